//! The headless Bevy app of the tests and of the comparison example
//! (`examples/compare.rs` includes this file): DefaultPlugins without a
//! window, pipelines compiled synchronously, wgpu errors recorded instead of
//! quitting, and texture readback through a buffer.
#![allow(dead_code)]

use std::sync::Mutex;

use bevy::app::PluginsState;
use bevy::asset::RenderAssetUsages;
use bevy::camera::RenderTarget;
use bevy::core_pipeline::tonemapping::Tonemapping;
use bevy::mesh::{Indices, PrimitiveTopology};
use bevy::prelude::*;
use bevy::render::error_handler::{RenderErrorHandler, RenderErrorPolicy};
use bevy::render::render_resource::*;
use bevy::render::renderer::{RenderContext, RenderDevice};
use bevy::render::settings::{RenderCreation, WgpuLimits, WgpuSettings};
use bevy::render::view::Msaa;
use bevy::render::{RenderApp, RenderPlugin};
use bevy::window::ExitCondition;
use sao_scene::Scene;

/// wgpu errors seen by the app (validation, out of memory).
pub static ERRORS: Mutex<Vec<String>> = Mutex::new(Vec::new());

/// Panics with the recorded wgpu errors, if any.
pub fn assert_no_wgpu_error() {
    let errors = ERRORS.lock().unwrap();
    assert!(errors.is_empty(), "wgpu errors: {errors:?}");
}

/// A headless app with DefaultPlugins and `SaoPlugin`, ready to `update`.
/// Fails with the install line when no adapter is found.
pub fn headless_app(setup: impl FnOnce(&mut App)) -> App {
    headless_app_limited(None, setup)
}

/// [`headless_app`] on a device whose limits are at most `limits` (each
/// limit the worse of the adapter's and this one's).
pub fn headless_app_limited(limits: Option<WgpuLimits>, setup: impl FnOnce(&mut App)) -> App {
    // The log subscriber is global: only the process's first app sets it.
    static LOGGING: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
    let mut plugins = DefaultPlugins.build();
    if LOGGING.swap(true, std::sync::atomic::Ordering::SeqCst) {
        plugins = plugins.disable::<bevy::log::LogPlugin>();
    }
    let mut app = App::new();
    app.add_plugins(
        plugins
            .set(WindowPlugin {
                primary_window: None,
                exit_condition: ExitCondition::DontExit,
                ..default()
            })
            .set(RenderPlugin {
                synchronous_pipeline_compilation: true,
                render_creation: RenderCreation::Automatic(Box::new(WgpuSettings {
                    constrained_limits: limits,
                    ..default()
                })),
                ..default()
            }),
    )
    .add_plugins(bevy_sao::SaoPlugin)
    .insert_resource(RenderErrorHandler(|error, _, _| {
        ERRORS
            .lock()
            .unwrap()
            .push(format!("{:?}: {}", error.ty, error.description));
        RenderErrorPolicy::StopRendering
    }));
    setup(&mut app);
    while app.plugins_state() == PluginsState::Adding {
        bevy::tasks::tick_global_task_pools_on_main_thread();
    }
    app.finish();
    app.cleanup();
    if app.get_sub_app(RenderApp).is_none() {
        panic!(
            "no GPU adapter: install Mesa's lavapipe (apt-get install -y libvulkan1 \
             mesa-vulkan-drivers) and run with WGPU_BACKEND=vulkan"
        );
    }
    app
}

/// Bytes of one padded row of a `width`-texel row.
pub fn padded_row(width: u32, bytes_per_texel: u32) -> u32 {
    // wgpu::COPY_BYTES_PER_ROW_ALIGNMENT (not re-exported by bevy_render).
    (width * bytes_per_texel).next_multiple_of(256)
}

/// A texture read back: its size, texel size and the mappable buffer.
pub struct Copy {
    pub buffer: Buffer,
    pub width: u32,
    pub height: u32,
    pub texel: u32,
}

/// Records a copy of mip 0 of `texture` (R16Float or R32Float) into a new
/// mappable buffer.
pub fn copy_to_buffer(device: &RenderDevice, ctx: &mut RenderContext, texture: &Texture) -> Copy {
    let (width, height) = (texture.width(), texture.height());
    let texel = texture
        .format()
        .block_copy_size(None)
        .expect("a colour format");
    let row = padded_row(width, texel);
    let buffer = device.create_buffer(&BufferDescriptor {
        label: Some("readback"),
        size: u64::from(row * height),
        usage: BufferUsages::COPY_DST | BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    ctx.command_encoder().copy_texture_to_buffer(
        texture.as_image_copy(),
        TexelCopyBufferInfo {
            buffer: &buffer,
            layout: TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(row),
                rows_per_image: None,
            },
        },
        Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
    );
    Copy {
        buffer,
        width,
        height,
        texel,
    }
}

/// Maps a finished copy and gives each texel's bytes to `texel`, row-major.
fn texels<T>(device: &RenderDevice, copy: &Copy, mut texel: impl FnMut(&[u8]) -> T) -> Vec<T> {
    let slice = copy.buffer.slice(..);
    slice.map_async(MapMode::Read, |r| r.expect("map the readback buffer"));
    device
        .wgpu_device()
        .poll(PollType::wait_indefinitely())
        .expect("poll");
    let data = slice.get_mapped_range();
    let row = padded_row(copy.width, copy.texel) as usize;
    let size = copy.texel as usize;
    let mut out = Vec::with_capacity((copy.width * copy.height) as usize);
    for y in 0..copy.height as usize {
        for x in 0..copy.width as usize {
            out.push(texel(&data[y * row + x * size..][..size]));
        }
    }
    out
}

/// Every texel of a finished copy of an R16Float or R32Float texture, as
/// f32, row-major.
pub fn read(device: &RenderDevice, copy: &Copy) -> Vec<f32> {
    texels(device, copy, |b| {
        if b.len() == 2 {
            half::f16::from_le_bytes([b[0], b[1]]).to_f32()
        } else {
            f32::from_le_bytes([b[0], b[1], b[2], b[3]])
        }
    })
}

/// The render world's device.
pub fn device(app: &App) -> RenderDevice {
    app.get_sub_app(RenderApp)
        .expect("render app")
        .world()
        .resource::<RenderDevice>()
        .clone()
}

pub fn arrays(v: &[glam::Vec3]) -> Vec<[f32; 3]> {
    v.iter().map(|p| p.to_array()).collect()
}

/// A `sao-scene` scene in a Bevy world: its meshes (double-sided, dark
/// grey) and a camera with the scene's view (no AO, `Msaa::Off`, no
/// tonemapping) rendering to a `width` x `height` image. Returns the camera.
pub fn spawn_scene(app: &mut App, scene: &Scene, width: u32, height: u32) -> Entity {
    let world = app.world_mut();
    let material = world
        .resource_mut::<Assets<StandardMaterial>>()
        .add(StandardMaterial {
            base_color: Color::linear_rgb(0.2, 0.2, 0.2),
            perceptual_roughness: 1.0,
            // sao-scene's prepass and the truth see both sides of a face.
            double_sided: true,
            cull_mode: None,
            ..default()
        });
    for o in scene.objects.iter().filter(|o| !o.indices.is_empty()) {
        let mesh = Mesh::new(
            PrimitiveTopology::TriangleList,
            RenderAssetUsages::default(),
        )
        .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, arrays(&o.positions))
        .with_inserted_attribute(Mesh::ATTRIBUTE_NORMAL, arrays(&o.normals))
        .with_inserted_indices(Indices::U32(o.indices.clone()));
        let mesh = world.resource_mut::<Assets<Mesh>>().add(mesh);
        world.spawn((Mesh3d(mesh), MeshMaterial3d(material.clone())));
    }
    let mut image = Image::new_target_texture(width, height, TextureFormat::Rgba8UnormSrgb, None);
    image.texture_descriptor.usage |= TextureUsages::COPY_SRC;
    let image = world.resource_mut::<Assets<Image>>().add(image);
    // sao-scene is on glam 0.34, Bevy 0.19 on glam 0.32: through arrays.
    let eye = Vec3::from_array((scene.view.eye - scene.origin).as_vec3().to_array());
    let target = Vec3::from_array((scene.view.target - scene.origin).as_vec3().to_array());
    world
        .spawn((
            Camera3d::default(),
            Projection::Perspective(PerspectiveProjection {
                fov: scene.view.fov_y as f32,
                near: scene.view.near as f32,
                ..default()
            }),
            RenderTarget::Image(image.into()),
            Tonemapping::None,
            Msaa::Off,
            Transform::from_translation(eye).looking_at(target, Vec3::Y),
        ))
        .id()
}

/// The first three channels of every texel of a finished Rgba16Float copy,
/// row-major.
pub fn read_rgba16(device: &RenderDevice, copy: &Copy) -> Vec<[f32; 3]> {
    assert_eq!(copy.texel, 8, "an Rgba16Float copy");
    texels(device, copy, |b| {
        let c = |i: usize| half::f16::from_le_bytes([b[2 * i], b[2 * i + 1]]).to_f32();
        [c(0), c(1), c(2)]
    })
}
