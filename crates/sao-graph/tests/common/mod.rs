//! Shared by the GPU tests and the example: one device per test binary whose
//! validation errors panic, texture readback, and a frame of a procedural scene.
#![allow(dead_code)]

use std::sync::OnceLock;

pub use sao_testkit::Gpu;

/// The device every test in a binary shares (sao-testkit's headless device:
/// validation errors panic; no adapter fails with the lavapipe install line).
pub fn gpu() -> &'static Gpu {
    static GPU: OnceLock<Gpu> = OnceLock::new();
    GPU.get_or_init(Gpu::expect)
}

/// Copies a whole single-level texture and returns its texels tightly packed.
pub fn read_bytes(gpu: &Gpu, texture: &wgpu::Texture) -> Vec<u8> {
    let bpp = texture
        .format()
        .block_copy_size(None)
        .expect("a colour format");
    gpu.read_texture(texture, 0, bpp)
}

/// A float texture as f32 channels (Rg32Float, R32Float, Rgba16Float).
pub fn read_floats(gpu: &Gpu, texture: &wgpu::Texture) -> Vec<f32> {
    let bytes = read_bytes(gpu, texture);
    match texture.format() {
        wgpu::TextureFormat::Rgba16Float => bytemuck::pod_collect_to_vec::<u8, u16>(&bytes)
            .into_iter()
            .map(sao_testkit::f16_to_f32)
            .collect(),
        _ => bytemuck::pod_collect_to_vec(&bytes),
    }
}

/// The camera the graph tests render with: reversed-Z, infinite far plane.
pub fn camera(view: &sao_scene::View) -> sao::SaoCamera {
    sao::SaoCamera::perspective(
        view.fov_y,
        view.near,
        f64::INFINITY,
        sao::DepthConvention::ReversedZ,
    )
}
