//! The depth + normal prepass (`prepass.wgsl`) of a [`GpuScene`]: reads its
//! vertex buffers (and per-vertex AO), writes depth, optionally view-space
//! normals ([`NORMAL_FORMAT`]) and the interpolated per-vertex accessibility
//! ([`VERTEX_AO_FORMAT`]); single-sampled or multisampled.

use crate::View;
use crate::gpu::{GpuScene, NORMAL_FORMAT, VERTEX_AO_FORMAT, VERTEX_AO_STRIDE, VertexAoError};
use glam::DMat4;

/// Depth (+ optional normals) targets of one size.
pub struct PrepassTargets {
    /// The depth buffer: the prepass's format, `RENDER_ATTACHMENT | TEXTURE_BINDING | COPY_SRC`.
    pub depth: wgpu::Texture,
    /// View-space normals ([`NORMAL_FORMAT`]), when the prepass writes them.
    pub normals: Option<wgpu::Texture>,
}

/// The pipelines of a prepass that writes accessibility.
struct VertexAoPipelines {
    /// Reads the scene's per-vertex AO buffer (vertex buffer slot 1).
    attribute: wgpu::RenderPipeline,
    /// For scenes without vertex AO: writes 1 (open) everywhere.
    open: wgpu::RenderPipeline,
}

/// Renders depth, and optionally view-space normals and the interpolated
/// per-vertex accessibility, of a [`GpuScene`].
pub struct Prepass {
    pipeline: wgpu::RenderPipeline,
    vertex_ao: Option<VertexAoPipelines>,
    uniform: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    /// Depth format it renders.
    pub depth_format: wgpu::TextureFormat,
    /// Whether it writes the normal target.
    pub with_normals: bool,
    /// Samples per pixel of its targets (1, or 4 for MSAA).
    pub samples: u32,
    reversed_z: bool,
}

/// Everything that differs between the prepass's pipelines.
struct PipelineSpec<'a> {
    vs: &'a str,
    with_ao_attribute: bool,
    fs: Option<&'a str>,
    targets: &'a [Option<wgpu::ColorTargetState>],
}

impl Prepass {
    /// A prepass into `depth_format`; `reversed_z` flips the depth test and clear.
    pub fn new(
        device: &wgpu::Device,
        depth_format: wgpu::TextureFormat,
        with_normals: bool,
        reversed_z: bool,
    ) -> Self {
        Self::build(device, depth_format, with_normals, reversed_z, false, 1)
    }

    /// Like [`Prepass::new`] with multisampled targets (`samples` per pixel:
    /// 4 is the count every adapter supports), as an engine with MSAA has.
    pub fn multisampled(
        device: &wgpu::Device,
        depth_format: wgpu::TextureFormat,
        with_normals: bool,
        reversed_z: bool,
        samples: u32,
    ) -> Self {
        Self::build(
            device,
            depth_format,
            with_normals,
            reversed_z,
            false,
            samples,
        )
    }

    /// Like [`Prepass::new`], and able to write the per-vertex accessibility
    /// of the scene ([`GpuScene::set_vertex_ao`]) into a [`VERTEX_AO_FORMAT`]
    /// target ([`Prepass::vertex_ao_target`],
    /// [`Prepass::encode_with_vertex_ao`]). [`Prepass::encode`] still works
    /// and writes no accessibility.
    pub fn with_vertex_ao(
        device: &wgpu::Device,
        depth_format: wgpu::TextureFormat,
        with_normals: bool,
        reversed_z: bool,
    ) -> Self {
        Self::build(device, depth_format, with_normals, reversed_z, true, 1)
    }

    fn build(
        device: &wgpu::Device,
        depth_format: wgpu::TextureFormat,
        with_normals: bool,
        reversed_z: bool,
        vertex_ao: bool,
        samples: u32,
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
        let target = |format| {
            Some(wgpu::ColorTargetState {
                format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })
        };
        let make = |spec: PipelineSpec<'_>| {
            let vertex_layouts = [
                Some(wgpu::VertexBufferLayout {
                    array_stride: 24,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3],
                }),
                Some(wgpu::VertexBufferLayout {
                    array_stride: VERTEX_AO_STRIDE,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![2 => Float32x4],
                }),
            ];
            let buffers = if spec.with_ao_attribute {
                &vertex_layouts[..]
            } else {
                &vertex_layouts[..1]
            };
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("prepass"),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some(spec.vs),
                    compilation_options: Default::default(),
                    buffers,
                },
                fragment: spec.fs.map(|entry| wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(entry),
                    compilation_options: Default::default(),
                    targets: spec.targets,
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
                multisample: wgpu::MultisampleState {
                    count: samples,
                    ..Default::default()
                },
                multiview_mask: None,
                cache: None,
            })
        };
        let normals_only = [target(NORMAL_FORMAT)];
        let pipeline = make(PipelineSpec {
            vs: "vs",
            with_ao_attribute: false,
            fs: with_normals.then_some("fs"),
            targets: &normals_only,
        });
        let vertex_ao = vertex_ao.then(|| {
            // Normals (if any) at location 0, accessibility after them.
            let with_ao = [target(NORMAL_FORMAT), target(VERTEX_AO_FORMAT)];
            let targets = if with_normals {
                &with_ao[..]
            } else {
                &with_ao[1..]
            };
            let (fs_attribute, fs_open) = if with_normals {
                ("fs_normals_ao", "fs_normals_open")
            } else {
                ("fs_ao", "fs_open")
            };
            VertexAoPipelines {
                attribute: make(PipelineSpec {
                    vs: "vs_ao",
                    with_ao_attribute: true,
                    fs: Some(fs_attribute),
                    targets,
                }),
                open: make(PipelineSpec {
                    vs: "vs",
                    with_ao_attribute: false,
                    fs: Some(fs_open),
                    targets,
                }),
            }
        });
        Self {
            pipeline,
            vertex_ao,
            uniform,
            bind_group,
            depth_format,
            with_normals,
            samples,
            reversed_z,
        }
    }

    /// Whether it renders reversed-Z depth (cleared to 0, `Greater` test).
    pub fn reversed_z(&self) -> bool {
        self.reversed_z
    }

    /// Whether it can write accessibility ([`Prepass::with_vertex_ao`]).
    pub fn writes_vertex_ao(&self) -> bool {
        self.vertex_ao.is_some()
    }

    /// Targets of `width` x `height` for this prepass.
    pub fn targets(&self, device: &wgpu::Device, width: u32, height: u32) -> PrepassTargets {
        PrepassTargets {
            depth: target_texture(
                device,
                "depth",
                self.depth_format,
                (width, height),
                self.samples,
            ),
            normals: self.with_normals.then(|| {
                target_texture(
                    device,
                    "normals",
                    NORMAL_FORMAT,
                    (width, height),
                    self.samples,
                )
            }),
        }
    }

    /// The accessibility target ([`VERTEX_AO_FORMAT`], `RENDER_ATTACHMENT |
    /// TEXTURE_BINDING | COPY_SRC`) of `width` x `height`, or `None` (nothing
    /// allocated) when this prepass was built without vertex AO.
    pub fn vertex_ao_target(
        &self,
        device: &wgpu::Device,
        width: u32,
        height: u32,
    ) -> Option<wgpu::Texture> {
        self.vertex_ao.is_some().then(|| {
            target_texture(
                device,
                "vertex AO",
                VERTEX_AO_FORMAT,
                (width, height),
                self.samples,
            )
        })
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
        let frame = Frame {
            queue,
            scene,
            targets,
            view,
            projection,
            visible,
        };
        self.record(encoder, &frame, None, &self.pipeline);
    }

    /// [`Prepass::encode`] that also writes the scene's interpolated
    /// per-vertex accessibility into `vertex_ao` (from
    /// [`Prepass::vertex_ao_target`], the size of `targets`); 1 everywhere
    /// when the scene has no vertex AO attached, and on sky.
    #[allow(clippy::too_many_arguments)]
    pub fn encode_with_vertex_ao(
        &self,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        scene: &GpuScene,
        targets: &PrepassTargets,
        vertex_ao: &wgpu::Texture,
        view: &View,
        projection: DMat4,
        visible: &[bool],
    ) -> Result<(), VertexAoError> {
        let pipelines = self.vertex_ao.as_ref().ok_or(VertexAoError::NotEnabled)?;
        if vertex_ao.format() != VERTEX_AO_FORMAT {
            return Err(VertexAoError::Target(format!(
                "format {:?}, expected {VERTEX_AO_FORMAT:?}",
                vertex_ao.format()
            )));
        }
        if vertex_ao.size() != targets.depth.size() {
            return Err(VertexAoError::Target(format!(
                "{}x{}, the depth target is {}x{}",
                vertex_ao.width(),
                vertex_ao.height(),
                targets.depth.width(),
                targets.depth.height()
            )));
        }
        if !vertex_ao
            .usage()
            .contains(wgpu::TextureUsages::RENDER_ATTACHMENT)
        {
            return Err(VertexAoError::Target("not a RENDER_ATTACHMENT".into()));
        }
        let pipeline = if scene.vertex_ao.is_some() {
            &pipelines.attribute
        } else {
            &pipelines.open
        };
        let frame = Frame {
            queue,
            scene,
            targets,
            view,
            projection,
            visible,
        };
        self.record(encoder, &frame, Some(vertex_ao), pipeline);
        Ok(())
    }

    fn record(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        frame: &Frame<'_>,
        vertex_ao: Option<&wgpu::Texture>,
        pipeline: &wgpu::RenderPipeline,
    ) {
        let scene = frame.scene;
        // Model-view in f64 (the origin's translation cancels the eye's), cast last.
        let v = frame.view.view_matrix() * DMat4::from_translation(scene.origin);
        let vp = frame.projection * v;
        let mut data = [0.0f32; 32];
        data[..16].copy_from_slice(&vp.as_mat4().to_cols_array());
        data[16..].copy_from_slice(&v.as_mat4().to_cols_array());
        frame
            .queue
            .write_buffer(&self.uniform, 0, bytemuck::cast_slice(&data));
        let depth_view = frame.targets.depth.create_view(&Default::default());
        let normal_view = frame
            .targets
            .normals
            .as_ref()
            .map(|t| t.create_view(&Default::default()));
        let ao_view = vertex_ao.map(|t| t.create_view(&Default::default()));
        let attachment = |view, clear| wgpu::RenderPassColorAttachment {
            view,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Clear(clear),
                store: wgpu::StoreOp::Store,
            },
        };
        // Slot 0: normals (when this prepass writes them); then accessibility,
        // cleared to 1 (open) so sky reads as unoccluded.
        let mut colors = Vec::with_capacity(2);
        if self.with_normals {
            colors.push(
                normal_view
                    .as_ref()
                    .map(|v| attachment(v, wgpu::Color::TRANSPARENT)),
            );
        }
        if let Some(v) = &ao_view {
            colors.push(Some(attachment(v, wgpu::Color::WHITE)));
        }
        let has_stencil = self.depth_format.has_stencil_aspect();
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("depth prepass"),
            color_attachments: &colors,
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
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &self.bind_group, &[]);
        pass.set_vertex_buffer(0, scene.vertices.slice(..));
        if vertex_ao.is_some()
            && let Some(ao) = &scene.vertex_ao
        {
            pass.set_vertex_buffer(1, ao.slice(..));
        }
        pass.set_index_buffer(scene.indices.slice(..), wgpu::IndexFormat::Uint32);
        for (i, range) in scene.ranges.iter().enumerate() {
            if !range.is_empty() && frame.visible.get(i).copied().unwrap_or(true) {
                pass.draw_indexed(range.clone(), 0, 0..1);
            }
        }
    }
}

/// One prepass call's inputs.
struct Frame<'a> {
    queue: &'a wgpu::Queue,
    scene: &'a GpuScene,
    targets: &'a PrepassTargets,
    view: &'a View,
    projection: DMat4,
    visible: &'a [bool],
}

/// A render target the prepass writes and later passes read or copy.
fn target_texture(
    device: &wgpu::Device,
    label: &str,
    format: wgpu::TextureFormat,
    (width, height): (u32, u32),
    samples: u32,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: samples,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    })
}
