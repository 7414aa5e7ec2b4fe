//! Pass 5 (`upsample.wgsl`), half and quarter resolution only. Reads mip 0
//! and the working level of the z pyramid, the working visibility and, in
//! its bent-normal variant, the working bent normals; writes the
//! full-resolution R32Float output (and Rgba16Float bent normals) by a joint
//! bilateral (depth-aware) upsample.

use crate::SaoError;
use crate::gpu::{Slot, Variants};
use crate::targets::{AO_FORMAT, BENT_FORMAT, Resources};

/// The pass with and without bent normals (`get(&[bent])`).
pub(crate) struct Upsample(Variants);

/// The pass bound to the working and full-resolution targets.
pub(crate) struct Bound {
    group: wgpu::BindGroup,
    bent: bool,
    size: (u32, u32),
}

impl Upsample {
    pub fn new(device: &wgpu::Device) -> Self {
        Self(Variants::new(
            device,
            "sao upsample",
            sao_core::shaders::UPSAMPLE,
            &[
                Slot::Uniform,
                Slot::Texture,
                Slot::Texture,
                Slot::Texture,
                Slot::Storage(AO_FORMAT),
                Slot::Storage(BENT_FORMAT),
            ],
            &[],
            &["BENT_NORMALS"],
        ))
    }

    /// Compiles (inside error scopes) the variant with or without bent
    /// normals, unless built.
    pub fn ensure(&mut self, device: &wgpu::Device, bent: bool) -> Result<(), SaoError> {
        self.0.ensure(device, &[bent])
    }

    /// None at full resolution (no full-resolution target to write).
    pub fn bind(&self, r: &Resources<'_>) -> Option<Bound> {
        use wgpu::BindingResource as R;
        let t = r.targets;
        let full = t.ao.full.as_ref()?;
        let bent_full = t.bent.as_ref().and_then(|c| c.full.as_ref());
        let group = self.0.bind(
            r.device,
            &[
                r.uniform(),
                R::TextureView(&t.pyramid_view),
                R::TextureView(&t.ao.work[0].view),
                r.bent_read(0),
                R::TextureView(&full.view),
                R::TextureView(bent_full.map_or(r.unused_storage, |b| &b.view)),
            ],
        );
        Some(Bound {
            group,
            bent: t.shape.bent,
            size: (t.shape.width, t.shape.height),
        })
    }

    /// One invocation per full-resolution pixel.
    pub fn dispatch(&self, pass: &mut wgpu::ComputePass<'_>, b: &Bound) {
        let kernel = self.0.get(&[b.bent]);
        debug_assert!(
            kernel.is_some(),
            "prepare compiles every variant encode runs"
        );
        if let Some(kernel) = kernel {
            kernel.dispatch(pass, &b.group, b.size.0, b.size.1);
        }
    }
}
