//! Per-vertex AO on the GPU scene: the accessibility target exists only when
//! a prepass is built for it, the prepass writes the interpolated per-vertex
//! value (1 on sky and on scenes without vertex AO), and bad attribute arrays
//! are typed errors. Needs an adapter (lavapipe on CI); without one the tests
//! fail with the install hint.

use glam::DMat4;
use sao_scene::gpu::{GpuScene, NORMAL_FORMAT, VERTEX_AO_FORMAT, VertexAoError};
use sao_scene::prepass::Prepass;
use sao_scene::procedural;

const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
const SIZE: u32 = 64;

fn device() -> (wgpu::Device, wgpu::Queue) {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = pollster::block_on(instance.request_adapter(&Default::default()))
        .unwrap_or_else(|e| panic!("{} ({e})", sao_testkit::NO_ADAPTER_HELP));
    let (device, queue) = pollster::block_on(adapter.request_device(&Default::default()))
        .unwrap_or_else(|e| panic!("request_device failed: {e}"));
    device.on_uncaptured_error(std::sync::Arc::new(|e: wgpu::Error| {
        panic!("wgpu validation error: {e}")
    }));
    (device, queue)
}

/// Every object's vertices with the same accessibility `a` (bent normal up).
fn uniform_ao(scene: &GpuScene, per_object: &[f32]) -> Vec<Vec<[f32; 4]>> {
    scene
        .vertex_counts()
        .iter()
        .zip(per_object)
        .map(|(&n, &a)| vec![[0.0, 1.0, 0.0, a]; n])
        .collect()
}

/// The texels of a 2-byte (R16Float) or 8-byte (Rgba16Float) target as f32s.
fn read_f16(device: &wgpu::Device, queue: &wgpu::Queue, tex: &wgpu::Texture) -> Vec<f32> {
    let bytes_per_texel = tex.format().block_copy_size(None).expect("colour format");
    let bytes = sao_testkit::read_texture(device, queue, tex, 0, bytes_per_texel)
        .unwrap_or_else(|e| panic!("readback: {e}"));
    sao_testkit::f16_bytes_to_f32(&bytes)
}

/// Renders `scene`'s prepass with the vertex-AO target; returns (accessibility, normals' w).
fn render(device: &wgpu::Device, queue: &wgpu::Queue, gpu: &GpuScene) -> (Vec<f32>, Vec<f32>) {
    let scene = procedural::box_on_plane();
    let prepass = Prepass::with_vertex_ao(device, DEPTH, true, true);
    let targets = prepass.targets(device, SIZE, SIZE);
    let ao = prepass
        .vertex_ao_target(device, SIZE, SIZE)
        .expect("asked for");
    assert_eq!(ao.format(), VERTEX_AO_FORMAT);
    let v = &scene.view;
    // Reversed Z (the prepass was built with `reversed_z`), square target.
    let projection =
        glam::dcamera::rh::proj::directx::perspective_infinite_reverse(v.fov_y, 1.0, v.near);
    let mut encoder = device.create_command_encoder(&Default::default());
    prepass
        .encode_with_vertex_ao(queue, &mut encoder, gpu, &targets, &ao, v, projection, &[])
        .expect("valid targets");
    queue.submit([encoder.finish()]);
    let normals = targets.normals.as_ref().expect("with normals");
    assert_eq!(normals.format(), NORMAL_FORMAT);
    let w = read_f16(device, queue, normals)
        .chunks_exact(4)
        .map(|c| c[3])
        .collect();
    (read_f16(device, queue, &ao), w)
}

#[test]
fn the_vertex_ao_target_exists_only_when_asked_for() {
    let (device, queue) = device();
    let plain = Prepass::new(&device, DEPTH, true, true);
    assert!(!plain.writes_vertex_ao());
    assert!(plain.vertex_ao_target(&device, SIZE, SIZE).is_none());
    assert!(plain.targets(&device, SIZE, SIZE).normals.is_some());
    // Asking a plain prepass to write accessibility is an error, not a panic.
    let with = Prepass::with_vertex_ao(&device, DEPTH, true, true);
    let ao = with
        .vertex_ao_target(&device, SIZE, SIZE)
        .expect("asked for");
    let gpu = GpuScene::new(&device, &procedural::box_on_plane()).expect("fits");
    assert!(!gpu.has_vertex_ao());
    let targets = plain.targets(&device, SIZE, SIZE);
    let mut encoder = device.create_command_encoder(&Default::default());
    let view = procedural::box_on_plane().view;
    let err = plain.encode_with_vertex_ao(
        &queue,
        &mut encoder,
        &gpu,
        &targets,
        &ao,
        &view,
        DMat4::IDENTITY,
        &[],
    );
    assert_eq!(err, Err(VertexAoError::NotEnabled));
    // A target of another size is refused before anything is recorded.
    let small = with.vertex_ao_target(&device, SIZE / 2, SIZE).unwrap();
    let err = with.encode_with_vertex_ao(
        &queue,
        &mut encoder,
        &gpu,
        &targets,
        &small,
        &view,
        DMat4::IDENTITY,
        &[],
    );
    assert!(matches!(err, Err(VertexAoError::Target(_))), "{err:?}");
}

#[test]
fn the_prepass_writes_per_vertex_accessibility() {
    let (device, queue) = device();
    let scene = procedural::box_on_plane();
    let mut gpu = GpuScene::new(&device, &scene).expect("fits");
    // Without vertex AO attached: open (1) everywhere.
    let (open, coverage) = render(&device, &queue, &gpu);
    assert!(
        open.iter().all(|&a| a == 1.0),
        "not all 1 without vertex AO"
    );
    let geometry = coverage.iter().filter(|&&w| w > 0.5).count();
    assert!(
        geometry > 100 && geometry < coverage.len(),
        "{geometry} geometry texels"
    );
    // Ground 0.25, box 0.75: each geometry texel holds one of them, sky stays 1.
    assert_eq!(scene.objects.len(), 2);
    gpu.set_vertex_ao(&device, &uniform_ao(&gpu, &[0.25, 0.75]))
        .expect("valid arrays");
    assert!(gpu.has_vertex_ao());
    let (ao, coverage) = render(&device, &queue, &gpu);
    let (mut ground, mut cube) = (0, 0);
    for (&a, &w) in ao.iter().zip(&coverage) {
        if w < 0.5 {
            assert_eq!(a, 1.0, "sky must read as open");
        } else if (a - 0.25).abs() < 1e-3 {
            ground += 1;
        } else if (a - 0.75).abs() < 1e-3 {
            cube += 1;
        } else {
            panic!("accessibility {a} is neither object's");
        }
    }
    assert!(
        ground > 50 && cube > 50,
        "ground {ground}, cube {cube} texels"
    );
    // Dropping it goes back to open.
    gpu.clear_vertex_ao();
    let (open, _) = render(&device, &queue, &gpu);
    assert!(open.iter().all(|&a| a == 1.0));
}

#[test]
fn bad_vertex_ao_arrays_are_typed_errors() {
    let (device, _queue) = device();
    let mut gpu = GpuScene::new(&device, &procedural::box_on_plane()).expect("fits");
    let good = uniform_ao(&gpu, &[0.5, 0.5]);
    assert_eq!(
        gpu.set_vertex_ao(&device, &good[..1]),
        Err(VertexAoError::ObjectCount {
            expected: 2,
            got: 1
        })
    );
    let mut short = good.clone();
    short[1].pop();
    assert!(matches!(
        gpu.set_vertex_ao(&device, &short),
        Err(VertexAoError::VertexCount { object: 1, .. })
    ));
    for bad in [f32::NAN, 1.5, -0.1, f32::INFINITY] {
        let mut b = good.clone();
        b[0][3][3] = bad;
        assert_eq!(
            gpu.set_vertex_ao(&device, &b),
            Err(VertexAoError::BadValue {
                object: 0,
                vertex: 3
            }),
            "accessibility {bad}"
        );
    }
    let mut b = good.clone();
    b[1][0][0] = f32::NAN;
    assert!(matches!(
        gpu.set_vertex_ao(&device, &b),
        Err(VertexAoError::BadValue { object: 1, .. })
    ));
    assert!(!gpu.has_vertex_ao(), "a refused array attaches nothing");
    gpu.set_vertex_ao(&device, &good).expect("valid");
    assert!(gpu.has_vertex_ao());
}
