//! One headless Bevy app on lavapipe (`WGPU_BACKEND=vulkan`), five cameras
//! on the same box-on-a-plane scene lit only by ambient light (the term AO
//! scales), each rendering to its own image:
//! - `sao`: `Sao` (Medium, r = 0.5), `Msaa::Off`;
//! - `none`: no AO;
//! - `msaa`: `Sao` as `sao` but `Msaa::Sample4`;
//! - `cpu`: `Sao` with custom settings (no blur, normals from depth), for the
//!   comparison with the CPU reference;
//! - `both`: Bevy's `ScreenSpaceAmbientOcclusion` and `Sao` together.
//!
//! The frames are taken once (the first test to run renders them) and each
//! test checks one property. A wgpu validation error is recorded by a
//! `RenderErrorHandler` and fails every test. `BEVY_SAO_DUMP=DIR` writes
//! each camera's frame and visibility there as PNG.

mod common;

use std::sync::OnceLock;

use bevy::camera::RenderTarget;
use bevy::core_pipeline::Core3dSystems;
use bevy::core_pipeline::schedule::Core3d;
use bevy::core_pipeline::tonemapping::Tonemapping;
use bevy::pbr::{
    ScreenSpaceAmbientOcclusion, ScreenSpaceAmbientOcclusionResources, SsaoBindGroups,
};
use bevy::prelude::*;
use bevy::render::RenderApp;
use bevy::render::gpu_readback::{Readback, ReadbackComplete};
use bevy::render::render_resource::*;
use bevy::render::renderer::{RenderContext, RenderDevice, ViewQuery};
use bevy::render::sync_world::MainEntity;
use bevy::render::view::Msaa;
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
const CAMERAS: [&str; 5] = ["sao", "none", "msaa", "cpu", "both"];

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
}

/// Copies made in the render world this frame, mapped after the update.
#[derive(Resource, Default)]
struct Pending(Vec<(Entity, Copy, Copy, ViewState)>);

/// After the passes: copy the view's SaoOutput (visibility, z level 0).
fn capture(
    view: ViewQuery<(
        &SaoOutput,
        &MainEntity,
        Has<SsaoBindGroups>,
        Option<&ScreenSpaceAmbientOcclusionResources>,
    )>,
    device: Res<RenderDevice>,
    mut pending: ResMut<Pending>,
    mut ctx: RenderContext,
) {
    let (out, main, bevy_bind_groups, resources) = view.into_inner();
    let state = ViewState {
        bevy_bind_groups,
        pbr_reads_ours: resources.map(|r| {
            r.screen_space_ambient_occlusion_texture.texture.id() == out.visibility.texture.id()
        }),
    };
    assert_eq!(
        out.visibility.texture.width(),
        W,
        "the output is target-sized"
    );
    let vis = copy_to_buffer(&device, &mut ctx, &out.visibility.texture);
    let z = copy_to_buffer(&device, &mut ctx, &out.linear_depth.texture);
    pending.0.push((main.id(), vis, z, state));
}

fn cpu_settings() -> SaoSettings {
    SaoSettings {
        radius: RADIUS,
        blur: false,
        estimator: Estimator::Reference,
        ..Default::default()
    }
}

fn setup(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
    mut images: ResMut<Assets<Image>>,
) {
    let material = materials.add(StandardMaterial {
        base_color: Color::linear_rgb(0.5, 0.5, 0.5),
        perceptual_roughness: 1.0,
        reflectance: 0.0,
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
    let medium = Sao {
        quality: SaoQuality::Medium,
        radius: RADIUS,
        ..default()
    };
    for (i, name) in CAMERAS.iter().enumerate() {
        let mut image = Image::new_target_texture(W, H, TextureFormat::Rgba8UnormSrgb, None);
        image.texture_descriptor.usage |= TextureUsages::COPY_SRC;
        let handle = images.add(image);
        let mut camera = commands.spawn((
            Camera3d::default(),
            Camera {
                order: i as isize,
                ..default()
            },
            Projection::Perspective(PerspectiveProjection {
                fov: FOV_Y,
                near: NEAR,
                ..default()
            }),
            RenderTarget::Image(handle.clone().into()),
            Tonemapping::None,
            Msaa::Off,
            AmbientLight {
                color: Color::WHITE,
                brightness: 2000.0,
                ..default()
            },
            Transform::from_translation(EYE).looking_at(TARGET, Vec3::Y),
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
            _ => {}
        }
        commands.spawn(Readback::texture(handle)).observe(
            move |ev: On<ReadbackComplete>, mut shots: ResMut<Shots>| {
                // Rows arrive padded to wgpu's 256-byte copy alignment.
                let row = common::padded_row(W, 4) as usize;
                let color: Vec<u8> = ev
                    .data
                    .chunks(row)
                    .flat_map(|r| &r[..(W * 4) as usize])
                    .copied()
                    .collect();
                assert_eq!(color.len(), (W * H * 4) as usize, "readback size");
                shots.0[i].color = Some(color);
                shots.0[i].color_count += 1;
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
            .map(|(main, vis, z, state)| (main, read(&device, &vis), read(&device, &z), state))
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
    let z = shot("sao").depth.as_ref().expect("depth");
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
    let with = shot("sao").color.as_ref().expect("color");
    let without = shot("none").color.as_ref().expect("color");
    let contact = ground(|d| d > 0.0 && d < 0.08);
    let open = ground(|d| d > 2.5 * RADIUS);
    assert!(
        contact.len() > 20 && open.len() > 1000,
        "{} {}",
        contact.len(),
        open.len()
    );
    let mean =
        |c: &[u8], px: &[usize]| px.iter().map(|&i| luminance(c, i)).sum::<f64>() / px.len() as f64;
    let (cw, cn) = (mean(with, &contact), mean(without, &contact));
    let worst_open = open
        .iter()
        .map(|&i| (luminance(with, i) - luminance(without, i)).abs())
        .fold(0.0, f64::max);
    let mean_open = open
        .iter()
        .map(|&i| (luminance(with, i) - luminance(without, i)).abs())
        .sum::<f64>()
        / open.len() as f64;
    println!(
        "contact ({} px) {cw:.1} with SAO, {cn:.1} without; open ground ({} px) |diff| mean {mean_open:.3}, max {worst_open:.1} levels",
        contact.len(),
        open.len()
    );
    // sRGB levels; the ambient term is scaled by PBR's multibounce of A.
    assert!(cw < cn - 8.0, "contact not darker: {cw:.1} vs {cn:.1}");
    assert!(
        mean_open < 0.25 && worst_open <= 2.0,
        "open ground changed: mean {mean_open}, max {worst_open}"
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

#[test]
fn bevy_node_equals_the_wgpu_node() {
    // The same scene and camera through both hosts: sao-scene's prepass and
    // the wgpu 30 node, and Bevy's prepass and bevy_sao (wgpu 29).
    let scene = sao_scene::procedural::by_name("box_on_plane").expect("scene");
    let settings = SaoSettings {
        radius: scene.ao_radius,
        ..cpu_settings()
    };
    let camera = SaoCamera::perspective(
        scene.view.fov_y,
        scene.view.near,
        f64::INFINITY,
        DepthConvention::ReversedZ,
    );
    let gpu = sao_testkit::Gpu::expect();
    let mut run = sao_bench::scenes::SceneRun::new(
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
    run.render(&gpu, &settings, false).expect("render");
    let reference = run.visibility(&gpu);

    let mut app = headless_app(|app| {
        app.sub_app_mut(RenderApp)
            .init_resource::<Pending>()
            .add_systems(
                Core3d,
                capture.after(SaoSystems).before(Core3dSystems::MainPass),
            );
    });
    let entity = common::spawn_scene(&mut app, &scene, W, H);
    app.world_mut().entity_mut(entity).insert(Sao {
        quality: SaoQuality::Custom(settings),
        use_normal_prepass: false,
        ..default()
    });
    let device = common::device(&app);
    let mut bevy = None;
    for _ in 0..4 {
        app.update();
        common::assert_no_wgpu_error();
        let pending = std::mem::take(
            &mut app
                .sub_app_mut(RenderApp)
                .world_mut()
                .resource_mut::<Pending>()
                .0,
        );
        if let Some((_, vis, _, _)) = pending.last() {
            bevy = Some(read(&device, vis));
        }
    }
    let bevy = bevy.expect("the Bevy node ran");
    // The CPU reference's sampling tolerance (tests/gpu_vs_cpu.rs) plus
    // R16Float rounding; the two prepasses rasterise the same triangles with
    // their own f32 matrices, so a few silhouette pixels may differ more.
    let tol = 1e-3 + 4.9e-4;
    let diff: Vec<f64> = bevy
        .iter()
        .zip(&reference)
        .map(|(&b, &r)| (f64::from(b) - f64::from(r)).abs())
        .collect();
    let over = diff.iter().filter(|&&d| d > tol).count();
    let mean = diff.iter().sum::<f64>() / diff.len() as f64;
    println!(
        "Bevy node vs wgpu node: mean |diff| {mean:.6}, {over} of {} px beyond {tol}, max {:.4}",
        diff.len(),
        diff.iter().fold(0.0f64, |a, &b| a.max(b))
    );
    assert!(
        reference.iter().any(|&v| v < 0.9),
        "the wgpu node sees no occlusion"
    );
    assert!(over * 100 <= diff.len(), "{over} px beyond {tol}");
    assert!(mean < 2e-4, "mean |diff| {mean}");
}

#[test]
fn bevy_ssao_never_runs_on_a_sao_view_and_pbr_reads_ours() {
    for name in ["sao", "both", "cpu"] {
        let state = shot(name).state.expect("captured");
        assert_eq!(
            state,
            ViewState {
                bevy_bind_groups: false,
                pbr_reads_ours: Some(true)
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
