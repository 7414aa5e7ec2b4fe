//! The surface prepass (albedo and object ids), clipping planes in the
//! prepass, and the draw runs of a scene. Needs an adapter (lavapipe on CI).

use glam::{DVec3, DVec4, Vec3};
use sao_scene::clip::{ClipError, ClipPlanes};
use sao_scene::gpu::{ALBEDO_FORMAT, GpuScene, OBJECT_ID_FORMAT};
use sao_scene::prepass::{Prepass, PrepassOutputs};
use sao_scene::{Object, Scene, View};

const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
const SIZE: u32 = 32;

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

/// Two quads side by side facing +z (left x -1..0 red, right x 0..1 of no
/// colour), filling the view from z = 2.
fn two_quads() -> Scene {
    let quad = |name: &str, x0: f32, color| Object {
        name: name.into(),
        positions: vec![
            Vec3::new(x0, -1.0, 0.0),
            Vec3::new(x0 + 1.0, -1.0, 0.0),
            Vec3::new(x0 + 1.0, 1.0, 0.0),
            Vec3::new(x0, 1.0, 0.0),
        ],
        normals: vec![Vec3::Z; 4],
        indices: vec![0, 1, 2, 0, 2, 3],
        color,
        ..Default::default()
    };
    Scene {
        name: "quads".into(),
        objects: vec![
            quad("left", -1.0, Some([1.0, 0.0, 0.0, 1.0])),
            quad("right", 0.0, None),
        ],
        view: View {
            eye: DVec3::new(0.0, 0.0, 1.5),
            target: DVec3::ZERO,
            fov_y: 1.5,
            near: 0.1,
            far: 100.0,
        },
        ..Default::default()
    }
}

fn projection(v: &View) -> glam::DMat4 {
    glam::dcamera::rh::proj::directx::perspective_infinite_reverse(v.fov_y, 1.0, v.near)
}

#[test]
fn the_surface_prepass_writes_albedo_and_object_ids() {
    let (device, queue) = device();
    let scene = two_quads();
    let gpu = GpuScene::new(&device, &scene).unwrap();
    let prepass = Prepass::with_surface(&device, DEPTH, true, false);
    assert!(prepass.writes_surface());
    assert!(
        Prepass::new(&device, DEPTH, true, true)
            .surface_targets(&device, 4, 4)
            .is_none()
    );
    let targets = prepass.targets(&device, SIZE, SIZE);
    let surface = prepass.surface_targets(&device, SIZE, SIZE).unwrap();
    assert_eq!(surface.albedo.format(), ALBEDO_FORMAT);
    assert_eq!(surface.object_id.format(), OBJECT_ID_FORMAT);
    let mut encoder = device.create_command_encoder(&Default::default());
    prepass
        .encode_with_surface(
            &queue,
            &mut encoder,
            &gpu,
            &targets,
            &surface,
            None,
            &scene.view,
            projection(&scene.view),
            &[],
        )
        .unwrap();
    queue.submit([encoder.finish()]);
    let ids = sao_testkit::read_texture(&device, &queue, &surface.object_id, 0, 4).unwrap();
    let albedo = sao_testkit::read_texture(&device, &queue, &surface.albedo, 0, 4).unwrap();
    let mid = (SIZE / 2) as usize;
    let at = |x: usize| mid * SIZE as usize + x;
    let id = |x: usize| u32::from_le_bytes(ids[4 * at(x)..4 * at(x) + 4].try_into().unwrap());
    // Left quad: object 0 (id 1), red; right: object 1 (id 2), default grey 0.8.
    assert_eq!(id(6), 1);
    assert_eq!(id(SIZE as usize - 7), 2);
    assert_eq!(&albedo[4 * at(6)..4 * at(6) + 4], &[255, 0, 0, 255]);
    let grey = (0.8f32.powf(1.0 / 2.2) * 255.0).round() as u8;
    assert_eq!(
        &albedo[4 * at(SIZE as usize - 7)..4 * at(SIZE as usize - 7) + 3],
        &[grey; 3]
    );
    // Hiding the left quad: sky there (id 0).
    let mut encoder = device.create_command_encoder(&Default::default());
    prepass
        .encode_with_surface(
            &queue,
            &mut encoder,
            &gpu,
            &targets,
            &surface,
            None,
            &scene.view,
            projection(&scene.view),
            &[false, true],
        )
        .unwrap();
    queue.submit([encoder.finish()]);
    let ids = sao_testkit::read_texture(&device, &queue, &surface.object_id, 0, 4).unwrap();
    assert_eq!(
        u32::from_le_bytes(ids[4 * at(6)..4 * at(6) + 4].try_into().unwrap()),
        0
    );
    // Consecutive drawn objects share one draw.
    assert_eq!(gpu.visible_runs(&[]), vec![0..12]);
    assert_eq!(gpu.visible_runs(&[false, true]), vec![6..12]);
}

#[test]
fn a_clipping_prepass_leaves_out_what_lies_outside_its_planes() {
    let (device, queue) = device();
    let scene = two_quads();
    let gpu = GpuScene::new(&device, &scene).unwrap();
    // Keep x >= 0.25 (world): the left quad and a strip of the right go.
    let planes = ClipPlanes::new(&[DVec4::new(2.0, 0.0, 0.0, -0.5)]).unwrap();
    assert!(planes.keeps(DVec3::new(0.3, 0.0, 0.0)) && !planes.keeps(DVec3::new(0.2, 0.0, 0.0)));
    let depth_at = |outputs: PrepassOutputs| {
        let mut prepass = Prepass::with_outputs(&device, DEPTH, true, outputs);
        prepass.set_clip_planes(&planes);
        let targets = prepass.targets(&device, SIZE, SIZE);
        let mut encoder = device.create_command_encoder(&Default::default());
        prepass.encode(
            &queue,
            &mut encoder,
            &gpu,
            &targets,
            &scene.view,
            projection(&scene.view),
            &[],
        );
        queue.submit([encoder.finish()]);
        let bytes = sao_testkit::read_texture(&device, &queue, &targets.depth, 0, 4).unwrap();
        let row = (SIZE / 2) as usize * SIZE as usize;
        (0..SIZE as usize)
            .map(|x| {
                f32::from_le_bytes(bytes[4 * (row + x)..4 * (row + x) + 4].try_into().unwrap())
            })
            .collect::<Vec<f32>>()
    };
    for normals in [false, true] {
        let clipped = depth_at(PrepassOutputs {
            normals,
            clip: true,
            ..Default::default()
        });
        // Reversed Z: 0 is nothing drawn. The view spans x from -1.4 to 1.4
        // at z = 0, so x = 0.25 is about 0.59 of the width across.
        let cut = (0.59 * SIZE as f32) as usize;
        assert!(
            clipped[..cut - 1].iter().all(|&d| d == 0.0),
            "normals {normals}: {clipped:?}"
        );
        assert!(
            clipped[cut + 1..SIZE as usize - 6].iter().all(|&d| d > 0.0),
            "normals {normals}: {clipped:?}"
        );
        // A prepass built without clipping ignores the planes.
        let plain = depth_at(PrepassOutputs {
            normals,
            ..Default::default()
        });
        assert!(
            plain[6..SIZE as usize - 6].iter().all(|&d| d > 0.0),
            "{plain:?}"
        );
    }
}

#[test]
fn bad_clipping_planes_are_typed_errors() {
    let p = DVec4::new(1.0, 0.0, 0.0, 0.0);
    assert_eq!(ClipPlanes::new(&[p; 4]), Err(ClipError::TooMany(4)));
    assert_eq!(
        ClipPlanes::new(&[p, DVec4::ZERO]),
        Err(ClipError::Degenerate(1))
    );
    assert_eq!(
        ClipPlanes::new(&[DVec4::new(f64::NAN, 0.0, 0.0, 0.0)]),
        Err(ClipError::Degenerate(0))
    );
    let ok = ClipPlanes::new(&[DVec4::new(0.0, 3.0, 0.0, -3.0)]).unwrap();
    assert_eq!(
        ok.planes()[0],
        DVec4::new(0.0, 1.0, 0.0, -1.0),
        "normalised"
    );
    assert!(ClipPlanes::default().keeps(DVec3::splat(1e9)));
}

#[test]
fn clip_scene_cuts_the_triangles_for_cpu_consumers() {
    let scene = two_quads();
    let area = |s: &Scene| -> f64 {
        s.objects
            .iter()
            .flat_map(|o| {
                o.indices.chunks_exact(3).map(move |t| {
                    let p = |i: u32| o.positions[i as usize].as_dvec3();
                    0.5 * (p(t[1]) - p(t[0])).cross(p(t[2]) - p(t[0])).length()
                })
            })
            .sum()
    };
    assert!((area(&scene) - 4.0).abs() < 1e-9);
    // Keep x >= 0.25: the left quad goes, 0.75 of the right stays.
    let planes = ClipPlanes::new(&[DVec4::new(1.0, 0.0, 0.0, -0.25)]).unwrap();
    let cut = planes.clip_scene(&scene);
    assert_eq!(cut.objects.len(), 2);
    assert!(
        cut.objects[0].indices.is_empty(),
        "the left quad is cut away"
    );
    assert!((area(&cut) - 1.5).abs() < 1e-6, "area {}", area(&cut));
    for o in &cut.objects {
        assert_eq!(o.normals.len(), o.positions.len());
        for t in &o.indices {
            assert!(
                o.positions[*t as usize].x >= 0.25 - 1e-6,
                "a kept vertex lies outside"
            );
        }
    }
    // Translated scenes (an f64 origin) cut at the same world plane.
    let moved = scene.translated(DVec3::new(1e6, 0.0, 0.0));
    let planes = ClipPlanes::new(&[DVec4::new(1.0, 0.0, 0.0, -(1e6 + 0.25))]).unwrap();
    assert!((area(&planes.clip_scene(&moved)) - 1.5).abs() < 1e-3);
    // No planes: unchanged.
    assert_eq!(ClipPlanes::default().clip_scene(&scene).triangle_count(), 4);
}
