//! Pass 1 (`linear_depth.wgsl`). Reads the engine's depth texture (any
//! supported depth format, depth aspect; single-sampled, or multisampled and
//! read at sample 0) and writes camera-space z as R32Float into mip 0 of the
//! z pyramid; sky pixels get a finite sentinel.

use crate::gpu::{Kernel, Slot};
use crate::targets::Resources;

/// The pass for single-sampled (`[0]`) and multisampled (`[1]`) depth: the
/// same source with the input declared `texture_depth_multisampled_2d`,
/// where `textureLoad`'s last argument is the sample index (0) instead of
/// the mip level (0).
pub(crate) struct LinearDepth([Kernel; 2]);

/// The pass bound to one depth texture and pyramid.
pub(crate) struct Bound {
    group: wgpu::BindGroup,
    multisampled: bool,
    size: (u32, u32),
}

impl LinearDepth {
    pub fn new(device: &wgpu::Device) -> Self {
        Self([false, true].map(|multisampled| {
            let (label, depth) = if multisampled {
                ("sao linear depth (multisampled)", Slot::DepthMultisampled)
            } else {
                ("sao linear depth", Slot::Depth)
            };
            let source = sao_core::shaders::linear_depth(multisampled);
            Kernel::new(
                device,
                label,
                &source,
                &[
                    Slot::Uniform,
                    depth,
                    Slot::Storage(wgpu::TextureFormat::R32Float),
                ],
                &[],
            )
        }))
    }

    /// Binds `depth` (its depth aspect) and pyramid level 0.
    pub fn bind(&self, r: &Resources<'_>, depth: &wgpu::Texture) -> Bound {
        use wgpu::BindingResource as R;
        let view = depth.create_view(&wgpu::TextureViewDescriptor {
            aspect: wgpu::TextureAspect::DepthOnly,
            ..Default::default()
        });
        let multisampled = depth.sample_count() > 1;
        let group = self.0[usize::from(multisampled)].bind(
            r.device,
            &[
                r.uniform(),
                R::TextureView(&view),
                R::TextureView(&r.targets.levels[0]),
            ],
        );
        let shape = &r.targets.shape;
        Bound {
            group,
            multisampled,
            size: (shape.width, shape.height),
        }
    }

    /// One invocation per input pixel.
    pub fn dispatch(&self, pass: &mut wgpu::ComputePass<'_>, b: &Bound) {
        self.0[usize::from(b.multisampled)].dispatch(pass, &b.group, b.size.0, b.size.1);
    }
}
