//! Pass 1 (`linear_depth.wgsl`). Reads the engine's depth texture (any
//! supported depth format, depth aspect; single-sampled, or multisampled and
//! read at sample 0) and writes camera-space z as R32Float into mip 0 of the
//! z pyramid; sky pixels get a finite sentinel.

use crate::gpu::{Kernel, Slot};

const SOURCE: &str = include_str!("../shaders/linear_depth.wgsl");

/// The pass for single-sampled depth, or with `multisampled` for a
/// multisampled depth buffer: the same source with the input declared
/// `texture_depth_multisampled_2d`, where `textureLoad`'s last argument is
/// the sample index (0) instead of the mip level (0).
pub(crate) fn kernel(device: &wgpu::Device, multisampled: bool) -> Kernel {
    let (label, depth, source) = if multisampled {
        (
            "sao linear depth (multisampled)",
            Slot::DepthMultisampled,
            SOURCE.replace("texture_depth_2d", "texture_depth_multisampled_2d"),
        )
    } else {
        ("sao linear depth", Slot::Depth, SOURCE.to_string())
    };
    Kernel::new(
        device,
        label,
        &source,
        &[
            Slot::Uniform,
            depth,
            Slot::Storage(wgpu::TextureFormat::R32Float),
        ],
        &[],
    )
}
