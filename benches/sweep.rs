//! What accuracy costs in time: sweeps SAO's settings over scenes and sizes,
//! times every case next to the copy floor in the same run, scores it against
//! the converged screen-space and the ray-traced references, and writes
//! `sweep.json`, `sweep.md` and PNG plots.
//!
//! `cargo bench --bench sweep -- --quick` (a few minutes on lavapipe), or the
//! full sweep: `cargo bench --bench sweep` (the shared scenes, 1080p timings).
//! After the SAO cases it times vertex AO ([`sao_bench::vertex_ao`]) unless
//! `--groups` leaves `vertex_ao` out.

use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};
use sao_bench::config::SweepConfig;
use sao_bench::sweep::Sweep;
use sao_bench::{Gpu, calibrate, report, results, vertex_ao};
use std::path::PathBuf;

#[derive(Parser)]
struct Args {
    /// The short sweep (two procedural scenes, 640x360 timings).
    #[arg(long)]
    quick: bool,
    /// Output folder.
    #[arg(long, default_value = "out/sweep")]
    out: PathBuf,
    /// Scenes instead of the preset's: procedural names or glTF paths, comma-separated.
    #[arg(long, value_delimiter = ',')]
    scenes: Option<Vec<String>>,
    /// Sample counts of the frontier instead of the preset's (1..=99).
    #[arg(long, value_delimiter = ',')]
    samples: Option<Vec<u32>>,
    /// Disk radii in pixels of the radius sweep.
    #[arg(long, value_delimiter = ',')]
    radii_px: Option<Vec<f32>>,
    /// Timed runs per case.
    #[arg(long)]
    runs: Option<usize>,
    /// Rays per pixel of the ray-traced reference.
    #[arg(long)]
    rays: Option<u32>,
    /// Where the shared scenes are (full sweep).
    #[arg(long, default_value = "../shared/scenes")]
    shared_scenes: String,
    /// Also write a Chrome trace (chrome://tracing, Perfetto) of every case's passes.
    #[arg(long)]
    trace: Option<PathBuf>,
    /// Only these groups (frontier, blur, precision, radius, resolution,
    /// reduced, bent, coverage, vertex_ao), comma-separated.
    #[arg(long, value_delimiter = ',')]
    groups: Option<Vec<String>>,
    /// Vertex AO scenes instead of the preset's, comma-separated.
    #[arg(long, value_delimiter = ',')]
    vertex_scenes: Option<Vec<String>>,
    /// Seconds per vertex AO measurement above which it is extrapolated, not run.
    #[arg(long)]
    vertex_limit_s: Option<f64>,
    /// Fit the estimator's constants to the truth instead of sweeping
    /// ([`sao_bench::calibrate`]): writes calibration.json and calibration.md
    /// into --out.
    #[arg(long)]
    calibrate: bool,
    /// With --calibrate: the small test configuration.
    #[arg(long)]
    tiny: bool,
    /// With --calibrate: only the grids of these estimators (reference, horizon).
    #[arg(long, value_delimiter = ',')]
    estimators: Option<Vec<String>>,
    /// With --calibrate: these intensities instead of each grid's.
    #[arg(long, value_delimiter = ',')]
    intensities: Option<Vec<f32>>,
    /// With --calibrate: these contrasts instead of each grid's.
    #[arg(long, value_delimiter = ',')]
    contrasts: Option<Vec<f32>>,
    /// With --calibrate: these thicknesses (units of r; `inf` for none)
    /// instead of the preset's.
    #[arg(long, value_delimiter = ',')]
    thicknesses: Option<Vec<f32>>,
    /// With --calibrate: separations Δ (units of r) of the second depth layer
    /// for the layer ceilings and the two-layer grid, instead of the preset's.
    #[arg(long, value_delimiter = ',')]
    layer_separations: Option<Vec<f32>>,
    /// With --calibrate: the two-layer grid's intensities instead of the preset's.
    #[arg(long, value_delimiter = ',')]
    two_layer_intensities: Option<Vec<f32>>,
    /// With --calibrate: the two-layer grid's contrasts instead of the preset's.
    #[arg(long, value_delimiter = ',')]
    two_layer_contrasts: Option<Vec<f32>>,
    /// With --calibrate: no two-layer grid.
    #[arg(long)]
    one_layer: bool,
    /// cargo bench passes --bench; ignored.
    #[arg(long, hide = true)]
    bench: bool,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    if args.calibrate {
        let gpu = Gpu::new()?;
        eprintln!("adapter: {}", gpu.describe());
        let mut config = if args.tiny {
            calibrate::CalibrationConfig::tiny()
        } else {
            calibrate::CalibrationConfig::full(&args.shared_scenes)
        };
        if let Some(v) = args.rays {
            config.rays = v.max(1);
        }
        if let Some(v) = args.scenes {
            // Training scenes only; the held-out set stays the preset's.
            config.training = v;
        }
        if let Some(v) = args.estimators {
            let wanted = v
                .iter()
                .map(|e| match e.as_str() {
                    "paper" => Ok(sao::Estimator::Paper),
                    "reference" => Ok(sao::Estimator::Reference),
                    "horizon" => Ok(sao::Estimator::Horizon),
                    other => Err(format!("--estimators: unknown `{other}`")),
                })
                .collect::<Result<Vec<_>, _>>()?;
            config.grids.retain(|g| wanted.contains(&g.estimator));
        }
        if let Some(v) = args.intensities {
            for g in &mut config.grids {
                g.intensities = v.clone();
            }
        }
        if let Some(v) = args.contrasts {
            for g in &mut config.grids {
                g.contrasts = v.clone();
            }
        }
        if let Some(v) = args.thicknesses {
            config.thicknesses = v.into_iter().map(|t| t.is_finite().then_some(t)).collect();
        }
        if let Some(v) = args.layer_separations {
            if v.iter().any(|d| !(d.is_finite() && *d > 0.0)) {
                return Err("--layer-separations: each must be finite and > 0".into());
            }
            if let Some(g) = &mut config.two_layer {
                g.separations = v.clone();
            }
            config.layer_separations = v;
        }
        if let Some(g) = &mut config.two_layer {
            if let Some(v) = args.two_layer_intensities {
                g.intensities = v;
            }
            if let Some(v) = args.two_layer_contrasts {
                g.contrasts = v;
            }
        }
        if args.one_layer {
            config.two_layer = None;
        }
        config.images = Some(args.out.join("images"));
        let report = calibrate::run(&gpu, config, |line| eprintln!("{line}"));
        std::fs::create_dir_all(&args.out)?;
        let json = args.out.join("calibration.json");
        std::fs::write(&json, serde_json::to_string_pretty(&report)?)?;
        let md = args.out.join("calibration.md");
        std::fs::write(&md, calibrate::markdown(&report))?;
        println!("wrote {}\nwrote {}", json.display(), md.display());
        return Ok(());
    }
    let mut config = if args.quick {
        SweepConfig::quick()
    } else {
        SweepConfig::full(&args.shared_scenes)
    };
    if let Some(v) = args.scenes {
        config.scenes = v;
    }
    if let Some(v) = args.samples {
        config.samples = v;
    }
    if let Some(v) = args.radii_px {
        config.radii_px = v;
    }
    if let Some(v) = args.runs {
        config.runs = v.max(1);
    }
    if let Some(v) = args.rays {
        config.rays = v.max(1);
    }
    if let Some(v) = args.vertex_scenes {
        config.vertex_ao.scenes = v;
    }
    if let Some(v) = args.vertex_limit_s {
        config.vertex_ao.limit_s = v;
    }
    let gpu = Gpu::new()?;
    eprintln!("adapter: {}", gpu.describe());
    let sweep = Sweep::new(&gpu, config);
    let mut cases = sweep.cases();
    if let Some(groups) = &args.groups {
        cases.retain(|c| groups.iter().any(|g| g == c.group));
    }
    let bar = ProgressBar::new(cases.len() as u64).with_style(ProgressStyle::with_template(
        "{elapsed_precise} [{bar:40}] {pos}/{len} {msg}",
    )?);
    let mut report = sweep.run(cases, |r| {
        bar.set_message(format!(
            "{} {}",
            r.case.group,
            results::short(&r.case.scene)
        ));
        if let Some(e) = &r.error {
            bar.println(format!(
                "case failed ({} {}): {e}",
                r.case.group, r.case.scene
            ));
        }
        bar.inc(1);
    });
    bar.finish();
    if args
        .groups
        .as_ref()
        .is_none_or(|g| g.iter().any(|g| g == "vertex_ao"))
    {
        report.vertex_ao =
            vertex_ao::run(&gpu, &report.config.vertex_ao, |line| eprintln!("{line}"));
    }
    for file in report::write_all(&report, &args.out)? {
        println!("wrote {}", file.display());
    }
    if let Some(path) = args.trace {
        std::fs::write(&path, report::chrome_trace(&report))?;
        println!("wrote {}", path.display());
    }
    let failed = report.cases.iter().filter(|c| c.error.is_some()).count();
    println!("{} cases, {failed} failed", report.cases.len());
    let failed = report
        .vertex_ao
        .iter()
        .filter(|r| r.error.is_some())
        .count();
    println!(
        "{} vertex AO scenes, {failed} failed",
        report.vertex_ao.len()
    );
    Ok(())
}
