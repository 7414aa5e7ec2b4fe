//! The ground-truth ray tracer against analytic obscurance, and the metrics on
//! synthetic images with known answers. No GPU needed.

use glam::Vec3;
use sao_truth::metrics::{edge_mask, errors, flip_mean, ssim};
use sao_truth::{Falloff, RayTracer};

#[test]
fn metrics_have_their_known_values() {
    let zero = vec![0.0f32; 100];
    let e = errors(&zero, &zero, &[]);
    assert_eq!((e.rmse, e.mae, e.p99, e.count), (0.0, 0.0, 0.0, 100));
    let shifted = vec![0.1f32; 100];
    let e = errors(&shifted, &zero, &[]);
    assert!(
        (e.rmse - 0.1).abs() < 1e-7 && (e.mae - 0.1).abs() < 1e-7 && (e.p99 - 0.1).abs() < 1e-7
    );
    // One outlier of 100 is above the 99th percentile; two are not.
    let mut one = zero.clone();
    one[7] = 1.0;
    assert_eq!(errors(&one, &zero, &[]).p99, 0.0);
    one[8] = 1.0;
    assert_eq!(errors(&one, &zero, &[]).p99, 1.0);
    // [0, 0.2] against 0: rmse sqrt(0.02), mae 0.1.
    let e = errors(&[0.0, 0.2], &[0.0, 0.0], &[]);
    assert!((e.rmse - 0.02f64.sqrt()).abs() < 1e-7 && (e.mae - 0.1).abs() < 1e-7);
    // The mask restricts the comparison.
    let e = errors(&[0.0, 0.5], &[0.0, 0.0], &[true, false]);
    assert_eq!((e.rmse, e.count), (0.0, 1));
}

#[test]
fn ssim_and_flip_rank_images_by_how_different_they_are() {
    let (w, h) = (64u32, 48u32);
    // A smooth ramp with a dark disk: structure for SSIM to see.
    let a: Vec<f32> = (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f32, (i / w) as f32);
            let disk = ((x - 30.0).powi(2) + (y - 20.0).powi(2)).sqrt() < 10.0;
            if disk { 0.2 } else { 0.5 + 0.4 * x / w as f32 }
        })
        .collect();
    // Deterministic checker noise of two amplitudes.
    let noisy = |amp: f32| -> Vec<f32> {
        a.iter()
            .enumerate()
            .map(|(i, v)| {
                v + if (i + i / w as usize).is_multiple_of(2) {
                    amp
                } else {
                    -amp
                }
            })
            .collect()
    };
    let (small, large) = (noisy(0.03), noisy(0.15));
    let inverse: Vec<f32> = a.iter().map(|v| 1.0 - v).collect();
    let s = |b: &[f32]| ssim(b, &a, w, h, &[]).expect("sizes match");
    let f = |b: &[f32]| flip_mean(b, &a, w, h, &[]).expect("sizes match");
    assert!(
        (s(&a) - 1.0).abs() < 1e-9,
        "SSIM of an image with itself: {}",
        s(&a)
    );
    assert!(
        f(&a).abs() < 1e-6,
        "FLIP of an image with itself: {}",
        f(&a)
    );
    assert!(s(&a) > s(&small) && s(&small) > s(&large) && s(&large) > s(&inverse));
    assert!(f(&a) < f(&small) && f(&small) < f(&large) && f(&large) < f(&inverse));
    assert!(
        s(&inverse) < 0.5 && f(&inverse) > 0.3,
        "{} {}",
        s(&inverse),
        f(&inverse)
    );
    // Masked: all pixels selected is the unmasked score; selecting only the
    // left half (window-aligned at x = 32) of an image whose right half is
    // inverted scores the left half alone (identical: 1), selecting the
    // right half scores it as low as the inverse; no pixel selected is NaN.
    assert!((ssim(&large, &a, w, h, &vec![true; a.len()]).unwrap() - s(&large)).abs() < 1e-9);
    let half: Vec<f32> = (0..w * h)
        .map(|i| {
            let v = a[i as usize];
            if i % w < 32 { v } else { 1.0 - v }
        })
        .collect();
    let left: Vec<bool> = (0..w * h).map(|i| i % w < 32).collect();
    let right: Vec<bool> = left.iter().map(|l| !l).collect();
    assert!((ssim(&half, &a, w, h, &left).unwrap() - 1.0).abs() < 1e-9);
    assert!(ssim(&half, &a, w, h, &right).unwrap() < 0.5);
    assert!(
        ssim(&half, &a, w, h, &vec![false; a.len()])
            .unwrap()
            .is_nan()
    );
    assert_eq!(
        ssim(&a, &a, w, h, &[true; 3]),
        None,
        "a mask of another size"
    );
    // Sizes that do not match the data are refused, not a panic.
    assert_eq!(ssim(&a, &a, w + 1, h, &[]), None);
    assert_eq!(flip_mean(&a, &a[1..], w, h, &[]), None);
}

#[test]
fn the_edge_mask_is_a_band_around_depth_steps_and_sky() {
    // 10x4: depth -1 left of x = 5, -3 from x = 5: a vertical step.
    let (w, h) = (10u32, 4u32);
    let z: Vec<f32> = (0..w * h)
        .map(|i| if i % w < 5 { -1.0 } else { -3.0 })
        .collect();
    let sky = |z: f32| z < -1e20;
    let m = edge_mask(&z, w, h, 0.1, 0, sky);
    let cols: Vec<u32> = (0..w).filter(|&x| m[x as usize]).collect();
    assert_eq!(cols, vec![4, 5]);
    let m = edge_mask(&z, w, h, 0.1, 2, sky);
    let cols: Vec<u32> = (0..w).filter(|&x| m[x as usize]).collect();
    assert_eq!(cols, vec![2, 3, 4, 5, 6, 7]);
    // A smooth slope is no edge; a sky boundary is.
    let slope: Vec<f32> = (0..w * h).map(|i| -1.0 - 0.01 * (i % w) as f32).collect();
    assert!(edge_mask(&slope, w, h, 0.1, 1, sky).iter().all(|e| !e));
    let mut with_sky = slope.clone();
    with_sky[0] = -1e30;
    assert!(edge_mask(&with_sky, w, h, 0.1, 0, sky)[1]);
}

#[test]
fn a_point_on_an_infinite_plane_sees_no_obscurance() {
    let rt = RayTracer::new(&sao_scene::procedural::plane());
    for falloff in [Falloff::Binary, Falloff::Reference] {
        let a = rt.visibility_at(Vec3::new(3.0, 0.0, -2.0), Vec3::Y, 1.0, 256, falloff, 1);
        assert_eq!(a, 1.0);
    }
}

/// Cosine-weighted directions project uniformly onto the unit disk; a wall at
/// distance d is hit within r exactly when the disk coordinate toward it is
/// greater than d / r, at distance t = d / u.
fn corner_obscurance(a: f64, falloff: Falloff) -> f64 {
    let n = 1500;
    let (mut inside, mut occluded) = (0u64, 0.0f64);
    for i in 0..n {
        for j in 0..n {
            let u = 2.0 * (i as f64 + 0.5) / n as f64 - 1.0;
            let w = 2.0 * (j as f64 + 0.5) / n as f64 - 1.0;
            if u * u + w * w > 1.0 {
                continue;
            }
            inside += 1;
            if u > a {
                occluded += match falloff {
                    Falloff::Binary => 1.0,
                    Falloff::Reference => (1.0 - (a / u).powi(2)).powi(3),
                };
            }
        }
    }
    occluded / inside as f64
}

#[test]
fn the_inside_corner_matches_the_analytic_integral() {
    let rt = RayTracer::new(&sao_scene::procedural::inside_corner());
    let r = 1.0f32;
    for a in [0.0f64, 0.25, 0.5, 0.75, 1.2] {
        // A floor point at distance a r from the wall x = 0, far from the wall z = 0.
        let p = Vec3::new(a as f32 * r + 1e-4, 0.0, 25.0);
        // Closed form for the binary falloff: the disk segment u > a.
        let closed = if a < 1.0 {
            (a.acos() - a * (1.0 - a * a).sqrt()) / std::f64::consts::PI
        } else {
            0.0
        };
        assert!(
            (corner_obscurance(a, Falloff::Binary) - closed).abs() < 2e-3,
            "quadrature check at a = {a}"
        );
        for falloff in [Falloff::Binary, Falloff::Reference] {
            let expected = 1.0 - corner_obscurance(a, falloff);
            let traced = f64::from(rt.visibility_at(p, Vec3::Y, r, 4096, falloff, 7));
            assert!(
                (traced - expected).abs() < 0.01,
                "{falloff:?} a = {a}: traced {traced}, expected {expected}"
            );
        }
    }
}

#[test]
fn the_traced_image_is_deterministic_finite_and_dark_at_contacts() {
    let scene = sao_scene::procedural::box_on_plane();
    let cam = sao::SaoCamera::perspective(
        scene.view.fov_y,
        scene.view.near,
        scene.view.far,
        sao::DepthConvention::ReversedZ,
    );
    let rt = RayTracer::new(&scene);
    let img = rt.visibility_image(&scene.view, &cam, 48, 36, 0.5, 64, Falloff::Reference);
    assert_eq!(
        img,
        rt.visibility_image(&scene.view, &cam, 48, 36, 0.5, 64, Falloff::Reference)
    );
    assert!(img.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)));
    let min = img.iter().copied().fold(1.0, f32::min);
    assert!(
        min < 0.8,
        "the contact between box and ground is occluded: min {min}"
    );
    assert!(
        img.iter().filter(|v| **v == 1.0).count() > 48 * 36 / 4,
        "open ground and sky stay 1"
    );
}

/// A top-down view of `boxes` on a ground plane, 48x36, and its layered truth
/// (64 rays, r = 0.5, reference falloff, separation `delta`).
fn layered_top_down(
    boxes: &[(Vec3, Vec3)],
    delta: f32,
) -> (sao_truth::LayeredVisibility, Vec<f32>) {
    let view = sao_scene::View {
        eye: glam::DVec3::new(0.0, 5.0, 0.0),
        target: glam::DVec3::ZERO,
        fov_y: 1.0,
        near: 0.05,
        far: 100.0,
    };
    let scene = sao_scene::procedural::boxes("layers", Some(50.0), boxes, view);
    let cam = sao::SaoCamera::perspective(
        view.fov_y,
        view.near,
        view.far,
        sao::DepthConvention::ReversedZ,
    );
    let rt = RayTracer::new(&scene);
    let layered =
        rt.layered_visibility_image(&view, &cam, 48, 36, 0.5, 64, Falloff::Reference, delta);
    let plain = rt.visibility_image(&view, &cam, 48, 36, 0.5, 64, Falloff::Reference);
    (layered, plain)
}

#[test]
fn the_layered_truth_is_the_truth_and_its_classes_sum_to_it() {
    let slab = [(Vec3::new(-1.0, 0.15, -1.0), Vec3::new(1.0, 0.45, 1.0))];
    let (layered, plain) = layered_top_down(&slab, 0.1);
    assert_eq!(layered.truth, plain, "same rays, seeds and falloff");
    for (t, o) in layered.truth.iter().zip(&layered.occlusion) {
        assert!(o.iter().all(|v| (0.0..=1.0).contains(v)));
        assert!(
            (1.0 - t - o.iter().sum::<f32>()).abs() < 1e-5,
            "truth {t}, classes {o:?}"
        );
    }
    // Depth layers: the slab's top at 4.55, its underside (0.3 behind) second.
    let centre = 18 * 48 + 24;
    let (d1, d2) = (
        layered.layers.first[centre].unwrap(),
        layered.layers.second[centre].unwrap(),
    );
    assert!(
        (d1 - 4.55).abs() < 1e-3 && (d2 - 4.85).abs() < 1e-3,
        "layers {d1} {d2}"
    );
}

#[test]
fn a_floating_slab_occludes_the_ground_from_the_second_layer() {
    // Seen from straight above, the ground around a slab floating 0.15 over it
    // is shaded by the slab's underside, which the depth buffer hides behind
    // the slab's top: the second layer (0.3 behind the top, Δ = 0.1) holds it.
    let slab = [(Vec3::new(-1.0, 0.15, -1.0), Vec3::new(1.0, 0.45, 1.0))];
    let (layered, _) = layered_top_down(&slab, 0.1);
    let all = vec![true; layered.truth.len()];
    let s = layered.shares(&all);
    assert!(
        s[1] > 0.5 && s[0] < 0.3,
        "shares first/second/hidden/off {s:?}"
    );
    let e1 = errors(&layered.first_layer_ceiling(), &layered.truth, &all).rmse;
    let e2 = errors(&layered.two_layer_ceiling(), &layered.truth, &all).rmse;
    // Measured: 0.0122 and 0.0035.
    assert!(
        e1 > 0.008 && e2 < 0.5 * e1,
        "ceilings: one layer {e1}, two layers {e2}"
    );
}

#[test]
fn an_occluder_outside_the_image_is_off_screen_and_visible_surfaces_are_first() {
    // A wall just right of the frame (half width at the ground: 5 tan(0.5)
    // 4/3 = 3.64): all the ground's occlusion comes from off screen.
    let wall = [(Vec3::new(3.7, 0.0, -5.0), Vec3::new(4.0, 3.0, 5.0))];
    let (layered, _) = layered_top_down(&wall, 0.1);
    let all = vec![true; layered.truth.len()];
    let s = layered.shares(&all);
    assert!(s[3] > 0.95, "shares first/second/hidden/off {s:?}");
    // The inside corner seen from its own view: every occluder is visible.
    let scene = sao_scene::procedural::inside_corner();
    let cam = sao::SaoCamera::perspective(
        scene.view.fov_y,
        scene.view.near,
        scene.view.far,
        sao::DepthConvention::ReversedZ,
    );
    let l = RayTracer::new(&scene).layered_visibility_image(
        &scene.view,
        &cam,
        48,
        36,
        scene.ao_radius,
        64,
        Falloff::Reference,
        0.25 * scene.ao_radius,
    );
    let s = l.shares(&vec![true; l.truth.len()]);
    assert!(s[0] > 0.9, "inside corner: shares {s:?}");
}
