//! Reflection for `sao-core`'s settings (a crate without Bevy), so that
//! [`crate::SaoQuality::Custom`] can be edited in an inspector and saved in
//! a scene like the rest of [`crate::Sao`]: field-for-field mirrors of
//! [`SaoSettings`] and its enums, checked against them at compile time by
//! Bevy's `reflect_remote`.

use bevy::reflect::{reflect_remote, std_traits::ReflectDefault};
use sao_core::{Estimator, LayerCombine, Resolution, SaoSettings};

/// The mirror of [`Estimator`].
#[reflect_remote(Estimator)]
#[derive(Debug, Default, PartialEq)]
#[reflect(Debug, Default, PartialEq)]
pub enum EstimatorReflect {
    /// [`Estimator::Paper`].
    Paper,
    /// [`Estimator::Reference`].
    #[default]
    Reference,
    /// [`Estimator::Horizon`].
    Horizon,
}

/// The mirror of [`Resolution`].
#[reflect_remote(Resolution)]
#[derive(Debug, Default, PartialEq)]
#[reflect(Debug, Default, PartialEq)]
pub enum ResolutionReflect {
    /// [`Resolution::Full`].
    #[default]
    Full,
    /// [`Resolution::Half`].
    Half,
    /// [`Resolution::Quarter`].
    Quarter,
}

/// The mirror of [`LayerCombine`].
#[reflect_remote(LayerCombine)]
#[derive(Debug, Default, PartialEq)]
#[reflect(Debug, Default, PartialEq)]
pub enum LayerCombineReflect {
    /// [`LayerCombine::Max`].
    Max,
    /// [`LayerCombine::Sum`].
    #[default]
    Sum,
}

/// The mirror of [`SaoSettings`] (see it for every field's unit and range).
#[reflect_remote(SaoSettings)]
#[derive(Debug, PartialEq)]
#[reflect(Debug, PartialEq)]
#[allow(missing_docs)]
pub struct SaoSettingsReflect {
    pub radius: f32,
    pub samples: u32,
    pub spiral_turns: Option<u32>,
    pub intensity: f32,
    pub bias: f32,
    pub contrast: f32,
    pub epsilon: f32,
    pub log2_q: u32,
    pub max_mip_level: u32,
    pub mip_pyramid: bool,
    #[reflect(remote = EstimatorReflect)]
    pub estimator: Estimator,
    pub blur: bool,
    pub blur_radius: u32,
    pub blur_stride: u32,
    pub edge_sharpness: f32,
    #[reflect(remote = ResolutionReflect)]
    pub resolution: Resolution,
    pub bent_normals: bool,
    pub thickness: Option<f32>,
    pub temporal: Option<u32>,
    pub layer_separation: f32,
    #[reflect(remote = LayerCombineReflect)]
    pub layer_combine: LayerCombine,
}
