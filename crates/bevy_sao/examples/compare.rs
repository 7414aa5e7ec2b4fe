//! Bevy's SSAO against SAO (`bevy_sao`) in one process and one run: the
//! same geometry and camera rendered by Bevy with its SSAO at Low / Medium /
//! High / Ultra and with `Sao` at its four presets, cheaper custom settings,
//! half and quarter resolution and temporal accumulation, each against the
//! ray-traced truth (`sao-truth`) of the same camera, with and without the
//! reference falloff; sky masked out.
//!
//! `cargo run -p bevy_sao --example compare -- [--out DIR] [--width W]
//! [--height H] [--rays N] [--rounds N] [SCENE...]`
//! (defaults: docs/bevy, 320 x 180, 256 rays, 5 rounds; scenes
//! box_on_plane, courtyard, the medical body and Sponza's curtains from
//! `$SAO_SCENES`).
//!
//! - **AO factor**: the texture Bevy's PBR reads (its SSAO result, or ours
//!   swapped in), copied after the main pass: the raw visibility, before
//!   PBR's multibounce, so no shading or albedo enters the comparison.
//! - **Radius**: Bevy's SSAO has a fixed world-space radius (0.5 x 1.457 =
//!   0.7285 units in its shader). Each scene is scaled so that its suggested
//!   AO radius becomes that, and SAO and the truth use the same radius.
//! - **Time**: wall clock of whole frames (`App::update`; lavapipe's
//!   timestamps do not time passes): in each round every configuration is
//!   timed and then the frame without AO, so its cost is a paired
//!   difference; the median over rounds is reported.
//! - **Two depth layers**: Bevy 0.19 has no second prepass layer, so the
//!   two-layer rows (and a one-layer row to pair them with) run the wgpu
//!   node (`sao::SaoNode`, the same WGSL) on the same triangles and camera,
//!   through sao-scene's prepass and depth peel; their AO ms is the wall
//!   time of the node (and, with two layers, the peel) in one submission,
//!   median over the rounds.

#[path = "../tests/common/mod.rs"]
mod common;

use std::path::PathBuf;
use std::time::Instant;

use bevy::core_pipeline::Core3dSystems;
use bevy::core_pipeline::schedule::Core3d;
use bevy::pbr::{
    ScreenSpaceAmbientOcclusion, ScreenSpaceAmbientOcclusionQualityLevel as Level,
    ScreenSpaceAmbientOcclusionResources,
};
use bevy::prelude::*;
use bevy::render::render_resource::*;
use bevy::render::renderer::{RenderAdapterInfo, RenderContext, RenderDevice, ViewQuery};
use bevy::render::{GpuResourceAppExt, RenderApp};
use bevy_sao::{Estimator, Resolution, Sao, SaoQuality, SaoSettings};
use sao_bench::stats::Stats;
use sao_core::{DepthConvention, SaoCamera};
use sao_scene::{Scene, View};
use sao_truth::{Falloff, RayTracer, metrics};

/// Bevy 0.19's SSAO radius (`effect_radius` in its ssao.wgsl), world units.
const BEVY_RADIUS: f32 = 0.5 * 1.457;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Config {
    Off,
    Bevy(Level),
    Sao(SaoQuality),
    /// A preset at a reduced resolution and / or with temporal
    /// accumulation (frames accumulated: the 6 frames since the switch).
    SaoWith(SaoQuality, Resolution, Option<u32>),
    /// The wgpu node at the default settings, one or two depth layers.
    Node {
        two_layers: bool,
    },
}

impl Config {
    fn name(self) -> String {
        match self {
            Config::Off => "no AO".into(),
            Config::Bevy(l) => format!("Bevy SSAO {l:?}"),
            Config::Sao(SaoQuality::Custom(s)) => format!(
                "SAO s = {}{}{}",
                s.samples,
                if s.blur { "" } else { ", no blur" },
                if s.estimator == Estimator::Horizon {
                    ", horizon"
                } else {
                    ""
                }
            ),
            Config::Sao(q) => format!("SAO {q:?}"),
            Config::SaoWith(q, r, t) => format!(
                "SAO {q:?}{}{}",
                match r {
                    Resolution::Full => String::new(),
                    r => format!(", {r:?} resolution"),
                },
                t.map_or(String::new(), |n| format!(", temporal {n}"))
            ),
            Config::Node { two_layers: false } => "SAO Medium, wgpu node, one layer".into(),
            Config::Node { two_layers: true } => "SAO Medium, wgpu node, two layers".into(),
        }
    }
}

/// SAO's cheapest rungs: few taps, no blur (the presets blur).
fn cheap(samples: u32) -> Config {
    Config::Sao(SaoQuality::Custom(SaoSettings {
        radius: BEVY_RADIUS,
        samples,
        blur: false,
        ..SaoSettings::default()
    }))
}

fn configs() -> Vec<Config> {
    vec![
        Config::Bevy(Level::Low),
        Config::Bevy(Level::Medium),
        Config::Bevy(Level::High),
        Config::Bevy(Level::Ultra),
        cheap(3),
        cheap(6),
        Config::Sao(SaoQuality::Low),
        Config::Sao(SaoQuality::Medium),
        Config::Sao(SaoQuality::High),
        Config::Sao(SaoQuality::Ultra),
        Config::Sao(SaoQuality::Custom(SaoSettings {
            radius: BEVY_RADIUS,
            estimator: Estimator::Horizon,
            ..SaoSettings::preset(sao_core::Quality::High)
        })),
        Config::SaoWith(SaoQuality::Medium, Resolution::Half, None),
        Config::SaoWith(SaoQuality::High, Resolution::Half, None),
        Config::SaoWith(SaoQuality::Medium, Resolution::Quarter, None),
        Config::SaoWith(SaoQuality::Medium, Resolution::Full, Some(8)),
        Config::SaoWith(SaoQuality::Medium, Resolution::Half, Some(8)),
    ]
}

/// Bevy's SSAO against SAO against the ray-traced truth.
#[derive(clap::Parser)]
struct Args {
    /// Where the table and plot go.
    #[arg(long, default_value = "docs/bevy")]
    out: PathBuf,
    /// Image width in pixels (1..=8192).
    #[arg(long, default_value_t = 320, value_parser = clap::value_parser!(u32).range(1..=8192))]
    width: u32,
    /// Image height in pixels (1..=8192).
    #[arg(long, default_value_t = 180, value_parser = clap::value_parser!(u32).range(1..=8192))]
    height: u32,
    /// Truth rays per pixel.
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..))]
    rays: u32,
    /// Timed rounds per configuration.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..))]
    rounds: u64,
    /// Procedural scene names or glTF files (default: box_on_plane,
    /// courtyard, and the medical body and Sponza's curtains from
    /// SAO_SCENES).
    scenes: Vec<String>,
}

fn args() -> Args {
    let mut a = <Args as clap::Parser>::parse();
    if a.scenes.is_empty() {
        a.scenes = vec!["box_on_plane".into(), "courtyard".into()];
        match std::env::var("SAO_SCENES") {
            Ok(dir) => {
                for f in [
                    "medical/hra_vh_male_organs.glb",
                    "real/sponza_curtains_notex.gltf",
                ] {
                    a.scenes.push(format!("{dir}/{f}"));
                }
            }
            Err(_) => eprintln!("SAO_SCENES is not set: the glTF scenes are left out"),
        }
    }
    a
}

/// The scene scaled by `k` about the world origin (geometry, view, radius).
fn scaled(scene: &Scene, k: f32) -> Scene {
    let mut s = scene.clone();
    let kd = f64::from(k);
    for o in &mut s.objects {
        for p in &mut o.positions {
            *p *= k;
        }
    }
    s.origin *= kd;
    s.view = View {
        eye: scene.view.eye * kd,
        target: scene.view.target * kd,
        near: scene.view.near * kd,
        far: scene.view.far * kd,
        ..scene.view
    };
    s.ao_radius = scene.ao_radius * k;
    s
}

/// The copy pipeline (sao-core's output pass: `.r` into an R32Float target).
#[derive(Resource)]
struct CopyPipeline {
    pipeline: RenderPipeline,
    layout: BindGroupLayout,
}

impl FromWorld for CopyPipeline {
    fn from_world(world: &mut World) -> Self {
        let device = world.resource::<RenderDevice>();
        let module = device.create_and_validate_shader_module(ShaderModuleDescriptor {
            label: Some("compare copy"),
            source: ShaderSource::Wgsl(sao_core::shaders::OUTPUT.into()),
        });
        let layout = device.create_bind_group_layout(
            "compare copy",
            &BindGroupLayoutEntries::single(
                ShaderStages::FRAGMENT,
                binding_types::texture_2d(TextureSampleType::Float { filterable: false }),
            ),
        );
        let pipeline_layout = device.create_pipeline_layout(&PipelineLayoutDescriptor {
            label: Some("compare copy"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&RawRenderPipelineDescriptor {
            label: Some("compare copy"),
            layout: Some(&pipeline_layout),
            vertex: RawVertexState {
                module: &module,
                entry_point: Some("vs"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            fragment: Some(RawFragmentState {
                module: &module,
                entry_point: Some("fs"),
                compilation_options: Default::default(),
                targets: &[Some(ColorTargetState {
                    format: TextureFormat::R32Float,
                    blend: None,
                    write_mask: ColorWrites::ALL,
                })],
            }),
            primitive: Default::default(),
            depth_stencil: None,
            multisample: Default::default(),
            multiview_mask: None,
            cache: None,
        });
        Self { pipeline, layout }
    }
}

/// This frame's copy of the AO texture Bevy's PBR read.
#[derive(Resource, Default)]
struct Captured(Option<common::Copy>);

/// After the main pass: the view's SSAO texture (Bevy's or ours) into an
/// R32Float texture, then into a mappable buffer.
fn capture(
    view: ViewQuery<&ScreenSpaceAmbientOcclusionResources>,
    device: Res<RenderDevice>,
    copy: Res<CopyPipeline>,
    mut captured: ResMut<Captured>,
    mut ctx: RenderContext,
) {
    let ao = &view.into_inner().screen_space_ambient_occlusion_texture;
    let (w, h) = (ao.texture.width(), ao.texture.height());
    let target = device.create_texture(&TextureDescriptor {
        label: Some("compare ao"),
        size: Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: TextureDimension::D2,
        format: TextureFormat::R32Float,
        usage: TextureUsages::RENDER_ATTACHMENT | TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let target_view = target.create_view(&TextureViewDescriptor::default());
    let group = device.create_bind_group(
        "compare copy",
        &copy.layout,
        &BindGroupEntries::single(&ao.default_view),
    );
    {
        let mut pass = ctx
            .command_encoder()
            .begin_render_pass(&RenderPassDescriptor {
                label: Some("compare copy"),
                color_attachments: &[Some(RenderPassColorAttachment {
                    view: &target_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: Operations {
                        load: LoadOp::Clear(LinearRgba::WHITE.into()),
                        store: StoreOp::Store,
                    },
                })],
                ..Default::default()
            });
        pass.set_pipeline(&copy.pipeline);
        pass.set_bind_group(0, &group, &[]);
        pass.draw(0..3, 0..1);
    }
    captured.0 = Some(common::copy_to_buffer(&device, &mut ctx, &target));
}

fn configure(app: &mut App, camera: Entity, config: Config) {
    let mut e = app.world_mut().entity_mut(camera);
    e.remove::<(Sao, ScreenSpaceAmbientOcclusion)>();
    match config {
        // The wgpu node runs outside the app.
        Config::Off | Config::Node { .. } => {}
        Config::Bevy(quality_level) => {
            e.insert(ScreenSpaceAmbientOcclusion {
                quality_level,
                ..default()
            });
        }
        Config::Sao(quality) => {
            e.insert(Sao {
                quality,
                radius: BEVY_RADIUS,
                ..default()
            });
        }
        Config::SaoWith(quality, resolution, temporal) => {
            e.insert(Sao {
                quality,
                radius: BEVY_RADIUS,
                resolution,
                temporal,
                ..default()
            });
        }
    }
}

struct Row {
    scene: String,
    config: Config,
    frame_ms: f64,
    cost_ms: f64,
    /// (RMSE, bias) against the truth with the reference falloff, then binary.
    reference: metrics::Errors,
    binary: metrics::Errors,
    /// Mean 1 - visibility where the truth (binary) is 1: darkening of open ground.
    open_darkening: f64,
}

fn main() {
    let a = args();
    std::fs::create_dir_all(&a.out).expect("create the output folder");
    let (w, h) = (a.width, a.height);
    let mut rows = Vec::new();
    let mut adapter = String::new();
    for name in &a.scenes {
        let raw = sao_bench::scenes::load(name).unwrap_or_else(|e| panic!("{e}"));
        let k = BEVY_RADIUS / raw.ao_radius;
        let scene = scaled(&raw, k);
        let short = std::path::Path::new(name)
            .file_stem()
            .map_or(name.clone(), |s| s.to_string_lossy().into_owned());
        println!("{short}: scaled by {k:.3} so its AO radius is Bevy's {BEVY_RADIUS} units");

        // The truth through the same camera.
        let camera = SaoCamera::perspective(
            scene.view.fov_y,
            scene.view.near,
            f64::INFINITY,
            DepthConvention::ReversedZ,
        );
        let tracer = RayTracer::new(&scene);
        let t0 = Instant::now();
        let mask: Vec<bool> = tracer
            .primary_hits(&scene.view, &camera, w, h)
            .iter()
            .map(Option::is_some)
            .collect();
        let truth = |falloff| {
            tracer.visibility_image(&scene.view, &camera, w, h, BEVY_RADIUS, a.rays, falloff)
        };
        let truth_ref = truth(Falloff::Reference);
        let truth_bin = truth(Falloff::Binary);
        println!(
            "  truth ({} rays, both falloffs): {:.1} s",
            a.rays,
            t0.elapsed().as_secs_f64()
        );

        let mut app = common::headless_app(|app| {
            app.sub_app_mut(RenderApp)
                .init_gpu_resource::<CopyPipeline>()
                .init_resource::<Captured>()
                .add_systems(Core3d, capture.after(Core3dSystems::MainPass));
        });
        let camera_entity = common::spawn_scene(&mut app, &scene, w, h);
        let device = common::device(&app);
        adapter = app
            .get_sub_app(RenderApp)
            .unwrap()
            .world()
            .resource::<RenderAdapterInfo>()
            .name
            .clone();
        // Round robin over the configurations, `frames` rounds: each round
        // times every configuration and, right after it, the frame without
        // AO, so the cost is a paired difference (drift cancels); a
        // configuration's cost is the median over rounds. After a switch, 3
        // frames settle (allocation, extraction) before 3 are timed, of which
        // the fastest counts (a frame is one sample of lavapipe's scheduling).
        let configs = configs();
        let mut costs = vec![Vec::new(); configs.len()];
        let mut frame_ms = vec![Vec::new(); configs.len()];
        let mut off_ms = Vec::new();
        let mut last_ao: Vec<Option<common::Copy>> = configs.iter().map(|_| None).collect();
        let time = |app: &mut App, config: Config| {
            configure(app, camera_entity, config);
            for _ in 0..3 {
                app.update();
            }
            (0..3)
                .map(|_| {
                    let t = Instant::now();
                    app.update();
                    t.elapsed().as_secs_f64() * 1e3
                })
                .fold(f64::INFINITY, f64::min)
        };
        for _ in 0..a.rounds {
            for (i, &config) in configs.iter().enumerate() {
                let with = time(&mut app, config);
                last_ao[i] = app
                    .sub_app_mut(RenderApp)
                    .world_mut()
                    .resource_mut::<Captured>()
                    .0
                    .take();
                let without = time(&mut app, Config::Off);
                common::assert_no_wgpu_error();
                costs[i].push(with - without);
                frame_ms[i].push(with);
                off_ms.push(without);
            }
        }
        let off = Stats::of(&off_ms).median;
        println!(
            "  frame without AO: {off:.1} ms (median of {})",
            off_ms.len()
        );
        let measured: Vec<(Config, f64, f64, Vec<f32>)> = configs
            .iter()
            .enumerate()
            .map(|(i, &config)| {
                let copy = last_ao[i]
                    .take()
                    .unwrap_or_else(|| panic!("{}: no AO texture", config.name()));
                (
                    config,
                    Stats::of(&frame_ms[i]).median,
                    Stats::of(&costs[i]).median,
                    common::read(&device, &copy),
                )
            })
            .collect();
        let mut measured = measured;
        measured.extend(wgpu_node_rows(&scene, camera, w, h, a.rounds as usize));
        for (config, median, cost, ao) in measured {
            let open: Vec<bool> = mask
                .iter()
                .zip(&truth_bin)
                .map(|(&m, &t)| m && t >= 0.9999)
                .collect();
            let open_n = open.iter().filter(|&&o| o).count().max(1);
            let open_darkening = ao
                .iter()
                .zip(&open)
                .filter(|(_, o)| **o)
                .map(|(&v, _)| 1.0 - f64::from(v))
                .sum::<f64>()
                / open_n as f64;
            let row = Row {
                scene: short.clone(),
                config,
                frame_ms: median,
                cost_ms: cost,
                reference: metrics::errors(&ao, &truth_ref, &mask),
                binary: metrics::errors(&ao, &truth_bin, &mask),
                open_darkening,
            };
            println!(
                "  {:<18} frame {:7.1} ms, AO {:6.1} ms, RMSE {:.4} (bias {:+.4}) reference falloff, {:.4} ({:+.4}) binary, open ground darkened {:.4}",
                config.name(),
                row.frame_ms,
                row.cost_ms,
                row.reference.rmse,
                row.reference.bias,
                row.binary.rmse,
                row.binary.bias,
                row.open_darkening
            );
            rows.push(row);
        }
    }
    let md = table(&rows, &a, &adapter);
    std::fs::write(a.out.join("compare.md"), &md).expect("write compare.md");
    print!("{md}");
    match plot(&rows, &a.out.join("compare.png"), &adapter) {
        Ok(()) => println!("wrote {}", a.out.join("compare.png").display()),
        Err(e) => eprintln!("no plot: {e}"),
    }
}

/// The wgpu node (default settings at Bevy's radius) with one and with two
/// depth layers on `scene` through `camera`: (config, frame ms, AO ms,
/// visibility). AO ms: the node (and the peel) in one submission, wall
/// clock, median over `rounds`.
fn wgpu_node_rows(
    scene: &Scene,
    camera: SaoCamera,
    w: u32,
    h: u32,
    rounds: usize,
) -> Vec<(Config, f64, f64, Vec<f32>)> {
    let gpu = sao_bench::Gpu::expect();
    let settings = sao_core::SaoSettings {
        radius: BEVY_RADIUS,
        ..Default::default()
    };
    [false, true]
        .into_iter()
        .map(|two_layers| {
            let mut run = sao_bench::scenes::SceneRun::new(
                &gpu,
                scene,
                scene.view,
                camera,
                wgpu::TextureFormat::Depth32Float,
                false,
                w,
                h,
                false,
            )
            .expect("wgpu node");
            run.set_second_layer(&gpu, two_layers);
            run.render(&gpu, &settings, false).expect("render");
            let times: Vec<f64> = (0..rounds.max(1))
                .map(|_| {
                    let mut encoder = gpu.device.create_command_encoder(&Default::default());
                    if let Some((peel, target)) = &run.second {
                        peel.encode(
                            &gpu.device,
                            &gpu.queue,
                            &mut encoder,
                            &run.gpu_scene,
                            &run.targets.depth,
                            target,
                            &run.view,
                            run.projection(),
                            settings.layer_separation_world(),
                            &[],
                        )
                        .expect("peel");
                    }
                    run.node.encode(&mut encoder);
                    sao_bench::timer::time_submission(&gpu, encoder)
                })
                .collect();
            let ms = Stats::of(&times).median;
            (Config::Node { two_layers }, ms, ms, run.visibility(&gpu))
        })
        .collect()
}

fn table(rows: &[Row], a: &Args, adapter: &str) -> String {
    let mut s = format!(
        "Bevy 0.19.1 SSAO against SAO (bevy_sao), {}x{}, {adapter}; truth: sao-truth, {} rays, \
         radius {BEVY_RADIUS} (Bevy's), sky masked; AO time: median over {} rounds of (fastest \
         of 3 frames with the configuration) - (fastest of 3 frames without AO right after).\n\n\
         | scene | config | AO ms | / Bevy High | RMSE (reference falloff) | bias | RMSE (binary) | bias | open ground 1 - A |\n\
         |---|---|---|---|---|---|---|---|---|\n",
        a.width, a.height, a.rays, a.rounds
    );
    for r in rows {
        let high = rows
            .iter()
            .find(|o| o.scene == r.scene && o.config == Config::Bevy(Level::High))
            .map_or(f64::NAN, |o| o.cost_ms);
        s.push_str(&format!(
            "| {} | {} | {:.1} | {:.2} | {:.4} | {:+.4} | {:.4} | {:+.4} | {:.4} |\n",
            r.scene,
            r.config.name(),
            r.cost_ms,
            r.cost_ms / high,
            r.reference.rmse,
            r.reference.bias,
            r.binary.rmse,
            r.binary.bias,
            r.open_darkening
        ));
    }
    s
}

fn plot(rows: &[Row], path: &std::path::Path, adapter: &str) -> Result<(), String> {
    use plotters::prelude::*;
    sao_bench::plots::font()?;
    let (wpx, hpx) = (900u32, 560u32);
    let mut buffer = vec![0u8; (wpx * hpx * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, (wpx, hpx)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let x_max = rows.iter().map(|r| r.cost_ms).fold(1.0, f64::max) * 1.1;
        // A cost within the noise can come out below zero.
        let x_min = rows.iter().map(|r| r.cost_ms).fold(0.0, f64::min) * 1.1;
        let y_max = rows.iter().map(|r| r.reference.rmse).fold(0.01, f64::max) * 1.1;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("Bevy SSAO vs SAO: error against time ({adapter})"),
                ("sans-serif", 20),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x_min..x_max, 0.0..y_max)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("AO cost, ms a frame (frame minus frame without AO)")
            .y_desc("RMSE vs ray-traced truth (reference falloff)")
            .draw()
            .map_err(|e| e.to_string())?;
        let mut scenes: Vec<&str> = rows.iter().map(|r| r.scene.as_str()).collect();
        scenes.dedup();
        for (si, scene) in scenes.iter().enumerate() {
            let color = Palette99::pick(si).to_rgba();
            for (family, is_bevy) in [("Bevy SSAO", true), ("SAO", false)] {
                let points: Vec<(f64, f64)> = rows
                    .iter()
                    .filter(|r| r.scene == *scene && matches!(r.config, Config::Bevy(_)) == is_bevy)
                    .map(|r| (r.cost_ms, r.reference.rmse))
                    .collect();
                // Points only: configurations are not a sequence.
                let label = format!("{scene}: {family}");
                if is_bevy {
                    chart
                        .draw_series(
                            points
                                .iter()
                                .map(|p| Cross::new(*p, 6, color.stroke_width(2))),
                        )
                        .map_err(|e| e.to_string())?
                        .label(label)
                        .legend(move |(x, y)| Cross::new((x + 10, y), 5, color.stroke_width(2)));
                } else {
                    chart
                        .draw_series(points.iter().map(|p| Circle::new(*p, 5, color.filled())))
                        .map_err(|e| e.to_string())?
                        .label(label)
                        .legend(move |(x, y)| Circle::new((x + 10, y), 4, color.filled()));
                }
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    image::RgbImage::from_raw(wpx, hpx, buffer)
        .ok_or("plot buffer size")?
        .save(path)
        .map_err(|e| e.to_string())
}
