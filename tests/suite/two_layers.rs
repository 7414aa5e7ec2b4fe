//! The second depth layer (`SaoInputs::second_layer`), rendered by the depth
//! peel of `sao-scene` and read by the node: without one the node is the
//! one-layer node; with one it matches the CPU reference and sees geometry
//! the first layer hides, closer to the ray-traced truth.
//!
//! Tolerances (lavapipe, set by these runs):
//! - equality with the one-layer node: exact (same pipelines' arithmetic,
//!   the second layer's terms are 0);
//! - GPU against `sao_cpu::sample_layers` on the GPU's own pyramids: as in
//!   `gpu_vs_cpu`: 1e-3 per pixel, at most 1% of pixels up to 2/s;
//! - against the truth (256 rays, reference falloff, geometry pixels, 160x90):
//!   each hard case's two-layer RMSE at most its bound (measured + 0.01)
//!   and below the one-layer RMSE by at least the margin measured less half.

use crate::common::{self, gpu};
use sao::{Estimator, LayerCombine, Resolution, SaoError, SaoInputs, SaoSettings};
use sao_bench::scenes::SceneRun;
use sao_truth::metrics::errors;
use sao_truth::{Falloff, RayTracer};

/// A run of `scene` from its view at `w` x `h`, Depth32Float, reversed-Z.
fn scene_run(scene: &sao_scene::Scene, w: u32, h: u32, second: bool) -> SceneRun {
    let g = gpu();
    let mut r = SceneRun::of_scene(g, scene, w, h, false, false).expect("scene run");
    r.set_second_layer(g, second);
    r
}

fn settings(scene: &sao_scene::Scene) -> SaoSettings {
    SaoSettings {
        radius: scene.ao_radius,
        ..Default::default()
    }
}

#[test]
fn a_second_layer_with_nothing_behind_gives_the_one_layer_result() {
    let g = gpu();
    let scene = sao_scene::procedural::courtyard();
    let s = settings(&scene);
    let (w, h) = (160, 90);
    let mut one = scene_run(&scene, w, h, false);
    one.render(g, &s, false).expect("render");
    let passes = one.node.passes();
    let a = one.visibility(g);
    let bytes_one = one.node.allocated_bytes();
    // The same depth, and a second layer cleared to the far value (reversed-Z: 0).
    let empty = sao_scene::peel::Peel::new(&g.device, &one.prepass).target(&g.device, w, h);
    {
        let mut encoder = g.device.create_command_encoder(&Default::default());
        let view = empty.create_view(&Default::default());
        encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("clear"),
            color_attachments: &[],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(0.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        g.queue.submit([encoder.finish()]);
    }
    for combine in [LayerCombine::Sum, LayerCombine::Max] {
        let s2 = SaoSettings {
            layer_combine: combine,
            ..s
        };
        let inputs = SaoInputs {
            depth: &one.targets.depth,
            normals: None,
            second_layer: Some(&empty),
        };
        let mut node = sao::SaoNode::new(&g.device, &Default::default()).expect("node");
        node.prepare(&g.device, &g.queue, &inputs, &one.camera, &s2)
            .expect("prepare");
        let mut encoder = g.device.create_command_encoder(&Default::default());
        node.encode(&mut encoder);
        g.queue.submit([encoder.finish()]);
        let b: Vec<f32> = g.read_f32(node.output_texture(), 0, 1);
        assert_eq!(a, b, "{combine:?}: nothing behind must change nothing");
        assert_eq!(node.passes(), passes, "same passes");
        assert!(node.second_linear_depth().is_some());
        assert!(
            node.allocated_bytes() > bytes_one,
            "the second pyramid is allocated"
        );
    }
    // Without a second layer: no second pyramid, and a node that had one
    // drops it on the next one-layer prepare.
    assert!(one.node.second_linear_depth().is_none());
    one.set_second_layer(g, true);
    one.render(g, &s, false).expect("render");
    assert!(one.node.allocated_bytes() > bytes_one);
    one.set_second_layer(g, false);
    one.render(g, &s, false).expect("render");
    assert_eq!(one.node.allocated_bytes(), bytes_one);
    assert_eq!(one.visibility(g), a, "back to the one-layer result");
}

#[test]
fn an_open_plane_stays_exactly_one_with_a_second_layer_behind_it() {
    // A slab's top filling the view, its underside and the ground behind
    // it: the hidden surfaces lie below the top's tangent plane.
    let view = sao_scene::View {
        eye: glam::DVec3::new(0.0, 3.0, 2.0),
        target: glam::DVec3::new(0.0, 1.0, 0.0),
        fov_y: 0.8,
        near: 0.05,
        far: 200.0,
    };
    // Wider than the far plane: no ground or slab edge is in view.
    let slab = [(
        glam::Vec3::new(-300.0, 1.0, -300.0),
        glam::Vec3::new(300.0, 1.3, 300.0),
    )];
    let scene = sao_scene::procedural::boxes("slab", Some(100.0), &slab, view);
    let g = gpu();
    for combine in [LayerCombine::Sum, LayerCombine::Max] {
        for estimator in [Estimator::Reference, Estimator::Horizon, Estimator::Paper] {
            let s = SaoSettings {
                layer_combine: combine,
                estimator,
                ..settings(&scene)
            };
            let mut r = scene_run(&scene, 96, 64, true);
            r.render(g, &s, false).expect("render");
            let second = g.read_f32(r.node.second_linear_depth().expect("second"), 0, 1);
            let behind = second
                .iter()
                .filter(|z| !sao_cpu::is_sky(f64::from(**z)))
                .count();
            assert!(
                behind > 96 * 64 / 2,
                "the second layer holds the slab's underside: {behind}"
            );
            let v = r.visibility(g);
            let mut r1 = scene_run(&scene, 96, 64, false);
            r1.render(g, &s, false).expect("render");
            // The hidden layer adds nothing: the one-layer result, bit for
            // bit. (Both leave a few pixels of this 600 m slab at 1 - 1.2e-7,
            // f32 rounding of the one-layer estimator.)
            assert_eq!(
                v,
                r1.visibility(g),
                "{combine:?} {estimator:?}: differs from one layer"
            );
            let min = v.iter().copied().fold(1.0f32, f32::min);
            assert!(
                min > 0.9999,
                "{combine:?} {estimator:?}: open plane at {min}"
            );
        }
    }
}

#[test]
fn a_mismatched_second_layer_is_a_typed_error_and_replaces_nothing() {
    let g = gpu();
    let scene = sao_scene::procedural::box_on_plane();
    let s = settings(&scene);
    let mut r = scene_run(&scene, 64, 48, false);
    r.render(g, &s, false).expect("render");
    let good = r.visibility(g);
    let depth = &r.targets.depth;
    let usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING;
    let other = |w, h, format, samples| common::texture(format, usage, (w, h), samples);
    let d32 = wgpu::TextureFormat::Depth32Float;
    let cases = [
        (other(32, 48, d32, 1), "size"),
        (other(64, 48, wgpu::TextureFormat::Depth24Plus, 1), "format"),
        (other(64, 48, d32, 4), "sample count"),
    ];
    for (texture, what) in &cases {
        let inputs = SaoInputs {
            depth,
            normals: None,
            second_layer: Some(texture),
        };
        match r.node.prepare(&g.device, &g.queue, &inputs, &r.camera, &s) {
            Err(SaoError::SecondLayerMismatch { what: w, .. }) => assert_eq!(w, *what),
            other => panic!("{what}: expected SecondLayerMismatch, got {other:?}"),
        }
        assert!(r.node.passes().is_empty(), "stale after a failed prepare");
    }
    let bad_separation = SaoSettings {
        layer_separation: 0.0,
        ..s
    };
    assert!(matches!(
        r.node.prepare(
            &g.device,
            &g.queue,
            &SaoInputs {
                depth,
                normals: None,
                second_layer: None
            },
            &r.camera,
            &bad_separation
        ),
        Err(SaoError::InvalidSetting {
            name: "layer_separation",
            ..
        })
    ));
    assert_eq!(
        r.visibility(g),
        good,
        "the output keeps the last good frame"
    );
}

/// The GPU's two-layer sampling against the CPU reference on the GPU's own
/// pyramids, for `settings` on `scene` (blur off).
fn compare_with_cpu(name: &str, scene: &sao_scene::Scene, s: &SaoSettings) -> (usize, f64) {
    let g = gpu();
    let (w, h) = (64, 48);
    let mut r = scene_run(scene, w, h, true);
    r.render(g, s, false).expect("render");
    let levels = |t: &wgpu::Texture| -> Vec<sao_cpu::Image> {
        (0..r.node.mip_levels())
            .map(|m| sao_cpu::Image {
                width: (w >> m).max(1),
                height: (h >> m).max(1),
                data: g.read_f32(t, m, 1).into_iter().map(f64::from).collect(),
            })
            .collect()
    };
    let first = levels(r.node.linear_depth());
    let second = levels(r.node.second_linear_depth().expect("second layer"));
    let hidden = second[0]
        .data
        .iter()
        .filter(|z| !sao_cpu::is_sky(**z))
        .count();
    assert!(
        hidden > 0,
        "{name}: the peel found surfaces behind the first layer"
    );
    let frame = sao_cpu::Frame::new(&r.camera, w, h);
    let (cpu, _) = sao_cpu::sample_layers(
        &frame,
        s,
        &first,
        Some(&second),
        None,
        sao::SamplingPattern::Hashed,
    );
    let gpu_v = r.visibility(g);
    let diffs: Vec<f64> = cpu
        .data
        .iter()
        .zip(&gpu_v)
        .map(|(c, v)| (c - f64::from(*v)).abs())
        .collect();
    let over = diffs.iter().filter(|d| **d > 1e-3).count();
    let max = diffs.iter().copied().fold(0.0, f64::max);
    (over, max)
}

#[test]
fn two_layer_sampling_matches_the_cpu_reference() {
    let mut failures = Vec::new();
    for scene_name in ["slab_over_sphere", "nested_shells", "sphere_on_plane"] {
        let scene = sao_scene::procedural::by_name(scene_name).unwrap();
        for (label, s) in [
            (
                "sum",
                SaoSettings {
                    blur: false,
                    ..settings(&scene)
                },
            ),
            (
                "max",
                SaoSettings {
                    blur: false,
                    layer_combine: LayerCombine::Max,
                    ..settings(&scene)
                },
            ),
            (
                "horizon",
                SaoSettings {
                    blur: false,
                    estimator: Estimator::Horizon,
                    ..settings(&scene)
                },
            ),
            (
                "thin",
                SaoSettings {
                    blur: false,
                    thickness: Some(0.2),
                    ..settings(&scene)
                },
            ),
        ] {
            let (over, max) = compare_with_cpu(scene_name, &scene, &s);
            let allowed = 64 * 48 / 100;
            if over > allowed || max > 2.0 / f64::from(s.samples) {
                failures.push(format!(
                    "{scene_name}/{label}: {over} pixels over 1e-3 (max {max:.2e})"
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn two_layers_work_with_every_resolution_temporal_accumulation_and_bent_normals() {
    let g = gpu();
    let scene = sao_scene::procedural::slab_over_sphere();
    let base = settings(&scene);
    let mut one = scene_run(&scene, 96, 64, false);
    let mut two = scene_run(&scene, 96, 64, true);
    for (label, s) in [
        (
            "half",
            SaoSettings {
                resolution: Resolution::Half,
                ..base
            },
        ),
        (
            "quarter",
            SaoSettings {
                resolution: Resolution::Quarter,
                ..base
            },
        ),
        (
            "bent",
            SaoSettings {
                bent_normals: true,
                ..base
            },
        ),
        (
            "temporal",
            SaoSettings {
                temporal: Some(8),
                ..base
            },
        ),
    ] {
        one.render(g, &s, false).expect("one layer");
        two.render(g, &s, false).expect("two layers");
        let (a, b) = (one.visibility(g), two.visibility(g));
        assert!(
            b.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)),
            "{label}: range"
        );
        let mean = |v: &[f32]| v.iter().map(|x| f64::from(*x)).sum::<f64>() / v.len() as f64;
        let darker = a.iter().zip(&b).filter(|(x, y)| **y < **x - 0.01).count();
        // Measured: half resolution, means 0.99766 and 0.99692; quarter,
        // 0.99508 and 0.99492, 27 pixels darker by 0.01.
        assert!(
            mean(&b) < mean(&a) - 1e-4 && darker > 10,
            "{label}: the hidden underside darkens: {} vs {}, {darker} pixels by 0.01",
            mean(&b),
            mean(&a)
        );
        if s.bent_normals {
            let bent = common::read_rgba16(g, two.node.bent_normals_texture().expect("bent"));
            assert!(
                bent.iter().all(|p| p.iter().all(|c| c.is_finite())),
                "bent normals finite"
            );
        }
    }
}

/// RMSE against the truth (geometry pixels) of the one- and two-layer node
/// with the default settings on `scene` at 160x90.
fn against_truth(scene: &sao_scene::Scene) -> (f64, f64) {
    let g = gpu();
    let (w, h) = (160, 90);
    let s = settings(scene);
    let mut one = scene_run(scene, w, h, false);
    one.render(g, &s, false).expect("render");
    let geometry = one.geometry(g);
    let truth = RayTracer::new(scene).visibility_image(
        &scene.view,
        &one.camera,
        w,
        h,
        s.radius,
        256,
        Falloff::Reference,
    );
    let e1 = errors(&one.visibility(g), &truth, &geometry).rmse;
    let mut two = scene_run(scene, w, h, true);
    two.render(g, &s, false).expect("render");
    let e2 = errors(&two.visibility(g), &truth, &geometry).rmse;
    (e1, e2)
}

/// The medical body (24 organs, the product's own case) from its harness
/// view, when the shared scenes are there (`SAO_SCENES` or ../shared/scenes).
fn medical_body() -> sao_scene::Scene {
    let dir = std::env::var_os("SAO_SCENES")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| {
            std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/scenes")
        });
    let path = dir.join("medical/hra_vh_male_organs.glb");
    sao_bench::scenes::load(path.to_str().expect("utf-8 path"))
        .unwrap_or_else(|e| panic!("{e} (set SAO_SCENES to the shared scenes folder)"))
}

#[test]
fn two_layers_come_closer_to_the_truth_on_the_hard_cases() {
    let mut report = Vec::new();
    let mut scenes: Vec<(String, sao_scene::Scene)> =
        ["slab_over_sphere", "nested_shells", "box_behind_wall"]
            .iter()
            .map(|n| (n.to_string(), sao_scene::procedural::by_name(n).unwrap()))
            .collect();
    scenes.push(("medical body".into(), medical_body()));
    // (scene, bound on the two-layer RMSE, least gain over one layer):
    // measured + 0.005, and half the measured gain (one layer / two layers:
    // slab 0.0362 / 0.0273, shells 0.0072 / 0.0066, wall 0.0138 / 0.0138,
    // medical body 0.1777 / 0.1299). The wall is the control case: its
    // hidden surfaces lie within Δ of the visible ones, two layers must
    // only not be worse.
    let bounds = [
        (0.033, 0.0044),
        (0.012, 0.0003),
        (0.019, 0.0),
        (0.135, 0.024),
    ];
    let mut failures = Vec::new();
    for ((name, scene), (bound, gain)) in scenes.iter().zip(bounds) {
        let (e1, e2) = against_truth(scene);
        report.push(format!("{name}: one layer {e1:.4}, two layers {e2:.4}"));
        if e2 > bound || e1 - e2 < gain {
            failures.push(format!(
                "{name}: one layer {e1:.4}, two layers {e2:.4} (bound {bound}, gain >= {gain})"
            ));
        }
    }
    eprintln!("{report:#?}");
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn the_peel_refuses_bad_targets_and_separations_with_typed_errors() {
    use sao_scene::peel::PeelError;
    let g = gpu();
    let scene = sao_scene::procedural::box_on_plane();
    let r = scene_run(&scene, 32, 24, true);
    let (peel, target) = r.second.as_ref().expect("second layer on");
    let small = peel.target(&g.device, 16, 24);
    let mut encoder = g.device.create_command_encoder(&Default::default());
    let mut run = |second: &wgpu::Texture, sep: f32| {
        peel.encode(
            &g.device,
            &g.queue,
            &mut encoder,
            &r.gpu_scene,
            &r.targets.depth,
            second,
            &r.view,
            r.projection(),
            sep,
            &[],
        )
    };
    for sep in [f32::NAN, -1.0, f32::INFINITY] {
        assert!(
            matches!(run(target, sep), Err(PeelError::Separation(_))),
            "{sep}"
        );
    }
    assert!(matches!(run(&small, 0.1), Err(PeelError::Texture(_))));
    assert!(run(target, 0.1).is_ok());
}
