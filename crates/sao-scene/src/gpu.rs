//! wgpu side of a scene: upload ([`GpuScene`]), the depth + normal prepass
//! ([`Prepass`]) and the shading composite ([`Shader`]).

use crate::{Scene, View};
use glam::{DMat4, Vec3};
use wgpu::util::DeviceExt;

/// View-space normals written by the prepass: xyz = unit normal, w = 1 on
/// geometry, 0 on sky.
pub const NORMAL_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Vertex {
    p: [f32; 3],
    n: [f32; 3],
}

/// A scene's triangles on the GPU: one vertex and one index buffer, one index
/// range per object so objects can be shown or hidden per draw.
pub struct GpuScene {
    /// The scene's f64 origin; vertices are relative to it.
    pub origin: glam::DVec3,
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    /// Index range of each object, in `Scene::objects` order.
    pub ranges: Vec<std::ops::Range<u32>>,
}

impl GpuScene {
    /// Uploads every object of `scene`.
    pub fn new(device: &wgpu::Device, scene: &Scene) -> Self {
        let mut vertices = Vec::new();
        let mut indices = Vec::new();
        let mut ranges = Vec::new();
        for o in &scene.objects {
            let base = vertices.len() as u32;
            let start = indices.len() as u32;
            vertices.extend(o.positions.iter().zip(&o.normals).map(|(p, n)| Vertex {
                p: p.to_array(),
                n: n.to_array(),
            }));
            indices.extend(o.indices.iter().map(|i| i + base));
            ranges.push(start..indices.len() as u32);
        }
        // wgpu rejects empty buffers in draws; keep one dummy element.
        if vertices.is_empty() {
            vertices.push(Vertex {
                p: [0.0; 3],
                n: [0.0, 1.0, 0.0],
            });
        }
        if indices.is_empty() {
            indices.extend([0, 0, 0]);
        }
        let init = |label, contents, usage| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage,
            })
        };
        Self {
            origin: scene.origin,
            vertices: init(
                "scene vertices",
                bytemuck::cast_slice(&vertices),
                wgpu::BufferUsages::VERTEX,
            ),
            indices: init(
                "scene indices",
                bytemuck::cast_slice(&indices),
                wgpu::BufferUsages::INDEX,
            ),
            ranges,
        }
    }
}

/// Depth (+ optional normals) targets of one size.
pub struct PrepassTargets {
    /// The depth buffer: the prepass's format, `RENDER_ATTACHMENT | TEXTURE_BINDING | COPY_SRC`.
    pub depth: wgpu::Texture,
    /// View-space normals ([`NORMAL_FORMAT`]), when the prepass writes them.
    pub normals: Option<wgpu::Texture>,
}

/// Renders depth, and optionally view-space normals, of a [`GpuScene`].
pub struct Prepass {
    pipeline: wgpu::RenderPipeline,
    uniform: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    /// Depth format it renders.
    pub depth_format: wgpu::TextureFormat,
    /// Whether it writes the normal target.
    pub with_normals: bool,
    reversed_z: bool,
}

impl Prepass {
    /// A prepass into `depth_format`; `reversed_z` flips the depth test and clear.
    pub fn new(
        device: &wgpu::Device,
        depth_format: wgpu::TextureFormat,
        with_normals: bool,
        reversed_z: bool,
    ) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("prepass"),
            source: wgpu::ShaderSource::Wgsl(include_str!("prepass.wgsl").into()),
        });
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("prepass frame"),
            size: 128,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("prepass"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("prepass"),
            layout: &layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniform.as_entire_binding(),
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("prepass"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let targets = [Some(wgpu::ColorTargetState {
            format: NORMAL_FORMAT,
            blend: None,
            write_mask: wgpu::ColorWrites::ALL,
        })];
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("prepass"),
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
            fragment: with_normals.then(|| wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs"),
                compilation_options: Default::default(),
                targets: &targets,
            }),
            primitive: wgpu::PrimitiveState {
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: depth_format,
                depth_write_enabled: Some(true),
                depth_compare: Some(if reversed_z {
                    wgpu::CompareFunction::Greater
                } else {
                    wgpu::CompareFunction::Less
                }),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            multiview_mask: None,
            cache: None,
        });
        Self {
            pipeline,
            uniform,
            bind_group,
            depth_format,
            with_normals,
            reversed_z,
        }
    }

    /// Targets of `width` x `height` for this prepass.
    pub fn targets(&self, device: &wgpu::Device, width: u32, height: u32) -> PrepassTargets {
        let tex = |label, format| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::TEXTURE_BINDING
                    | wgpu::TextureUsages::COPY_SRC,
                view_formats: &[],
            })
        };
        PrepassTargets {
            depth: tex("depth", self.depth_format),
            normals: self.with_normals.then(|| tex("normals", NORMAL_FORMAT)),
        }
    }

    /// Uploads the matrices and records the prepass of the objects whose
    /// `visible` flag is set (all objects when `visible` is empty).
    #[allow(clippy::too_many_arguments)]
    pub fn encode(
        &self,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        scene: &GpuScene,
        targets: &PrepassTargets,
        view: &View,
        projection: DMat4,
        visible: &[bool],
    ) {
        // Model-view in f64 (the origin's translation cancels the eye's), cast last.
        let v = view.view_matrix() * DMat4::from_translation(scene.origin);
        let vp = projection * v;
        let mut data = [0.0f32; 32];
        data[..16].copy_from_slice(&vp.as_mat4().to_cols_array());
        data[16..].copy_from_slice(&v.as_mat4().to_cols_array());
        queue.write_buffer(&self.uniform, 0, bytemuck::cast_slice(&data));
        let depth_view = targets.depth.create_view(&Default::default());
        let normal_view = targets
            .normals
            .as_ref()
            .map(|t| t.create_view(&Default::default()));
        let colors = [normal_view
            .as_ref()
            .map(|view| wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            })];
        let has_stencil = self.depth_format.has_stencil_aspect();
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("depth prepass"),
            color_attachments: if self.with_normals { &colors } else { &[] },
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(if self.reversed_z { 0.0 } else { 1.0 }),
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
        pass.set_bind_group(0, &self.bind_group, &[]);
        pass.set_vertex_buffer(0, scene.vertices.slice(..));
        pass.set_index_buffer(scene.indices.slice(..), wgpu::IndexFormat::Uint32);
        for (i, range) in scene.ranges.iter().enumerate() {
            if !range.is_empty() && visible.get(i).copied().unwrap_or(true) {
                pass.draw_indexed(range.clone(), 0, 0..1);
            }
        }
    }
}

/// What the shading composite shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShadeMode {
    /// Sun plus ambient, ambient times SAO visibility.
    WithAo = 0,
    /// The same without AO.
    WithoutAo = 1,
    /// Visibility alone, grey.
    AoOnly = 2,
}

/// Composites normals and SAO visibility into an Rgba8Unorm image.
pub struct Shader {
    pipeline: wgpu::ComputePipeline,
    uniform: wgpu::Buffer,
}

impl Shader {
    /// Compiles the composite.
    pub fn new(device: &wgpu::Device) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("shade"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shade.wgsl").into()),
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("shade"),
            layout: None,
            module: &module,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        });
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("shade"),
            size: 16,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self { pipeline, uniform }
    }

    /// Records the composite into `out` (Rgba8Unorm, `STORAGE_BINDING`).
    /// `normals`: the prepass's normal target; `ao`: the SAO node's output.
    #[allow(clippy::too_many_arguments)]
    pub fn encode(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        normals: &wgpu::TextureView,
        ao: &wgpu::TextureView,
        out: &wgpu::Texture,
        sun_view_dir: Vec3,
        mode: ShadeMode,
    ) {
        let s = sun_view_dir.normalize_or(Vec3::Z);
        queue.write_buffer(
            &self.uniform,
            0,
            bytemuck::cast_slice(&[s.x, s.y, s.z, mode as u32 as f32]),
        );
        let out_view = out.create_view(&Default::default());
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shade"),
            layout: &self.pipeline.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.uniform.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(normals),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(ao),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: wgpu::BindingResource::TextureView(&out_view),
                },
            ],
        });
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("shade"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.dispatch_workgroups(out.width().div_ceil(8), out.height().div_ceil(8), 1);
    }
}
