//! The depth peel (`peel.wgsl`) of a [`GpuScene`]: reads the first layer's
//! depth (the prepass's target; sample 0 when multisampled), writes a second
//! depth target holding, per pixel, the nearest surface whose view depth is
//! at least Δ behind the first layer's (the far value where there is none).
//! What `sao::SaoInputs::second_layer` takes: Δ from
//! `sao::SaoSettings::layer_separation_world`.
//!
//! wgpu has no geometry shaders, so this is the two-pass form of the deep
//! G-buffer's second layer (Mara, McGuire, Nowrouzezahrai, Luebke, HPG 2016):
//! the opaque geometry is drawn again, two-sided, with every fragment nearer
//! than the first layer plus Δ discarded.

use crate::View;
use crate::gpu::GpuScene;
use crate::prepass::Prepass;
use glam::DMat4;

/// What can be wrong with a peel call's textures or Δ.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PeelError {
    /// The first layer or the target differs from what the peel was built
    /// for (format, sample count), they differ in size, or the target is
    /// not a render attachment.
    #[error("peel texture: {0}")]
    Texture(String),
    /// Δ must be finite and >= 0.
    #[error("peel separation {0} must be finite and >= 0 (world units)")]
    Separation(f32),
}

/// Renders the second depth layer of a [`GpuScene`] behind a [`Prepass`]'s depth.
pub struct Peel {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    uniform: wgpu::Buffer,
    /// Depth format of both layers.
    pub depth_format: wgpu::TextureFormat,
    /// Samples per pixel of both layers.
    pub samples: u32,
    reversed_z: bool,
}

impl Peel {
    /// A peel for the depth targets of `prepass` (same format, sample count
    /// and depth convention).
    pub fn new(device: &wgpu::Device, prepass: &Prepass) -> Self {
        let multisampled = prepass.samples > 1;
        let mut source = include_str!("peel.wgsl").to_string();
        if multisampled {
            // textureLoad's last argument is then the sample index (0).
            source = source.replace("texture_depth_2d", "texture_depth_multisampled_2d");
        }
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("depth peel"),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        });
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("depth peel frame"),
            size: 160,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("depth peel"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Depth,
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled,
                    },
                    count: None,
                },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("depth peel"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let reversed_z = prepass.reversed_z();
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("depth peel"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: 24,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3],
                })],
            },
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs"),
                compilation_options: Default::default(),
                targets: &[],
            }),
            // Two-sided: the back faces of closed shells are the hidden layer.
            primitive: wgpu::PrimitiveState {
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: prepass.depth_format,
                depth_write_enabled: Some(true),
                depth_compare: Some(if reversed_z {
                    wgpu::CompareFunction::Greater
                } else {
                    wgpu::CompareFunction::Less
                }),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: wgpu::MultisampleState {
                count: prepass.samples,
                ..Default::default()
            },
            multiview_mask: None,
            cache: None,
        });
        Self {
            pipeline,
            layout,
            uniform,
            depth_format: prepass.depth_format,
            samples: prepass.samples,
            reversed_z,
        }
    }

    /// A second-layer target of `width` x `height`: the first layer's
    /// format and sample count, `RENDER_ATTACHMENT | TEXTURE_BINDING | COPY_SRC`.
    pub fn target(&self, device: &wgpu::Device, width: u32, height: u32) -> wgpu::Texture {
        device.create_texture(&wgpu::TextureDescriptor {
            label: Some("second depth layer"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: self.samples,
            dimension: wgpu::TextureDimension::D2,
            format: self.depth_format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        })
    }

    /// Uploads the matrices and Δ (`separation`, world units of view depth)
    /// and records the peel of the objects whose `visible` flag is set (all
    /// when `visible` is empty) into `second` (from [`Self::target`]),
    /// reading `first` (the prepass's depth of the same frame, view and
    /// projection). Submit it after the prepass.
    #[allow(clippy::too_many_arguments)]
    pub fn encode(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        scene: &GpuScene,
        first: &wgpu::Texture,
        second: &wgpu::Texture,
        view: &View,
        projection: DMat4,
        separation: f32,
        visible: &[bool],
    ) -> Result<(), PeelError> {
        if !(separation.is_finite() && separation >= 0.0) {
            return Err(PeelError::Separation(separation));
        }
        for (name, t) in [("first layer", first), ("second layer", second)] {
            if t.format() != self.depth_format || t.sample_count() != self.samples {
                return Err(PeelError::Texture(format!(
                    "{name} is {:?} x{}, the peel renders {:?} x{}",
                    t.format(),
                    t.sample_count(),
                    self.depth_format,
                    self.samples
                )));
            }
        }
        if first.size() != second.size() {
            return Err(PeelError::Texture(format!(
                "first layer {}x{}, second {}x{}: they must match",
                first.width(),
                first.height(),
                second.width(),
                second.height()
            )));
        }
        if !first.usage().contains(wgpu::TextureUsages::TEXTURE_BINDING)
            || !second
                .usage()
                .contains(wgpu::TextureUsages::RENDER_ATTACHMENT)
        {
            return Err(PeelError::Texture(
                "the first layer needs TEXTURE_BINDING, the second RENDER_ATTACHMENT".into(),
            ));
        }
        // Model-view in f64 (the origin's translation cancels the eye's), cast last.
        let v = view.view_matrix() * DMat4::from_translation(scene.origin);
        let vp = projection * v;
        let rows = [
            projection.z_axis.z,
            projection.w_axis.z,
            projection.z_axis.w,
            projection.w_axis.w,
        ];
        let clear = if self.reversed_z { 0.0 } else { 1.0 };
        let mut data = [0.0f32; 40];
        data[..16].copy_from_slice(&vp.as_mat4().to_cols_array());
        data[16..32].copy_from_slice(&v.as_mat4().to_cols_array());
        for (slot, r) in data[32..36].iter_mut().zip(rows) {
            *slot = r as f32;
        }
        data[36] = separation;
        data[37] = clear;
        queue.write_buffer(&self.uniform, 0, bytemuck::cast_slice(&data));
        let first_view = first.create_view(&wgpu::TextureViewDescriptor {
            aspect: wgpu::TextureAspect::DepthOnly,
            ..Default::default()
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("depth peel"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.uniform.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&first_view),
                },
            ],
        });
        let second_view = second.create_view(&Default::default());
        let has_stencil = self.depth_format.has_stencil_aspect();
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("depth peel"),
            color_attachments: &[],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &second_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(clear),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: has_stencil.then_some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(0),
                    store: wgpu::StoreOp::Store,
                }),
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.set_vertex_buffer(0, scene.vertices.slice(..));
        pass.set_index_buffer(scene.indices.slice(..), wgpu::IndexFormat::Uint32);
        for (i, range) in scene.ranges.iter().enumerate() {
            if !range.is_empty() && visible.get(i).copied().unwrap_or(true) {
                pass.draw_indexed(range.clone(), 0, 0..1);
            }
        }
        Ok(())
    }
}
