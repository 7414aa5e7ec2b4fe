//! Inputs an engine hands over as they are: multisampled depth
//! and normals, read at sample 0, agree with a single-sampled prepass of
//! the same scene; world-space normals (as Bevy's normal prepass writes
//! them, Rgb10a2Unorm with n * 0.5 + 0.5) agree with the same normals in
//! view space; world-space normals without the camera are a typed error;
//! the compact outputs (R16Float, R8Unorm) hold the R32Float visibility
//! to their formats' rounding.

use crate::common;

use common::gpu;
use sao::{
    NormalEncoding, NormalInput, NormalSpace, Resolution, SaoDescriptor, SaoError, SaoInputs,
    SaoOutputFormat, SaoPass, SaoSettings,
};
use sao_bench::scenes::SceneRun;
use sao_scene::prepass::Prepass;

const W: u32 = 160;
const H: u32 = 90;

fn settings() -> SaoSettings {
    SaoSettings {
        radius: 1.0,
        ..Default::default()
    }
}

/// The courtyard (walls, pillars, steps: many silhouettes), its prepass
/// rendered with `samples` per pixel.
fn run(samples: u32, normals: bool) -> SceneRun {
    let scene = sao_scene::procedural::courtyard();
    let mut r = SceneRun::of_scene(gpu(), &scene, W, H, normals, false).expect("scene run");
    if samples > 1 {
        r.prepass = Prepass::multisampled(
            &gpu().device,
            wgpu::TextureFormat::Depth32Float,
            normals,
            true,
            samples,
        );
        r.targets = r.prepass.targets(&gpu().device, W, H);
    }
    r
}

/// (mean |a - b|, largest |a - b|, fraction over `far`) over `keep`.
fn compare(a: &[f32], b: &[f32], keep: &[bool], far: f32) -> (f64, f32, f64) {
    let (mut sum, mut max, mut over, mut n) = (0.0, 0.0f32, 0usize, 0usize);
    for i in 0..a.len() {
        if keep[i] {
            let d = (a[i] - b[i]).abs();
            sum += f64::from(d);
            max = max.max(d);
            over += usize::from(d > far);
            n += 1;
        }
    }
    assert!(n > a.len() / 4, "the view must be mostly geometry ({n} px)");
    (sum / n as f64, max, over as f64 / n as f64)
}

/// Renders `r`'s prepass with `projection` and runs the node on it.
fn render_with(r: &mut SceneRun, projection: glam::DMat4, use_normals: bool) -> Vec<f32> {
    let g = gpu();
    let normals = r.targets.normals.as_ref().filter(|_| use_normals);
    let inputs = SaoInputs {
        depth: &r.targets.depth,
        normals: normals.map(|texture| NormalInput {
            texture,
            encoding: NormalEncoding::Signed,
            space: NormalSpace::View,
        }),
        second_layer: None,
    };
    r.node
        .prepare(&g.device, &g.queue, &inputs, &r.camera, &settings())
        .expect("prepare");
    let mut encoder = g.device.create_command_encoder(&Default::default());
    r.prepass.encode(
        &g.queue,
        &mut encoder,
        &r.gpu_scene,
        &r.targets,
        &r.view,
        projection,
        &[],
    );
    r.node.encode(&mut encoder);
    g.queue.submit([encoder.finish()]);
    r.visibility(g)
}

#[test]
fn multisampled_depth_and_normals_are_read_at_sample_zero() {
    // Sample 0 of the standard 4x pattern (Vulkan, D3D, Metal) sits at
    // (0.375, 0.125) in the pixel. A single-sampled prepass whose projection
    // is shifted so that pixel centres land there rasterises the same
    // depth: the node must then give the same visibility. Against the
    // unshifted prepass only silhouettes (and what the blur spreads from
    // them) differ.
    for use_normals in [false, true] {
        let mut msaa = run(4, use_normals);
        assert_eq!(msaa.targets.depth.sample_count(), 4);
        let projection = msaa.projection();
        let b = render_with(&mut msaa, projection, use_normals);
        assert!(b.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)));
        let mut single = run(1, use_normals);
        let a = render_with(&mut single, projection, use_normals);
        assert_eq!(msaa.node.passes(), single.node.passes());
        let keep = single.geometry(gpu());
        // Clip-space shift: +0.125 px in x, +0.375 px down (NDC y is up).
        let shift = glam::DMat4::from_translation(glam::DVec3::new(
            2.0 * 0.125 / f64::from(W),
            -2.0 * 0.375 / f64::from(H),
            0.0,
        ));
        let mut shifted = run(1, use_normals);
        let c = render_with(&mut shifted, shift * projection, use_normals);
        let (mean_s, max_s, over_s) = compare(&c, &b, &keep, 0.05);
        let (mean, max, over) = compare(&a, &b, &keep, 0.05);
        eprintln!(
            "normals {use_normals}: 4x MSAA vs 1x shifted to sample 0: mean {mean_s:.6}, max {max_s:.4}; \
             vs 1x at pixel centres: mean {mean:.5}, max {max:.3}, {:.2}% over 0.05",
            100.0 * over
        );
        // Depth matches to f32 rounding. A normal is shaded once per pixel
        // at its centre and stored in every covered sample, so on curved
        // surfaces and at silhouettes sample 0's normal is not the one
        // shaded at its own position: a few pixels differ there.
        assert!(
            mean_s < 1e-3 && over_s < 0.005 && (use_normals || max_s < 1e-3),
            "sample 0 not what the node read: mean {mean_s}, max {max_s}, {over_s} over 0.05"
        );
        assert!(
            mean < 0.02 && over < 0.1,
            "MSAA far from 1x: mean {mean}, {over} over 0.05"
        );
        // And the scene is occluded at all.
        let dark = b
            .iter()
            .zip(&keep)
            .filter(|(v, k)| **k && **v < 0.8)
            .count();
        assert!(dark > 100, "only {dark} occluded pixels");
    }
}

/// Rgb10a2Unorm texels from unit vectors, Bevy's normal prepass encoding.
fn rgb10a2(n: &[[f64; 3]]) -> Vec<u8> {
    let q = |x: f64| ((x * 0.5 + 0.5).clamp(0.0, 1.0) * 1023.0).round() as u32;
    n.iter()
        .flat_map(|v| (q(v[0]) | q(v[1]) << 10 | q(v[2]) << 20 | 3 << 30).to_le_bytes())
        .collect()
}

fn upload(format: wgpu::TextureFormat, bytes: &[u8], texel: u32) -> wgpu::Texture {
    let t = common::input_texture(format, W, H);
    common::write_texels(&t, bytes, texel);
    t
}

#[test]
fn world_space_normals_match_the_same_normals_in_view_space() {
    let g = gpu();
    let mut r = run(1, true);
    r.render(g, &settings(), true).expect("view-space normals");
    let reference = r.visibility(g);
    let keep = r.geometry(gpu());
    // The prepass's view-space normals taken to world space on the CPU.
    let view = r.view.view_matrix();
    let to_world = glam::DMat3::from_mat4(view).inverse();
    let world: Vec<[f64; 3]> = common::read_rgba16(g, r.targets.normals.as_ref().unwrap())
        .iter()
        .map(|n| {
            let v = glam::DVec3::new(n[0].into(), n[1].into(), n[2].into());
            (to_world * v).normalize_or_zero().to_array()
        })
        .collect();
    let signed: Vec<u8> = world
        .iter()
        .flat_map(|v| [v[0] as f32, v[1] as f32, v[2] as f32, 1.0])
        .flat_map(f32::to_le_bytes)
        .collect();
    let cases = [
        (
            "Rgba32Float, signed",
            upload(wgpu::TextureFormat::Rgba32Float, &signed, 16),
            NormalEncoding::Signed,
            1e-3,
        ),
        (
            "Rgb10a2Unorm, unorm (Bevy)",
            upload(wgpu::TextureFormat::Rgb10a2Unorm, &rgb10a2(&world), 4),
            NormalEncoding::Unorm,
            5e-3,
        ),
    ];
    let frame = |node: &mut sao::SaoNode, input: SaoInputs<'_>| {
        node.prepare(&g.device, &g.queue, &input, &r.camera, &settings())?;
        let mut encoder = g.device.create_command_encoder(&Default::default());
        node.encode(&mut encoder);
        g.queue.submit([encoder.finish()]);
        Ok::<_, SaoError>(g.read_f32(node.output_texture(), 0, 1))
    };
    let mut node = sao::SaoNode::new(&g.device, &Default::default()).expect("node");
    for (name, texture, encoding, bound) in &cases {
        let input = SaoInputs {
            depth: &r.targets.depth,
            normals: Some(NormalInput {
                texture,
                encoding: *encoding,
                space: NormalSpace::World,
            }),
            second_layer: None,
        };
        node.set_world_to_view(view);
        let out = frame(&mut node, input).expect("world-space normals");
        let (mean, max, _) = compare(&reference, &out, &keep, 0.05);
        eprintln!("{name}: world vs view space mean {mean:.6}, max {max:.4}");
        assert!(mean < *bound, "{name}: mean {mean}");
        // The same texture read as if it were in view space is wrong: the
        // test sees the rotation.
        let as_view = frame(
            &mut node,
            SaoInputs {
                normals: Some(NormalInput {
                    space: NormalSpace::View,
                    ..input.normals.unwrap()
                }),
                ..input
            },
        )
        .expect("view space");
        let (wrong, _, _) = compare(&reference, &as_view, &keep, 0.05);
        eprintln!("{name}: read as view space mean {wrong:.4}");
        assert!(wrong > 10.0 * mean.max(1e-4), "{name}: rotation not seen");
        // Without the camera, world-space normals are refused and the
        // node records nothing.
        let err = frame(&mut node, input).expect_err("needs set_world_to_view");
        assert!(
            matches!(err, SaoError::InvalidCamera { .. }),
            "{name}: {err}"
        );
        assert!(!node.passes().contains(&SaoPass::Sampling));
    }
}

#[test]
fn compact_outputs_hold_the_visibility_to_their_rounding() {
    let g = gpu();
    for resolution in [Resolution::Full, Resolution::Half] {
        let s = SaoSettings {
            resolution,
            ..settings()
        };
        let mut plain = run(1, false);
        plain.render(g, &s, false).expect("R32Float");
        let reference = plain.visibility(g);
        let keep = plain.geometry(gpu());
        for (output, bound, bytes) in [
            (SaoOutputFormat::R16Float, 4.9e-4f32, 2u64),
            (SaoOutputFormat::R8Unorm, 0.5 / 255.0 + 1e-6, 1),
        ] {
            let mut r = run(1, false);
            r.node = sao::SaoNode::new(
                &g.device,
                &SaoDescriptor {
                    output,
                    ..Default::default()
                },
            )
            .expect("node");
            r.render(g, &s, false).expect("compact output");
            let passes = r.node.passes();
            assert_eq!(passes.last(), Some(&SaoPass::Output));
            assert_eq!(&passes[..passes.len() - 1], &plain.node.passes()[..]);
            let t = r.node.output_texture();
            assert_eq!(t.format(), output.format());
            assert_eq!((t.width(), t.height()), (W, H));
            assert_eq!(
                r.node.allocated_bytes() - plain.node.allocated_bytes(),
                bytes * u64::from(W * H)
            );
            let out: Vec<f32> = match output {
                SaoOutputFormat::R16Float => g.read_f16(t, 0, 1),
                _ => g
                    .read_texture(t, 0, 1)
                    .iter()
                    .map(|&b| f32::from(b) / 255.0)
                    .collect(),
            };
            let worst = reference
                .iter()
                .zip(&out)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0f32, f32::max);
            eprintln!("{resolution:?} {output:?}: worst |compact - R32Float| {worst:.2e}");
            assert!(worst <= bound, "{output:?}: {worst}");
            // Sky and open ground stay exactly 1.
            for (i, (&a, &b)) in reference.iter().zip(&out).enumerate() {
                if a == 1.0 || !keep[i] {
                    assert_eq!(b, 1.0, "{output:?} pixel {i}");
                }
            }
            // Sky at 1 is not enough: the geometry must be there too.
            assert!(out.iter().filter(|&&v| v < 0.8).count() > 100);
        }
    }
}
