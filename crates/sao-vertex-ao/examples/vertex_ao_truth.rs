//! Vertex AO against ray-traced visibility (sao-truth) at the vertices: for N
//! evenly spaced vertices, the fraction of cosine-weighted rays that escape the
//! scene (unbounded: rays reach the scene's diagonal), against pass 1 of the
//! exact sum and, unless `--pass1-only`, the default settings (hierarchy,
//! mean of passes 1 and 2) over every vertex. Prints RMSE, mean bias and
//! the 99th-percentile error.
//!
//! `cargo run --release -p sao-vertex-ao --example vertex_ao_truth -- SCENE.glb [--vertices 2000] [--rays 256]`

use clap::Parser;
use sao_truth::{Falloff, RayTracer};
use sao_vertex_ao::{Combine, Elements, Method, Settings, Tree, cpu};

#[derive(Parser)]
struct Args {
    /// A .glb / .gltf scene.
    scene: std::path::PathBuf,
    /// Vertices compared (evenly spaced).
    #[arg(long, default_value_t = 2000)]
    vertices: usize,
    /// Rays per vertex.
    #[arg(long, default_value_t = 256)]
    rays: u32,
    /// Skip the full default-settings run (for large scenes).
    #[arg(long)]
    pass1_only: bool,
}

fn stats(what: &str, truth: &[f32], ours: &[f32]) {
    let mut d: Vec<f32> = ours.iter().zip(truth).map(|(a, b)| a - b).collect();
    let n = d.len() as f32;
    let rmse = (d.iter().map(|x| x * x).sum::<f32>() / n).sqrt();
    let bias = d.iter().sum::<f32>() / n;
    d.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
    let p99 = d[((d.len() as f32 * 0.99) as usize).min(d.len() - 1)].abs();
    println!(
        "{what}: rmse {rmse:.4}, bias {bias:+.4}, p99 |error| {p99:.4} over {} vertices",
        d.len()
    );
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let scene = sao_scene::load_gltf(&args.scene)?;
    let elements = Elements::from_scene(&scene)?;
    let k = args.vertices.min(elements.len()).max(1);
    let receivers: Vec<u32> = (0..k).map(|i| (i * elements.len() / k) as u32).collect();
    let (lo, hi) = scene.bounds().ok_or("empty scene")?;
    let reach = 2.0 * lo.distance(hi);
    let tracer = RayTracer::new(&scene);
    let truth: Vec<f32> = receivers
        .iter()
        .map(|&i| {
            let i = i as usize;
            let (p, n) = (elements.positions()[i], elements.normals()[i]);
            tracer.visibility_at(p, n, reach, args.rays, Falloff::Binary, i as u64)
        })
        .collect();
    println!(
        "{}: {} vertices, {} compared, {} cosine rays each, unbounded (reach {reach:.3})",
        args.scene.display(),
        elements.len(),
        k,
        args.rays
    );
    let pass1 = Settings {
        passes: 1,
        combine: Combine::Last,
        method: Method::Exact,
        ..Default::default()
    };
    let exact = cpu::gather(&elements, &Tree::flat(&elements), &pass1, None, &receivers);
    let ours: Vec<f32> = exact
        .iter()
        .map(|g| (1.0 - g.shadow).clamp(0.0, 1.0))
        .collect();
    stats("pass 1, exact", &truth, &ours);
    if !args.pass1_only {
        let ao = cpu::compute(&elements, &Settings::default())?;
        let ours: Vec<f32> = receivers
            .iter()
            .map(|&i| ao.accessibility[i as usize])
            .collect();
        stats("default (hierarchy, mean of passes 1 and 2)", &truth, &ours);
        let two = Settings {
            method: Method::Exact,
            ..Default::default()
        };
        let ao = cpu::compute(&elements, &two)?;
        let ours: Vec<f32> = receivers
            .iter()
            .map(|&i| ao.accessibility[i as usize])
            .collect();
        stats("exact, mean of passes 1 and 2", &truth, &ours);
    }
    Ok(())
}
