//! Pass 1 (`linear_depth.wgsl`). Reads the engine's depth texture (any
//! supported depth format, depth aspect) and writes camera-space z as
//! R32Float into mip 0 of the z pyramid; sky pixels get a finite sentinel.

use crate::gpu::{Kernel, Slot};

pub(crate) fn kernel(device: &wgpu::Device) -> Kernel {
    Kernel::new(
        device,
        "sao linear depth",
        include_str!("../shaders/linear_depth.wgsl"),
        &[
            Slot::Uniform,
            Slot::Depth,
            Slot::Storage(wgpu::TextureFormat::R32Float),
        ],
        &[],
    )
}
