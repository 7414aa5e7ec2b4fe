//! Times vertex AO on a glTF scene: element and tree build, the sum (exact or
//! hierarchical, CPU or GPU, median of a few runs), element and node counts and
//! bytes, the adapter; `--check N` adds the hierarchy's error against the exact
//! sum on N deterministic receivers (pass 1).
//!
//! `cargo run --release -p sao-vertex-ao --example vertex_ao_bench -- SCENE.glb [--exact] [--gpu] [--passes 2]`

use clap::Parser;
use sao_vertex_ao::{Combine, Elements, Method, Settings, ShadowForm, Tree, cpu, gpu::GpuVertexAo};
use std::time::{Duration, Instant};

#[derive(Parser)]
struct Args {
    /// A .glb / .gltf scene.
    scene: std::path::PathBuf,
    /// The exact O(n²) sum instead of the hierarchy.
    #[arg(long)]
    exact: bool,
    /// Run the sum on the GPU (wgpu; WGPU_BACKEND picks the backend).
    #[arg(long, conflicts_with = "cpu")]
    gpu: bool,
    /// Run the sum on the CPU (rayon; the default).
    #[arg(long)]
    cpu: bool,
    /// Number of passes.
    #[arg(long, default_value_t = 2)]
    passes: u32,
    /// Descent factor of the hierarchy.
    #[arg(long, default_value_t = 4.0)]
    descend: f32,
    /// Timed runs (the median is printed).
    #[arg(long, default_value_t = 3)]
    runs: usize,
    /// Also compare the hierarchy with the exact sum on this many receivers (pass 1).
    #[arg(long, default_value_t = 0)]
    check: usize,
    /// The printed shadow form instead of the solid angle form.
    #[arg(long)]
    printed: bool,
}

fn median(mut t: Vec<Duration>) -> Duration {
    t.sort();
    t[t.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let t = Instant::now();
    let scene = sao_scene::load_gltf(&args.scene)?;
    println!(
        "scene {} : {} triangles, load {:.2?}",
        args.scene.display(),
        scene.triangle_count(),
        t.elapsed()
    );
    let t = Instant::now();
    let elements = Elements::from_scene(&scene)?;
    println!(
        "elements: {} ({} bytes), build {:.2?}",
        elements.len(),
        elements.bytes(),
        t.elapsed()
    );
    let settings = Settings {
        form: if args.printed {
            ShadowForm::Printed
        } else {
            ShadowForm::SolidAngle
        },
        passes: args.passes,
        combine: Combine::MeanOfLastTwo,
        method: if args.exact {
            Method::Exact
        } else {
            Method::Hierarchical {
                descend: args.descend,
            }
        },
    };
    settings.validate()?;
    let t = Instant::now();
    let tree = if args.exact {
        Tree::flat(&elements)
    } else {
        Tree::build(&elements)
    };
    println!(
        "{}: {} nodes ({} bytes), build {:.2?}",
        if args.exact { "flat list" } else { "tree" },
        tree.nodes().len(),
        tree.bytes(),
        t.elapsed()
    );
    let mut times = Vec::new();
    let mut mean = 0.0f64;
    if args.gpu {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter =
            pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions::default()))?;
        let info = adapter.get_info();
        println!(
            "adapter: {} ({} {}, {:?})",
            info.name, info.driver, info.driver_info, info.backend
        );
        let (device, queue) =
            pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
                required_limits: wgpu::Limits {
                    max_storage_buffer_binding_size:
                        adapter.limits().max_storage_buffer_binding_size,
                    max_buffer_size: adapter.limits().max_buffer_size,
                    ..Default::default()
                },
                ..Default::default()
            }))?;
        let kernel = GpuVertexAo::new(&device);
        for _ in 0..args.runs {
            let t = Instant::now();
            let ao = kernel.compute_with(&device, &queue, &elements, &tree, &settings)?;
            times.push(t.elapsed());
            mean = ao.accessibility.iter().map(|&a| f64::from(a)).sum::<f64>()
                / ao.len().max(1) as f64;
        }
    } else {
        println!("cpu: {} rayon threads", rayon::current_num_threads());
        for _ in 0..args.runs {
            let t = Instant::now();
            let ao = cpu::compute_with(&elements, &tree, &settings)?;
            times.push(t.elapsed());
            mean = ao.accessibility.iter().map(|&a| f64::from(a)).sum::<f64>()
                / ao.len().max(1) as f64;
        }
    }
    if times.is_empty() {
        println!("no timed runs");
    } else {
        println!(
            "{} {} sum, {} passes: median {:.3?} of {:?}; mean accessibility {mean:.4}",
            if args.gpu { "gpu" } else { "cpu" },
            if args.exact { "exact" } else { "hierarchical" },
            args.passes,
            median(times.clone()),
            times
        );
    }
    if args.check > 0 {
        check(&elements, &settings, args.check, args.descend);
    }
    Ok(())
}

/// Pass-1 hierarchy error against the exact sum on `k` evenly spaced receivers.
fn check(elements: &Elements, settings: &Settings, k: usize, descend: f32) {
    let step = (elements.len() / k).max(1);
    let receivers: Vec<u32> = (0..elements.len())
        .step_by(step)
        .take(k)
        .map(|i| i as u32)
        .collect();
    let one = |method| Settings {
        passes: 1,
        method,
        ..*settings
    };
    let t = Instant::now();
    let exact = cpu::gather(
        elements,
        &Tree::flat(elements),
        &one(Method::Exact),
        None,
        &receivers,
    );
    let te = t.elapsed();
    let tree = Tree::build(elements);
    let v = cpu::visits(
        elements,
        &tree,
        &one(Method::Hierarchical { descend }),
        &receivers,
    );
    println!(
        "mean nodes visited per receiver: {:.0}",
        v.iter().map(|&x| x as f64).sum::<f64>() / v.len() as f64
    );
    let t = Instant::now();
    let hier = cpu::gather(
        elements,
        &tree,
        &one(Method::Hierarchical { descend }),
        None,
        &receivers,
    );
    let th = t.elapsed();
    let acc = |s: f32| (1.0 - s).clamp(0.0, 1.0);
    let errs: Vec<f32> = exact
        .iter()
        .zip(&hier)
        .map(|(a, b)| (acc(a.shadow) - acc(b.shadow)).abs())
        .collect();
    let rmse = (errs.iter().map(|e| e * e).sum::<f32>() / errs.len() as f32).sqrt();
    let max = errs.iter().copied().fold(0.0, f32::max);
    let bias = exact
        .iter()
        .zip(&hier)
        .map(|(a, b)| acc(b.shadow) - acc(a.shadow))
        .sum::<f32>()
        / errs.len() as f32;
    println!(
        "check on {} receivers, descend {descend}: rmse {rmse:.4}, max {max:.4}, bias {bias:+.4} (exact {te:.2?}, hierarchical {th:.2?})",
        receivers.len()
    );
}
