#![doc = include_str!("../README.md")]

mod budget;
mod camera;
mod settings;
/// The glam version of this crate's matrices (`SaoCamera`, [`temporal`]),
/// for hosts that use another one.
pub use glam;
pub mod shaders;
pub mod temporal;
pub mod uniforms;

pub use budget::{
    BudgetRung, LADDER, MIN_STILL_SAMPLES, PRIOR_MS_PER_MEGAPIXEL, PriorCosts, SaoBudget,
};
pub use camera::{CameraConstants, DepthConvention, Projection, SaoCamera};
pub use settings::{
    AUTHORS, CALIBRATED, CALIBRATED_HORIZON, CALIBRATED_TWO_LAYER, Calibration, Estimator,
    LayerCombine, Quality, Resolution, SaoSettings, TwoLayerCalibration, spiral_turns_for,
};

/// How the sampling pass rotates each pixel's spiral of taps and assigns
/// pixels to GPU invocations. Both estimate the same integral; they differ
/// in which pixels share a rotation, so in memory access and in the
/// pattern of the residual noise.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum SamplingPattern {
    /// The reference's per-pixel hash rotates each pixel's spiral; lanes
    /// take neighbouring pixels, whose taps scatter over the image.
    #[default]
    Hashed,
    /// Deinterleaved sampling (Bavoil 2014): the rotation comes from the
    /// pixel's place in a 4x4 block (16 rotations, a 2x2 quad's four a
    /// quarter turn apart), and invocations are grouped so the lanes of a
    /// workgroup share one rotation: each tap reads neighbouring texels of
    /// one pyramid level. A cache-locality layout for GPUs; on llvmpipe it
    /// is no faster (the repository's docs/cost.md).
    Deinterleaved,
}

/// A settings field, budget or camera out of its documented range. `sao`
/// turns it into the same-named variant of its `SaoError`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SettingsError {
    /// A settings field is out of its documented range (or NaN / infinite).
    #[error("setting `{name}` = {value} is out of range (valid: {valid})")]
    InvalidSetting {
        /// The field's name in [`SaoSettings`] (or `budget_ms`).
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// The documented valid range.
        valid: &'static str,
    },
    /// The camera is unusable (near <= 0, far <= near, non-finite values...).
    #[error("invalid camera: {reason}")]
    InvalidCamera {
        /// What is wrong with it.
        reason: &'static str,
    },
}

/// How finely the depth buffer stores depth, for the sampling pass's
/// quantisation-aware bias ([`uniforms::depth_error_model`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DepthPrecision {
    /// 16-bit unorm (Depth16Unorm).
    Unorm16,
    /// 24-bit unorm (Depth24Plus, Depth24PlusStencil8).
    Unorm24,
    /// 32-bit float (Depth32Float, Depth32FloatStencil8).
    Float32,
}

/// How a normal texture stores components in [-1, 1].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum NormalEncoding {
    /// Stored as is (float or snorm formats).
    #[default]
    Signed,
    /// Stored as `n * 0.5 + 0.5` (unorm formats).
    Unorm,
}

/// One of the node's passes, in recording order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SaoPass {
    /// Hardware depth to camera-space z.
    LinearDepth = 0,
    /// The z mip pyramid (skipped when no tap needs a mip above 0).
    MipPyramid = 1,
    /// Spiral sampling and the estimator.
    Sampling = 2,
    /// Horizontal bilateral blur (skipped when blur is off).
    BlurHorizontal = 3,
    /// Vertical bilateral blur (skipped when blur is off).
    BlurVertical = 4,
    /// Joint bilateral upsample to full resolution (only at half or quarter
    /// [`Resolution`]).
    Upsample = 5,
    /// Visibility copied into the compact output (only with an
    /// `sao::SaoDescriptor::output` other than R32Float); a render pass.
    Output = 6,
}

impl SaoPass {
    /// Every pass, in recording order.
    pub const ALL: [SaoPass; 7] = [
        Self::LinearDepth,
        Self::MipPyramid,
        Self::Sampling,
        Self::BlurHorizontal,
        Self::BlurVertical,
        Self::Upsample,
        Self::Output,
    ];

    /// The debug label its compute pass carries.
    pub fn label(self) -> &'static str {
        match self {
            Self::LinearDepth => "sao linear depth",
            Self::MipPyramid => "sao mip pyramid",
            Self::Sampling => "sao sampling",
            Self::BlurHorizontal => "sao blur horizontal",
            Self::BlurVertical => "sao blur vertical",
            Self::Upsample => "sao upsample",
            Self::Output => "sao output",
        }
    }
}

/// GPU time of each pass of one frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SaoTimings {
    /// Which frame: the node's count of recorded frames with timestamps,
    /// from 0 (`sao::SaoNode::read_timings` returns the latest finished).
    pub frame: u64,
    /// (pass, milliseconds), in recording order.
    pub passes: Vec<(SaoPass, f64)>,
}

impl SaoTimings {
    /// Sum of the passes, milliseconds.
    pub fn total_ms(&self) -> f64 {
        self.passes.iter().map(|p| p.1).sum()
    }
}
