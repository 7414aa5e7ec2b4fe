//! Pass 6 (`output.wgsl`), only with a compact [`crate::SaoOutputFormat`]. Reads
//! the chain's final visibility (R32Float) target and writes
//! visibility alone into the node's R16Float or R8Unorm output with one
//! full-screen triangle (a render pass: neither format is a guaranteed
//! storage format, both are guaranteed render targets and filterable).

use crate::targets::Resources;

/// The pipeline and its bind-group layout for one output format.
pub(crate) struct Output {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
}

/// The pass bound to the final target and the compact output.
pub(crate) struct Bound {
    group: wgpu::BindGroup,
    target: wgpu::TextureView,
}

impl Output {
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Self {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sao output"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: false },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            }],
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("sao output"),
            source: wgpu::ShaderSource::Wgsl(sao_core::shaders::OUTPUT.into()),
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("sao output"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("sao output"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs"),
                compilation_options: Default::default(),
                targets: &[Some(format.into())],
            }),
            primitive: Default::default(),
            depth_stencil: None,
            multisample: Default::default(),
            multiview_mask: None,
            cache: None,
        });
        Self { pipeline, layout }
    }

    /// Binds the chain's final target; None without a compact output
    /// target.
    pub fn bind(&self, r: &Resources<'_>) -> Option<Bound> {
        let target = r.targets.compact.as_ref()?.view.clone();
        let group = r.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sao output"),
            layout: &self.layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&r.targets.ao.output().view),
            }],
        });
        Some(Bound { group, target })
    }

    /// Records the pass into the node's compact output.
    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        b: &Bound,
        timestamps: Option<wgpu::RenderPassTimestampWrites<'_>>,
    ) {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some(crate::SaoPass::Output.label()),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &b.target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::WHITE),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: timestamps,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &b.group, &[]);
        pass.draw(0..3, 0..1);
    }
}
