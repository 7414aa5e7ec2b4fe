//! Pass 4 (`bilateral_blur.wgsl`). Reads (visibility, key) Rg32Float at the
//! working level and writes the same format blurred along one axis, key
//! passed through; horizontal then vertical, in runs staged through workgroup
//! memory. Its bent-normal variants also read and write Rgba16Float bent
//! normals with the same weights.

use crate::gpu::{Slot, Variants};

/// Workgroup shapes: 64 x 1 runs horizontally, 8 columns of 32 vertically
/// (rows of 8 adjacent texels load well on SIMD CPUs and GPUs alike).
const HORIZONTAL: [(&str, f64); 5] = [
    ("AXIS", 0.0),
    ("RUN", 64.0),
    ("CROSS", 1.0),
    ("WG_X", 64.0),
    ("WG_Y", 1.0),
];
const VERTICAL: [(&str, f64); 5] = [
    ("AXIS", 1.0),
    ("RUN", 32.0),
    ("CROSS", 8.0),
    ("WG_X", 8.0),
    ("WG_Y", 32.0),
];
/// Pixels one workgroup covers along each axis, per pass.
pub(crate) const GROUP: [(u32, u32); 2] = [(64, 1), (8, 32)];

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
            if axis == 0 { &HORIZONTAL } else { &VERTICAL },
            &["BENT_NORMALS"],
        )
    })
}
