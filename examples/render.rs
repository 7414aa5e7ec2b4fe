//! Headless render: a scene's depth prepass, SAO, and a shaded composite.
//!
//! `cargo run --release --example render -- [SCENE.glb] --out ao.png [--width W --height H]`
//!
//! Without a file it renders the procedural courtyard (or `--procedural NAME`).
//! Writes OUT (visibility, grey), OUT_shaded.png (shading with AO) and
//! OUT_no_ao.png (the same shading without AO).

use clap::Parser;
use sao::SaoSettings;
use sao_bench::Gpu;
use sao_bench::images::write_grey_png;
use sao_bench::scenes::SceneRun;
use sao_scene::shade::{ShadeMode, Shader};
use std::path::{Path, PathBuf};

#[derive(Parser)]
#[command(about = "Render a scene's ambient obscurance headlessly")]
struct Args {
    /// A .gltf / .glb file; the procedural courtyard when absent.
    scene: Option<PathBuf>,
    /// Procedural scene name when no file is given.
    #[arg(long, default_value = "courtyard")]
    procedural: String,
    /// Output PNG of the visibility.
    #[arg(long, default_value = "ao.png")]
    out: PathBuf,
    #[arg(long, default_value_t = 1280)]
    width: u32,
    #[arg(long, default_value_t = 720)]
    height: u32,
    /// AO radius in world units (default: the scene's suggestion).
    #[arg(long)]
    radius: Option<f32>,
    /// Taps per pixel.
    #[arg(long, default_value_t = 11)]
    samples: u32,
}

fn sibling(out: &Path, suffix: &str) -> PathBuf {
    let stem = out
        .file_stem()
        .map_or_else(|| "ao".into(), |s| s.to_string_lossy().into_owned());
    out.with_file_name(format!("{stem}_{suffix}.png"))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let scene = match &args.scene {
        Some(path) => sao_scene::load_gltf(path)?,
        None => sao_scene::procedural::by_name(&args.procedural)?,
    };
    let gpu = Gpu::new()?;
    println!("adapter: {}", gpu.describe());
    println!(
        "scene: {} ({} triangles)",
        scene.name,
        scene.triangle_count()
    );
    let settings = SaoSettings {
        radius: args.radius.unwrap_or(scene.ao_radius),
        samples: args.samples,
        ..Default::default()
    };
    let (w, h) = (args.width, args.height);
    let mut run = SceneRun::of_scene(&gpu, &scene, w, h, true, false)?;
    run.render(&gpu, &settings, false)?;
    write_grey_png(&args.out, w, h, &run.visibility(&gpu))?;

    let shader = Shader::new(&gpu.device);
    let color = gpu.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("shaded"),
        size: wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8Unorm,
        usage: wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let normals = run
        .targets
        .normals
        .as_ref()
        .expect("normal prepass")
        .create_view(&Default::default());
    let sun = (run.view.view_matrix().as_mat4()).transform_vector3(glam::Vec3::new(0.4, 0.8, 0.3));
    for (mode, suffix) in [
        (ShadeMode::WithAo, "shaded"),
        (ShadeMode::WithoutAo, "no_ao"),
    ] {
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        shader.encode(
            &gpu.device,
            &gpu.queue,
            &mut encoder,
            &normals,
            run.node.output(),
            &color,
            sun,
            mode,
        );
        gpu.queue.submit([encoder.finish()]);
        let rgba = gpu.read_texture(&color, 0, 4);
        let path = sibling(&args.out, suffix);
        image::RgbaImage::from_raw(w, h, rgba)
            .expect("size matches")
            .save(&path)?;
        println!("wrote {}", path.display());
    }
    println!(
        "wrote {} (radius {} world units, {} taps)",
        args.out.display(),
        settings.radius,
        settings.samples
    );
    Ok(())
}
