//! Pass 3 (`sample_ao.wgsl`). Reads the z pyramid (all levels) and, in its
//! normal-buffer variant, the engine's view-space normals; writes
//! (visibility, blur key) as Rg32Float.

use crate::gpu::{Kernel, Slot};

/// The two variants: normals reconstructed from depth, or read from a buffer.
pub(crate) fn kernels(device: &wgpu::Device) -> [Kernel; 2] {
    [false, true].map(|normals| {
        Kernel::new(
            device,
            if normals { "sao sampling (normal buffer)" } else { "sao sampling" },
            include_str!("../shaders/sample_ao.wgsl"),
            &[
                Slot::Uniform,
                Slot::Texture,
                Slot::Texture,
                Slot::Storage(wgpu::TextureFormat::Rg32Float),
            ],
            &[("USE_NORMAL_BUFFER", if normals { 1.0 } else { 0.0 })],
        )
    })
}
