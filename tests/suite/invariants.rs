//! What any correct AO must do, checked on the GPU: flat planes are open at
//! every view angle, contact shadows are dark and end at the radius, outputs
//! are finite and in [0, 1] with sky exactly 1, and only the work asked for
//! is recorded.

use crate::common;

use common::{camera, gpu, plane_view, run, run_with, texture};
use sao::{DepthConvention, SaoCamera, SaoPass, SaoSettings};
use sao_scene::procedural;

fn non_sky_min(f: &common::Frame) -> f32 {
    f.ao.iter()
        .filter(|a| a[1] < 1.0)
        .map(|a| a[0])
        .fold(1.0, f32::min)
}

#[test]
fn a_flat_plane_is_open_at_every_view_angle_up_to_85_degrees() {
    let scene = procedural::plane();
    let mut report = Vec::new();
    for (depth, estimator) in [
        (DepthConvention::Standard, sao::Estimator::Reference),
        (DepthConvention::ReversedZ, sao::Estimator::Reference),
        (DepthConvention::Standard, sao::Estimator::Horizon),
        (DepthConvention::ReversedZ, sao::Estimator::Horizon),
    ] {
        for normals in [false, true] {
            for angle in [0.0, 20.0, 45.0, 60.0, 70.0, 75.0, 80.0, 85.0] {
                let view = plane_view(angle, 4.0);
                let settings = SaoSettings {
                    radius: 1.0,
                    estimator,
                    ..Default::default()
                };
                let f = run_with(
                    &scene,
                    view,
                    camera(&view, depth),
                    &settings,
                    160,
                    120,
                    wgpu::TextureFormat::Depth32Float,
                    normals,
                );
                let covered = f.ao.iter().filter(|a| a[1] < 1.0).count();
                assert!(
                    covered > 1000,
                    "{angle} deg: the plane covers only {covered} px"
                );
                let min = non_sky_min(&f);
                report.push(format!(
                    "{estimator:?} {depth:?} normals={normals} {angle} deg: min {min:.4}"
                ));
                assert!(
                    min >= 0.99,
                    "{estimator:?}, {depth:?}, normal buffer {normals}, {angle} deg: min visibility {min}"
                );
            }
        }
    }
    println!("{}", report.join("\n"));
}

#[test]
fn a_box_on_a_plane_darkens_the_contact_and_nothing_beyond_the_radius() {
    let scene = procedural::box_on_plane();
    let view = scene.view;
    let settings = SaoSettings {
        radius: 0.5,
        ..Default::default()
    };
    let f = run(
        &scene,
        view,
        camera(&view, DepthConvention::ReversedZ),
        &settings,
        256,
        192,
    );
    let (mut near, mut far) = (Vec::new(), Vec::new());
    for y in 0..f.height {
        for x in 0..f.width {
            let Some(p) = f.world_pos(x, y) else { continue };
            if p.y.abs() > 1e-3 {
                continue; // not on the ground
            }
            // Distance in the ground plane to the box footprint [-0.5, 0.5]^2.
            let d =
                glam::DVec2::new((p.x.abs() - 0.5).max(0.0), (p.z.abs() - 0.5).max(0.0)).length();
            let v = f.ao[(y * f.width + x) as usize][0];
            if d < 0.05 {
                near.push(v);
            } else if d > 1.5 * f64::from(settings.radius) {
                far.push(v);
            }
        }
    }
    assert!(
        near.len() > 50 && far.len() > 1000,
        "near {} far {}",
        near.len(),
        far.len()
    );
    near.sort_by(f32::total_cmp);
    let median = near[near.len() / 2];
    let far_min = far.iter().copied().fold(1.0, f32::min);
    println!("contact median {median}, beyond radius min {far_min}");
    assert!(median < 0.8, "contact band median visibility {median}");
    assert!(
        far_min >= 0.99,
        "ground beyond the radius has visibility {far_min}"
    );
}

#[test]
fn outputs_are_finite_in_unit_range_and_sky_is_exactly_one() {
    use DepthConvention::*;
    for name in procedural::NAMES {
        let scene = procedural::by_name(name).unwrap();
        let v = scene.view;
        for cam in [
            SaoCamera::perspective(v.fov_y, v.near, v.far, Standard),
            SaoCamera::perspective(v.fov_y, v.near, f64::INFINITY, ReversedZ),
            SaoCamera::orthographic(8.0, v.near, v.far, ReversedZ),
        ] {
            for ((w, h), estimator) in
                [(97, 61), (1, 1), (3, 5), (7, 1)]
                    .into_iter()
                    .flat_map(|size| {
                        [sao::Estimator::Reference, sao::Estimator::Horizon].map(|e| (size, e))
                    })
            {
                let s = SaoSettings {
                    radius: scene.ao_radius,
                    estimator,
                    ..Default::default()
                };
                let f = run(&scene, v, cam, &s, w, h);
                for (i, a) in f.ao.iter().enumerate() {
                    assert!(
                        a[0].is_finite() && (0.0..=1.0).contains(&a[0]),
                        "{name} {w}x{h} px {i}: A = {}",
                        a[0]
                    );
                    let sky = sao_cpu::is_sky(f64::from(f.levels[0][i]));
                    if sky {
                        assert_eq!(a[0], 1.0, "{name} {w}x{h}: sky pixel {i} has A = {}", a[0]);
                    }
                }
                for level in &f.levels {
                    assert!(
                        level.iter().all(|z| z.is_finite() && *z <= 0.0),
                        "{name}: linear depth not finite / negative"
                    );
                }
            }
        }
    }
}

#[test]
fn a_pixel_at_the_top_of_the_screen_is_above_the_axis() {
    // WebGPU pixel rows grow downwards; view-space y grows upwards.
    let cam = SaoCamera::perspective(1.0, 0.1, 10.0, DepthConvention::Standard);
    let f = sao_cpu::Frame::new(&cam, 64, 48);
    assert!(f.position(32.0, 0.5, -1.0)[1] > 0.0);
    assert!(f.position(32.0, 47.5, -1.0)[1] < 0.0);
    // The GPU agrees with this convention: with the prepass's true normals
    // (y up) a flipped reconstruction would shade a plane itself, which the
    // plane test above rules out; gpu_vs_cpu compares positions directly.
}

#[test]
fn only_the_requested_work_is_recorded() {
    let scene = procedural::box_on_plane();
    let v = scene.view;
    let cam = camera(&v, DepthConvention::ReversedZ);
    let all = vec![
        SaoPass::LinearDepth,
        SaoPass::MipPyramid,
        SaoPass::Sampling,
        SaoPass::BlurHorizontal,
        SaoPass::BlurVertical,
    ];
    let f = run(&scene, v, cam, &SaoSettings::default(), 128, 96);
    assert_eq!(f.passes, all);
    let f = run(
        &scene,
        v,
        cam,
        &SaoSettings {
            blur: false,
            ..Default::default()
        },
        128,
        96,
    );
    assert_eq!(
        f.passes,
        vec![SaoPass::LinearDepth, SaoPass::MipPyramid, SaoPass::Sampling]
    );
    let f = run(
        &scene,
        v,
        cam,
        &SaoSettings {
            mip_pyramid: false,
            ..Default::default()
        },
        128,
        96,
    );
    assert!(!f.passes.contains(&SaoPass::MipPyramid));
    assert_eq!(f.levels.len(), 1);
    // An orthographic camera's disk is r * h / height px everywhere: 0.5 * 96 / 8 = 6 px
    // reads mip floor(log2 6) - 3 < 0, so no pyramid at all.
    let ortho = SaoCamera::orthographic(8.0, 0.1, 50.0, DepthConvention::Standard);
    let f = run(
        &scene,
        v,
        ortho,
        &SaoSettings {
            radius: 0.5,
            ..Default::default()
        },
        128,
        96,
    );
    assert_eq!(f.levels.len(), 1);
    assert!(!f.passes.contains(&SaoPass::MipPyramid));
    // A 64 px disk reads mips up to floor(log2 64) - 3 = 3.
    let ortho_big = SaoCamera::orthographic(1.5, 0.1, 50.0, DepthConvention::Standard);
    let f = run(
        &scene,
        v,
        ortho_big,
        &SaoSettings {
            radius: 1.0,
            ..Default::default()
        },
        128,
        96,
    );
    assert_eq!(f.levels.len(), 4, "levels 0..=3");
}

#[test]
fn bad_input_gives_typed_errors_and_keeps_the_last_frame() {
    use sao::{NormalEncoding, NormalInput, SaoError, SaoInputs, SaoNode};
    let g = gpu();
    let tex = |format, usage, w, h, samples| texture(format, usage, (w, h), samples);
    let tb = wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::RENDER_ATTACHMENT;
    let depth = tex(wgpu::TextureFormat::Depth32Float, tb, 16, 16, 1);
    let cam = SaoCamera::perspective(1.0, 0.1, 10.0, DepthConvention::Standard);
    let s = SaoSettings::default();
    let mut node = SaoNode::new(&g.device, &Default::default()).unwrap();
    let ok = SaoInputs {
        depth: &depth,
        normals: None,
        second_layer: None,
    };
    node.prepare(&g.device, &g.queue, &ok, &cam, &s)
        .expect("valid input");
    let color = tex(wgpu::TextureFormat::Rgba8Unorm, tb, 16, 16, 1);
    let no_binding = tex(
        wgpu::TextureFormat::Depth32Float,
        wgpu::TextureUsages::RENDER_ATTACHMENT,
        16,
        16,
        1,
    );
    let small_normals = tex(wgpu::TextureFormat::Rgba16Float, tb, 8, 8, 1);
    let int_normals = tex(wgpu::TextureFormat::Rgba8Uint, tb, 16, 16, 1);
    let n = |t| {
        Some(NormalInput {
            texture: t,
            encoding: NormalEncoding::Signed,
            space: sao::NormalSpace::View,
        })
    };
    let bad = |r: Result<(), SaoError>| r.expect_err("must be rejected");
    let mut prep = |inputs: SaoInputs<'_>, cam: &SaoCamera, s: &SaoSettings| {
        node.prepare(&g.device, &g.queue, &inputs, cam, s)
    };
    assert!(matches!(
        bad(prep(
            SaoInputs {
                depth: &color,
                normals: None,
                second_layer: None,
            },
            &cam,
            &s
        )),
        SaoError::UnsupportedDepthFormat(_)
    ));
    assert!(matches!(
        bad(prep(
            SaoInputs {
                depth: &no_binding,
                normals: None,
                second_layer: None,
            },
            &cam,
            &s
        )),
        SaoError::MissingUsage { .. }
    ));
    // Multisampled depth and normals are accepted (read at sample 0): tests/inputs.rs.
    assert!(matches!(
        bad(prep(
            SaoInputs {
                depth: &depth,
                normals: n(&small_normals),
                second_layer: None,
            },
            &cam,
            &s
        )),
        SaoError::SizeMismatch { .. }
    ));
    assert!(matches!(
        bad(prep(
            SaoInputs {
                depth: &depth,
                normals: n(&int_normals),
                second_layer: None,
            },
            &cam,
            &s
        )),
        SaoError::UnsupportedNormalFormat(_)
    ));
    assert!(matches!(
        bad(prep(ok, &SaoCamera { near: 0.0, ..cam }, &s)),
        SaoError::InvalidCamera { .. }
    ));
    assert!(matches!(
        bad(prep(ok, &SaoCamera { far: 0.05, ..cam }, &s)),
        SaoError::InvalidCamera { .. }
    ));
    assert!(matches!(
        bad(prep(
            ok,
            &cam,
            &SaoSettings {
                radius: f32::NAN,
                ..s
            }
        )),
        SaoError::InvalidSetting { name: "radius", .. }
    ));
    assert!(matches!(
        bad(prep(ok, &cam, &SaoSettings { samples: 100, ..s })),
        SaoError::InvalidSetting {
            name: "samples",
            ..
        }
    ));
    // After all of that the node is stale: it records nothing (so it cannot
    // recompute from an input the engine moved on from) and its output still
    // has the good frame's size; tests/robustness.rs checks the values.
    assert!(node.passes().is_empty());
    let out = g.read_f32(node.output_texture(), 0, 1);
    assert_eq!(out.len(), 16 * 16);
    // A valid prepare brings the passes back.
    node.prepare(&g.device, &g.queue, &ok, &cam, &s)
        .expect("valid input");
    assert_eq!(node.passes().len(), 5);
}

/// Bytes the node's size-dependent targets should hold at the defaults and
/// full resolution: the R32Float z pyramid (every level) and two R32Float
/// visibility targets, written out here from the formats rather than read
/// from the node.
fn expected_target_bytes(w: u32, h: u32, levels: u32) -> u64 {
    let (w, h) = (u64::from(w), u64::from(h));
    let pyramid: u64 = (0..levels)
        .map(|m| 4 * (w >> m).max(1) * (h >> m).max(1))
        .sum();
    pyramid + 2 * 4 * w * h
}

#[test]
fn full_resolution_targets_stay_under_14_bytes_a_pixel() {
    let g = gpu();
    let cam = SaoCamera::perspective(1.0, 0.1, 100.0, DepthConvention::Standard);
    let s = SaoSettings::default();
    let mut sizes = Vec::new();
    for (w, h) in [(1920, 1080), (64, 48)] {
        let usage = wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::RENDER_ATTACHMENT;
        let depth = texture(wgpu::TextureFormat::Depth32Float, usage, (w, h), 1);
        let mut node = sao::SaoNode::new(&g.device, &Default::default()).expect("node");
        let inputs = sao::SaoInputs {
            depth: &depth,
            normals: None,
            second_layer: None,
        };
        node.prepare(&g.device, &g.queue, &inputs, &cam, &s)
            .expect("prepare");
        assert_eq!(
            node.working_size(),
            (w, h),
            "defaults run at full resolution"
        );
        let expected = expected_target_bytes(w, h, node.mip_levels());
        sizes.push((w, h, node.allocated_bytes(), expected));
    }
    // The size-independent rest (uniform, stand-ins, timer buffers) cancels
    // between the two sizes.
    let [(w, h, big, big_expected), (_, _, small, small_expected)] = sizes[..] else {
        unreachable!()
    };
    assert_eq!(
        big - small,
        big_expected - small_expected,
        "targets beyond the pyramid and the visibility pair"
    );
    let per_pixel = big_expected as f64 / (f64::from(w) * f64::from(h));
    eprintln!("1920x1080 defaults: {per_pixel:.2} B a pixel of targets");
    assert!(per_pixel <= 14.0, "{per_pixel:.2} B a pixel");
}
