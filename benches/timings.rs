//! Per-pass GPU timestamps of the SAO node next to the copy floor, measured
//! in the same run on the same adapter.
//!
//! `cargo bench --bench timings -- [--width 1920 --height 1080 --runs 15 --warmup 3 --radius 1.5 --samples 11 --resolution half --bent-normals]`
//!
//! `--ladder` instead times the whole node at every rung of `sao::LADDER`
//! (the budget controller's candidates). `--second-layer` instead times the
//! one-layer and the two-layer node side by side, round-robin in the same
//! run (each pass in its own submission), and the depth peel that renders
//! the second layer (the engine's cost), with both nodes' bytes a pixel.

use clap::Parser;
use sao::{Resolution, SaoPass, SaoSettings};
use sao_bench::Gpu;
use sao_bench::scenes::SceneRun;
use sao_bench::stats::Stats;
use sao_bench::timer::{CopyFloor, finished_timings, time_submission, timestamps_agree};

#[derive(Parser)]
struct Args {
    #[arg(long, default_value_t = 1920)]
    width: u32,
    #[arg(long, default_value_t = 1080)]
    height: u32,
    #[arg(long, default_value_t = 15)]
    runs: usize,
    #[arg(long, default_value_t = 3)]
    warmup: usize,
    /// World-space radius (metres in the courtyard).
    #[arg(long, default_value_t = 1.5)]
    radius: f32,
    #[arg(long, default_value_t = 11)]
    samples: u32,
    /// full, half or quarter.
    #[arg(long, default_value = "full", value_parser = parse_resolution)]
    resolution: Resolution,
    /// Also write bent normals.
    #[arg(long)]
    bent_normals: bool,
    /// Time every rung of the budget ladder instead (whole node, wall clock).
    #[arg(long)]
    ladder: bool,
    /// Time the one-layer and the two-layer node (and the depth peel) side
    /// by side instead.
    #[arg(long)]
    second_layer: bool,
    /// Temporal accumulation with this cap on frames (off when absent).
    #[arg(long)]
    temporal: Option<u32>,
    /// The node's output format: r32float (default), r16float or r8unorm.
    #[arg(long, default_value = "r32float", value_parser = parse_output)]
    output: sao::SaoOutputFormat,
    /// Also write the figures as JSON here (for scripts/gpu-bench.sh).
    #[arg(long)]
    json: Option<std::path::PathBuf>,
    /// cargo bench passes --bench; ignored.
    #[arg(long, hide = true)]
    bench: bool,
}

fn parse_resolution(s: &str) -> Result<Resolution, String> {
    match s {
        "full" => Ok(Resolution::Full),
        "half" => Ok(Resolution::Half),
        "quarter" => Ok(Resolution::Quarter),
        _ => Err(format!("unknown resolution {s:?} (full, half or quarter)")),
    }
}

fn parse_output(s: &str) -> Result<sao::SaoOutputFormat, String> {
    match s {
        "r32float" => Ok(sao::SaoOutputFormat::R32Float),
        "r16float" => Ok(sao::SaoOutputFormat::R16Float),
        "r8unorm" => Ok(sao::SaoOutputFormat::R8Unorm),
        _ => Err(format!(
            "unknown output {s:?} (r32float, r16float or r8unorm)"
        )),
    }
}

/// A pass's samples: own-submission wall ms, own-submission timestamp ms,
/// timestamp ms in the whole node's submission.
type PassSamples = (SaoPass, Vec<f64>, Vec<f64>, Vec<f64>);

/// Whole-node wall ms (median) of every ladder rung, next to the floor.
fn ladder(gpu: &Gpu, run: &mut SceneRun, args: &Args) -> Result<(), Box<dyn std::error::Error>> {
    let (w, h) = (args.width, args.height);
    let floor = CopyFloor::new(gpu, w, h);
    let mp = f64::from(w) * f64::from(h) / 1e6;
    println!("adapter: {}", gpu.describe());
    println!(
        "scene: courtyard, {w}x{h}, r = {} m, {} runs after {} warm-up\n",
        args.radius, args.runs, args.warmup
    );
    println!("| rung | whole node ms (median) | ms per megapixel | x floor |");
    println!("|---|---|---|---|");
    let mut table = Vec::new();
    for rung in sao::LADDER {
        let settings = SaoSettings {
            radius: args.radius,
            samples: rung.samples,
            resolution: rung.resolution,
            blur: rung.blur,
            ..Default::default()
        };
        run.render(gpu, &settings, false)?;
        let (mut walls, mut floors) = (Vec::new(), Vec::new());
        for i in 0..args.warmup + args.runs {
            let mut encoder = gpu.device.create_command_encoder(&Default::default());
            run.node.encode(&mut encoder);
            let wall = time_submission(gpu, encoder);
            let (_, f) = floor.run(gpu);
            if i >= args.warmup {
                walls.push(wall);
                floors.push(f);
            }
        }
        let (ms, f) = (Stats::of(&walls).median, Stats::of(&floors).median);
        println!(
            "| {:?} s={}{} | {ms:.2} | {:.1} | {:.2} |",
            rung.resolution,
            rung.samples,
            if rung.blur { "" } else { " no blur" },
            ms / mp,
            ms / f
        );
        table.push(format!("{:.1}", ms / mp));
    }
    println!("\nms per megapixel: [{}]", table.join(", "));
    Ok(())
}

/// The one-layer and the two-layer node on the same depth, each pass alone,
/// round-robin; the peel pass alone; bytes a pixel of each node.
fn layers(
    gpu: &Gpu,
    args: &Args,
    settings: &SaoSettings,
) -> Result<(), Box<dyn std::error::Error>> {
    let scene = sao_scene::procedural::courtyard();
    let (w, h) = (args.width, args.height);
    let mut one = SceneRun::of_scene(gpu, &scene, w, h, false, false)?;
    let mut two = SceneRun::of_scene(gpu, &scene, w, h, false, false)?;
    two.set_second_layer(gpu, true);
    one.render(gpu, settings, false)?;
    two.render(gpu, settings, false)?;
    let floor = CopyFloor::new(gpu, w, h);
    let passes = two.node.passes();
    let time_pass = |run: &SceneRun, pass: SaoPass| {
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        run.node.encode_pass(&mut encoder, pass);
        time_submission(gpu, encoder)
    };
    let time_peel = || {
        let (peel, target) = two.second.as_ref().expect("second layer on");
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        peel.encode(
            &gpu.device,
            &gpu.queue,
            &mut encoder,
            &two.gpu_scene,
            &two.targets.depth,
            target,
            &two.view,
            two.projection(),
            settings.layer_separation_world(),
            &[],
        )
        .expect("peel");
        time_submission(gpu, encoder)
    };
    let time_prepass = || {
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        two.prepass.encode(
            &gpu.queue,
            &mut encoder,
            &two.gpu_scene,
            &two.targets,
            &two.view,
            two.projection(),
            &[],
        );
        time_submission(gpu, encoder)
    };
    let mut rows: Vec<(SaoPass, Vec<f64>, Vec<f64>)> = passes
        .iter()
        .map(|&p| (p, Vec::new(), Vec::new()))
        .collect();
    let (mut whole1, mut whole2, mut peels, mut prepasses, mut floors) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for i in 0..args.warmup + args.runs {
        let mut sample = Vec::new();
        for &pass in &passes {
            sample.push((time_pass(&one, pass), time_pass(&two, pass)));
        }
        let whole = |run: &SceneRun| {
            let mut encoder = gpu.device.create_command_encoder(&Default::default());
            run.node.encode(&mut encoder);
            time_submission(gpu, encoder)
        };
        let (w1, w2) = (whole(&one), whole(&two));
        let (peel, pre) = (time_peel(), time_prepass());
        let (_, f) = floor.run(gpu);
        if i < args.warmup {
            continue;
        }
        for ((_, a, b), (x, y)) in rows.iter_mut().zip(sample) {
            a.push(x);
            b.push(y);
        }
        whole1.push(w1);
        whole2.push(w2);
        peels.push(peel);
        prepasses.push(pre);
        floors.push(f);
    }
    let m = |v: &[f64]| Stats::of(v).median;
    println!("adapter: {}", gpu.describe());
    println!(
        "scene: courtyard, {w}x{h}, s = {}, r = {} m, {:?} resolution, separation {} r ({:?}), {} runs after {} warm-up, round-robin\n",
        args.samples,
        args.radius,
        args.resolution,
        settings.layer_separation,
        settings.layer_combine,
        args.runs,
        args.warmup
    );
    println!("| pass | one layer: wall ms (median) | two layers | two / one |");
    println!("|---|---|---|---|");
    for (pass, a, b) in &rows {
        println!(
            "| {} | {:.2} | {:.2} | {:.2} |",
            pass.label(),
            m(a),
            m(b),
            m(b) / m(a)
        );
    }
    println!(
        "| **whole node, one submission** | {:.2} | {:.2} | {:.2} |",
        m(&whole1),
        m(&whole2),
        m(&whole2) / m(&whole1)
    );
    println!(
        "\nengine's cost: depth prepass {:.2} ms, depth peel (second layer) {:.2} ms = {:.2}x the prepass; copy floor (R32Float) {:.2} ms",
        m(&prepasses),
        m(&peels),
        m(&peels) / m(&prepasses),
        m(&floors)
    );
    let px = f64::from(w) * f64::from(h);
    println!(
        "node GPU memory: one layer {:.1} bytes a pixel, two layers {:.1} (plus the engine's second depth target, {} bytes a pixel)",
        one.node.allocated_bytes() as f64 / px,
        two.node.allocated_bytes() as f64 / px,
        two.targets
            .depth
            .format()
            .block_copy_size(Some(wgpu::TextureAspect::DepthOnly))
            .unwrap_or(4)
    );
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let gpu = Gpu::new()?;
    if !gpu
        .device
        .features()
        .contains(wgpu::Features::TIMESTAMP_QUERY)
    {
        return Err("this adapter has no TIMESTAMP_QUERY; per-pass timings need it".into());
    }
    let scene = sao_scene::procedural::courtyard();
    let (w, h) = (args.width, args.height);
    let desc = sao::SaoDescriptor {
        timestamps: true,
        output: args.output,
        ..Default::default()
    };
    // Start-up: a node of its own, so the figure is creation alone.
    let created = std::time::Instant::now();
    drop(sao::SaoNode::new(&gpu.device, &desc)?);
    let create_ms = created.elapsed().as_secs_f64() * 1e3;
    let mut run = SceneRun::of_scene_with(&gpu, &scene, w, h, false, &desc)?;
    if args.ladder {
        return ladder(&gpu, &mut run, &args);
    }
    let settings = SaoSettings {
        radius: args.radius,
        samples: args.samples,
        resolution: args.resolution,
        bent_normals: args.bent_normals,
        temporal: args.temporal,
        ..Default::default()
    };
    if args.second_layer {
        return layers(&gpu, &args, &settings);
    }
    let first = std::time::Instant::now();
    run.render(&gpu, &settings, false)?; // prepass once; the node re-runs on the same depth
    let first_ms = first.elapsed().as_secs_f64() * 1e3;
    let floor = CopyFloor::new(&gpu, w, h);

    // Mode 1: the whole node in one submission (how an engine runs it), its
    // per-pass timestamps. Mode 2: each pass in its own submission, timed by
    // wall clock and timestamp (where an adapter's timestamps do not time its
    // passes, as on Mesa 22.3.6's lavapipe, the lone pass's wall time is
    // the figure to trust). Mode 1's timestamps are used where they agree
    // with mode 1's wall clock (`timestamps_agree`).
    let passes = run.node.passes();
    let mut per_pass: Vec<PassSamples> = passes
        .iter()
        .map(|&p| (p, Vec::new(), Vec::new(), Vec::new()))
        .collect();
    let (mut totals, mut walls, mut floors, mut floor_walls, mut empties) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for i in 0..args.warmup + args.runs {
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        run.node.encode(&mut encoder);
        let wall = time_submission(&gpu, encoder);
        let t = finished_timings(&gpu, &run.node)?.expect("timestamps enabled");
        let mut alone = Vec::new();
        for &pass in &passes {
            let mut encoder = gpu.device.create_command_encoder(&Default::default());
            run.node.encode_pass(&mut encoder, pass);
            run.node.resolve_timestamps(&mut encoder);
            let pass_wall = time_submission(&gpu, encoder);
            let ts = finished_timings(&gpu, &run.node)?.expect("timestamps enabled");
            let ms = ts
                .passes
                .iter()
                .find(|(p, _)| *p == pass)
                .map_or(f64::NAN, |x| x.1);
            alone.push((pass_wall, ms));
        }
        let (f_gpu, f_wall) = floor.run(&gpu);
        let empty = time_submission(&gpu, gpu.device.create_command_encoder(&Default::default()));
        if i < args.warmup {
            continue;
        }
        for ((pass, w, g, whole), (pw, pg)) in per_pass.iter_mut().zip(alone) {
            w.push(pw);
            g.push(pg);
            whole.push(
                t.passes
                    .iter()
                    .find(|(p, _)| p == pass)
                    .map_or(f64::NAN, |x| x.1),
            );
        }
        empties.push(empty);
        totals.push(t.total_ms());
        walls.push(wall);
        floors.push(f_gpu);
        floor_walls.push(f_wall);
    }
    println!("adapter: {}", gpu.describe());
    println!(
        "scene: courtyard, {w}x{h}, s = {}, r = {} m, {:?} resolution{}, {} runs after {} warm-up\n",
        args.samples,
        args.radius,
        args.resolution,
        if args.bent_normals {
            ", bent normals"
        } else {
            ""
        },
        args.runs,
        args.warmup
    );
    println!(
        "start-up: SaoNode::new {create_ms:.1} ms; first frame recorded and submitted (its prepare compiles the pipelines it needs) {first_ms:.1} ms\n"
    );
    let floor_wall = Stats::of(&floor_walls);
    let floor_stamp = Stats::of(&floors);
    let (t, wl) = (Stats::of(&totals).median, Stats::of(&walls).median);
    let empty = Stats::of(&empties).median;
    let agree = timestamps_agree(t, wl, empty);
    // The x-floor columns use the timestamps where they time the passes,
    // else each pass's own submission's wall clock.
    println!(
        "| pass | GPU timestamp ms, whole node in one submission (median) | wall ms, own submission: median (min..max) | GPU timestamp ms, own submission | x floor (medians) | x floor (minima) |"
    );
    println!("|---|---|---|---|---|---|");
    let row = |name: &str, whole: Option<Stats>, w: Stats, g: Option<Stats>, floor_like: bool| {
        let fmt = |s: Option<Stats>| s.map_or_else(String::new, |s| format!("{:.2}", s.median));
        let (x_med, x_min) = match (agree, whole) {
            (true, Some(ts)) if !floor_like => {
                (ts.median / floor_stamp.median, ts.min / floor_stamp.min)
            }
            (true, _) if floor_like => (1.0, 1.0),
            _ => (w.median / floor_wall.median, w.min / floor_wall.min),
        };
        println!(
            "| {name} | {} | {:.2} ({:.2}..{:.2}) | {} | {x_med:.2} | {x_min:.2} |",
            fmt(whole),
            w.median,
            w.min,
            w.max,
            fmt(g),
        )
    };
    let add = |a: Stats, b: Stats| Stats {
        median: a.median + b.median,
        min: a.min + b.min,
        max: a.max + b.max,
    };
    let zero = Stats {
        median: 0.0,
        min: 0.0,
        max: 0.0,
    };
    let (mut sum, mut sum_whole) = (zero, zero);
    for (pass, w, g, whole) in &per_pass {
        let (s, ws) = (Stats::of(w), Stats::of(whole));
        row(pass.label(), Some(ws), s, Some(Stats::of(g)), false);
        sum = add(sum, s);
        sum_whole = add(sum_whole, ws);
    }
    row("**sum of passes**", Some(sum_whole), sum, None, false);
    row(
        "copy floor (R32Float)",
        Some(floor_stamp),
        floor_wall,
        Some(floor_stamp),
        true,
    );
    println!(
        "\nwhole node in one submission: wall {wl:.2} ms = {:.2}x the floor's wall; its per-pass timestamps sum to {t:.2} ms = {:.0}% of the wall ({:.0}% of the wall less an empty submission's {empty:.2} ms)",
        wl / floor_wall.median,
        100.0 * t / wl,
        100.0 * t / (wl - empty).max(1e-9),
    );
    println!(
        "timestamps {}: the x-floor columns use {}",
        if agree {
            "agree with the wall clock (within 20%)"
        } else {
            "disagree with the wall clock (they do not time this adapter's passes)"
        },
        if agree {
            "the whole-node submission's timestamps over the floor's timestamp"
        } else {
            "each pass's own-submission wall time over the floor's wall time"
        }
    );
    let bytes = run.node.allocated_bytes();
    let per_pixel = bytes as f64 / (f64::from(w) * f64::from(h));
    println!(
        "node GPU memory: {bytes} bytes = {per_pixel:.1} bytes per pixel (every target and buffer it allocated)"
    );
    if let Some(path) = &args.json {
        let passes: Vec<serde_json::Value> = per_pass
            .iter()
            .map(|(pass, w, g, whole)| {
                serde_json::json!({
                    "pass": pass.label(),
                    "wall_ms": Stats::of(w).median,
                    "timestamp_ms": Stats::of(g).median,
                    "timestamp_ms_one_submission": Stats::of(whole).median,
                    "x_floor": Stats::of(w).median / floor_wall.median,
                })
            })
            .collect();
        let out = serde_json::json!({
            "adapter": gpu.describe(),
            "width": w,
            "height": h,
            "samples": args.samples,
            "radius": args.radius,
            "resolution": format!("{:?}", args.resolution),
            "bent_normals": args.bent_normals,
            "runs": args.runs,
            "floor_wall_ms": floor_wall.median,
            "floor_timestamp_ms": Stats::of(&floors).median,
            "node_wall_ms": wl,
            "node_timestamp_ms": t,
            "empty_submission_ms": empty,
            "timestamps_agree": agree,
            "node_x_floor": wl / floor_wall.median,
            "node_bytes": bytes,
            "bytes_per_pixel": per_pixel,
            "passes": passes,
        });
        std::fs::write(path, serde_json::to_string_pretty(&out)?)?;
    }
    Ok(())
}
