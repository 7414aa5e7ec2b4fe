//! The WGSL sources of every SAO pass, shared by the wgpu node (`sao`) and
//! any other host (an engine's own pipeline cache). Each pass file expects
//! [`COMMON`] (the `Params` uniform block at group 0, binding 0, and the
//! helpers) prepended: [`with_common`]. Override constants (`BENT_NORMALS`,
//! `AXIS`, ...) are documented at the top of each file.

/// The uniform block (`Params`, laid out as [`crate::uniforms::GpuParams`])
/// and the helpers every pass uses.
pub const COMMON: &str = include_str!("../shaders/common.wgsl");
/// Pass 1: hardware depth to camera-space z.
pub const LINEAR_DEPTH: &str = include_str!("../shaders/linear_depth.wgsl");
/// Pass 2: one level of the z pyramid.
pub const MIP_PYRAMID: &str = include_str!("../shaders/mip_pyramid.wgsl");
/// Pass 3: spiral taps and the estimator.
pub const SAMPLE_AO: &str = include_str!("../shaders/sample_ao.wgsl");
/// Pass 3b: temporal accumulation.
pub const TEMPORAL: &str = include_str!("../shaders/temporal.wgsl");
/// Pass 4: one axis of the bilateral blur.
pub const BILATERAL_BLUR: &str = include_str!("../shaders/bilateral_blur.wgsl");
/// Pass 5: the joint bilateral upsample.
pub const UPSAMPLE: &str = include_str!("../shaders/upsample.wgsl");
/// Pass 6: visibility into a compact render target (vertex `vs`, fragment
/// `fs`; needs no [`COMMON`]).
pub const OUTPUT: &str = include_str!("../shaders/output.wgsl");

/// [`COMMON`] followed by a pass's own source.
pub fn with_common(pass: &str) -> String {
    format!("{COMMON}\n{pass}")
}
