//! What the approximations cost in accuracy, per scene: SAO (GPU, given
//! settings) against the truth, the ray-traced obscurance of the real
//! geometry (sao-truth, the estimator's falloff), with its bias; beside it the
//! estimator noise (against the same estimator converged: 2048 stratified
//! taps from mip 0, no blur; CPU), the converged estimator's own distance to
//! the truth (what more taps cannot remove) and the error near depth edges.
//! Geometry pixels only.
//!
//! `cargo run --release --example accuracy -- [--width 160 --height 90 --rays 256]`

use clap::Parser;
use sao::SaoSettings;
use sao_bench::Gpu;
use sao_bench::scenes::SceneRun;
use sao_truth::metrics::errors;
use sao_truth::{Falloff, RayTracer};

#[derive(Parser)]
struct Args {
    #[arg(long, default_value_t = 160)]
    width: u32,
    #[arg(long, default_value_t = 90)]
    height: u32,
    /// Rays per pixel for the ray-traced reference.
    #[arg(long, default_value_t = 256)]
    rays: u32,
    /// Taps per pixel for SAO.
    #[arg(long, default_value_t = 11)]
    samples: u32,
    /// Turn SAO's blur off.
    #[arg(long)]
    no_blur: bool,
    /// Extra blur shapes to score against the same references, as RxSTRIDE
    /// (e.g. `2x1,6x1`); each adds a row per scene.
    #[arg(long, value_delimiter = ',')]
    also_blur: Vec<String>,
    /// Scenes (procedural names).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "courtyard,box_on_plane,sphere_on_plane,inside_corner"
    )]
    scenes: Vec<String>,
    /// Also write each scene's images (SAO, the converged estimator, the truth,
    /// |SAO - truth| x 4) as PNGs here.
    #[arg(long)]
    dump: Option<std::path::PathBuf>,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let gpu = Gpu::new()?;
    let (w, h) = (args.width, args.height);
    println!(
        "adapter: {}; {w}x{h}, s = {}, blur {}, radius = the scene's",
        gpu.describe(),
        args.samples,
        !args.no_blur
    );
    println!(
        "\n| scene | r | RMSE vs truth | bias | p99 | noise (RMSE vs converged estimator) | converged estimator vs truth | edge RMSE vs truth |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let mut extra = Vec::new();
    for b in &args.also_blur {
        let parsed = b
            .split_once('x')
            .and_then(|(r, s)| Some((r.parse::<u32>().ok()?, s.parse::<u32>().ok()?)));
        extra.push(parsed.ok_or_else(|| format!("--also-blur {b}: expected RxSTRIDE, e.g. 2x1"))?);
    }
    for name in &args.scenes {
        let scene = sao_scene::procedural::by_name(name)?;
        let settings = SaoSettings {
            radius: scene.ao_radius,
            samples: args.samples,
            blur: !args.no_blur,
            ..Default::default()
        };
        let mut run = SceneRun::of_scene(&gpu, &scene, w, h, false, false)?;
        let camera = run.camera;
        run.render(&gpu, &settings, false)?;
        let sao_img = run.visibility(&gpu);
        let z = gpu.read_f32(run.node.linear_depth(), 0, 1);
        let screen = sao_bench::sweep::converged_parallel(&camera, &settings, &z, w, h, (32, 64));
        let traced = RayTracer::new(&scene).visibility_image(
            &scene.view,
            &camera,
            w,
            h,
            settings.radius,
            args.rays,
            Falloff::of(settings.estimator),
        );
        let geometry = sao_cpu::geometry_mask(&z);
        let edges = sao_bench::results::edge_band(&z, w, h);
        if let Some(dir) = &args.dump {
            std::fs::create_dir_all(dir)?;
            let diff: Vec<f32> = sao_img
                .iter()
                .zip(&traced)
                .zip(&geometry)
                .map(|((a, b), &g)| if g { 4.0 * (a - b).abs() } else { 0.0 })
                .collect();
            for (kind, img) in [
                ("sao", &sao_img),
                ("screen_ref", &screen),
                ("traced", &traced),
                ("error_x4", &diff),
            ] {
                sao_bench::images::write_grey_png(
                    &dir.join(format!("{name}_{kind}.png")),
                    w,
                    h,
                    img,
                )?;
            }
        }
        let e_screen = errors(&sao_img, &screen, &geometry);
        let e_traced = errors(&sao_img, &traced, &geometry);
        let gap = errors(&screen, &traced, &geometry);
        let e_edges = errors(&sao_img, &traced, &edges);
        println!(
            "| {name} | {} | {:.4} | {:+.4} | {:.4} | {:.4} | {:.4} | {:.4} ({} px) |",
            settings.radius,
            e_traced.rmse,
            e_traced.bias,
            e_traced.p99,
            e_screen.rmse,
            gap.rmse,
            e_edges.rmse,
            e_edges.count
        );
        for &(blur_radius, blur_stride) in &extra {
            let s = SaoSettings {
                blur: true,
                blur_radius,
                blur_stride,
                ..settings
            };
            run.render(&gpu, &s, false)?;
            let img = run.visibility(&gpu);
            let e = errors(&img, &traced, &geometry);
            println!(
                "| {name}, blur R {blur_radius} x stride {blur_stride} | {} | {:.4} | {:+.4} | {:.4} | {:.4} | {:.4} | {:.4} |",
                s.radius,
                e.rmse,
                e.bias,
                e.p99,
                errors(&img, &screen, &geometry).rmse,
                gap.rmse,
                errors(&img, &traced, &edges).rmse
            );
        }
    }
    Ok(())
}
