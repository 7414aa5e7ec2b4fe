//! Shared by the GPU tests: one device per test binary, and a helper that
//! renders a procedural scene's depth and runs the node over it.
#![allow(dead_code)]

use glam::{DMat4, DVec3, DVec4};
use sao::{DepthConvention, SaoCamera, SaoSettings};
use sao_bench::Gpu;
use sao_bench::scenes::SceneRun;
use sao_scene::{Scene, View};
use std::sync::OnceLock;

/// The device every test in a binary shares. Panics (fails the test) with the
/// lavapipe install hint when there is no adapter: GPU tests never skip.
pub fn gpu() -> &'static Gpu {
    static GPU: OnceLock<Gpu> = OnceLock::new();
    GPU.get_or_init(Gpu::expect)
}

/// Everything one GPU run produced, read back.
pub struct Frame {
    pub width: u32,
    pub height: u32,
    pub camera: SaoCamera,
    pub view: View,
    /// Raw depth as rendered (Depth32Float).
    pub depth: Vec<f32>,
    /// z pyramid levels as the GPU wrote them.
    pub levels: Vec<Vec<f32>>,
    /// (visibility, key) pairs: the output's visibility, and the blur's
    /// depth key of the pixel's z (`keys`), which the node derives in its
    /// blur rather than storing.
    pub ao: Vec<[f32; 2]>,
    /// View-space normals from the prepass (xyz, w = coverage), when rendered.
    pub normals: Option<Vec<[f32; 4]>>,
    /// Bent normals (xyz, w = coverage), when the settings asked for them.
    pub bent: Option<Vec<[f32; 4]>>,
    /// The size sampling ran at.
    pub working: (u32, u32),
    /// Passes recorded.
    pub passes: Vec<sao::SaoPass>,
}

impl Frame {
    pub fn visibility(&self) -> Vec<f32> {
        self.ao.iter().map(|a| a[0]).collect()
    }

    /// World-space position of pixel (x, y), None on sky.
    pub fn world_pos(&self, x: u32, y: u32) -> Option<DVec3> {
        let f = sao_cpu::Frame::new(&self.camera, self.width, self.height);
        let z = f64::from(self.levels[0][(y * self.width + x) as usize]);
        if sao_cpu::is_sky(z) {
            return None;
        }
        let p = f.position(f64::from(x) + 0.5, f64::from(y) + 0.5, z);
        let inv: DMat4 = self.view.view_matrix().inverse();
        Some((inv * DVec4::new(p[0], p[1], p[2], 1.0)).truncate())
    }
}

/// Renders `scene` from `view` into Depth32Float and runs the node.
pub fn run(
    scene: &Scene,
    view: View,
    camera: SaoCamera,
    settings: &SaoSettings,
    w: u32,
    h: u32,
) -> Frame {
    run_with(
        scene,
        view,
        camera,
        settings,
        w,
        h,
        wgpu::TextureFormat::Depth32Float,
        false,
    )
}

#[allow(clippy::too_many_arguments)]
pub fn run_with(
    scene: &Scene,
    view: View,
    camera: SaoCamera,
    settings: &SaoSettings,
    w: u32,
    h: u32,
    format: wgpu::TextureFormat,
    use_normals: bool,
) -> Frame {
    let gpu = gpu();
    let mut r =
        SceneRun::new(gpu, scene, view, camera, format, use_normals, w, h, false).expect("node");
    r.render(gpu, settings, use_normals).expect("render");
    let depth = if format == wgpu::TextureFormat::Depth32Float {
        gpu.read_f32(&r.targets.depth, 0, 1)
    } else {
        Vec::new()
    };
    let levels: Vec<Vec<f32>> = (0..r.node.mip_levels())
        .map(|m| gpu.read_f32(r.node.linear_depth(), m, 1))
        .collect();
    let ao = keys(
        &gpu.read_f32(r.node.output_texture(), 0, 1),
        &levels[0],
        &camera,
        settings,
        (w, h),
    );
    let normals = r.targets.normals.as_ref().map(|t| read_rgba16(gpu, t));
    let bent = r.node.bent_normals_texture().map(|t| read_rgba16(gpu, t));
    Frame {
        width: w,
        height: h,
        camera,
        view,
        depth,
        levels,
        ao,
        normals,
        bent,
        working: r.node.working_size(),
        passes: r.node.passes(),
    }
}

/// Each visibility paired with the blur's depth key of its pixel's z:
/// z / key_far clamped to [0, 1], in f32 as the shader computes it (1 = sky
/// or beyond the effect's range), key_far from `sao_core::uniforms`.
pub fn keys(
    visibility: &[f32],
    z: &[f32],
    camera: &SaoCamera,
    settings: &SaoSettings,
    (w, h): (u32, u32),
) -> Vec<[f32; 2]> {
    let constants = sao::sao_core::CameraConstants::new(camera, w, h);
    let key_far = sao::sao_core::uniforms::key_far(&constants, f64::from(settings.radius)) as f32;
    assert_eq!(visibility.len(), z.len(), "one z per output pixel");
    visibility
        .iter()
        .zip(z)
        .map(|(&a, &z)| [a, (z / key_far).clamp(0.0, 1.0)])
        .collect()
}

/// An Rgba16Float texture's texels as f32.
pub fn read_rgba16(gpu: &Gpu, t: &wgpu::Texture) -> Vec<[f32; 4]> {
    gpu.read_f16(t, 0, 4)
        .chunks_exact(4)
        .map(|c| [c[0], c[1], c[2], c[3]])
        .collect()
}

/// The camera of a scene view with a depth convention.
pub fn camera(view: &View, depth: DepthConvention) -> SaoCamera {
    SaoCamera::perspective(view.fov_y, view.near, view.far, depth)
}

/// A view of the plane y = 0 from `distance` away at `angle_deg` between the
/// view direction and the plane's normal.
pub fn plane_view(angle_deg: f64, distance: f64) -> View {
    let a = angle_deg.to_radians();
    View {
        eye: DVec3::new(0.0, distance * a.cos(), distance * a.sin()),
        target: DVec3::ZERO,
        fov_y: 1.0,
        near: 0.05,
        far: 5000.0,
    }
}

/// Largest per-pixel |a - b| and how many pixels exceed `tol`.
pub fn compare(a: &[f64], b: &[f64], tol: f64) -> (f64, usize) {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).fold((0.0f64, 0usize), |(m, n), (x, y)| {
        let d = (x - y).abs();
        (m.max(d), n + usize::from(d > tol))
    })
}

/// An input texture the test fills itself: `width` x `height`, one level,
/// single-sampled, `TEXTURE_BINDING | COPY_DST`.
pub fn input_texture(format: wgpu::TextureFormat, width: u32, height: u32) -> wgpu::Texture {
    let usage = wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST;
    texture(format, usage, (width, height), 1)
}

/// A one-level 2D texture on the shared device (`samples` per pixel).
pub fn texture(
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
    (width, height): (u32, u32),
    samples: u32,
) -> wgpu::Texture {
    gpu().device.create_texture(&wgpu::TextureDescriptor {
        label: Some("test input"),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: samples,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

/// Writes `bytes` (rows of `texel` bytes a texel, tightly packed) into all
/// of `texture`.
pub fn write_texels(texture: &wgpu::Texture, bytes: &[u8], texel: u32) {
    gpu().queue.write_texture(
        texture.as_image_copy(),
        bytes,
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(texture.width() * texel),
            rows_per_image: None,
        },
        texture.size(),
    );
}
