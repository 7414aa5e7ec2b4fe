//! The truth follows a clip: tracing a scene cut by
//! `sao_scene::clip::ClipPlanes::clip_scene` sees no occlusion from the
//! geometry cut away.

use glam::{DVec4, Vec3};
use sao_scene::clip::ClipPlanes;
use sao_scene::{Object, Scene};
use sao_truth::{Falloff, RayTracer};

fn quad(a: Vec3, b: Vec3, c: Vec3, n: Vec3) -> Object {
    Object {
        positions: vec![a, b, c, a + c - b],
        normals: vec![n; 4],
        indices: vec![0, 1, 2, 0, 2, 3],
        ..Default::default()
    }
}

#[test]
fn the_truth_of_a_clipped_scene_has_no_occlusion_from_what_was_cut() {
    let ground = quad(
        Vec3::new(-2.0, 0.0, -2.0),
        Vec3::new(2.0, 0.0, -2.0),
        Vec3::new(2.0, 0.0, 2.0),
        Vec3::Y,
    );
    let fin = quad(
        Vec3::new(0.0, 0.0, -1.0),
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(0.0, 1.0, 1.0),
        Vec3::X,
    );
    let with_fin = Scene {
        objects: vec![ground.clone(), fin],
        ..Default::default()
    };
    let without_fin = Scene {
        objects: vec![ground],
        ..Default::default()
    };
    // Keep y <= 0.01: the fin is cut away, the ground stays.
    let planes = ClipPlanes::new(&[DVec4::new(0.0, -1.0, 0.0, 0.01)]).unwrap();
    let cut = planes.clip_scene(&with_fin);
    let visibility = |s: &Scene| {
        RayTracer::new(s).visibility_at(
            Vec3::new(0.1, 1e-4, 0.0),
            Vec3::Y,
            0.5,
            256,
            Falloff::Reference,
            7,
        )
    };
    let (v_fin, v_none, v_cut) = (
        visibility(&with_fin),
        visibility(&without_fin),
        visibility(&cut),
    );
    assert!(
        v_fin < v_none - 0.1,
        "the fin occludes: {v_fin} vs {v_none}"
    );
    assert_eq!(v_cut, v_none, "the cut fin still occludes");
}
