//! Pass 4 (`bilateral_blur.wgsl`). Reads (visibility, key) Rg32Float at the
//! working level and writes the same format blurred along one axis, key
//! passed through; horizontal then vertical. Its bent-normal variants also
//! read and write Rgba16Float bent normals with the same weights.

use crate::gpu::{Slot, Variants};

/// The horizontal and the vertical kernel, each with and without bent normals
/// (`get(&[bent])`).
pub(crate) fn kernels(device: &wgpu::Device) -> [Variants; 2] {
    [0u32, 1].map(|axis| {
        Variants::new(
            device,
            if axis == 0 {
                "sao blur horizontal"
            } else {
                "sao blur vertical"
            },
            include_str!("../shaders/bilateral_blur.wgsl"),
            &[
                Slot::Uniform,
                Slot::Texture,
                Slot::Storage(wgpu::TextureFormat::Rg32Float),
                Slot::Texture,
                Slot::Storage(wgpu::TextureFormat::Rgba16Float),
            ],
            &[("AXIS", f64::from(axis))],
            &["BENT_NORMALS"],
        )
    })
}
