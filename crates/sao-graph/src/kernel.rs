//! The one place compute-pipeline boilerplate lives: a WGSL entry point with
//! a layout derived from the shader, its bind groups, and an 8x8 dispatch
//! over a texture-sized grid. Every composite of this crate is one `Kernel`.

/// Workgroup side every kernel of this crate is written for (`@workgroup_size(8, 8)`).
pub(crate) const GROUP_SIDE: u32 = 8;

pub(crate) struct Kernel {
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    label: &'static str,
}

impl Kernel {
    /// Compiles `entry` of `source`; bind group 0 is derived from the shader.
    pub fn new(device: &wgpu::Device, label: &'static str, source: &str, entry: &str) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(label),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(label),
            layout: None,
            module: &module,
            entry_point: Some(entry),
            compilation_options: Default::default(),
            cache: None,
        });
        Self {
            layout: pipeline.get_bind_group_layout(0),
            pipeline,
            label,
        }
    }

    /// A bind group with `resources` at bindings 0, 1, 2, ...
    pub fn bind(
        &self,
        device: &wgpu::Device,
        resources: &[wgpu::BindingResource<'_>],
    ) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry> = resources
            .iter()
            .enumerate()
            .map(|(i, r)| wgpu::BindGroupEntry {
                binding: i as u32,
                resource: r.clone(),
            })
            .collect();
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(self.label),
            layout: &self.layout,
            entries: &entries,
        })
    }

    /// Records one compute pass covering `width` x `height` invocations.
    pub fn record(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        bind_group: &wgpu::BindGroup,
        (width, height): (u32, u32),
        timestamp_writes: Option<wgpu::ComputePassTimestampWrites<'_>>,
    ) {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(self.label),
            timestamp_writes,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, bind_group, &[]);
        pass.dispatch_workgroups(width.div_ceil(GROUP_SIDE), height.div_ceil(GROUP_SIDE), 1);
    }

    /// Records the kernel as one timed pass of the graph over `bound` (its
    /// bind group and grid, from the node's `prepare`); nothing when unbound.
    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        cx: &mut crate::EncodeContext<'_>,
        bound: Option<&(wgpu::BindGroup, (u32, u32))>,
    ) {
        let Some((bind_group, size)) = bound else {
            return;
        };
        cx.compute_pass(encoder, self.label, |e, ts| {
            self.record(e, bind_group, *size, ts)
        });
    }
}

/// A uniform buffer of `size` bytes, written per frame with `queue.write_buffer`.
pub(crate) fn uniform(device: &wgpu::Device, label: &'static str, size: u64) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// A 1x1 texture bound where an optional input is absent (the shader is told
/// by a flag and never uses its value).
pub(crate) fn placeholder(device: &wgpu::Device, format: wgpu::TextureFormat) -> wgpu::TextureView {
    device
        .create_texture(&wgpu::TextureDescriptor {
            label: Some("graph placeholder"),
            size: wgpu::Extent3d {
                width: 1,
                height: 1,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        })
        .create_view(&Default::default())
}
