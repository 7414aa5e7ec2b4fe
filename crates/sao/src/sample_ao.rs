//! Pass 3 (`sample_ao.wgsl`). Reads the z pyramid (all levels) and, in its
//! normal-buffer variants, the engine's view-space normals; writes
//! (visibility, blur key) as Rg32Float.

use crate::Estimator;
use crate::gpu::{Kernel, Slot};

const SOURCE: &str = include_str!("../shaders/sample_ao.wgsl");

/// The sampling pass compiled once per (normal source, estimator), all
/// sharing one bind-group layout.
pub(crate) struct Sampling {
    variants: Vec<Kernel>,
}

impl Sampling {
    pub fn new(device: &wgpu::Device) -> Self {
        let first = Kernel::new(
            device,
            "sao sampling",
            SOURCE,
            &[
                Slot::Uniform,
                Slot::Texture,
                Slot::Texture,
                Slot::Storage(wgpu::TextureFormat::Rg32Float),
            ],
            &[("USE_NORMAL_BUFFER", 0.0), ("ESTIMATOR", 0.0)],
        );
        // Index normals * 2 + estimator; `first` is (no normal buffer, paper).
        let rest: Vec<Kernel> = [
            (false, Estimator::Reference),
            (true, Estimator::Paper),
            (true, Estimator::Reference),
        ]
        .into_iter()
        .map(|(normals, estimator)| {
            let constants = [
                ("USE_NORMAL_BUFFER", f64::from(u8::from(normals))),
                ("ESTIMATOR", Self::code(estimator)),
            ];
            first.variant(device, "sao sampling", SOURCE, &constants)
        })
        .collect();
        Self {
            variants: std::iter::once(first).chain(rest).collect(),
        }
    }

    fn code(estimator: Estimator) -> f64 {
        match estimator {
            Estimator::Paper => 0.0,
            Estimator::Reference => 1.0,
        }
    }

    /// The variant for a normal source and estimator.
    pub fn kernel(&self, normals: bool, estimator: Estimator) -> &Kernel {
        &self.variants[usize::from(normals) * 2 + Self::code(estimator) as usize]
    }
}
