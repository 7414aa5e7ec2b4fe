#![doc = include_str!("../README.md")]
//!
//! # API
//!
//! Passes (each a module named after its WGSL file, all compute):
//! 1. [`SaoPass::LinearDepth`]: hardware depth to camera-space z (mip 0).
//! 2. [`SaoPass::MipPyramid`]: rotated-grid point-sampled z mips.
//! 3. [`SaoPass::Sampling`]: spiral taps, the estimator, 2x2 smoothing and,
//!    only with [`SaoSettings::temporal`], temporal accumulation fused in:
//!    each texel's reprojected history averaged with this frame's taps
//!    (camera from [`SaoNode::set_world_to_view`]).
//! 4. [`SaoPass::BlurHorizontal`], [`SaoPass::BlurVertical`]: bilateral reconstruction.
//! 5. [`SaoPass::Upsample`]: joint bilateral upsample, only when sampling ran
//!    at half or quarter [`Resolution`].
//! 6. [`SaoPass::Output`]: visibility into an R16Float or R8Unorm
//!    texture, only with a compact [`SaoDescriptor::output`].
//!
//! Optional: bent normals ([`SaoSettings::bent_normals`]), accumulated by the
//! sampling pass, blurred with the same weights, read from
//! [`SaoNode::bent_normals`]; a second depth layer
//! ([`SaoInputs::second_layer`]), whose hidden surfaces every tap also counts
//! (the linear-depth and pyramid passes then build its pyramid too).
//!
//! Scaling down: [`SaoSettings::resolution`] runs sampling and the blur at
//! half or quarter resolution with a depth-aware upsample; [`SaoBudget`]
//! picks the resolution and sample count each frame from measured per-pass
//! times to stay under a GPU time budget.
//!
//! To schedule it in your own render graph: it reads the depth texture (and the
//! optional normal texture) you pass to `prepare`, writes only its own textures,
//! and `encode` may be called into any encoder after your depth prepass and
//! before the pass that reads [`SaoNode::output`].

mod bilateral_blur;
mod error;
mod gpu;
mod linear_depth;
mod mip_pyramid;
mod node;
mod output;
mod sample_ao;
mod targets;
mod timing;
mod upsample;

pub use error::SaoError;
pub use node::{DeviceLossFlag, SaoNode};
/// The engine-independent half (settings, camera, budget, uniform layout,
/// WGSL sources), also usable without wgpu.
pub use sao_core;
pub use sao_core::{
    AUTHORS, BudgetRung, CALIBRATED, CALIBRATED_HORIZON, CALIBRATED_TWO_LAYER, Calibration,
    DepthConvention, Estimator, LADDER, LayerCombine, MIN_STILL_SAMPLES, NormalEncoding,
    PRIOR_MS_PER_MEGAPIXEL, PriorCosts, Projection, Quality, Resolution, SamplingPattern,
    SaoBudget, SaoCamera, SaoPass, SaoSettings, SaoTimings, SettingsError, TwoLayerCalibration,
    spiral_turns_for,
};
pub use timing::{GpuTimer, TIMER_FRAMES_IN_FLIGHT};

/// Options fixed when the node is built.
#[derive(Clone, Copy, Debug, Default)]
pub struct SaoDescriptor {
    /// Write a GPU timestamp at the start and end of every pass (read with
    /// [`SaoNode::read_timings`]). Needs `Features::TIMESTAMP_QUERY` on the
    /// device. Default false.
    pub timestamps: bool,
    /// The format of [`SaoNode::output`]. Default [`SaoOutputFormat::R32Float`].
    pub output: SaoOutputFormat,
    /// How the sampling pass rotates each pixel's spiral and maps pixels to
    /// GPU lanes. Default [`SamplingPattern::Hashed`].
    pub sampling: SamplingPattern,
}

/// The [`SamplingPattern`] to use on an adapter of this type:
/// [`SamplingPattern::Hashed`] on every type until a measurement on that
/// type says otherwise (on llvmpipe, `DeviceType::Cpu`, the deinterleaved
/// layout is measured no faster; no GPU has measured it yet).
pub fn sampling_pattern_for(device_type: wgpu::DeviceType) -> SamplingPattern {
    match device_type {
        wgpu::DeviceType::Cpu
        | wgpu::DeviceType::DiscreteGpu
        | wgpu::DeviceType::IntegratedGpu
        | wgpu::DeviceType::VirtualGpu
        | wgpu::DeviceType::Other => SamplingPattern::Hashed,
    }
}

/// The format of the node's output texture.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum SaoOutputFormat {
    /// Visibility in `.r`, 4 bytes a pixel; not filterable without
    /// `Features::FLOAT32_FILTERABLE` (read with `textureLoad`). The chain's
    /// own last target: no extra pass, no extra memory.
    #[default]
    R32Float,
    /// Visibility alone, filterable, 2 bytes a pixel: written by one more
    /// pass ([`SaoPass::Output`]) from the R32Float result, which the node
    /// still holds. Within 2.5e-4 of the R32Float value below 0.5 and
    /// 4.9e-4 above (f16 rounding); sky and open ground exactly 1.
    R16Float,
    /// Visibility alone, filterable, 1 byte a pixel, quantised to 1/255
    /// (within 0.002); like `R16Float` otherwise.
    R8Unorm,
}

impl SaoOutputFormat {
    /// The texture format of [`SaoNode::output`].
    pub fn format(self) -> wgpu::TextureFormat {
        match self {
            Self::R32Float => wgpu::TextureFormat::R32Float,
            Self::R16Float => wgpu::TextureFormat::R16Float,
            Self::R8Unorm => wgpu::TextureFormat::R8Unorm,
        }
    }
}

/// The textures one frame's AO is computed from.
#[derive(Clone, Copy, Debug)]
pub struct SaoInputs<'a> {
    /// The engine's depth buffer: Depth16Unorm, Depth24Plus,
    /// Depth24PlusStencil8, Depth32Float or Depth32FloatStencil8, with
    /// `TEXTURE_BINDING` usage. Its size is the output's. Multisampled depth
    /// (any sample count) is read at sample 0, so an MSAA prepass needs no
    /// resolve; the result matches a single-sampled prepass away from
    /// silhouettes, where sample 0 may see the other side of the edge.
    pub depth: &'a wgpu::Texture,
    /// Optional normals (same size as `depth`, a float-sampleable color
    /// format such as Rgba16Float, Rgba8Unorm or Rgb10a2Unorm,
    /// `TEXTURE_BINDING`; multisampled ones are read at sample 0), in view
    /// or world space ([`NormalInput::space`]).
    /// `None`: normals are reconstructed from depth.
    pub normals: Option<NormalInput<'a>>,
    /// Optional second depth layer: per pixel, the nearest surface whose view
    /// depth is at least [`SaoSettings::layer_separation_world`] behind the
    /// first layer's, cleared to the far value (1, or 0 with reversed-Z)
    /// where there is none. Same size, format, sample count (read at sample
    /// 0) and depth convention as `depth`, `TEXTURE_BINDING`. Each tap then
    /// also counts the hidden surface behind it
    /// ([`SaoSettings::layer_combine`]), which the first layer alone cannot
    /// see (organs inside organs, the underside of a floating slab). `None`:
    /// the one-layer node, no extra target or pass. Not the depth texture
    /// itself: with [`crate::LayerCombine::Sum`] every occluder would count
    /// twice. An engine
    /// renders it with a peel pass: its opaque geometry again, two-sided,
    /// into a second depth target, discarding every fragment whose view
    /// depth is less than the first layer's (read at the same pixel) plus Δ;
    /// see the crate README.
    pub second_layer: Option<&'a wgpu::Texture>,
}

/// Per-pixel motion for temporal accumulation (see
/// [`SaoNode::set_motion_vectors`]), so moving objects reproject their own
/// history instead of ghosting.
#[derive(Clone, Copy, Debug)]
pub struct MotionInput<'a> {
    /// The motion texture: the depth input's size, single-sampled, a
    /// float-sampleable color format with at least two channels (Bevy's
    /// motion-vector prepass is Rg16Float), `TEXTURE_BINDING`.
    pub texture: &'a wgpu::Texture,
    /// How `.xy` maps to the previous frame: previous uv = uv - `.xy` x
    /// `scale`, uv in [0, 1] with y down (wgpu's texture coordinates).
    /// `[1.0, 1.0]` for motion stored as current uv - previous uv (Bevy's
    /// convention); `[1 / width, 1 / height]` for motion in pixels; `[0.5,
    /// -0.5]` for motion in NDC. Finite values.
    pub scale: [f32; 2],
}

/// A normal buffer and how its texels encode a unit vector.
#[derive(Clone, Copy, Debug)]
pub struct NormalInput<'a> {
    /// The normal texture (xyz = a normal in [`Self::space`], need not be
    /// unit length).
    pub texture: &'a wgpu::Texture,
    /// How xyz maps to [-1, 1].
    pub encoding: NormalEncoding,
    /// The space the normals are in.
    pub space: NormalSpace,
}

/// The space a normal texture's vectors are in.
///
/// Bevy's normal prepass, for instance, is `World` with
/// [`NormalEncoding::Unorm`] in Rgb10a2Unorm.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum NormalSpace {
    /// Camera space (right-handed, looking down -z), as the node works in.
    #[default]
    View,
    /// World space: rotated into view space with the transform given by
    /// [`SaoNode::set_world_to_view`], which is then needed before every
    /// `prepare` ([`SaoError::InvalidCamera`] without it).
    World,
}
