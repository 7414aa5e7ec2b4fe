//! Pass 3b (`temporal.wgsl`), only with [`crate::SaoSettings::temporal`].
//! Reads this frame's raw obscurance (R32Float), the z pyramid's
//! working level and the previous frame's history (Rg32Uint: mean
//! obscurance with the frame count in its low bits, camera-space z) and, in
//! its motion-vector variant, the engine's per-pixel motion (full
//! resolution); writes the accumulated visibility (R32Float) the blur
//! reads, and the next history.

use crate::SaoError;
use crate::gpu::{Slot, Variants};
use crate::targets::{AO_FORMAT, HISTORY_FORMAT, Resources};

/// The pass with and without motion vectors (`get(&[motion])`).
pub(crate) struct Temporal(Variants);

/// One bind group per history parity: parity p reads `history[p]` and
/// writes `history[1 - p]`.
pub(crate) struct Bound {
    groups: [wgpu::BindGroup; 2],
    size: (u32, u32),
    motion: bool,
}

impl Temporal {
    pub fn new(device: &wgpu::Device) -> Self {
        Self(Variants::new(
            device,
            "sao temporal",
            sao_core::shaders::TEMPORAL,
            &[
                Slot::Uniform,
                Slot::Texture,
                Slot::Texture,
                Slot::TextureUint,
                Slot::Storage(AO_FORMAT),
                Slot::Storage(HISTORY_FORMAT),
                Slot::Texture,
            ],
            &[],
            &["MOTION_VECTORS"],
        ))
    }

    /// Compiles (inside error scopes) the variant with or without motion
    /// vectors, unless built.
    pub fn ensure(&mut self, device: &wgpu::Device, motion: bool) -> Result<(), SaoError> {
        self.0.ensure(device, &[motion])
    }

    /// Binds the raw result (`ao.work[1]`), the pyramid, both histories,
    /// the accumulated result (`ao.work[0]`) and `motion` (or the stand-in);
    /// None without history targets.
    pub fn bind(&self, r: &Resources<'_>, motion: Option<&wgpu::Texture>) -> Option<Bound> {
        use wgpu::BindingResource as R;
        let t = r.targets;
        let history = t.history.as_ref()?;
        let motion_view = motion.map(|m| m.create_view(&Default::default()));
        let groups = [0, 1].map(|p| {
            self.0.bind(
                r.device,
                &[
                    r.uniform(),
                    R::TextureView(&t.ao.work[1].view),
                    R::TextureView(&t.pyramid_view),
                    R::TextureView(&history[p].view),
                    R::TextureView(&t.ao.work[0].view),
                    R::TextureView(&history[1 - p].view),
                    R::TextureView(motion_view.as_ref().unwrap_or(r.unused_texture)),
                ],
            )
        });
        Some(Bound {
            groups,
            size: t.shape.work,
            motion: motion.is_some(),
        })
    }

    /// One invocation per working pixel, reading history `parity`.
    pub fn dispatch(&self, pass: &mut wgpu::ComputePass<'_>, b: &Bound, parity: usize) {
        let kernel = self.0.get(&[b.motion]);
        debug_assert!(
            kernel.is_some(),
            "prepare compiles every variant encode runs"
        );
        if let Some(kernel) = kernel {
            kernel.dispatch(pass, &b.groups[parity & 1], b.size.0, b.size.1);
        }
    }
}
