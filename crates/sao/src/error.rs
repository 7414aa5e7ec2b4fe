//! The crate's one error type.

/// Everything that can go wrong when building or preparing a [`crate::SaoNode`].
/// Nothing in this crate panics on user input; every bad input maps here.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SaoError {
    /// The depth input is 0 pixels in some dimension or larger than the
    /// device's `max_texture_dimension_2d`.
    #[error("input size {width}x{height} is invalid: each side must be 1..={max}")]
    InvalidSize {
        /// Input width in pixels.
        width: u32,
        /// Input height in pixels.
        height: u32,
        /// The device's largest 2D texture side.
        max: u32,
    },
    /// The depth texture's format is not one the linear-depth pass can read.
    #[error(
        "depth format {0:?} is not supported (use Depth16Unorm, Depth24Plus, Depth24PlusStencil8, Depth32Float or Depth32FloatStencil8)"
    )]
    UnsupportedDepthFormat(wgpu::TextureFormat),
    /// The normal texture's format cannot be read as float.
    #[error("normal format {0:?} is not supported (it must be a float-sampleable color format)")]
    UnsupportedNormalFormat(wgpu::TextureFormat),
    /// The motion-vector texture cannot be used: its size differs from the
    /// depth texture's, it is multisampled, its format is not a
    /// float-sampleable color format of at least two channels, or its scale
    /// is not finite.
    #[error("motion vectors unusable: {0}")]
    UnsupportedMotion(String),
    /// An input texture lacks a usage the node needs (always `TEXTURE_BINDING`).
    #[error("the {input} texture lacks usage {missing:?}")]
    MissingUsage {
        /// "depth", "normal" or "motion".
        input: &'static str,
        /// The usages it must also have.
        missing: wgpu::TextureUsages,
    },
    /// An input texture is not a plain 2D texture of one layer: a texture
    /// array (a multiview target is one), a cube, a 1D or a 3D texture.
    #[error("the {input} texture is {found}; only a 2D texture with one layer is supported")]
    UnsupportedTexture {
        /// "depth", "normal" or "motion".
        input: &'static str,
        /// What it is instead, e.g. "a texture array of 2 layers".
        found: String,
    },
    /// wgpu reported a validation or internal error while `prepare` created
    /// targets or bind groups (an input texture from another device, or one
    /// already destroyed, for instance). Nothing was replaced: the node keeps
    /// its last good frame and works again on the next valid `prepare`.
    #[error("wgpu rejected the node's resources: {0}")]
    Wgpu(String),
    /// The device ran out of memory while `prepare` allocated targets. As
    /// with [`SaoError::Wgpu`], nothing was replaced.
    #[error("out of GPU memory while allocating the node's targets: {0}")]
    OutOfMemory(String),
    /// The device was lost (reported through [`crate::DeviceLossFlag`]):
    /// every later `prepare` fails with this. Create a new device and node.
    #[error("the device was lost: {0}")]
    DeviceLost(String),
    /// The second depth layer differs from the first in size, format or
    /// sample count: `what` names the property, `depth` and `second` give
    /// each texture's value.
    #[error("second depth layer's {what} is {second}, the depth's is {depth}: they must match")]
    SecondLayerMismatch {
        /// "size", "format" or "sample count".
        what: &'static str,
        /// The depth texture's value.
        depth: String,
        /// The second layer's value.
        second: String,
    },
    /// The normal texture's size differs from the depth texture's.
    #[error("normal texture is {normal:?}, depth is {depth:?}: they must match")]
    SizeMismatch {
        /// Depth size (width, height).
        depth: (u32, u32),
        /// Normal size (width, height).
        normal: (u32, u32),
    },
    /// A settings field is out of its documented range (or NaN / infinite).
    #[error("setting `{name}` = {value} is out of range (valid: {valid})")]
    InvalidSetting {
        /// The field's name in [`crate::SaoSettings`].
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
    /// The adapter or device lacks something the node needs.
    #[error("unsupported adapter or device: {0}")]
    Unsupported(String),
    /// Reading the GPU timestamps back failed.
    #[error("timestamp readback failed: {0}")]
    Readback(String),
}

impl From<sao_core::SettingsError> for SaoError {
    fn from(e: sao_core::SettingsError) -> Self {
        match e {
            sao_core::SettingsError::InvalidSetting { name, value, valid } => {
                Self::InvalidSetting { name, value, valid }
            }
            sao_core::SettingsError::InvalidCamera { reason } => Self::InvalidCamera { reason },
            // SettingsError is non_exhaustive; any later variant keeps its text.
            other => Self::Unsupported(other.to_string()),
        }
    }
}
