//! Pass 3 (`sample_ao.wgsl`). Reads the z pyramid (all levels) and, in its
//! normal-buffer variants, the engine's normals (view or world space,
//! single-sampled or multisampled and read at sample 0); writes
//! (visibility, blur key) as Rg32Float at the working level and, in its
//! bent-normal variants, the bent normals as Rgba16Float.

use crate::Estimator;
use crate::gpu::{Kernel, Slot, Variants};

const SOURCE: &str = include_str!("../shaders/sample_ao.wgsl");

/// The sampling pass compiled once per (normal source, sum estimator, bent
/// normals, horizon estimator), all sharing one bind-group layout.
pub(crate) struct Sampling(pub Variants);

impl Sampling {
    /// With `multisampled_normals` the normal input is declared
    /// `texture_multisampled_2d<f32>` (read at sample 0); the other variants
    /// are the same.
    pub fn new(device: &wgpu::Device, multisampled_normals: bool) -> Self {
        let (label, normals, source) = if multisampled_normals {
            (
                "sao sampling (multisampled normals)",
                Slot::TextureMultisampled,
                SOURCE.replace(
                    "var normals_in: texture_2d<f32>;",
                    "var normals_in: texture_multisampled_2d<f32>;",
                ),
            )
        } else {
            ("sao sampling", Slot::Texture, SOURCE.to_string())
        };
        Self(Variants::new(
            device,
            label,
            &source,
            &[
                Slot::Uniform,
                Slot::Texture,
                normals,
                Slot::Storage(wgpu::TextureFormat::Rg32Float),
                Slot::Storage(wgpu::TextureFormat::Rgba16Float),
            ],
            &[],
            &["USE_NORMAL_BUFFER", "ESTIMATOR", "BENT_NORMALS", "HORIZON"],
        ))
    }

    /// The variant for a normal source, estimator and bent-normal output.
    pub fn kernel(&self, normals: bool, estimator: Estimator, bent: bool) -> &Kernel {
        self.0.get(&[
            normals,
            estimator == Estimator::Reference,
            bent,
            estimator == Estimator::Horizon,
        ])
    }
}
