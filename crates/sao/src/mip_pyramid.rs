//! Pass 2 (`mip_pyramid.wgsl`). Reads z pyramid level m and writes level
//! m + 1 (R32Float, floor sizes) by the rotated-grid point sample, one
//! dispatch per level, all in one compute pass; the second layer's pyramid,
//! when there is one, by the same kernel, so a texel of either pyramid holds
//! the same source pixel.

use crate::gpu::{Kernel, Slot};
use crate::targets::{Resources, Z_FORMAT};

pub(crate) struct MipPyramid(Kernel);

/// One bind group and size per level written (1..=max_mip).
pub(crate) struct Bound(Vec<(wgpu::BindGroup, (u32, u32))>);

impl MipPyramid {
    pub fn new(device: &wgpu::Device) -> Self {
        Self(Kernel::new(
            device,
            "sao mip pyramid",
            sao_core::shaders::MIP_PYRAMID,
            &[Slot::Uniform, Slot::Texture, Slot::Storage(Z_FORMAT)],
            &[],
        ))
    }

    /// Binds each pair of consecutive levels of each pyramid.
    pub fn bind(&self, r: &Resources<'_>) -> Bound {
        use wgpu::BindingResource as R;
        let shape = &r.targets.shape;
        let second = r.targets.second.iter().map(|p| &p.levels);
        Bound(
            std::iter::once(&r.targets.levels)
                .chain(second)
                .flat_map(|levels| levels.windows(2).enumerate())
                .map(|(m, pair)| {
                    let group = self.0.bind(
                        r.device,
                        &[
                            r.uniform(),
                            R::TextureView(&pair[0]),
                            R::TextureView(&pair[1]),
                        ],
                    );
                    let m = m as u32 + 1;
                    let size = ((shape.width >> m).max(1), (shape.height >> m).max(1));
                    (group, size)
                })
                .collect(),
        )
    }

    /// One dispatch per level, finest first.
    pub fn dispatch(&self, pass: &mut wgpu::ComputePass<'_>, b: &Bound) {
        for (group, (w, h)) in &b.0 {
            self.0.dispatch(pass, group, *w, *h);
        }
    }
}
