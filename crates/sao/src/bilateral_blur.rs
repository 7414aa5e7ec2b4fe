//! Pass 4 (`bilateral_blur.wgsl`). Reads (visibility, key) Rg32Float and
//! writes the same format blurred along one axis, key passed through;
//! horizontal then vertical.

use crate::gpu::{Kernel, Slot};

/// The horizontal and the vertical kernel.
pub(crate) fn kernels(device: &wgpu::Device) -> [Kernel; 2] {
    [0u32, 1].map(|axis| {
        Kernel::new(
            device,
            if axis == 0 { "sao blur horizontal" } else { "sao blur vertical" },
            include_str!("../shaders/bilateral_blur.wgsl"),
            &[Slot::Uniform, Slot::Texture, Slot::Storage(wgpu::TextureFormat::Rg32Float)],
            &[("AXIS", f64::from(axis))],
        )
    })
}
