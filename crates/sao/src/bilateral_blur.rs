//! Pass 4 (`bilateral_blur.wgsl`). Reads visibility (R32Float) and the z
//! pyramid's working level (each tap's depth key) and writes visibility
//! blurred along one axis; horizontal (`work[0]` to `work[1]`) then vertical (back
//! to `work[0]`). Its bent-normal variants also read and write Rgba16Float
//! bent normals with the same weights.

use crate::SaoError;
use crate::gpu::{Slot, Variants};
use crate::targets::{AO_FORMAT, BENT_FORMAT, Resources};

const SOURCE: &str = sao_core::shaders::BILATERAL_BLUR;
const LABELS: [&str; 2] = ["sao blur horizontal", "sao blur vertical"];
const FLAGS: [&str; 1] = ["BENT_NORMALS"];

/// The horizontal and the vertical kernel, each with and without bent normals
/// (`get(&[bent])`, the bent-normal one compiled by `ensure` when first
/// needed), compiled for one blur radius: the tap loop has a
/// constant trip count, which llvmpipe runs about 30% faster than a loop
/// bounded by a uniform (53.9 -> 38.5 ms a pass at 1080p, R = 2).
pub(crate) struct Blur {
    kernels: [Variants; 2],
    radius: u32,
}

/// Both axes bound to the working pair.
pub(crate) struct Bound {
    groups: [wgpu::BindGroup; 2],
    bent: bool,
    size: (u32, u32),
}

impl Blur {
    pub fn new(device: &wgpu::Device, radius: u32) -> Self {
        let kernels = [0u32, 1].map(|axis| {
            Variants::new(
                device,
                LABELS[axis as usize],
                SOURCE,
                &[
                    Slot::Uniform,
                    Slot::Texture,
                    Slot::Storage(AO_FORMAT),
                    Slot::Texture,
                    Slot::Storage(BENT_FORMAT),
                    Slot::Texture,
                ],
                &constants(axis, radius),
                &FLAGS,
            )
        });
        Self { kernels, radius }
    }

    /// The kernels compiled for another radius (a settings change, in
    /// `prepare`), or None when the radius is this one's; the bind-group
    /// layout stays, so existing bind groups remain valid with them.
    pub fn with_radius(&self, device: &wgpu::Device, radius: u32) -> Option<Self> {
        if radius == self.radius {
            return None;
        }
        let kernels = [0usize, 1]
            .map(|axis| self.kernels[axis].with_base(device, &constants(axis as u32, radius)));
        Some(Self { kernels, radius })
    }

    /// Compiles (inside error scopes) both axes' variant with or without
    /// bent normals, unless built.
    pub fn ensure(&mut self, device: &wgpu::Device, bent: bool) -> Result<(), SaoError> {
        for kernels in &mut self.kernels {
            kernels.ensure(device, &[bent])?;
        }
        Ok(())
    }

    /// Binds axis 0 from `work[0]` to `work[1]` and axis 1 back.
    pub fn bind(&self, r: &Resources<'_>) -> Bound {
        use wgpu::BindingResource as R;
        let t = r.targets;
        let groups = [(0, 1), (1, 0)].map(|(src, dst)| {
            self.kernels[src].bind(
                r.device,
                &[
                    r.uniform(),
                    R::TextureView(&t.ao.work[src].view),
                    R::TextureView(&t.ao.work[dst].view),
                    r.bent_read(src),
                    r.bent_write(dst),
                    R::TextureView(&t.levels[t.shape.level as usize]),
                ],
            )
        });
        Bound {
            groups,
            bent: t.shape.bent,
            size: t.shape.work,
        }
    }

    /// One axis (0 horizontal, 1 vertical), one invocation per working pixel.
    pub fn dispatch(&self, pass: &mut wgpu::ComputePass<'_>, b: &Bound, axis: usize) {
        let kernel = self.kernels[axis].get(&[b.bent]);
        debug_assert!(
            kernel.is_some(),
            "prepare compiles every variant encode runs"
        );
        if let Some(kernel) = kernel {
            kernel.dispatch(pass, &b.groups[axis], b.size.0, b.size.1);
        }
    }
}

fn constants(axis: u32, radius: u32) -> [(&'static str, f64); 2] {
    [
        ("AXIS", f64::from(axis)),
        ("BLUR_RADIUS", f64::from(radius)),
    ]
}
