//! Pass 3 (`sample_ao.wgsl`). Reads the z pyramid (all levels) and, in its
//! normal-buffer variants, the engine's normals (view or world space,
//! single-sampled or multisampled and read at sample 0); writes
//! (visibility, blur key) as Rg32Float at the working level (into the
//! temporal pass's scratch target when temporal accumulation is on) and, in
//! its bent-normal variants, the bent normals as Rgba16Float.

use crate::gpu::{Slot, Variants, captured};
use crate::targets::Resources;
use crate::{Estimator, SaoError};

const FLAGS: [&str; 4] = ["USE_NORMAL_BUFFER", "ESTIMATOR", "BENT_NORMALS", "HORIZON"];

/// The sampling pass compiled once per (normal source, sum estimator, bent
/// normals, horizon estimator), all sharing one bind-group layout; the
/// variants for multisampled normal buffers are compiled on the first
/// `prepare` that is given one ([`Self::support`]).
pub(crate) struct SampleAo {
    single: Variants,
    multisampled: Option<Variants>,
}

/// The pass bound to one pyramid, normal input and output chain.
pub(crate) struct Bound {
    group: wgpu::BindGroup,
    normals: bool,
    multisampled_normals: bool,
    bent: bool,
    /// One invocation per 2x2 quad of the working size.
    size: (u32, u32),
}

/// With `multisampled_normals` the normal input is declared
/// `texture_multisampled_2d<f32>` (read at sample 0); the rest is the same.
fn variants(device: &wgpu::Device, multisampled_normals: bool) -> Variants {
    let (label, normals) = if multisampled_normals {
        (
            "sao sampling (multisampled normals)",
            Slot::TextureMultisampled,
        )
    } else {
        ("sao sampling", Slot::Texture)
    };
    let source = sao_core::shaders::sample_ao(multisampled_normals);
    Variants::new(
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
        &FLAGS,
    )
}

impl SampleAo {
    pub fn new(device: &wgpu::Device) -> Self {
        Self {
            single: variants(device, false),
            multisampled: None,
        }
    }

    /// Compiles the multisampled-normal variants (inside error scopes) when
    /// `normals` is multisampled and they are not built yet.
    pub fn support(
        &mut self,
        device: &wgpu::Device,
        normals: Option<&wgpu::Texture>,
    ) -> Result<(), SaoError> {
        if normals.is_some_and(|n| n.sample_count() > 1) && self.multisampled.is_none() {
            self.multisampled = Some(captured(device, || variants(device, true))?);
        }
        Ok(())
    }

    /// The variants for single-sampled or multisampled normals (the latter
    /// built by [`Self::support`] before any bind group needs them).
    fn variants(&self, multisampled_normals: bool) -> &Variants {
        match (multisampled_normals, &self.multisampled) {
            (true, Some(ms)) => ms,
            _ => &self.single,
        }
    }

    /// Binds the pyramid, `normals` (or the stand-in) and the chain's first
    /// targets: `ao.work[0]`, or the scratch `ao.work[1]` the temporal pass
    /// reads when there is a history.
    pub fn bind(&self, r: &Resources<'_>, normals: Option<&wgpu::Texture>) -> Bound {
        use wgpu::BindingResource as R;
        let t = r.targets;
        let normal_view = normals.map(|n| n.create_view(&Default::default()));
        let multisampled_normals = normals.is_some_and(|n| n.sample_count() > 1);
        let raw = usize::from(t.history.is_some());
        let group = self.variants(multisampled_normals).bind(
            r.device,
            &[
                r.uniform(),
                R::TextureView(&t.pyramid_view),
                R::TextureView(normal_view.as_ref().unwrap_or(r.unused_texture)),
                R::TextureView(&t.ao.work[raw].view),
                r.bent_write(0),
            ],
        );
        let (w, h) = t.shape.work;
        Bound {
            group,
            normals: normals.is_some(),
            multisampled_normals,
            bent: t.shape.bent,
            size: (w.div_ceil(2), h.div_ceil(2)),
        }
    }

    /// The variant for the bound inputs and `estimator`.
    pub fn dispatch(&self, pass: &mut wgpu::ComputePass<'_>, b: &Bound, estimator: Estimator) {
        self.variants(b.multisampled_normals)
            .get(&[
                b.normals,
                estimator == Estimator::Reference,
                b.bent,
                estimator == Estimator::Horizon,
            ])
            .dispatch(pass, &b.group, b.size.0, b.size.1);
    }
}
