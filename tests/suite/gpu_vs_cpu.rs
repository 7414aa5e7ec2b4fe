//! The GPU passes against the CPU f64 reference (`sao-cpu`), pass by pass, on
//! small images of the procedural scenes, for every camera convention.
//!
//! Tolerances (lavapipe, Mesa 22.3.6, set by these runs):
//! - linear depth: relative 1e-5 (f32 rounding of the rational form);
//! - pyramid: exact (a point sample moves values, it computes nothing);
//! - sampling before blur: 1e-3 per pixel, except pixels where float rounding
//!   flips a discrete choice: a tap's pixel (`trunc(dir * h)` on an integer
//!   boundary, f32 on the GPU, f64 here) or the side the depth normal is taken
//!   from (a near-tie between the two neighbours' depth differences at a
//!   crease; seen once: courtyard/ortho pixel (53, 4), 7.4e-3). At most 1% of
//!   pixels may do so, by at most 2/s; both bounds are asserted. Set
//!   SAO_DEBUG_PIXELS=1 to list them;
//! - blur: 2e-3 per pixel on the same input.

use crate::common;

use common::{compare, run_with};
use sao::{DepthConvention, Estimator, SaoCamera, SaoSettings};
use sao_cpu::{Frame, Image};

const W: u32 = 64;
const H: u32 = 48;

fn image(w: u32, h: u32, v: &[f32]) -> Image {
    Image {
        width: w,
        height: h,
        data: v.iter().map(|&x| f64::from(x)).collect(),
    }
}

struct Case {
    name: &'static str,
    scene: sao_scene::Scene,
    camera: SaoCamera,
    settings: SaoSettings,
    normals: bool,
}

fn cases() -> Vec<Case> {
    use DepthConvention::*;
    let mut out = Vec::new();
    let base = SaoSettings {
        blur: false,
        ..Default::default()
    };
    for scene_name in [
        "courtyard",
        "box_on_plane",
        "sphere_on_plane",
        "inside_corner",
    ] {
        let scene = sao_scene::procedural::by_name(scene_name).unwrap();
        let v = scene.view;
        let settings = SaoSettings {
            radius: scene.ao_radius,
            ..base
        };
        for (name, camera) in [
            (
                "standard",
                SaoCamera::perspective(v.fov_y, v.near, v.far, Standard),
            ),
            (
                "reversed",
                SaoCamera::perspective(v.fov_y, v.near, v.far, ReversedZ),
            ),
            (
                "infinite",
                SaoCamera::perspective(v.fov_y, v.near, f64::INFINITY, Standard),
            ),
            (
                "reversed_infinite",
                SaoCamera::perspective(v.fov_y, v.near, f64::INFINITY, ReversedZ),
            ),
            (
                "ortho",
                SaoCamera::orthographic(6.0, v.near, v.far, Standard),
            ),
            (
                "ortho_reversed",
                SaoCamera::orthographic(6.0, v.near, v.far, ReversedZ),
            ),
        ] {
            out.push(Case {
                name,
                scene: scene.clone(),
                camera,
                settings,
                normals: false,
            });
        }
        out.push(Case {
            name: "paper_estimator",
            scene: scene.clone(),
            camera: SaoCamera::perspective(v.fov_y, v.near, v.far, ReversedZ),
            settings: SaoSettings {
                estimator: Estimator::Paper,
                samples: 20,
                ..settings
            },
            normals: false,
        });
        for (name, samples, thickness) in
            [("horizon", 11, None), ("horizon_thin_s20", 20, Some(0.2))]
        {
            out.push(Case {
                name,
                scene: scene.clone(),
                camera: SaoCamera::perspective(v.fov_y, v.near, v.far, ReversedZ),
                settings: SaoSettings {
                    estimator: Estimator::Horizon,
                    samples,
                    thickness,
                    ..settings
                },
                normals: false,
            });
        }
        out.push(Case {
            name: "horizon_ortho",
            scene: scene.clone(),
            camera: SaoCamera::orthographic(6.0, v.near, v.far, Standard),
            settings: SaoSettings {
                estimator: Estimator::Horizon,
                ..settings
            },
            normals: false,
        });
        out.push(Case {
            name: "thin_surfaces",
            scene: scene.clone(),
            camera: SaoCamera::perspective(v.fov_y, v.near, v.far, ReversedZ),
            settings: SaoSettings {
                thickness: Some(0.1),
                ..settings
            },
            normals: false,
        });
        out.push(Case {
            name: "normal_buffer",
            scene: scene.clone(),
            camera: SaoCamera::perspective(v.fov_y, v.near, v.far, ReversedZ),
            settings,
            normals: true,
        });
    }
    out
}

#[test]
fn every_pass_matches_the_cpu_reference() {
    let mut report = Vec::new();
    let mut failures = Vec::new();
    for case in cases() {
        let label = format!("{}/{}", case.scene.name, case.name);
        let g = run_with(
            &case.scene,
            case.scene.view,
            case.camera,
            &case.settings,
            W,
            H,
            wgpu::TextureFormat::Depth32Float,
            case.normals,
        );
        let frame = Frame::new(&case.camera, W, H);

        // Pass 1: linear depth from the same raw depth.
        let z_cpu = sao_cpu::linear_depth(&frame, &g.depth);
        let rel = z_cpu
            .data
            .iter()
            .zip(&g.levels[0])
            .map(|(c, &gz)| {
                if sao_cpu::is_sky(*c) {
                    if sao_cpu::is_sky(f64::from(gz)) {
                        0.0
                    } else {
                        1.0
                    }
                } else {
                    (c - f64::from(gz)).abs() / c.abs().max(1e-30)
                }
            })
            .fold(0.0f64, f64::max);
        if rel > 1e-5 {
            failures.push(format!("{label}: linear depth rel err {rel:e}"));
        }

        // Pass 2: the pyramid from the GPU's own mip 0, exactly.
        assert_eq!(
            g.levels.len() as u32,
            frame.max_mip(&case.settings) + 1,
            "{label}: mip count"
        );
        let cpu_levels = sao_cpu::pyramid(image(W, H, &g.levels[0]), frame.max_mip(&case.settings));
        for (m, (c, gl)) in cpu_levels.iter().zip(&g.levels).enumerate() {
            let same = c.data.iter().zip(gl).all(|(a, &b)| *a == f64::from(b));
            if !same {
                failures.push(format!("{label}: mip {m} differs"));
            }
        }

        // Pass 3: sampling on the GPU's pyramid.
        let gpu_levels: Vec<Image> = g
            .levels
            .iter()
            .enumerate()
            .map(|(m, l)| image((W >> m).max(1), (H >> m).max(1), l))
            .collect();
        let normals: Option<Vec<[f64; 3]>> = g.normals.as_ref().filter(|_| case.normals).map(|n| {
            n.iter()
                .map(|v| [f64::from(v[0]), f64::from(v[1]), f64::from(v[2])])
                .collect()
        });
        // The CPU reference's keys feed its blur below: the GPU blur derives
        // its own from the z pyramid, so the comparison checks that too.
        let (a_cpu, key_cpu) =
            sao_cpu::sample(&frame, &case.settings, &gpu_levels, normals.as_deref());
        let a_gpu: Vec<f64> = g.ao.iter().map(|a| f64::from(a[0])).collect();
        let (max_err, over) = compare(&a_cpu.data, &a_gpu, 1e-3);
        if std::env::var_os("SAO_DEBUG_PIXELS").is_some() {
            for (i, (c, g)) in a_cpu.data.iter().zip(&a_gpu).enumerate() {
                if (c - g).abs() > 1e-3 {
                    println!(
                        "{label}: px ({}, {}) cpu {c} gpu {g}",
                        i as u32 % W,
                        i as u32 / W
                    );
                }
            }
        }
        let flip_bound = 2.0 / f64::from(case.settings.samples);
        let n = (W * H) as usize;
        report.push(format!(
            "{label}: sampling max {max_err:.2e}, {over}/{n} over 1e-3"
        ));
        if over * 100 > n || max_err > flip_bound {
            failures.push(format!(
                "{label}: sampling max {max_err:e}, {over} px over 1e-3"
            ));
        }

        // Pass 4: both blur axes on the GPU's own sampling output.
        let blurred = SaoSettings {
            blur: true,
            ..case.settings
        };
        let g2 = run_with(
            &case.scene,
            case.scene.view,
            case.camera,
            &blurred,
            W,
            H,
            wgpu::TextureFormat::Depth32Float,
            case.normals,
        );
        let a_in = image(W, H, &a_gpu.iter().map(|&v| v as f32).collect::<Vec<_>>());
        let k_in = image(
            W,
            H,
            &key_cpu.data.iter().map(|&v| v as f32).collect::<Vec<_>>(),
        );
        let b_cpu = sao_cpu::blur(
            &blurred,
            &sao_cpu::blur(&blurred, &a_in, &k_in, 0),
            &k_in,
            1,
        );
        let b_gpu: Vec<f64> = g2.ao.iter().map(|a| f64::from(a[0])).collect();
        let (blur_err, _) = compare(&b_cpu.data, &b_gpu, 2e-3);
        report.push(format!("{label}: blur max {blur_err:.2e}"));
        if blur_err > 2e-3 {
            failures.push(format!("{label}: blur err {blur_err:e}"));
        }
    }
    println!("{}", report.join("\n"));
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The deinterleaved sampling pattern (`SamplingPattern::Deinterleaved`)
/// against the CPU reference with the same rotations, before the blur, at a
/// size whose quads do not split evenly into layers (odd quad counts, a
/// partial last workgroup), with the sum and horizon estimators: the same
/// tolerances as the hashed pass. The reference with the hashed rotations
/// must not match (the pattern really changes the rotations), and every
/// pixel is written (a quad the layer mapping lost would keep the fresh
/// target's 0).
#[test]
fn deinterleaved_sampling_matches_the_cpu_reference() {
    use sao::SamplingPattern;
    use sao_bench::scenes::SceneRun;
    let (w, h) = (70, 46); // 35 x 23 quads: odd both ways
    let gpu = common::gpu();
    let mut failures = Vec::new();
    for (scene_name, estimator) in [
        ("courtyard", Estimator::Reference),
        ("box_on_plane", Estimator::Reference),
        ("inside_corner", Estimator::Horizon),
    ] {
        let scene = sao_scene::procedural::by_name(scene_name).unwrap();
        let settings = SaoSettings {
            radius: scene.ao_radius,
            blur: false,
            estimator,
            ..Default::default()
        };
        let desc = sao::SaoDescriptor {
            sampling: SamplingPattern::Deinterleaved,
            ..Default::default()
        };
        let mut run = SceneRun::of_scene_with(gpu, &scene, w, h, false, &desc).expect("scene");
        run.render(gpu, &settings, false).expect("render");
        let levels: Vec<Image> = (0..run.node.mip_levels())
            .map(|m| {
                image(
                    (w >> m).max(1),
                    (h >> m).max(1),
                    &gpu.read_f32(run.node.linear_depth(), m, 1),
                )
            })
            .collect();
        let ao: Vec<f64> = gpu
            .read_f32(run.node.output_texture(), 0, 1)
            .into_iter()
            .map(f64::from)
            .collect();
        let frame = Frame::new(&run.camera, w, h);
        let (cpu, _) = sao_cpu::sample_layers(
            &frame,
            &settings,
            &levels,
            None,
            None,
            SamplingPattern::Deinterleaved,
        );
        let (hashed, _) = sao_cpu::sample(&frame, &settings, &levels, None);
        let (max_err, over) = compare(&cpu.data, &ao, 1e-3);
        let (_, over_hashed) = compare(&hashed.data, &ao, 1e-3);
        let n = ao.len();
        println!(
            "{scene_name} ({estimator:?}): deinterleaved max {max_err:.2e}, {over}/{n} over 1e-3; against the hashed reference {over_hashed}/{n} over 1e-3"
        );
        if over * 100 > n || max_err > 2.0 / f64::from(settings.samples) {
            failures.push(format!(
                "{scene_name}: max {max_err:e}, {over} px over 1e-3"
            ));
        }
        // Open ground is 1 under any rotation: 1% of the pixels must differ.
        if over_hashed * 100 < n {
            failures.push(format!(
                "{scene_name}: only {over_hashed}/{n} px differ from the hashed rotations"
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
