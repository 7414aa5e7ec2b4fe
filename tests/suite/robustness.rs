//! Misuse of the node: inputs wgpu would reject at bind time, wgpu errors
//! inside `prepare`, the last good frame after a failure (checked by the
//! output's values), a lost device, and a soak of 1000 prepares whose host
//! and GPU memory must stay flat.

use crate::common;

use common::gpu;
use sao::{
    DepthConvention, NormalEncoding, NormalInput, Resolution, SaoCamera, SaoError, SaoInputs,
    SaoNode, SaoSettings,
};

const W: u32 = 32;
const H: u32 = 24;

fn texture(
    device: &wgpu::Device,
    format: wgpu::TextureFormat,
    size: (u32, u32, u32),
    dimension: wgpu::TextureDimension,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some("test input"),
        size: wgpu::Extent3d {
            width: size.0,
            height: size.1,
            depth_or_array_layers: size.2,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension,
        format,
        usage: wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_DST
            | wgpu::TextureUsages::RENDER_ATTACHMENT,
        view_formats: &[],
    })
}

/// A Depth16Unorm texture (the one depth format wgpu lets us write).
fn depth16(device: &wgpu::Device) -> wgpu::Texture {
    texture(
        device,
        wgpu::TextureFormat::Depth16Unorm,
        (W, H, 1),
        wgpu::TextureDimension::D2,
    )
}

/// Writes a floor with a raised block in its middle (steps that occlude), or
/// a flat wall (nothing occludes).
fn write_depth(queue: &wgpu::Queue, depth: &wgpu::Texture, block: bool) {
    let mut d = vec![0u16; (W * H) as usize];
    for y in 0..H {
        for x in 0..W {
            let inside = (10..22).contains(&x) && (8..16).contains(&y);
            let v = if block && inside { 0.94 } else { 0.95 };
            d[(y * W + x) as usize] = (v * 65535.0) as u16;
        }
    }
    queue.write_texture(
        depth.as_image_copy(),
        bytemuck::cast_slice(&d),
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(W * 2),
            rows_per_image: None,
        },
        wgpu::Extent3d {
            width: W,
            height: H,
            depth_or_array_layers: 1,
        },
    );
}

fn camera() -> SaoCamera {
    SaoCamera::perspective(1.0, 0.1, 10.0, DepthConvention::Standard)
}

fn settings() -> SaoSettings {
    SaoSettings {
        radius: 0.5,
        ..Default::default()
    }
}

/// Prepares (when `prepare`), encodes, submits and reads the visibility.
fn frame(node: &mut SaoNode, depth: &wgpu::Texture) -> Vec<f32> {
    let g = gpu();
    let mut encoder = g.device.create_command_encoder(&Default::default());
    node.encode(&mut encoder);
    g.queue.submit([encoder.finish()]);
    let _ = depth;
    g.read_f32(node.output_texture(), 0, 1)
}

fn prepare(node: &mut SaoNode, depth: &wgpu::Texture, s: &SaoSettings) -> Result<(), SaoError> {
    prepare_with(node, depth, &camera(), s)
}

/// [`prepare`] with another camera.
fn prepare_with(
    node: &mut SaoNode,
    depth: &wgpu::Texture,
    cam: &SaoCamera,
    s: &SaoSettings,
) -> Result<(), SaoError> {
    let g = gpu();
    node.prepare(
        &g.device,
        &g.queue,
        &SaoInputs {
            depth,
            normals: None,
            second_layer: None,
        },
        cam,
        s,
    )
}

#[test]
fn arrays_3d_textures_and_multiview_targets_are_typed_errors() {
    let g = gpu();
    let mut node = SaoNode::new(&g.device, &Default::default()).unwrap();
    let d2 = wgpu::TextureDimension::D2;
    // A two-layer depth array is what a multiview (stereo) prepass renders.
    let array = texture(&g.device, wgpu::TextureFormat::Depth32Float, (W, H, 2), d2);
    match prepare(&mut node, &array, &settings()) {
        Err(SaoError::UnsupportedTexture {
            input: "depth",
            found,
        }) => {
            assert!(found.contains("2 layers"), "{found}")
        }
        other => panic!("a depth array must be refused, got {other:?}"),
    }
    let depth = depth16(&g.device);
    let bad_normals = [
        texture(&g.device, wgpu::TextureFormat::Rgba16Float, (W, H, 4), d2),
        texture(
            &g.device,
            wgpu::TextureFormat::Rgba16Float,
            (W, H, 3),
            wgpu::TextureDimension::D3,
        ),
    ];
    for (normals, what) in bad_normals.iter().zip(["4 layers", "3D"]) {
        let r = node.prepare(
            &g.device,
            &g.queue,
            &SaoInputs {
                depth: &depth,
                normals: Some(NormalInput {
                    texture: normals,
                    encoding: NormalEncoding::Signed,
                    space: sao::NormalSpace::View,
                }),
                second_layer: None,
            },
            &camera(),
            &settings(),
        );
        match r {
            Err(
                e @ SaoError::UnsupportedTexture {
                    input: "normal", ..
                },
            ) => {
                assert!(e.to_string().contains(what), "{e}")
            }
            other => panic!("{what} normals must be refused, got {other:?}"),
        }
    }
    assert!(node.passes().is_empty(), "nothing to record after errors");
}

#[test]
fn a_failed_prepare_keeps_the_last_good_frame_and_does_not_reread_old_inputs() {
    let g = gpu();
    let mut node = SaoNode::new(&g.device, &Default::default()).unwrap();
    let depth = depth16(&g.device);
    write_depth(&g.queue, &depth, true);
    prepare(&mut node, &depth, &settings()).expect("valid frame");
    let good = frame(&mut node, &depth);
    let min = good.iter().copied().fold(1.0, f32::min);
    // The calibrated intensity darkens a 0.2 m step modestly (to about 0.96).
    assert!(
        min < 0.98,
        "the block must occlude the floor (min visibility {min})"
    );

    // The engine reuses the depth texture for a flat wall, then makes mistakes.
    write_depth(&g.queue, &depth, false);
    let mut failures = Vec::new();
    failures.push(prepare(
        &mut node,
        &depth,
        &SaoSettings {
            samples: 0,
            ..settings()
        },
    ));
    failures.push(prepare_with(
        &mut node,
        &depth,
        &SaoCamera {
            near: 1e-40,
            ..camera()
        },
        &settings(),
    ));
    // A depth texture of another device: wgpu's bind-group validation fails
    // inside prepare's error scopes (this device panics on any uncaptured
    // error, so the test would fail if it escaped).
    let (other, _other_queue) =
        pollster::block_on(g.adapter.request_device(&Default::default())).expect("second device");
    let foreign = depth16(&other);
    failures.push(prepare(&mut node, &foreign, &settings()));
    // A destroyed texture, and a size change that would replace the targets.
    let gone = texture(
        &g.device,
        wgpu::TextureFormat::Depth32Float,
        (W + 8, H, 1),
        wgpu::TextureDimension::D2,
    );
    gone.destroy();
    failures.push(prepare(&mut node, &gone, &settings()));
    assert!(matches!(
        failures[0],
        Err(SaoError::InvalidSetting {
            name: "samples",
            ..
        })
    ));
    assert!(
        matches!(failures[1], Err(SaoError::InvalidCamera { .. })),
        "{:?}",
        failures[1]
    );
    assert!(
        matches!(failures[2], Err(SaoError::Wgpu(_))),
        "{:?}",
        failures[2]
    );
    assert!(
        matches!(failures[3], Err(SaoError::Wgpu(_))),
        "{:?}",
        failures[3]
    );

    // Encoding now records nothing: the output still holds the good frame,
    // not a recomputation from the wall now in the old depth texture.
    assert!(node.passes().is_empty());
    let after = frame(&mut node, &depth);
    assert_eq!(
        after, good,
        "the last good frame must survive failed prepares"
    );
    assert_eq!(node.working_size(), (W, H), "targets were not replaced");

    // The next valid prepare works, and sees the wall.
    prepare(&mut node, &depth, &settings()).expect("valid again");
    let wall = frame(&mut node, &depth);
    let min = wall.iter().copied().fold(1.0, f32::min);
    assert!(min > 0.995, "a flat wall is unoccluded, got min {min}");
}

#[test]
fn values_valid_in_f64_but_not_in_f32_are_refused() {
    let g = gpu();
    let mut node = SaoNode::new(&g.device, &Default::default()).unwrap();
    let depth = depth16(&g.device);
    let cams = [
        SaoCamera {
            near: 1e-40,
            ..camera()
        },
        SaoCamera::perspective(1e-300, 0.1, 10.0, DepthConvention::Standard),
        SaoCamera::perspective(1.0, 0.1, 1e300, DepthConvention::ReversedZ),
        SaoCamera::orthographic(1e-30, 0.1, 10.0, DepthConvention::Standard),
        SaoCamera::orthographic(1e200, 0.1, 10.0, DepthConvention::Standard),
    ];
    for cam in cams {
        let r = prepare_with(&mut node, &depth, &cam, &settings());
        assert!(
            matches!(r, Err(SaoError::InvalidCamera { .. })),
            "{cam:?}: {r:?}"
        );
    }
    for radius in [f32::MAX, 1e30, 1e-30, f32::MIN_POSITIVE / 2.0] {
        let r = prepare(
            &mut node,
            &depth,
            &SaoSettings {
                radius,
                ..settings()
            },
        );
        assert!(
            matches!(r, Err(SaoError::InvalidSetting { name: "radius", .. })),
            "radius {radius}: {r:?}"
        );
    }
    // The ends of the documented ranges are accepted.
    for cam in [
        SaoCamera {
            near: SaoCamera::MIN_DISTANCE,
            ..camera()
        },
        SaoCamera {
            far: SaoCamera::MAX_FAR,
            ..camera()
        },
        SaoCamera::perspective(SaoCamera::FOV_MARGIN, 0.1, 10.0, DepthConvention::Standard),
    ] {
        prepare_with(
            &mut node,
            &depth,
            &cam,
            &SaoSettings {
                radius: 1e-15,
                ..settings()
            },
        )
        .unwrap_or_else(|e| panic!("{cam:?}: {e}"));
    }
}

#[test]
fn a_lost_device_is_a_typed_error_from_the_next_prepare() {
    // Its own device: destroying the shared one would break the other tests.
    let g = sao_bench::Gpu::expect();
    let mut node = SaoNode::new(&g.device, &Default::default()).unwrap();
    node.watch_device_loss(&g.device);
    let depth = depth16(&g.device);
    let inputs = SaoInputs {
        depth: &depth,
        normals: None,
        second_layer: None,
    };
    node.prepare(&g.device, &g.queue, &inputs, &camera(), &settings())
        .expect("before the loss");
    assert!(node.device_loss_flag().lost().is_none());
    g.device.destroy();
    let _ = g.device.poll(wgpu::PollType::wait_indefinitely());
    let lost = node.device_loss_flag().lost().expect("the callback ran");
    assert!(lost.contains("Destroyed"), "{lost}");
    match node.prepare(&g.device, &g.queue, &inputs, &camera(), &settings()) {
        Err(e @ SaoError::DeviceLost(_)) => assert!(e.to_string().contains("lost"), "{e}"),
        other => panic!("expected DeviceLost, got {other:?}"),
    }
    assert!(node.passes().is_empty());
    // A flag forwarded from an engine's own callback works the same way.
    let flag = sao::DeviceLossFlag::default();
    flag.report(wgpu::DeviceLostReason::Unknown, "driver reset");
    assert_eq!(flag.lost().as_deref(), Some("Unknown: driver reset"));
}

/// Resident set size of this process, bytes (Linux).
fn rss() -> u64 {
    let statm = std::fs::read_to_string("/proc/self/statm").expect("/proc/self/statm");
    let pages: u64 = statm.split_whitespace().nth(1).unwrap().parse().unwrap();
    pages * 4096
}

#[test]
fn a_thousand_prepares_with_changing_sizes_keep_memory_flat() {
    // Its own device: the live-texture count is per instance, and the other
    // tests of this binary create textures on the shared one in parallel.
    let own = sao_bench::Gpu::expect();
    let g = &own;
    let mut node = SaoNode::new(&g.device, &Default::default()).unwrap();
    let live_textures = || {
        g.instance
            .generate_report()
            .map(|r| r.hub_report().textures.num_kept_from_user)
            .unwrap_or(0)
    };
    let mut samples = Vec::new();
    for i in 0..1000u32 {
        // Size changes every frame; bent normals every 7, resolution every 11.
        let (w, h) = (24 + (i * 37) % 160, 16 + (i * 53) % 120);
        let depth = texture(
            &g.device,
            wgpu::TextureFormat::Depth32Float,
            (w, h, 1),
            wgpu::TextureDimension::D2,
        );
        let s = SaoSettings {
            bent_normals: (i / 7) % 2 == 1,
            resolution: [Resolution::Full, Resolution::Half, Resolution::Quarter]
                [((i / 11) % 3) as usize],
            samples: 5,
            ..settings()
        };
        let mut encoder = g.device.create_command_encoder(&Default::default());
        // Clear the depth to a plane so the passes have something to read.
        encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: None,
            color_attachments: &[],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &depth.create_view(&Default::default()),
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(0.9),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            ..Default::default()
        });
        let inputs = SaoInputs {
            depth: &depth,
            normals: None,
            second_layer: None,
        };
        node.prepare(&g.device, &g.queue, &inputs, &camera(), &s)
            .expect("valid frame");
        node.encode(&mut encoder);
        g.queue.submit([encoder.finish()]);
        if i % 50 == 49 {
            g.device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
            samples.push((i + 1, rss(), live_textures(), node.allocated_bytes(), w, h));
        }
    }
    for s in &samples {
        eprintln!(
            "after {:4} prepares: RSS {:.1} MiB, live textures {}, node {} bytes ({}x{})",
            s.0,
            s.1 as f64 / (1 << 20) as f64,
            s.2,
            s.3,
            s.4,
            s.5
        );
    }
    // Flat: from the 100th prepare to the 1000th RSS grows by less than
    // 48 MiB (one leaked frame's targets at 184x136 are about 0.5 MiB, so a
    // per-frame leak would add some 450 MiB), and the live texture count
    // does not grow at all.
    let (first, last) = (samples[1], samples[samples.len() - 1]);
    let growth = last.1 as i64 - first.1 as i64;
    assert!(
        growth < 48 << 20,
        "RSS grew by {:.1} MiB over 900 prepares",
        growth as f64 / (1 << 20) as f64
    );
    let most = samples.iter().map(|s| s.2).max().unwrap();
    let least = samples[1..].iter().map(|s| s.2).min().unwrap();
    assert!(
        most - least <= 4,
        "live textures vary from {least} to {most}: something is kept"
    );
    // The node's own bytes follow the current size only.
    let per_pixel = last.3 as f64 / f64::from(last.4 * last.5);
    assert!(
        (10.0..=60.0).contains(&per_pixel),
        "{per_pixel} bytes per pixel"
    );
}

#[test]
fn a_scene_too_big_for_the_device_is_a_typed_error() {
    use sao_scene::gpu::{GpuScene, GpuSceneError};
    // A device whose buffers may hold 4 KiB: the courtyard's 24-byte
    // vertices do not fit, and GpuScene::new says so before allocating.
    let g = gpu();
    let (small, _queue) = pollster::block_on(g.adapter.request_device(&wgpu::DeviceDescriptor {
        required_limits: wgpu::Limits {
            max_buffer_size: 4096,
            ..wgpu::Limits::downlevel_defaults()
        },
        ..Default::default()
    }))
    .expect("a device with small buffers");
    assert_eq!(small.limits().max_buffer_size, 4096);
    let scene = sao_scene::procedural::courtyard();
    match GpuScene::new(&small, &scene) {
        Err(e @ GpuSceneError::TooLarge { limit: 4096, .. }) => {
            assert!(e.to_string().contains("max_buffer_size"), "{e}")
        }
        Err(e) => panic!("expected TooLarge, got {e}"),
        Ok(_) => panic!("the courtyard cannot fit 4 KiB buffers"),
    }
    // One triangle (72 bytes of vertices) fits.
    let tiny = sao_scene::Scene {
        objects: vec![sao_scene::Object {
            positions: vec![glam::Vec3::ZERO, glam::Vec3::X, glam::Vec3::Y],
            normals: vec![glam::Vec3::Z; 3],
            indices: vec![0, 1, 2],
            ..Default::default()
        }],
        ..Default::default()
    };
    GpuScene::new(&small, &tiny).expect("a triangle fits");
}
