//! Temporal accumulation against the ray-traced truth (reference falloff,
//! geometry pixels only):
//! - a still camera: RMSE and bias after 1, 2, 4, 8, 16, 32 frames for
//!   s = 3, 5, 11 beside single frames of s = 3 .. 88;
//! - a camera orbiting its target at 0.5, 1.4 (the viewer's mouse drag at
//!   about 3 px a frame: 0.008 rad a pixel) and 5 degrees a frame: per-frame
//!   RMSE with and without accumulation, and near depth edges (ghosting);
//! - the per-frame cost at 1920x1080 with and without it.
//!
//! `cargo bench --bench temporal -- [--scene courtyard] [--out docs/temporal]`
//! writes temporal.md, temporal.json and temporal.png there.

use clap::Parser;
use glam::DVec3;
use plotters::prelude::*;
use sao::{SaoBudget, SaoSettings};
use sao_bench::Gpu;
use sao_bench::scenes::SceneRun;
use sao_bench::stats::Stats;
use sao_bench::timer::time_submission;
use sao_truth::metrics::errors;
use sao_truth::{Falloff, RayTracer};
use std::fmt::Write as _;

#[derive(Parser)]
struct Args {
    /// A procedural scene name or a .glb / .gltf path.
    #[arg(long, default_value = "courtyard")]
    scene: String,
    #[arg(long, default_value_t = 320)]
    width: u32,
    #[arg(long, default_value_t = 180)]
    height: u32,
    /// Rays per pixel of the truth.
    #[arg(long, default_value_t = 256)]
    rays: u32,
    /// Runs of each timing.
    #[arg(long, default_value_t = 7)]
    runs: usize,
    #[arg(long, default_value = "out/temporal")]
    out: std::path::PathBuf,
    /// cargo bench passes --bench; ignored.
    #[arg(long, hide = true)]
    bench: bool,
}

const CAP: u32 = 32;
const FRAMES: [u32; 6] = [1, 2, 4, 8, 16, 32];

fn settings(r: f32, samples: u32, temporal: bool) -> SaoSettings {
    SaoSettings {
        radius: r,
        samples,
        temporal: temporal.then_some(CAP),
        ..Default::default()
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let gpu = Gpu::new()?;
    let scene = sao_bench::scenes::load(&args.scene)?;
    let (w, h) = (args.width, args.height);
    let r = scene.ao_radius;
    let tracer = RayTracer::new(&scene);
    let mut md = String::new();
    writeln!(
        md,
        "adapter: {}\nscene: {}, {w}x{h}, r = {r}, truth: {} rays, reference falloff; geometry pixels only; calibrated defaults, blur on, cap {CAP} frames\n",
        gpu.describe(),
        args.scene,
        args.rays
    )?;

    // Still camera.
    let mut run = SceneRun::of_scene(&gpu, &scene, w, h, false, false)?;
    let view0 = run.view;
    let truth =
        tracer.visibility_image(&view0, &run.camera, w, h, r, args.rays, Falloff::Reference);
    run.render(&gpu, &settings(r, 3, false), false)?;
    let geometry = run.geometry(&gpu);
    let mut still = Vec::new();
    writeln!(md, "## Still camera: RMSE (bias) against the truth\n")?;
    writeln!(
        md,
        "| s | {} |",
        FRAMES.map(|f| format!("{f} frames")).join(" | ")
    )?;
    writeln!(md, "|---|{}", "---|".repeat(FRAMES.len()))?;
    // Frames 1..=32 from a reset with `taps(k)` taps on frame k; (frame,
    // RMSE, bias) at each of FRAMES, and that row's cells.
    let mut accumulate = |taps: &dyn Fn(u32) -> u32| -> Result<_, Box<dyn std::error::Error>> {
        let mut row = Vec::new();
        run.node.reset_history();
        for f in 1..=*FRAMES.last().unwrap() {
            run.render(&gpu, &settings(r, taps(f), true), false)?;
            if FRAMES.contains(&f) {
                let e = errors(&run.visibility(&gpu), &truth, &geometry);
                row.push((f, e.rmse, e.bias));
            }
        }
        let cells = row
            .iter()
            .map(|(_, rmse, bias)| format!("{rmse:.4} ({bias:+.4})"))
            .collect::<Vec<_>>()
            .join(" | ");
        Ok((row, cells))
    };
    for s in [3u32, 5, 11] {
        let (row, cells) = accumulate(&|_| s)?;
        writeln!(md, "| {s} | {cells} |")?;
        still.push((s, row));
    }
    // A still view under the budget controller: a 24-tap rung's taps spread
    // over the history (SaoBudget::settings_with_history); frame k follows
    // k - 1 still ones.
    let spread_taps: Vec<u32> = (0..*FRAMES.last().unwrap())
        .map(|still| SaoBudget::spread_samples(24, CAP, u64::from(still)))
        .collect();
    let (spread, cells) = accumulate(&|f| spread_taps[f as usize - 1])?;
    writeln!(
        md,
        "| 24 spread (budget: {}, ...) | {cells} |",
        spread_taps[..8]
            .iter()
            .map(|n| n.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    )?;
    let mut single = Vec::new();
    writeln!(
        md,
        "\nSingle frames (no accumulation):\n\n| s | RMSE | bias |\n|---|---|---|"
    )?;
    for s in [3u32, 5, 11, 24, 40, 88] {
        run.render(&gpu, &settings(r, s, false), false)?;
        let e = errors(&run.visibility(&gpu), &truth, &geometry);
        writeln!(md, "| {s} | {:.4} | {:+.4} |", e.rmse, e.bias)?;
        single.push((s, e.rmse, e.bias));
    }

    // Moving camera: orbit about the target.
    writeln!(
        md,
        "\n## Orbiting camera, s = 5: per-frame RMSE against each frame's truth\n\n| degrees a frame | frames | mean RMSE, temporal | mean RMSE, single | worst (temporal - single) | edge-band RMSE, temporal | edge-band RMSE, single |\n|---|---|---|---|---|---|---|"
    )?;
    let mut moving = Vec::new();
    for deg in [0.5f64, 1.4, 5.0] {
        let mut acc = SceneRun::of_scene(&gpu, &scene, w, h, false, false)?;
        let mut one = SceneRun::of_scene(&gpu, &scene, w, h, false, false)?;
        let (mut et, mut es, mut worst, mut edge_t, mut edge_s) = (0.0, 0.0, f64::MIN, 0.0, 0.0);
        let n = 16;
        for i in 0..n {
            let a = (deg * f64::from(i)).to_radians();
            let off = view0.eye - view0.target;
            let rotated = DVec3::new(
                off.x * a.cos() - off.z * a.sin(),
                off.y,
                off.x * a.sin() + off.z * a.cos(),
            );
            let view = sao_scene::View {
                eye: view0.target + rotated,
                ..view0
            };
            acc.view = view;
            one.view = view;
            acc.render(&gpu, &settings(r, 5, true), false)?;
            one.render(&gpu, &settings(r, 5, false), false)?;
            let truth =
                tracer.visibility_image(&view, &acc.camera, w, h, r, args.rays, Falloff::Reference);
            let z = gpu.read_f32(acc.node.linear_depth(), 0, 1);
            let geo = sao_cpu::geometry_mask(&z);
            // The sweep's and examples/accuracy.rs's edge band.
            let band = sao_bench::results::edge_band(&z, w, h);
            let (t, s) = (acc.visibility(&gpu), one.visibility(&gpu));
            let (a_t, a_s) = (errors(&t, &truth, &geo), errors(&s, &truth, &geo));
            et += a_t.rmse;
            es += a_s.rmse;
            worst = f64::max(worst, a_t.rmse - a_s.rmse);
            edge_t += errors(&t, &truth, &band).rmse;
            edge_s += errors(&s, &truth, &band).rmse;
        }
        let k = f64::from(n);
        writeln!(
            md,
            "| {deg} | {n} | {:.4} | {:.4} | {worst:+.4} | {:.4} | {:.4} |",
            et / k,
            es / k,
            edge_t / k,
            edge_s / k
        )?;
        moving.push((deg, et / k, es / k, worst));
    }

    // Per-frame cost at 1080p.
    writeln!(
        md,
        "\n## Per-frame cost, 1920x1080 (wall ms, own submission, median of {} runs)\n\n| s | without | with temporal | ratio |\n|---|---|---|---|",
        args.runs
    )?;
    let mut big = SceneRun::of_scene(&gpu, &scene, 1920, 1080, false, false)?;
    let mut cost = Vec::new();
    for s in [3u32, 4, 5, 6, 8, 11, 12, 24] {
        let mut time = |temporal: bool| -> Result<f64, Box<dyn std::error::Error>> {
            let mut v = Vec::new();
            for _ in 0..args.runs + 2 {
                big.render(&gpu, &settings(r, s, temporal), false)?;
                // The render's own submission must finish before the timed one.
                gpu.device.poll(wgpu::PollType::wait_indefinitely())?;
                let mut encoder = gpu.device.create_command_encoder(&Default::default());
                big.node.encode(&mut encoder);
                v.push(time_submission(&gpu, encoder));
            }
            Ok(Stats::of(&v[2..]).median)
        };
        let (off, on) = (time(false)?, time(true)?);
        writeln!(md, "| {s} | {off:.2} | {on:.2} | {:.2} |", on / off)?;
        cost.push((s, off, on));
    }
    let s24 = cost.iter().find(|c| c.0 == 24).map_or(f64::NAN, |c| c.1);
    let s3 = cost.iter().find(|c| c.0 == 3).map_or(f64::NAN, |c| c.2);
    let e8 = still[0]
        .1
        .iter()
        .find(|x| x.0 == 8)
        .map_or(f64::NAN, |x| x.1);
    let e24 = single.iter().find(|x| x.0 == 24).map_or(f64::NAN, |x| x.1);
    writeln!(
        md,
        "\nStill-view target: 8 frames at s = 3 give RMSE {e8:.4} against {e24:.4} for one frame of s = 24 (difference {:+.4}; target within 0.005), at {:.2}x its per-frame cost (target <= 0.4x).",
        e8 - e24,
        s3 / s24
    )?;
    // The spread frames' cost: frame k runs spread_taps[k - 1] with temporal.
    let with = |n: u32| cost.iter().find(|c| c.0 == n).map_or(f64::NAN, |c| c.2);
    let spread8: f64 = spread_taps[..8].iter().map(|&n| with(n)).sum::<f64>() / 8.0;
    let spread_e8 = spread.iter().find(|x| x.0 == 8).map_or(f64::NAN, |x| x.1);
    writeln!(
        md,
        "Budget on a still view (a 24-tap rung spread over the history): after 8 frames RMSE {spread_e8:.4} ({:+.4} from one frame of s = 24); its first 8 frames cost {:.2}x one frame of s = 24 on average, and {:.2}x from the 8th frame on (3 taps with temporal).",
        spread_e8 - e24,
        spread8 / s24,
        with(3) / s24
    )?;
    let worst_moving = moving.iter().find(|m| m.0 == 1.4).map_or(f64::NAN, |m| m.3);
    writeln!(
        md,
        "Moving target: at 1.4 degrees a frame the temporal RMSE is at most {worst_moving:+.4} above the single frame's (target <= 0.01)."
    )?;

    std::fs::create_dir_all(&args.out)?;
    std::fs::write(args.out.join("temporal.md"), &md)?;
    let json = serde_json::json!({
        "adapter": gpu.describe(), "scene": args.scene, "size": [w, h], "rays": args.rays, "cap": CAP,
        "still": still.iter().map(|(s, row)| serde_json::json!({"samples": s,
            "frames": row.iter().map(|(f, rmse, bias)| serde_json::json!({"frames": f, "rmse": rmse, "bias": bias})).collect::<Vec<_>>()})).collect::<Vec<_>>(),
        "spread_24": spread.iter().map(|(f, rmse, bias)| serde_json::json!({"frames": f, "rmse": rmse, "bias": bias})).collect::<Vec<_>>(),
        "single": single.iter().map(|(s, rmse, bias)| serde_json::json!({"samples": s, "rmse": rmse, "bias": bias})).collect::<Vec<_>>(),
        "moving": moving.iter().map(|(d, t, s, worst)| serde_json::json!({"degrees_per_frame": d, "rmse_temporal": t, "rmse_single": s, "worst_excess": worst})).collect::<Vec<_>>(),
        "cost_1080p_ms": cost.iter().map(|(s, off, on)| serde_json::json!({"samples": s, "without": off, "with": on})).collect::<Vec<_>>(),
    });
    std::fs::write(
        args.out.join("temporal.json"),
        serde_json::to_string_pretty(&json)?,
    )?;

    // Plot: RMSE against accumulated frames, and against total time.
    sao_bench::plots::font()?;
    let path = args.out.join("temporal.png");
    let mut buf = vec![0u8; 1200 * 450 * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (1200, 450)).into_drawing_area();
        root.fill(&WHITE)?;
        let (left, right) = root.split_horizontally(600);
        let max_e = still
            .iter()
            .flat_map(|(_, row)| row.iter().map(|x| x.1))
            .chain(single.iter().map(|x| x.1))
            .chain(spread.iter().map(|x| x.1))
            .fold(0.0, f64::max);
        let min_e = still
            .iter()
            .flat_map(|(_, row)| row.iter().map(|x| x.1))
            .chain(single.iter().map(|x| x.1))
            .chain(spread.iter().map(|x| x.1))
            .fold(f64::INFINITY, f64::min);
        // The curves differ by a few thousandths: zoom on them, not on zero.
        let pad = ((max_e - min_e) * 0.15).max(1e-4);
        let (lo_e, hi_e) = ((min_e - pad).max(0.0), max_e + pad);
        let colors = [RED, BLUE, GREEN];
        {
            let mut chart = ChartBuilder::on(&left)
                .caption("still camera: RMSE vs frames (truth)", ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(55)
                .build_cartesian_2d(0f64..33f64, lo_e..hi_e)?;
            chart
                .configure_mesh()
                .x_desc("frames accumulated")
                .y_desc("RMSE")
                .draw()?;
            for ((s, row), c) in still.iter().zip(colors) {
                chart
                    .draw_series(LineSeries::new(
                        row.iter().map(|x| (f64::from(x.0), x.1)),
                        c.stroke_width(2),
                    ))?
                    .label(format!("s = {s}"))
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 15, y)], c));
            }
            chart
                .draw_series(LineSeries::new(
                    spread.iter().map(|x| (f64::from(x.0), x.1)),
                    MAGENTA.stroke_width(2),
                ))?
                .label("24 spread by the budget")
                .legend(|(x, y)| PathElement::new([(x, y), (x + 15, y)], MAGENTA));
            chart.configure_series_labels().border_style(BLACK).draw()?;
        }
        {
            let s_cost = |s: u32, temporal: bool| {
                cost.iter()
                    .find(|c| c.0 == s)
                    .map_or(f64::NAN, |c| if temporal { c.2 } else { c.1 })
            };
            let t_max = 32.0 * s_cost(11, true) * 1.2;
            let t_min = cost.iter().map(|c| c.1).fold(f64::INFINITY, f64::min) * 0.8;
            let mut chart = ChartBuilder::on(&right)
                .caption("RMSE vs total time at 1080p (ms)", ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(55)
                .build_cartesian_2d((t_min..t_max.max(t_min * 2.0)).log_scale(), lo_e..hi_e)?;
            chart
                .configure_mesh()
                .x_desc("wall ms summed over the frames (log)")
                .x_labels(6)
                .y_desc("RMSE")
                .draw()?;
            for ((s, row), c) in still.iter().zip(colors) {
                let per = s_cost(*s, true);
                chart.draw_series(LineSeries::new(
                    row.iter().map(|x| (per * f64::from(x.0), x.1)),
                    c.stroke_width(2),
                ))?;
            }
            // The spread frames' time summed over the frames so far.
            let spread_time = |f: u32| -> f64 {
                spread_taps[..f as usize]
                    .iter()
                    .map(|&n| s_cost(n, true))
                    .sum()
            };
            chart.draw_series(LineSeries::new(
                spread.iter().map(|x| (spread_time(x.0), x.1)),
                MAGENTA.stroke_width(2),
            ))?;
            chart
                .draw_series(
                    single
                        .iter()
                        .filter(|x| cost.iter().any(|c| c.0 == x.0))
                        .map(|x| Circle::new((s_cost(x.0, false), x.1), 5, BLACK.filled())),
                )?
                .label("single frame, s = 3, 5, 11, 24")
                .legend(|(x, y)| Circle::new((x + 7, y), 5, BLACK.filled()));
            chart.configure_series_labels().border_style(BLACK).draw()?;
        }
        root.present()?;
    }
    image::RgbImage::from_raw(1200, 450, buf)
        .ok_or("plot buffer size")?
        .save(&path)?;
    print!("{md}");
    println!("wrote {}", args.out.display());
    Ok(())
}
