//! Bent normals: the mean unoccluded direction the sampling pass
//! can write beside visibility. Checked against geometry, not recorded output.

use crate::common;

use common::{Frame, camera, gpu, plane_view, run, run_with};
use glam::{DMat3, DVec3};
use sao::{DepthConvention, Resolution, SaoSettings};
use sao_scene::procedural;

fn settings(radius: f32) -> SaoSettings {
    SaoSettings {
        radius,
        bent_normals: true,
        ..Default::default()
    }
}

/// World-space bent normal and position of every covered pixel.
fn world_bent(f: &Frame) -> Vec<(DVec3, DVec3)> {
    let to_world = DMat3::from_mat4(f.view.view_matrix()).inverse();
    let bent = f.bent.as_ref().expect("bent normals were asked for");
    let mut out = Vec::new();
    for y in 0..f.height {
        for x in 0..f.width {
            let b = bent[(y * f.width + x) as usize];
            if let Some(p) = f.world_pos(x, y) {
                assert_eq!(b[3], 1.0, "covered pixel ({x}, {y}) has w = {}", b[3]);
                let v = DVec3::new(b[0].into(), b[1].into(), b[2].into());
                assert!((v.length() - 1.0).abs() < 2e-3, "not unit: {v}");
                out.push(((to_world * v).normalize(), p));
            } else {
                assert_eq!(b[3], 0.0, "sky pixel ({x}, {y}) has w = {}", b[3]);
            }
        }
    }
    out
}

#[test]
fn without_occluders_the_bent_normal_is_the_surface_normal() {
    let scene = procedural::plane();
    let view = plane_view(50.0, 6.0);
    for (normal_buffer, resolution) in [
        (false, Resolution::Full),
        (true, Resolution::Full),
        (false, Resolution::Half),
    ] {
        let s = SaoSettings {
            resolution,
            ..settings(1.0)
        };
        let f = run_with(
            &scene,
            view,
            camera(&view, DepthConvention::ReversedZ),
            &s,
            128,
            96,
            wgpu::TextureFormat::Depth32Float,
            normal_buffer,
        );
        let bent = world_bent(&f);
        assert!(bent.len() > 5000);
        let mut cos: Vec<f64> = bent.iter().map(|(b, _)| b.dot(DVec3::Y)).collect();
        cos.sort_by(f64::total_cmp);
        println!(
            "normal buffer {normal_buffer}, {resolution:?}: worst {:.3} deg, 1st percentile {:.3} deg",
            cos[0].acos().to_degrees(),
            cos[cos.len() / 100].acos().to_degrees()
        );
        let worst = cos[0];
        // 1 degree; half floats hold a unit vector to about 5e-4.
        assert!(
            worst > 1f64.to_radians().cos(),
            "normal buffer {normal_buffer}, {resolution:?}: a bent normal is {:.2} deg off the plane's normal",
            worst.acos().to_degrees()
        );
    }
}

#[test]
fn near_a_contact_the_bent_normal_tilts_away_from_the_plane() {
    // Sphere of radius 1 touching the plane y = 0 at the origin.
    let scene = procedural::sphere_on_plane();
    let view = scene.view;
    let f = run(
        &scene,
        view,
        camera(&view, DepthConvention::ReversedZ),
        &settings(1.0),
        192,
        128,
    );
    let centre = DVec3::new(0.0, 1.0, 0.0);
    let (mut sphere, mut sphere_up, mut sphere_lean) = (0, 0, 0.0);
    let (mut near, mut near_tilt) = (0, 0.0);
    let mut far_worst: f64 = 1.0;
    for (b, p) in world_bent(&f) {
        let d = DVec3::new(p.x, 0.0, p.z).length();
        if p.y.abs() < 1e-3 {
            if d < 1.0 {
                near += 1;
                near_tilt += 1.0 - b.y;
            } else if d > 3.0 {
                far_worst = far_worst.min(b.y);
            }
        } else if (0.05..0.5).contains(&p.y) {
            // The sphere's underside: its bent normal rises, away from the plane.
            let n = (p - centre).normalize();
            sphere += 1;
            sphere_up += usize::from(b.y > n.y);
            sphere_lean += b.y - n.y;
        }
    }
    assert!(
        sphere > 50 && near > 50,
        "{sphere} sphere and {near} plane pixels"
    );
    let sphere_lean = sphere_lean / sphere as f64;
    let near_tilt = near_tilt / near as f64;
    println!(
        "sphere underside: {sphere_up}/{sphere} rise, mean +{sphere_lean:.3} in y; plane within 1 of the contact: mean 1 - b.y {near_tilt:.4}; open plane worst b.y {far_worst:.6}"
    );
    assert!(sphere_up * 10 >= sphere * 9, "{sphere_up} of {sphere} rise");
    assert!(sphere_lean > 0.05, "mean rise {sphere_lean}");
    // The plane under the sphere is occluded, so its bent normal leaves the
    // vertical; far from the sphere it is the plane's normal (1 degree).
    assert!(near_tilt > 0.01, "plane near the contact: {near_tilt}");
    assert!(
        far_worst > 1f64.to_radians().cos(),
        "open plane: {far_worst}"
    );
}

#[test]
fn bent_normals_are_allocated_only_when_asked_for() {
    let scene = procedural::box_on_plane();
    let view = scene.view;
    let cam = camera(&view, DepthConvention::ReversedZ);
    let g = gpu();
    let mut r = sao_bench::scenes::SceneRun::new(
        g,
        &scene,
        view,
        cam,
        wgpu::TextureFormat::Depth32Float,
        false,
        64,
        48,
        false,
    )
    .expect("node");
    let off = SaoSettings {
        radius: 0.5,
        ..Default::default()
    };
    r.render(g, &off, false).expect("render");
    assert!(
        r.node.bent_normals().is_none(),
        "off by default: no texture"
    );
    r.render(g, &settings(0.5), false).expect("render");
    assert!(r.node.bent_normals().is_some());
    r.render(g, &off, false).expect("render");
    assert!(r.node.bent_normals().is_none(), "freed when turned off");
    // The visibility does not depend on whether bent normals are written.
    let plain = run(&scene, view, cam, &off, 64, 48).visibility();
    let with = run(&scene, view, cam, &settings(0.5), 64, 48);
    assert!(with.bent.is_some());
    let worst = plain
        .iter()
        .zip(with.visibility())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(
        worst < 1e-5,
        "bent normals changed the visibility by {worst}"
    );
}
