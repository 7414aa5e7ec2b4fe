//! Pass 1 (`linear_depth.wgsl`). Reads the engine's depth texture (any
//! supported depth format, depth aspect; single-sampled, or multisampled and
//! read at sample 0) and writes camera-space z as R32Float into mip 0 of the
//! z pyramid; sky pixels get a finite sentinel. With a second depth layer,
//! the same kernel also turns it into mip 0 of the second pyramid (pixels
//! with nothing behind the first layer are sky there).

use crate::gpu::{Kernel, Slot};
use crate::targets::{Resources, Z_FORMAT};

/// The pass for single-sampled (`[0]`) and multisampled (`[1]`) depth: the
/// same source with the input declared `texture_depth_multisampled_2d`,
/// where `textureLoad`'s last argument is the sample index (0) instead of
/// the mip level (0).
pub(crate) struct LinearDepth([Kernel; 2]);

/// The pass bound to the depth texture and pyramid, and to the second layer's.
pub(crate) struct Bound {
    groups: Vec<wgpu::BindGroup>,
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
                &[Slot::Uniform, depth, Slot::Storage(Z_FORMAT)],
                &[],
            )
        }))
    }

    /// Binds `depth` (its depth aspect) and pyramid level 0, and `second`
    /// (same size, format and sample count; checked by the node) and the
    /// second pyramid's level 0 when both are there.
    pub fn bind(
        &self,
        r: &Resources<'_>,
        depth: &wgpu::Texture,
        second: Option<&wgpu::Texture>,
    ) -> Bound {
        use wgpu::BindingResource as R;
        let multisampled = depth.sample_count() > 1;
        let kernel = &self.0[usize::from(multisampled)];
        let group = |texture: &wgpu::Texture, level0: &wgpu::TextureView| {
            let view = texture.create_view(&wgpu::TextureViewDescriptor {
                aspect: wgpu::TextureAspect::DepthOnly,
                ..Default::default()
            });
            kernel.bind(
                r.device,
                &[r.uniform(), R::TextureView(&view), R::TextureView(level0)],
            )
        };
        let mut groups = vec![group(depth, &r.targets.levels[0])];
        if let (Some(texture), Some(pyramid)) = (second, &r.targets.second) {
            groups.push(group(texture, &pyramid.levels[0]));
        }
        let shape = &r.targets.shape;
        Bound {
            groups,
            multisampled,
            size: (shape.width, shape.height),
        }
    }

    /// One invocation per input pixel, per layer.
    pub fn dispatch(&self, pass: &mut wgpu::ComputePass<'_>, b: &Bound) {
        for group in &b.groups {
            self.0[usize::from(b.multisampled)].dispatch(pass, group, b.size.0, b.size.1);
        }
    }
}
