//! Pass 5 (`upsample.wgsl`), half and quarter resolution only. Reads mip 0
//! and the working level of the z pyramid, the working (visibility, key) and,
//! in its bent-normal variant, the working bent normals; writes the
//! full-resolution Rg32Float output (and Rgba16Float bent normals) by a joint
//! bilateral (depth-aware) upsample.

use crate::gpu::{Slot, Variants};

/// The pass with and without bent normals (`get(&[bent])`).
pub(crate) fn kernels(device: &wgpu::Device) -> Variants {
    Variants::new(
        device,
        "sao upsample",
        include_str!("../shaders/upsample.wgsl"),
        &[
            Slot::Uniform,
            Slot::Texture,
            Slot::Texture,
            Slot::Texture,
            Slot::Storage(wgpu::TextureFormat::Rg32Float),
            Slot::Storage(wgpu::TextureFormat::Rgba16Float),
        ],
        &[],
        &["BENT_NORMALS"],
    )
}
