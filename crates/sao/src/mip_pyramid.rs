//! Pass 2 (`mip_pyramid.wgsl`). Reads z pyramid level m and writes level
//! m + 1 (R32Float, floor sizes) by the rotated-grid point sample, one
//! dispatch per level, all in one compute pass.

use crate::gpu::{Kernel, Slot};

pub(crate) fn kernel(device: &wgpu::Device) -> Kernel {
    Kernel::new(
        device,
        "sao mip pyramid",
        include_str!("../shaders/mip_pyramid.wgsl"),
        &[
            Slot::Uniform,
            Slot::Texture,
            Slot::Storage(wgpu::TextureFormat::R32Float),
        ],
        &[],
    )
}
