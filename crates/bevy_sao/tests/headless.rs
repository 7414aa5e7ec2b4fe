//! One headless Bevy app on lavapipe (`WGPU_BACKEND=vulkan`), five cameras
//! on the same box-on-a-plane scene lit only by ambient light (the term AO
//! scales), each rendering to its own image:
//! - `sao`: `Sao` (Medium, r = 0.5), `Msaa::Off`;
//! - `none`: no AO;
//! - `msaa`: `Sao` as `sao` but `Msaa::Sample4`;
//! - `cpu`: `Sao` with custom settings (no blur, normals from depth), for the
//!   comparison with the CPU reference;
//! - `both`: Bevy's `ScreenSpaceAmbientOcclusion` and `Sao` together;
//! - `left`, `right`: split screen, `Sao` as `sao` on two cameras side by
//!   side on one 2W x H image (viewports W x H at x = 0 and x = W); each
//!   half is compared as a camera of its own.
//!
//! The frames are taken once (the first test to run renders them) and each
//! test checks one property. A wgpu validation error is recorded by a
//! `RenderErrorHandler` and fails every test. `BEVY_SAO_DUMP=DIR` writes
//! each camera's frame and visibility there as PNG.

mod common;

use std::sync::OnceLock;

use bevy::camera::RenderTarget;
use bevy::camera::Viewport;
use bevy::core_pipeline::Core3dSystems;
use bevy::core_pipeline::schedule::Core3d;
use bevy::core_pipeline::tonemapping::Tonemapping;
use bevy::pbr::{
    ScreenSpaceAmbientOcclusion, ScreenSpaceAmbientOcclusionResources, SsaoBindGroups,
};
use bevy::prelude::*;
use bevy::render::camera::ExtractedCamera;
use bevy::render::gpu_readback::{Readback, ReadbackComplete};
use bevy::render::render_resource::*;
use bevy::render::renderer::{RenderContext, RenderDevice, ViewQuery};
use bevy::render::settings::WgpuLimits;
use bevy::render::sync_world::MainEntity;
use bevy::render::view::Msaa;
use bevy::render::{Render, RenderApp, RenderSystems};
use bevy_sao::{Estimator, Sao, SaoOutput, SaoQuality, SaoSettings, SaoSystems};
use common::{Copy, copy_to_buffer, headless_app, read};
use sao_core::{DepthConvention, SaoCamera};

const W: u32 = 160;
const H: u32 = 120;
const RADIUS: f32 = 0.5;
const FOV_Y: f32 = std::f32::consts::FRAC_PI_4;
const NEAR: f32 = 0.1;
const EYE: Vec3 = Vec3::new(2.2, 1.6, 2.8);
const TARGET: Vec3 = Vec3::new(0.0, 0.35, 0.0);
const CAMERAS: [&str; 7] = ["sao", "none", "msaa", "cpu", "both", "left", "right"];

/// What each camera produced on the last frame.
#[derive(Default, Clone)]
struct Shot {
    /// Rgba8UnormSrgb, row-major.
    color: Option<Vec<u8>>,
    /// Readbacks of `color` so far (they arrive a frame or more late).
    color_count: usize,
    /// Our visibility and camera-space z (row-major), when the camera has Sao.
    visibility: Option<Vec<f32>>,
    depth: Option<Vec<f32>>,
    state: Option<ViewState>,
}

#[derive(Resource, Default)]
struct Shots(Vec<Shot>);

/// Which camera (index into CAMERAS) a render-world view is.
#[derive(Component, Clone, Copy)]
struct Index(usize);

/// How a view stood when our passes had run: whether Bevy's SSAO bind
/// groups were still there (its passes would run), and whether the texture
/// PBR reads is ours (`None`: the view has no Bevy SSAO resources).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct ViewState {
    bevy_bind_groups: bool,
    pbr_reads_ours: Option<bool>,
    /// The view carried `ScreenSpaceAmbientOcclusion` in
    /// `RenderSystems::Prepare` (Bevy's SSAO pipelines, textures and uniform
    /// are prepared for such views).
    bevy_prepares: bool,
}

/// The views carrying Bevy's SSAO component in `RenderSystems::Prepare`
/// this frame (main-world entities).
#[derive(Resource, Default)]
struct PreparedByBevy(Vec<Entity>);

fn watch_bevy_ssao(
    views: Query<&MainEntity, With<ScreenSpaceAmbientOcclusion>>,
    mut seen: ResMut<PreparedByBevy>,
) {
    seen.0 = views.iter().map(|m| m.id()).collect();
}

/// One view's copies made in the render world, mapped after the update.
struct Captured {
    main: Entity,
    visibility: Copy,
    depth: Copy,
    bent: Option<Copy>,
    state: ViewState,
    /// The viewport's left edge (the visibility is target-sized).
    left: u32,
    temporal_frames: u32,
    motion_vectors: bool,
}

/// Copies made in the render world this frame.
#[derive(Resource, Default)]
struct Pending(Vec<Captured>);

/// What `capture` reads from a view.
type CapturedView<'a> = (
    &'a SaoOutput,
    &'a MainEntity,
    &'a ExtractedCamera,
    Has<SsaoBindGroups>,
    Option<&'a ScreenSpaceAmbientOcclusionResources>,
);

/// After the passes: copy the view's SaoOutput (visibility, z level 0).
fn capture(
    view: ViewQuery<CapturedView>,
    device: Res<RenderDevice>,
    mut pending: ResMut<Pending>,
    prepared: Res<PreparedByBevy>,
    mut ctx: RenderContext,
) {
    let (out, main, camera, bevy_bind_groups, resources) = view.into_inner();
    let state = ViewState {
        bevy_prepares: prepared.0.contains(&main.id()),
        bevy_bind_groups,
        pbr_reads_ours: resources.map(|r| {
            r.screen_space_ambient_occlusion_texture.texture.id() == out.visibility.texture.id()
        }),
    };
    let target = camera.physical_target_size.expect("target");
    assert_eq!(
        out.visibility.texture.width(),
        target.x,
        "the output is target-sized"
    );
    assert_eq!(
        out.linear_depth.texture.width(),
        W,
        "the depth is viewport-sized"
    );
    let left = camera
        .viewport
        .as_ref()
        .map_or(0, |v| v.physical_position.x);
    let visibility = copy_to_buffer(&device, &mut ctx, &out.visibility.texture);
    let depth = copy_to_buffer(&device, &mut ctx, &out.linear_depth.texture);
    let bent = out
        .bent_normals
        .as_ref()
        .map(|b| copy_to_buffer(&device, &mut ctx, &b.texture));
    pending.0.push(Captured {
        main: main.id(),
        visibility,
        depth,
        bent,
        state,
        left,
        temporal_frames: out.temporal_frames,
        motion_vectors: out.motion_vectors,
    });
}

fn cpu_settings() -> SaoSettings {
    SaoSettings {
        radius: RADIUS,
        blur: false,
        estimator: Estimator::Reference,
        ..Default::default()
    }
}

/// The test scene: a unit box on a 10 m plane, both grey and rough, the
/// material drawn with `method` (forward or deferred).
fn spawn_box_on_plane(
    commands: &mut Commands,
    meshes: &mut Assets<Mesh>,
    materials: &mut Assets<StandardMaterial>,
    method: bevy::material::OpaqueRendererMethod,
) {
    let material = materials.add(StandardMaterial {
        base_color: Color::linear_rgb(0.5, 0.5, 0.5),
        perceptual_roughness: 1.0,
        reflectance: 0.0,
        opaque_render_method: method,
        ..default()
    });
    commands.spawn((
        Mesh3d(meshes.add(Plane3d::default().mesh().size(10.0, 10.0))),
        MeshMaterial3d(material.clone()),
    ));
    commands.spawn((
        Mesh3d(meshes.add(Cuboid::new(1.0, 1.0, 1.0))),
        MeshMaterial3d(material),
        Transform::from_xyz(0.0, 0.5, 0.0),
    ));
}

/// An Rgba8UnormSrgb render target of `width` x `height` that can be read back.
fn target_image(images: &mut Assets<Image>, width: u32, height: u32) -> Handle<Image> {
    let mut image = Image::new_target_texture(width, height, TextureFormat::Rgba8UnormSrgb, None);
    image.texture_descriptor.usage |= TextureUsages::COPY_SRC;
    images.add(image)
}

/// Everything of a test camera but its `Camera` component: the test view
/// (EYE looking at TARGET, FOV_Y, NEAR), no tonemapping, no MSAA, a white
/// ambient light, rendering into `target`.
fn lit_camera(target: &Handle<Image>) -> impl Bundle {
    (
        Camera3d::default(),
        Projection::Perspective(PerspectiveProjection {
            fov: FOV_Y,
            near: NEAR,
            ..default()
        }),
        RenderTarget::Image(target.clone().into()),
        Tonemapping::None,
        Msaa::Off,
        AmbientLight {
            color: Color::WHITE,
            brightness: 2000.0,
            ..default()
        },
        Transform::from_translation(EYE).looking_at(TARGET, Vec3::Y),
    )
}

fn setup(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
    mut images: ResMut<Assets<Image>>,
) {
    spawn_box_on_plane(
        &mut commands,
        &mut meshes,
        &mut materials,
        StandardMaterial::default().opaque_render_method,
    );
    let medium = Sao {
        quality: SaoQuality::Medium,
        radius: RADIUS,
        ..default()
    };
    let split = target_image(&mut images, 2 * W, H);
    for (i, name) in CAMERAS.iter().enumerate() {
        let halves = matches!(*name, "left" | "right");
        let handle = if halves {
            split.clone()
        } else {
            target_image(&mut images, W, H)
        };
        let mut camera = commands.spawn((
            Camera {
                order: i as isize,
                viewport: halves.then(|| Viewport {
                    physical_position: UVec2::new(if *name == "right" { W } else { 0 }, 0),
                    physical_size: UVec2::new(W, H),
                    ..default()
                }),
                // The left camera clears the shared image.
                clear_color: if *name == "right" {
                    ClearColorConfig::None
                } else {
                    ClearColorConfig::Default
                },
                ..default()
            },
            lit_camera(&handle),
            Index(i),
        ));
        match *name {
            "sao" => {
                camera.insert(medium);
            }
            "msaa" => {
                camera.insert((medium, Msaa::Sample4));
            }
            "cpu" => {
                camera.insert(Sao {
                    quality: SaoQuality::Custom(cpu_settings()),
                    use_normal_prepass: false,
                    ..default()
                });
            }
            "both" => {
                camera.insert((medium, ScreenSpaceAmbientOcclusion::default()));
            }
            "left" | "right" => {
                camera.insert(medium);
            }
            _ => {}
        }
        if *name == "right" {
            continue; // read back with "left"
        }
        // The split image's halves go to "left" and "right" (i, i + 1).
        let parts = if halves { 2 } else { 1 };
        commands.spawn(Readback::texture(handle)).observe(
            move |ev: On<ReadbackComplete>, mut shots: ResMut<Shots>| {
                // Rows arrive padded to wgpu's 256-byte copy alignment.
                let row = common::padded_row(parts * W, 4) as usize;
                for part in 0..parts {
                    let at = (part * W * 4) as usize;
                    let color: Vec<u8> = ev
                        .data
                        .chunks(row)
                        .flat_map(|r| &r[at..at + (W * 4) as usize])
                        .copied()
                        .collect();
                    assert_eq!(color.len(), (W * H * 4) as usize, "readback size");
                    let shot = &mut shots.0[i + part as usize];
                    shot.color = Some(color);
                    shot.color_count += 1;
                }
            },
        );
    }
}

struct Frames {
    shots: Vec<Shot>,
    frames: u32,
}

fn render() -> Frames {
    let mut app = headless_app(|app| {
        app.insert_resource(Shots(vec![Shot::default(); CAMERAS.len()]))
            .add_systems(Startup, setup);
        app.sub_app_mut(RenderApp)
            .init_resource::<Pending>()
            .init_resource::<PreparedByBevy>()
            .add_systems(Render, watch_bevy_ssao.in_set(RenderSystems::Prepare))
            .add_systems(
                Core3d,
                capture.after(SaoSystems).before(Core3dSystems::MainPass),
            );
    });
    let device = common::device(&app);

    let mut last: Vec<Shot> = Vec::new();
    let mut stable = 0;
    for frame in 0..400 {
        app.update();
        common::assert_no_wgpu_error();
        // Map this frame's copies of SaoOutput.
        let render_world = app.sub_app_mut(RenderApp).world_mut();
        let pending = std::mem::take(&mut render_world.resource_mut::<Pending>().0);
        let outputs: Vec<_> = pending
            .into_iter()
            .map(|c| {
                // The viewport's columns of the target-sized visibility.
                let full = read(&device, &c.visibility);
                let width = c.visibility.width as usize;
                let left = c.left as usize;
                let vis: Vec<f32> = full
                    .chunks(width)
                    .flat_map(|r| &r[left..left + W as usize])
                    .copied()
                    .collect();
                (c.main, vis, read(&device, &c.depth), c.state)
            })
            .collect();
        let world = app.world_mut();
        let mut index = world.query::<(Entity, &Index)>();
        let by_entity: Vec<(Entity, usize)> = index.iter(world).map(|(e, i)| (e, i.0)).collect();
        let mut shots = world.resource_mut::<Shots>();
        for (main, vis, z, state) in outputs {
            let (_, i) = by_entity
                .iter()
                .find(|(e, _)| *e == main)
                .expect("a test camera");
            shots.0[*i].visibility = Some(vis);
            shots.0[*i].depth = Some(z);
            shots.0[*i].state = Some(state);
        }
        let ready =
            shots.0.iter().enumerate().all(|(i, s)| {
                s.color.is_some() && (CAMERAS[i] == "none" || s.visibility.is_some())
            }) && shots.0[0]
                .visibility
                .as_ref()
                .is_some_and(|v| v.iter().any(|&a| a < 0.9));
        let now = shots.0.clone();
        // Settled: every camera delivered a new frame and none changed.
        let same = ready
            && now.len() == last.len()
            && now.iter().zip(&last).all(|(a, b)| {
                a.color_count > b.color_count && a.color == b.color && a.visibility == b.visibility
            });
        let fresh = now.len() == last.len()
            && now
                .iter()
                .zip(&last)
                .all(|(a, b)| a.color_count > b.color_count);
        if fresh || !same {
            stable = if same { stable + 1 } else { 0 };
            last = now;
        }
        if stable >= 3 {
            return Frames {
                shots: last,
                frames: frame + 1,
            };
        }
    }
    panic!("the frames did not settle in 400 updates (pipelines never ready, or no occlusion)");
}

fn frames() -> &'static Frames {
    static FRAMES: OnceLock<Frames> = OnceLock::new();
    FRAMES.get_or_init(|| {
        let f = render();
        println!("settled after {} updates", f.frames);
        if let Ok(dir) = std::env::var("BEVY_SAO_DUMP") {
            for (name, shot) in CAMERAS.iter().zip(&f.shots) {
                println!("{name}: {} color readbacks", shot.color_count);
                if let Some(c) = &shot.color {
                    image::RgbaImage::from_raw(W, H, c.clone())
                        .unwrap()
                        .save(format!("{dir}/{name}_color.png"))
                        .unwrap();
                }
                if let Some(v) = &shot.visibility {
                    let g: Vec<u8> = v
                        .iter()
                        .map(|a| (a.clamp(0.0, 1.0) * 255.0) as u8)
                        .collect();
                    image::GrayImage::from_raw(W, H, g)
                        .unwrap()
                        .save(format!("{dir}/{name}_ao.png"))
                        .unwrap();
                }
            }
        }
        f
    })
}

fn shot(name: &str) -> &'static Shot {
    &frames().shots[CAMERAS.iter().position(|c| *c == name).unwrap()]
}

/// World position of pixel (x, y) at camera-space z.
fn world_pos(x: u32, y: u32, z: f32) -> Vec3 {
    let t = (0.5 * FOV_Y).tan();
    let aspect = W as f32 / H as f32;
    let ndc = Vec2::new(
        2.0 * (x as f32 + 0.5) / W as f32 - 1.0,
        1.0 - 2.0 * (y as f32 + 0.5) / H as f32,
    );
    let view = Vec3::new(ndc.x * t * aspect * -z, ndc.y * t * -z, z);
    Transform::from_translation(EYE)
        .looking_at(TARGET, Vec3::Y)
        .transform_point(view)
}

/// Distance in the ground plane from the box's 1 x 1 footprint (0 inside).
fn footprint_distance(p: Vec3) -> f32 {
    let d = Vec2::new(p.x.abs() - 0.5, p.z.abs() - 0.5).max(Vec2::ZERO);
    d.length()
}

/// Ground pixels (from the `sao` camera's depth), by distance to the box.
fn ground(filter: impl Fn(f32) -> bool) -> Vec<usize> {
    ground_in(shot("sao").depth.as_ref().expect("depth"), filter)
}

/// Ground pixels of camera-space depth `z` (the test cameras' view), by
/// distance to the box.
fn ground_in(z: &[f32], filter: impl Fn(f32) -> bool) -> Vec<usize> {
    (0..H)
        .flat_map(|y| (0..W).map(move |x| (x, y)))
        .filter_map(|(x, y)| {
            let i = (y * W + x) as usize;
            let p = world_pos(x, y, z[i]);
            (z[i] > -1e29 && p.y.abs() < 0.01 && filter(footprint_distance(p))).then_some(i)
        })
        .collect()
}

fn luminance(color: &[u8], i: usize) -> f64 {
    color[4 * i..4 * i + 3]
        .iter()
        .map(|&c| f64::from(c))
        .sum::<f64>()
        / 3.0
}

#[test]
fn linear_depth_matches_the_ground_plane() {
    // Independent of our passes: where the eye ray meets y = 0 (inside the
    // plane) nothing can be farther than that hit, and visible ground is at it.
    let z = shot("sao").depth.as_ref().expect("depth");
    let look = Transform::from_translation(EYE).looking_at(TARGET, Vec3::Y);
    let (mut on_plane, mut beyond) = (0, 0);
    let mut candidates = 0;
    for y in 0..H {
        for x in 0..W {
            let dir = (world_pos(x, y, -1.0) - EYE).normalize();
            if dir.y >= -1e-3 {
                continue;
            }
            let hit = EYE + dir * (-EYE.y / dir.y);
            if hit.x.abs() > 4.9 || hit.z.abs() > 4.9 {
                continue;
            }
            candidates += 1;
            let expected = look.compute_affine().inverse().transform_point3(hit).z;
            let got = z[(y * W + x) as usize];
            let rel = (got - expected) / expected.abs();
            if rel.abs() < 1e-3 {
                on_plane += 1;
            }
            if got < expected && rel.abs() > 1e-3 {
                beyond += 1;
            }
        }
    }
    println!("{on_plane} of {candidates} ground-ray pixels on the plane, {beyond} beyond it");
    assert!(candidates > 1000);
    assert_eq!(
        beyond, 0,
        "depth farther than the ground plane: wrong depth convention"
    );
    assert!(
        on_plane * 2 > candidates,
        "too few pixels on the plane: {on_plane} / {candidates}"
    );
}

#[test]
fn contact_is_darker_and_open_ground_is_unchanged() {
    // sRGB levels; the ambient term is scaled by PBR's multibounce of A.
    contact_and_open(
        "forward",
        shot("sao").color.as_ref().expect("color"),
        shot("none").color.as_ref().expect("color"),
        shot("sao").depth.as_ref().expect("depth"),
    );
}

#[test]
fn msaa_agrees_with_single_sampled() {
    let one = shot("sao").visibility.as_ref().expect("visibility");
    let four = shot("msaa").visibility.as_ref().expect("visibility");
    let diff: Vec<f32> = one.iter().zip(four).map(|(a, b)| (a - b).abs()).collect();
    let mean = diff.iter().sum::<f32>() / diff.len() as f32;
    let over = diff.iter().filter(|&&d| d > 0.05).count();
    println!(
        "4x MSAA vs 1x visibility: mean |diff| {mean:.5}, {over} px over 0.05, max {:.3}",
        diff.iter().fold(0.0f32, |a, &b| a.max(b))
    );
    assert!(mean < 2e-3, "mean |diff| {mean}");
    assert!(
        over * 100 < diff.len(),
        "{over} px differ by more than 0.05"
    );
}

#[test]
fn bevy_ssao_and_sao_together_give_only_sao() {
    let sao = shot("sao").color.as_ref().expect("color");
    let both = shot("both").color.as_ref().expect("color");
    let worst = sao
        .iter()
        .zip(both)
        .map(|(a, b)| a.abs_diff(*b))
        .max()
        .unwrap();
    println!("both vs Sao only: max {worst} levels");
    assert!(worst <= 1, "a second AO term: {worst} levels apart");
    let without = shot("none").color.as_ref().expect("color");
    assert_ne!(both, without, "no AO at all on the camera with both");
}

#[test]
fn bevy_node_matches_the_cpu_reference() {
    let s = shot("cpu");
    let (vis, z) = (s.visibility.as_ref().unwrap(), s.depth.as_ref().unwrap());
    let settings = cpu_settings();
    let camera = SaoCamera::perspective(
        f64::from(FOV_Y),
        f64::from(NEAR),
        f64::INFINITY,
        DepthConvention::ReversedZ,
    );
    let frame = sao_cpu::Frame::new(&camera, W, H);
    let level0 = sao_cpu::Image {
        width: W,
        height: H,
        data: z.iter().map(|&v| f64::from(v)).collect(),
    };
    let levels = sao_cpu::pyramid(level0, frame.max_mip(&settings));
    let (cpu, _) = sao_cpu::sample(&frame, &settings, &levels, None);
    // The GPU-vs-CPU tolerances of the wgpu node (tests/gpu_vs_cpu.rs), plus
    // R16Float's rounding (2^-11 near 1).
    let tol = 1e-3 + 4.9e-4;
    let flips: Vec<f64> = vis
        .iter()
        .zip(&cpu.data)
        .map(|(&g, &c)| (f64::from(g) - c).abs())
        .filter(|&d| d > tol)
        .collect();
    let worst = flips.iter().fold(0.0f64, |a, &b| a.max(b));
    println!(
        "{} of {} px beyond {tol}, worst {worst:.4}",
        flips.len(),
        vis.len()
    );
    assert!(
        flips.len() * 100 <= vis.len(),
        "{} px beyond tolerance",
        flips.len()
    );
    assert!(
        worst <= 2.0 / f64::from(settings.samples) + tol,
        "worst {worst}"
    );
    assert!(
        cpu.data.iter().any(|&v| v < 0.9),
        "the reference sees no occlusion"
    );
}

/// The last frame of the Bevy node on box_on_plane through sao-scene's
/// camera: visibility, bent normals (xyz) and its temporal frame count.
struct BevyRun {
    visibility: Vec<f32>,
    bent: Option<Vec<[f32; 3]>>,
    temporal_frames: u32,
    motion_vectors: bool,
}

/// Renders `updates` frames of `scene` in a fresh app with `Sao` set to
/// `settings` (normals from depth, as the wgpu node is fed); `each` runs on
/// the app before every update (to move the camera).
fn bevy_run(
    scene: &sao_scene::Scene,
    settings: SaoSettings,
    updates: u32,
    mut each: impl FnMut(&mut App, Entity, u32),
) -> BevyRun {
    let mut app = headless_app(|app| {
        app.sub_app_mut(RenderApp)
            .init_resource::<Pending>()
            .init_resource::<PreparedByBevy>()
            .add_systems(Render, watch_bevy_ssao.in_set(RenderSystems::Prepare))
            .add_systems(
                Core3d,
                capture.after(SaoSystems).before(Core3dSystems::MainPass),
            );
    });
    let entity = common::spawn_scene(&mut app, scene, W, H);
    app.world_mut().entity_mut(entity).insert(Sao {
        quality: SaoQuality::Custom(settings),
        use_normal_prepass: false,
        ..default()
    });
    let device = common::device(&app);
    let mut last = None;
    for update in 0..updates {
        each(&mut app, entity, update);
        app.update();
        common::assert_no_wgpu_error();
        let pending = std::mem::take(
            &mut app
                .sub_app_mut(RenderApp)
                .world_mut()
                .resource_mut::<Pending>()
                .0,
        );
        if let Some(c) = pending.last() {
            last = Some(BevyRun {
                visibility: read(&device, &c.visibility),
                bent: c.bent.as_ref().map(|b| common::read_rgba16(&device, b)),
                temporal_frames: c.temporal_frames,
                motion_vectors: c.motion_vectors,
            });
        }
    }
    last.expect("the Bevy node ran")
}

/// The wgpu node on the same scene and camera for `frames` frames: its
/// visibility and bent normals (xyz).
fn wgpu_run(
    scene: &sao_scene::Scene,
    settings: &SaoSettings,
    frames: u32,
) -> (Vec<f32>, Option<Vec<[f32; 3]>>) {
    let camera = SaoCamera::perspective(
        scene.view.fov_y,
        scene.view.near,
        f64::INFINITY,
        DepthConvention::ReversedZ,
    );
    let gpu = sao_testkit::Gpu::expect();
    let mut run = sao_bench::scenes::SceneRun::new(
        &gpu,
        scene,
        scene.view,
        camera,
        wgpu::TextureFormat::Depth32Float,
        false,
        W,
        H,
        false,
    )
    .expect("the wgpu node");
    for _ in 0..frames {
        run.render(&gpu, settings, false).expect("render");
    }
    let bent = run.node.bent_normals_texture().map(|t| {
        gpu.read_f16(t, 0, 4)
            .chunks_exact(4)
            .map(|c| [c[0], c[1], c[2]])
            .collect()
    });
    (run.visibility(&gpu), bent)
}

/// |difference| statistics of two images: (mean, pixels over `tol`, max).
fn diff_stats(a: &[f32], b: &[f32], tol: f64) -> (f64, usize, f64) {
    assert_eq!(a.len(), b.len());
    let diff: Vec<f64> = a
        .iter()
        .zip(b)
        .map(|(&x, &y)| (f64::from(x) - f64::from(y)).abs())
        .collect();
    let mean = diff.iter().sum::<f64>() / diff.len() as f64;
    let over = diff.iter().filter(|&&d| d > tol).count();
    (mean, over, diff.iter().fold(0.0f64, |m, &d| m.max(d)))
}

/// The CPU reference's sampling tolerance (tests/gpu_vs_cpu.rs) plus
/// R16Float rounding; the two prepasses rasterise the same triangles with
/// their own f32 matrices, so a few silhouette pixels may differ more.
const NODE_TOL: f64 = 1e-3 + 4.9e-4;

/// The Bevy node against the wgpu node with `settings` after `frames`
/// frames of each (`frames` from the Bevy run when temporal is on).
fn assert_nodes_agree(label: &str, settings: SaoSettings) -> BevyRun {
    let scene = sao_scene::procedural::by_name("box_on_plane").expect("scene");
    let settings = SaoSettings {
        radius: scene.ao_radius,
        ..settings
    };
    // Temporal accumulation starts once the scene is on screen (Bevy draws
    // no mesh on the first frame, whose history would differ from the wgpu
    // node's): the first frames run without it, then it is switched on
    // (a settings change: the history starts there).
    let warmup = 3;
    let bevy = bevy_run(&scene, settings, warmup + 5, |app, camera, update| {
        let temporal = if update < warmup {
            None
        } else {
            settings.temporal
        };
        app.world_mut().entity_mut(camera).insert(Sao {
            quality: SaoQuality::Custom(SaoSettings {
                temporal,
                ..settings
            }),
            use_normal_prepass: false,
            ..default()
        });
    });
    let frames = if settings.temporal.is_some() {
        bevy.temporal_frames
    } else {
        1
    };
    let (reference, bent) = wgpu_run(&scene, &settings, frames);
    let (mean, over, max) = diff_stats(&bevy.visibility, &reference, NODE_TOL);
    println!(
        "{label}: Bevy node vs wgpu node ({frames} frames): mean |diff| {mean:.6}, {over} of {} px beyond {NODE_TOL}, max {max:.4}",
        reference.len()
    );
    assert!(
        reference.iter().any(|&v| v < 0.9),
        "{label}: the wgpu node sees no occlusion"
    );
    assert!(
        over * 100 <= reference.len(),
        "{label}: {over} px beyond {NODE_TOL}"
    );
    assert!(mean < 2e-4, "{label}: mean |diff| {mean}");
    if settings.bent_normals {
        let ours = bevy.bent.as_ref().expect("Bevy bent normals");
        let theirs = bent.expect("wgpu node bent normals");
        // Angle between the two directions (each renormalised: f16 rounding
        // leaves them up to 1e-3 off unit length), on occluded geometry.
        let unit = |v: &[f32; 3]| Vec3::from_array(*v).normalize_or_zero();
        let angles: Vec<f32> = ours
            .iter()
            .zip(&theirs)
            .zip(&reference)
            .filter(|(_, v)| **v < 1.0)
            .map(|((a, b), _)| unit(a).angle_between(unit(b)))
            .collect();
        let over = angles.iter().filter(|&&a| a > 0.01 || a.is_nan()).count();
        let mean = angles.iter().sum::<f32>() / angles.len() as f32;
        println!(
            "{label}: bent normals, {} occluded px: mean angle {mean:.5} rad, {over} over 0.01 rad",
            angles.len()
        );
        // As for the visibility: at most 1 % of the image differs (the
        // upsample's choices at silhouettes follow the two rasterisations).
        assert!(angles.len() > 1000);
        assert!(
            over * 100 <= reference.len(),
            "{label}: {over} bent normals differ"
        );
        assert!(mean < 1e-2, "{label}: mean bent-normal angle {mean}");
    } else {
        assert!(bevy.bent.is_none(), "{label}: bent normals without asking");
    }
    bevy
}

#[test]
fn bevy_node_equals_the_wgpu_node() {
    // The same scene and camera through both hosts: sao-scene's prepass and
    // the wgpu 30 node, and Bevy's prepass and bevy_sao (wgpu 29).
    assert_nodes_agree("full resolution", cpu_settings());
}

#[test]
fn half_and_quarter_resolution_equal_the_wgpu_node() {
    for resolution in [bevy_sao::Resolution::Half, bevy_sao::Resolution::Quarter] {
        assert_nodes_agree(
            &format!("{resolution:?}"),
            SaoSettings {
                resolution,
                blur: true,
                ..cpu_settings()
            },
        );
    }
}

#[test]
fn bent_normals_equal_the_wgpu_node() {
    for resolution in [bevy_sao::Resolution::Full, bevy_sao::Resolution::Half] {
        assert_nodes_agree(
            &format!("bent normals, {resolution:?}"),
            SaoSettings {
                resolution,
                bent_normals: true,
                blur: true,
                ..cpu_settings()
            },
        );
    }
}

#[test]
fn temporal_accumulation_equals_the_wgpu_node() {
    let bevy = assert_nodes_agree(
        "temporal, cap 4",
        SaoSettings {
            temporal: Some(4),
            blur: true,
            ..cpu_settings()
        },
    );
    assert!(
        bevy.temporal_frames >= 3,
        "only {} frames accumulated",
        bevy.temporal_frames
    );
}

#[test]
fn a_camera_cut_resets_the_history() {
    // A still camera accumulates; a jump of 100 radii resets the count to 1,
    // and the history then accumulates again from there.
    let scene = sao_scene::procedural::by_name("box_on_plane").expect("scene");
    let settings = SaoSettings {
        radius: scene.ao_radius,
        temporal: Some(8),
        ..cpu_settings()
    };
    let cut_at = 5;
    let run = bevy_run(&scene, settings, cut_at + 2, |app, camera, update| {
        if update == cut_at {
            let mut t = app.world_mut().get_mut::<Transform>(camera).unwrap();
            t.translation += Vec3::X * 100.0 * scene.ao_radius;
        }
    });
    println!("frames after the cut and one more: {}", run.temporal_frames);
    assert_eq!(run.temporal_frames, 2, "the cut did not reset the history");
    let still = bevy_run(&scene, settings, cut_at + 2, |_, _, _| {});
    assert!(
        still.temporal_frames > 2,
        "a still camera accumulated only {} frames",
        still.temporal_frames
    );
}

#[test]
fn bevy_ssao_never_runs_on_a_sao_view_and_pbr_reads_ours() {
    for name in ["sao", "both", "cpu", "left", "right"] {
        let state = shot(name).state.expect("captured");
        assert_eq!(
            state,
            ViewState {
                bevy_bind_groups: false,
                pbr_reads_ours: Some(true),
                bevy_prepares: false,
            },
            "{name}"
        );
    }
    // With MSAA, Bevy's SSAO resources must not be on the view at all.
    let msaa = shot("msaa").state.expect("captured");
    assert_eq!(
        msaa.pbr_reads_ours, None,
        "msaa view carries Bevy's SSAO resources"
    );
    assert!(!msaa.bevy_bind_groups);
}

#[test]
fn sao_is_reflected_registered_and_named_like_bevy() {
    use bevy::pbr::ScreenSpaceAmbientOcclusionQualityLevel;
    use bevy::reflect::enums::{DynamicEnum, DynamicVariant, Enum};
    use bevy::reflect::{GetPath, TypeInfo, Typed};
    // The plugin registers the types without a render app (build()).
    let mut app = App::new();
    app.add_plugins(bevy_sao::SaoPlugin);
    let registry = app.world().resource::<AppTypeRegistry>().read();
    for path in ["bevy_sao::Sao", "bevy_sao::SaoQuality"] {
        assert!(
            registry.get_with_type_path(path).is_some(),
            "{path} not registered"
        );
    }
    let sao = registry
        .get_with_type_path("bevy_sao::Sao")
        .expect("registered");
    assert!(
        sao.data::<ReflectComponent>().is_some(),
        "Sao has no ReflectComponent (scenes cannot insert it)"
    );
    drop(registry);

    // Named, ordered and defaulted like Bevy's quality level.
    let names = |info: &TypeInfo| -> Vec<String> {
        let TypeInfo::Enum(e) = info else {
            panic!("not an enum")
        };
        e.variant_names().iter().map(|s| s.to_string()).collect()
    };
    assert_eq!(
        names(SaoQuality::type_info()),
        names(ScreenSpaceAmbientOcclusionQualityLevel::type_info())
    );
    assert_eq!(
        SaoQuality::default().variant_name(),
        ScreenSpaceAmbientOcclusionQualityLevel::default().variant_name()
    );
    assert_eq!(Sao::default().quality, SaoQuality::High);

    // A reflected edit reaches the settings the passes use.
    let mut sao = Sao::default();
    *sao.path_mut::<f32>("radius").expect("radius") = 0.25;
    *sao.path_mut::<Option<f32>>("thickness").expect("thickness") = Some(0.5);
    *sao.path_mut::<Option<u32>>("temporal").expect("temporal") = Some(8);
    sao.reflect_path_mut("resolution")
        .expect("resolution")
        .apply(&DynamicEnum::new("Quarter", DynamicVariant::Unit));
    let s = sao.settings();
    assert_eq!((s.radius, s.thickness), (0.25, Some(0.5)));
    assert_eq!(
        (s.temporal, s.resolution),
        (Some(8), bevy_sao::Resolution::Quarter)
    );
    sao.quality = SaoQuality::Custom(SaoSettings::default());
    *sao.path_mut::<u32>("quality.0.samples")
        .expect("custom samples") = 7;
    // What an inspector does with an enum field: apply a dynamic variant.
    sao.reflect_path_mut("quality.0.resolution")
        .expect("custom resolution")
        .apply(&DynamicEnum::new("Half", DynamicVariant::Unit));
    assert_eq!(sao.settings().samples, 7);
    assert_eq!(sao.settings().resolution, bevy_sao::Resolution::Half);
}

#[test]
fn split_screen_gets_ao_in_both_halves() {
    // Two cameras side by side on one image, each the `sao` camera's view
    // in a W x H viewport: each half is the `sao` camera's frame.
    let sao = shot("sao");
    let without = shot("none").color.as_ref().expect("color");
    let contact = ground(|d| d > 0.0 && d < 0.08);
    for name in ["left", "right"] {
        let s = shot(name);
        let vis = s
            .visibility
            .as_ref()
            .unwrap_or_else(|| panic!("{name}: no AO"));
        let worst_vis = vis
            .iter()
            .zip(sao.visibility.as_ref().unwrap())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        let color = s.color.as_ref().expect("color");
        let worst_color = color
            .iter()
            .zip(sao.color.as_ref().unwrap())
            .map(|(a, b)| a.abs_diff(*b))
            .max()
            .unwrap();
        let mean =
            |c: &[u8]| contact.iter().map(|&i| luminance(c, i)).sum::<f64>() / contact.len() as f64;
        println!(
            "{name} half vs the sao camera: visibility max |diff| {worst_vis:.5}, colour max {worst_color} levels; contact {:.1} (no AO {:.1})",
            mean(color),
            mean(without)
        );
        assert!(vis.iter().any(|&a| a < 0.9), "{name}: no occlusion");
        assert!(
            worst_vis < 1e-3,
            "{name}: visibility differs by {worst_vis}"
        );
        assert!(worst_color <= 1, "{name}: colour differs by {worst_color}");
        assert!(
            mean(color) < mean(without) - 8.0,
            "{name}: contact not darker"
        );
    }
}

#[test]
fn below_the_storage_texture_limit_sao_stays_unloaded_like_bevy_ssao() {
    // The adapter's limits but WebGPU's default of 4 storage textures per
    // stage (the whole default set is below what Bevy's StandardMaterial
    // needs): Bevy's SSAO plugin does not load, so neither does SaoPlugin
    // (a warning says why); the camera renders without AO and without a
    // wgpu error.
    let mut limits = common::device(&headless_app(|_| {})).limits();
    limits.max_storage_textures_per_shader_stage =
        WgpuLimits::default().max_storage_textures_per_shader_stage;
    assert!(limits.max_storage_textures_per_shader_stage < bevy_sao::REQUIRED_STORAGE_TEXTURES);
    let scene = sao_scene::procedural::by_name("box_on_plane").expect("scene");
    let mut app = common::headless_app_limited(Some(limits.clone()), |app| {
        app.sub_app_mut(RenderApp)
            .init_resource::<Pending>()
            .init_resource::<PreparedByBevy>()
            .add_systems(Render, watch_bevy_ssao.in_set(RenderSystems::Prepare))
            .add_systems(
                Core3d,
                capture.after(SaoSystems).before(Core3dSystems::MainPass),
            );
    });
    let device = common::device(&app);
    assert_eq!(
        device.limits().max_storage_textures_per_shader_stage,
        limits.max_storage_textures_per_shader_stage,
        "the device did not take the restricted limit"
    );
    let entity = common::spawn_scene(&mut app, &scene, W, H);
    app.world_mut().entity_mut(entity).insert(Sao::default());
    let mut captured = 0;
    for _ in 0..5 {
        app.update();
        common::assert_no_wgpu_error();
        let render = app.sub_app_mut(RenderApp).world_mut();
        captured += std::mem::take(&mut render.resource_mut::<Pending>().0).len();
        let outputs = render.query::<&SaoOutput>().iter(render).count();
        assert_eq!(outputs, 0, "SAO ran on a device below the limit");
    }
    assert_eq!(captured, 0, "SAO ran on a device below the limit");
}

/// The colour of a camera with and without `Sao` (Medium, r = 0.5) on the
/// test scene, both made what `path` makes them (deferred, HDR), in their
/// own app; the material uses `method`. Returns (with, without, the Sao
/// camera's linear depth) once the frames settle.
fn lit_pair(
    method: bevy::material::OpaqueRendererMethod,
    path: impl Fn(&mut EntityCommands) + Send + Sync + 'static,
) -> (Vec<u8>, Vec<u8>, Vec<f32>) {
    #[derive(Resource, Default)]
    struct Colors([Option<Vec<u8>>; 2], [usize; 2]);
    let mut app = headless_app(|app| {
        app.init_resource::<Colors>();
        app.add_systems(
            Startup,
            move |mut commands: Commands,
                  mut meshes: ResMut<Assets<Mesh>>,
                  mut materials: ResMut<Assets<StandardMaterial>>,
                  mut images: ResMut<Assets<Image>>| {
                spawn_box_on_plane(&mut commands, &mut meshes, &mut materials, method);
                for i in 0..2usize {
                    let handle = target_image(&mut images, W, H);
                    let mut camera = commands.spawn((
                        Camera {
                            order: i as isize,
                            ..default()
                        },
                        lit_camera(&handle),
                    ));
                    path(&mut camera);
                    if i == 0 {
                        camera.insert(Sao {
                            quality: SaoQuality::Medium,
                            radius: RADIUS,
                            ..default()
                        });
                    }
                    commands.spawn(Readback::texture(handle)).observe(
                        move |ev: On<ReadbackComplete>, mut colors: ResMut<Colors>| {
                            let row = common::padded_row(W, 4) as usize;
                            let color: Vec<u8> = ev
                                .data
                                .chunks(row)
                                .flat_map(|r| &r[..(W * 4) as usize])
                                .copied()
                                .collect();
                            colors.0[i] = Some(color);
                            colors.1[i] += 1;
                        },
                    );
                }
            },
        );
        app.sub_app_mut(RenderApp)
            .init_resource::<Pending>()
            .init_resource::<PreparedByBevy>()
            .add_systems(Render, watch_bevy_ssao.in_set(RenderSystems::Prepare))
            .add_systems(
                Core3d,
                capture.after(SaoSystems).before(Core3dSystems::MainPass),
            );
    });
    let device = common::device(&app);
    let (mut depth, mut last, mut stable) = (None, None, 0);
    for _ in 0..200 {
        app.update();
        common::assert_no_wgpu_error();
        let render = app.sub_app_mut(RenderApp).world_mut();
        for c in std::mem::take(&mut render.resource_mut::<Pending>().0) {
            depth = Some(read(&device, &c.depth));
            let vis = read(&device, &c.visibility);
            assert!(vis.iter().all(|v| v.is_finite()));
        }
        let colors = app.world().resource::<Colors>();
        let now = (colors.0.clone(), colors.1);
        let drawn = depth
            .as_ref()
            .is_some_and(|z: &Vec<f32>| z.iter().any(|&v| v > -1e29));
        if let ([Some(a), Some(b)], counts) = &now
            && drawn
            && last
                .as_ref()
                .is_some_and(|(l, c): &([Option<Vec<u8>>; 2], [usize; 2])| {
                    l[0].as_ref() == Some(a) && l[1].as_ref() == Some(b) && c[0] < counts[0]
                })
        {
            stable += 1;
            if stable >= 3 {
                return (a.clone(), b.clone(), depth.unwrap());
            }
        } else {
            stable = 0;
        }
        last = Some(now);
    }
    panic!("the frames did not settle");
}

/// Contact pixels (ground within 8 cm of the box) at least 8 sRGB levels
/// darker with SAO, open ground (farther than 2.5 r) unchanged (mean
/// |difference| under 0.25 levels, none over 2).
fn contact_and_open(label: &str, with: &[u8], without: &[u8], z: &[f32]) {
    let contact = ground_in(z, |d| d > 0.0 && d < 0.08);
    let open = ground_in(z, |d| d > 2.5 * RADIUS);
    assert!(contact.len() > 20 && open.len() > 1000, "{label}: masks");
    let mean =
        |c: &[u8], px: &[usize]| px.iter().map(|&i| luminance(c, i)).sum::<f64>() / px.len() as f64;
    let (cw, cn) = (mean(with, &contact), mean(without, &contact));
    let diffs: Vec<f64> = open
        .iter()
        .map(|&i| (luminance(with, i) - luminance(without, i)).abs())
        .collect();
    let mean_open = diffs.iter().sum::<f64>() / diffs.len() as f64;
    let worst_open = diffs.iter().fold(0.0, |a: f64, &b| a.max(b));
    println!(
        "{label}: contact ({} px) {cw:.1} with SAO, {cn:.1} without; open ground ({} px) |diff| mean {mean_open:.3}, max {worst_open:.1} levels",
        contact.len(),
        open.len()
    );
    assert!(
        cw < cn - 8.0,
        "{label}: contact not darker: {cw:.1} vs {cn:.1}"
    );
    assert!(
        mean_open < 0.25 && worst_open <= 2.0,
        "{label}: open ground changed: mean {mean_open}, max {worst_open}"
    );
}

#[test]
fn deferred_lighting_gets_the_ao() {
    use bevy::core_pipeline::prepass::DeferredPrepass;
    let (with, without, z) = lit_pair(bevy::material::OpaqueRendererMethod::Deferred, |c| {
        c.insert(DeferredPrepass);
    });
    contact_and_open("deferred", &with, &without, &z);
}

#[test]
fn hdr_cameras_get_the_ao() {
    let (with, without, z) = lit_pair(bevy::material::OpaqueRendererMethod::Forward, |c| {
        c.insert(bevy::camera::Hdr);
    });
    contact_and_open("hdr", &with, &without, &z);
}

/// box_on_plane and the CPU settings with temporal accumulation (cap 8, blur on).
fn temporal_box() -> (sao_scene::Scene, SaoSettings) {
    let scene = sao_scene::procedural::by_name("box_on_plane").expect("scene");
    let settings = SaoSettings {
        radius: scene.ao_radius,
        temporal: Some(8),
        blur: true,
        ..cpu_settings()
    };
    (scene, settings)
}

/// [`bevy_run`] with temporal accumulation switched on after `warmup`
/// updates (Bevy draws no mesh on the first frame) for `frames` more;
/// `each` adds to the camera every update (given the accumulated frame
/// index, 0 during the warm-up).
fn temporal_run(
    scene: &sao_scene::Scene,
    settings: SaoSettings,
    (warmup, frames): (u32, u32),
    each: impl Fn(&mut EntityWorldMut, u32),
) -> BevyRun {
    bevy_run(scene, settings, warmup + frames, |app, camera, update| {
        let temporal = (update >= warmup).then_some(settings.temporal).flatten();
        let mut e = app.world_mut().entity_mut(camera);
        e.insert(Sao {
            quality: SaoQuality::Custom(SaoSettings {
                temporal,
                ..settings
            }),
            use_normal_prepass: false,
            ..default()
        });
        each(&mut e, update.saturating_sub(warmup));
    })
}

#[test]
fn msaa_cameras_reproject_with_their_own_motion() {
    // With MSAA, Bevy's motion-vector prepass is multisampled, which the
    // sampling pass cannot bind: such a camera finds its history through its
    // own motion (and records no wgpu error, checked every update).
    let (scene, settings) = temporal_box();
    let frames = 4;
    let run = |msaa: Msaa| {
        temporal_run(&scene, settings, (3, frames), |e, _| {
            e.insert((msaa, bevy::core_pipeline::prepass::MotionVectorPrepass));
        })
    };
    let four = run(Msaa::Sample4);
    let one = run(Msaa::Off);
    assert!(
        !four.motion_vectors,
        "an MSAA camera read its motion vectors"
    );
    assert!(
        one.motion_vectors,
        "a single-sampled camera ignored its motion vectors"
    );
    assert_eq!(four.temporal_frames, frames);
    let mean = four
        .visibility
        .iter()
        .zip(&one.visibility)
        .map(|(a, b)| (a - b).abs())
        .sum::<f32>()
        / one.visibility.len() as f32;
    println!("temporal, 4x MSAA vs 1x (still camera): mean |diff| {mean:.5}");
    assert!(one.visibility.iter().any(|&v| v < 0.9), "no occlusion");
    assert!(mean < 2e-3, "mean |diff| {mean}");
}

#[test]
fn temporal_with_motion_vectors_follows_an_orbiting_camera() {
    // The camera orbits the box by 4 degrees a frame (about 12 pixels) while
    // accumulating: with MotionVectorPrepass the history is found through
    // Bevy's motion vectors, without it through the camera's motion; both
    // against the wgpu node given the camera's motion, frame for frame.
    let (scene, settings) = temporal_box();
    let (warmup, frames) = (3u32, 6u32);
    // sao-scene's glam and Bevy's are different crates: through arrays.
    let target = Vec3::from_array((scene.view.target - scene.origin).as_vec3().to_array());
    let eye0 = Vec3::from_array((scene.view.eye - scene.origin).as_vec3().to_array());
    let eye = |i: u32| {
        let a = (4.0 * i as f32).to_radians();
        target + Quat::from_rotation_y(a) * (eye0 - target)
    };
    let run = |motion: bool| {
        temporal_run(&scene, settings, (warmup, frames), |e, i| {
            e.insert(Transform::from_translation(eye(i)).looking_at(target, Vec3::Y));
            if motion {
                e.insert(bevy::core_pipeline::prepass::MotionVectorPrepass);
            }
        })
    };
    let with_mv = run(true);
    let without = run(false);
    assert!(with_mv.motion_vectors && !without.motion_vectors);
    assert_eq!(with_mv.temporal_frames, frames);
    assert_eq!(without.temporal_frames, frames);

    // The wgpu node, the same eyes (world to view given for reprojection).
    let camera = SaoCamera::perspective(
        scene.view.fov_y,
        scene.view.near,
        f64::INFINITY,
        DepthConvention::ReversedZ,
    );
    let gpu = sao_testkit::Gpu::expect();
    let mut node = sao_bench::scenes::SceneRun::new(
        &gpu,
        &scene,
        scene.view,
        camera,
        wgpu::TextureFormat::Depth32Float,
        false,
        W,
        H,
        false,
    )
    .expect("the wgpu node");
    for i in 0..frames {
        let e = eye(i);
        node.view.eye =
            scene.origin + glam::DVec3::new(f64::from(e.x), f64::from(e.y), f64::from(e.z));
        let world_to_view = node.view.view_matrix();
        node.render_with(&gpu, &settings, false, world_to_view, None)
            .expect("render");
    }
    let reference = node.visibility(&gpu);
    for (label, bevy) in [("motion vectors", &with_mv), ("camera motion", &without)] {
        let (mean, over, max) = diff_stats(&bevy.visibility, &reference, NODE_TOL);
        println!(
            "orbit, {label}: Bevy node vs wgpu node ({frames} frames): mean |diff| {mean:.6}, {over} of {} px beyond {NODE_TOL}, max {max:.4}",
            reference.len()
        );
        assert!(
            over * 100 <= reference.len(),
            "{label}: {over} px beyond {NODE_TOL}"
        );
        assert!(mean < 2e-4, "{label}: mean |diff| {mean}");
    }
}
