//! The GPU benchmark: the node run frame after frame as an engine runs it
//! (two frames in flight), every pass timed by GPU timestamps, p10 / p50 /
//! p90 over the frames measured, with the bytes each pass must move and the
//! bandwidth that implies against the device's peak.
//!
//! `cargo bench --bench frames -- [--sizes 1920x1080,3840x2160 --frames 200 --warmup 30 --peak-gbs 3350 --allow-adapter-type cpu --json out.json]`
//!
//! It refuses to report unless the adapter is a discrete GPU (the figures
//! are meant for one), printing the adapter and its driver;
//! `--allow-adapter-type` names other types to accept (`cpu` for lavapipe).
//! `scripts/gpu-bench.sh` builds it beforehand and runs the built binary.

use clap::Parser;
use sao_bench::Gpu;
use sao_bench::frames::{FrameCase, FramesReport, run};

#[derive(Parser, Debug)]
#[command(about = "SAO frames back to back, timed by GPU timestamps")]
struct Args {
    /// Sizes to run, WIDTHxHEIGHT, comma-separated.
    #[arg(long, default_value = "1920x1080,3840x2160", value_delimiter = ',', value_parser = parse_size)]
    sizes: Vec<(u32, u32)>,
    /// Frames measured per case (after the warm-up).
    #[arg(long, default_value_t = 200)]
    frames: usize,
    /// Frames run before measuring.
    #[arg(long, default_value_t = 30)]
    warmup: usize,
    /// AO radius, metres (the courtyard's scale).
    #[arg(long, default_value_t = 1.5)]
    radius: f32,
    /// The device's peak memory bandwidth, GB/s, for the "% of peak" column.
    #[arg(long)]
    peak_gbs: Option<f64>,
    /// Adapter types accepted besides a discrete GPU: integrated, virtual, cpu, other.
    #[arg(long, value_delimiter = ',')]
    allow_adapter_type: Vec<String>,
    /// Also write the results as JSON here.
    #[arg(long)]
    json: Option<std::path::PathBuf>,
    /// cargo bench passes --bench; ignored.
    #[arg(long, hide = true)]
    bench: bool,
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once('x')
        .ok_or_else(|| format!("{s}: expected WIDTHxHEIGHT"))?;
    let parse = |v: &str| {
        v.parse::<u32>()
            .ok()
            .filter(|&n| n > 0)
            .ok_or_else(|| format!("{s}: {v} is not a positive integer"))
    };
    Ok((parse(w)?, parse(h)?))
}

fn type_name(t: wgpu::DeviceType) -> &'static str {
    match t {
        wgpu::DeviceType::DiscreteGpu => "discrete",
        wgpu::DeviceType::IntegratedGpu => "integrated",
        wgpu::DeviceType::VirtualGpu => "virtual",
        wgpu::DeviceType::Cpu => "cpu",
        wgpu::DeviceType::Other => "other",
    }
}

fn print(r: &FramesReport, peak: Option<f64>) {
    println!(
        "\n### {} ({} frames measured of {} submitted; {:.3} ms a frame by wall clock, CPU included)\n",
        r.case.name(),
        r.measured,
        r.submitted,
        r.wall_ms_per_frame
    );
    println!("| pass | p10 ms | p50 ms | p90 ms | MB moved (at least) | GB/s at p50 | % of peak |");
    println!("|---|---|---|---|---|---|---|");
    for p in &r.passes {
        let pct = peak.map_or_else(String::new, |pk| {
            format!("{:.1}", 100.0 * p.gb_per_s() / pk)
        });
        println!(
            "| {} | {:.4} | {:.4} | {:.4} | {:.2} | {:.1} | {pct} |",
            p.pass.label(),
            p.ms.p10,
            p.ms.p50,
            p.ms.p90,
            p.bytes as f64 / 1e6,
            p.gb_per_s()
        );
    }
    println!(
        "| **node (sum of passes)** | {:.4} | {:.4} | {:.4} | {:.2} | | |",
        r.node_ms.p10,
        r.node_ms.p50,
        r.node_ms.p90,
        r.passes.iter().map(|p| p.bytes).sum::<u64>() as f64 / 1e6
    );
    println!(
        "node GPU memory: {:.1} bytes a pixel",
        r.node_bytes as f64 / (f64::from(r.case.width) * f64::from(r.case.height))
    );
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let gpu = Gpu::new()?;
    let info = gpu.adapter.get_info();
    println!(
        "adapter: {} (type {})",
        gpu.describe(),
        type_name(info.device_type)
    );
    let allowed = info.device_type == wgpu::DeviceType::DiscreteGpu
        || args
            .allow_adapter_type
            .iter()
            .any(|t| t.eq_ignore_ascii_case(type_name(info.device_type)));
    if !allowed {
        return Err(format!(
            "refusing to report: the adapter is {} ({} {}), type {}, not a discrete GPU; \
             is its driver installed (for NVIDIA, the ICD json under /usr/share/vulkan/icd.d \
             or /etc/vulkan/icd.d)? Pass --allow-adapter-type {} to measure it anyway",
            info.name,
            info.driver,
            info.driver_info,
            type_name(info.device_type),
            type_name(info.device_type)
        )
        .into());
    }
    println!(
        "courtyard, r = {} m, the defaults otherwise; {} frames measured after {} warm-up, two in flight; GPU timestamps",
        args.radius, args.frames, args.warmup
    );
    let mut reports = Vec::new();
    for &(w, h) in &args.sizes {
        for case in FrameCase::standard(w, h, args.radius) {
            let r = run(&gpu, &case, args.warmup, args.frames)?;
            print(&r, args.peak_gbs);
            reports.push(r);
        }
    }
    if let Some(path) = &args.json {
        let cases: Vec<serde_json::Value> = reports
            .iter()
            .map(|r| {
                serde_json::json!({
                    "case": r.case.name(),
                    "width": r.case.width,
                    "height": r.case.height,
                    "measured": r.measured,
                    "submitted": r.submitted,
                    "wall_ms_per_frame": r.wall_ms_per_frame,
                    "node_ms": [r.node_ms.p10, r.node_ms.p50, r.node_ms.p90],
                    "node_bytes": r.node_bytes,
                    "passes": r.passes.iter().map(|p| serde_json::json!({
                        "pass": p.pass.label(),
                        "ms": [p.ms.p10, p.ms.p50, p.ms.p90],
                        "bytes": p.bytes,
                        "gb_per_s": p.gb_per_s(),
                    })).collect::<Vec<_>>(),
                })
            })
            .collect();
        let out = serde_json::json!({
            "adapter": gpu.describe(),
            "device_type": type_name(info.device_type),
            "peak_gbs": args.peak_gbs,
            "cases": cases,
        });
        std::fs::write(path, serde_json::to_string_pretty(&out)?)?;
    }
    Ok(())
}
