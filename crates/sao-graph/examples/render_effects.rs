//! Headless: renders a scene through the effects graph with the effects it
//! declares (after `--effects` overrides), writes a PNG, and prints which
//! nodes ran, which were culled, every recorded pass, and per-pass GPU
//! timestamps when the adapter has them.
//!
//! `cargo run --release -p sao-graph --example render_effects -- [SCENE] --out lit.png`
//! SCENE: a procedural name (`box_on_plane`, `courtyard`, ...) or a .gltf / .glb
//! file (its `<stem>.effects.toml` sidecar, else its `sao_effects` extras).

#[path = "../tests/common/mod.rs"]
mod common;

use clap::Parser;
use sao_graph::{EffectsConfig, FinalView, FrameInputs, build, sao_settings};
use sao_scene::effects::{Effects, EffectsOverride};
use sao_scene::gpu::GpuScene;
use std::path::{Path, PathBuf};

#[derive(Parser)]
#[command(about = "Render a scene through sao-graph with its declared effects")]
struct Args {
    /// A procedural scene name or a .gltf / .glb file.
    #[arg(default_value = "box_on_plane")]
    scene: String,
    /// Output PNG.
    #[arg(long, default_value = "effects.png")]
    out: PathBuf,
    /// Width in pixels.
    #[arg(long, default_value_t = 640)]
    width: u32,
    /// Height in pixels.
    #[arg(long, default_value_t = 360)]
    height: u32,
    /// Override the scene's effects, e.g. `ao=off`, `env=studio,bent=on`, `none`.
    #[arg(long, default_value = "")]
    effects: String,
    /// What to show: shaded, ao, bent-normals, normals.
    #[arg(long, default_value = "shaded")]
    view: String,
}

fn run(args: &Args) -> Result<(), String> {
    let view = match args.view.as_str() {
        "shaded" => FinalView::Shaded,
        "ao" => FinalView::Ao,
        "bent-normals" => FinalView::BentNormals,
        "normals" => FinalView::Normals,
        other => return Err(format!("unknown --view `{other}`")),
    };
    let (scene, declared) = if Path::new(&args.scene).is_file() {
        let path = Path::new(&args.scene);
        let scene = sao_scene::load_gltf(path).map_err(|e| e.to_string())?;
        let effects = Effects::for_file(path, &scene).map_err(|e| e.to_string())?;
        (scene, effects)
    } else {
        let scene = sao_scene::procedural::by_name(&args.scene).map_err(|e| e.to_string())?;
        let effects = Effects::for_procedural(&args.scene, &scene);
        (scene, effects)
    };
    let over = EffectsOverride::parse(&args.effects, "--effects").map_err(|e| e.to_string())?;
    let effects = declared.with(&over, scene.ao_radius);
    effects.validate("--effects").map_err(|e| e.to_string())?;
    println!("scene {}: declared {declared:?}", scene.name);
    println!("rendering {effects:?}");

    let gpu = common::gpu();
    let info = gpu.adapter.get_info();
    println!("adapter: {} ({})", info.name, info.driver);
    let config = EffectsConfig {
        view,
        ..EffectsConfig::new(effects).timestamps_if_supported(&gpu.device)
    };
    let mut graph = build(&gpu.device, &gpu.queue, &config).map_err(|e| e.to_string())?;
    let gpu_scene = GpuScene::new(&gpu.device, &scene).map_err(|e| e.to_string())?;
    let frame = FrameInputs {
        scene: &gpu_scene,
        view: scene.view,
        camera: common::camera(&scene.view),
        width: args.width,
        height: args.height,
        visible: &[],
        sao: sao_settings(&effects, Default::default()),
    };
    graph
        .prepare(&gpu.device, &gpu.queue, &frame)
        .map_err(|e| e.to_string())?;
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    graph.encode(&gpu.device, &gpu.queue, &mut encoder, &frame);
    let start = std::time::Instant::now();
    gpu.queue.submit([encoder.finish()]);
    gpu.device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| e.to_string())?;
    let wall_ms = start.elapsed().as_secs_f64() * 1e3;

    println!("nodes run: {}", graph.running().join(", "));
    println!("culled:    {}", graph.culled().join(", "));
    println!("transient textures: {}", graph.allocated_textures());
    match graph.read_timings(&gpu.device).map_err(|e| e.to_string())? {
        Some(timings) => {
            for t in &timings {
                println!("  {:<22} {:<22} {:>9.3} ms", t.node, t.pass, t.ms);
            }
            let sum: f64 = timings.iter().map(|t| t.ms).sum();
            println!(
                "  sum of timestamps {sum:.3} ms (lavapipe's timestamps are not reliable; see the root README)"
            );
        }
        None => {
            for p in graph.recorded() {
                println!("  {:<22} {}", p.node, p.pass);
            }
            println!("  (no timestamps on this adapter)");
        }
    }
    println!("wall clock, submit to idle: {wall_ms:.1} ms");

    let output = graph
        .output()
        .and_then(|r| r.texture.clone())
        .ok_or("no output")?;
    let bytes = common::read_bytes(gpu, &output);
    let image = image::RgbaImage::from_raw(output.width(), output.height(), bytes)
        .ok_or("readback size mismatch")?;
    image
        .save(&args.out)
        .map_err(|e| format!("{}: {e}", args.out.display()))?;
    println!("wrote {}", args.out.display());
    Ok(())
}

fn main() {
    let args = Args::parse();
    if let Err(e) = run(&args) {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
