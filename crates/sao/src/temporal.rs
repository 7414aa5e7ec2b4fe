//! Pass 3b (`temporal.wgsl`), only with [`crate::SaoSettings::temporal`].
//! Reads this frame's raw (visibility, key) Rg32Float, the z pyramid's
//! working level and the previous frame's history (Rgba32Float: visibility,
//! key, frame count, camera-space z) and, in its motion-vector variant, the
//! engine's per-pixel motion (full resolution); writes the accumulated
//! (visibility, key) Rg32Float the blur reads, and the next history.

use crate::gpu::{Slot, Variants};
use crate::targets::Resources;

/// The history's format: (visibility, key, frame count, camera-space z).
pub(crate) const HISTORY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;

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
                Slot::Texture,
                Slot::Storage(wgpu::TextureFormat::Rg32Float),
                Slot::Storage(HISTORY_FORMAT),
                Slot::Texture,
            ],
            &[],
            &["MOTION_VECTORS"],
        ))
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
        self.0
            .get(&[b.motion])
            .dispatch(pass, &b.groups[parity & 1], b.size.0, b.size.1);
    }
}

/// The spiral's rotation (turns) and radius shift (in alpha units) for the
/// `frame`-th accumulated frame: the R2 low-discrepancy sequence (Roberts
/// 2018), so any run of consecutive frames covers rotations and radii evenly;
/// frame 0 is the unrotated spiral.
pub(crate) fn frame_offsets(frame: u64, samples: u32) -> (f64, f64) {
    const A1: f64 = 0.754_877_666_246_692_8; // 1 / g, g the plastic number
    const A2: f64 = 0.569_840_290_998_053_3; // 1 / g^2
    let k = (frame % (1 << 24)) as f64;
    let rotation = (k * A1).fract();
    let shift = ((k * A2).fract() - 0.5) / f64::from(samples.max(1));
    if frame == 0 {
        (0.0, 0.0)
    } else {
        (rotation, shift)
    }
}
