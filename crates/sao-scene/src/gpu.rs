//! wgpu side of a scene: upload ([`GpuScene`], optionally with per-vertex
//! ambient occlusion), the depth + normal prepass ([`Prepass`], optionally
//! writing the interpolated per-vertex accessibility) and the shading
//! composite ([`Shader`]).

use crate::{Scene, View};
use glam::{DMat4, Vec3};
use wgpu::util::DeviceExt;

/// View-space normals written by the prepass: xyz = unit normal, w = 1 on
/// geometry, 0 on sky.
pub const NORMAL_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// Per-pixel accessibility written by a prepass built with
/// [`Prepass::with_vertex_ao`]: the per-vertex value interpolated over each
/// triangle, in `[0, 1]`; 1 (nothing occludes) on sky and on scenes without
/// vertex AO.
pub const VERTEX_AO_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R16Float;

/// Bytes of one per-vertex AO attribute (`[bent normal xyz, accessibility]`, f32).
const VERTEX_AO_STRIDE: u64 = 16;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Vertex {
    p: [f32; 3],
    n: [f32; 3],
}

/// A scene too big for the device: [`GpuScene::new`] checks before allocating.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[non_exhaustive]
pub enum GpuSceneError {
    /// A buffer the scene needs exceeds the device's `max_buffer_size`
    /// (request a larger limit when creating the device, or load less).
    #[error(
        "the scene's {buffer} buffer needs {bytes} bytes, the device allows {limit} (max_buffer_size)"
    )]
    TooLarge {
        /// "vertex" or "index".
        buffer: &'static str,
        /// Bytes it needs.
        bytes: u64,
        /// The device's `max_buffer_size`.
        limit: u64,
    },
    /// More than 2^32 - 1 vertices or indices: not addressable by u32 indices.
    #[error("the scene has {count} {what}; at most 4,294,967,295 are addressable")]
    TooMany {
        /// "vertices" or "indices".
        what: &'static str,
        /// How many.
        count: u64,
    },
}

/// What can go wrong attaching per-vertex AO to a [`GpuScene`] or drawing it.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum VertexAoError {
    /// One attribute array per scene object is expected.
    #[error("vertex AO for {got} objects, the scene has {expected}")]
    ObjectCount {
        /// Objects in the scene.
        expected: usize,
        /// Arrays given.
        got: usize,
    },
    /// An object's array does not have one entry per vertex.
    #[error("vertex AO of object {object}: {got} entries for {expected} vertices")]
    VertexCount {
        /// Index in `Scene::objects`.
        object: usize,
        /// The object's vertex count on the GPU.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// A value is NaN or infinite, or an accessibility lies outside `[0, 1]`.
    #[error(
        "vertex AO of object {object}, vertex {vertex}: not finite or accessibility outside [0, 1]"
    )]
    BadValue {
        /// Index in `Scene::objects`.
        object: usize,
        /// Vertex index in the object.
        vertex: usize,
    },
    /// [`Prepass::encode_with_vertex_ao`] on a prepass built without vertex AO.
    #[error("this prepass was built without vertex AO (use Prepass::with_vertex_ao)")]
    NotEnabled,
    /// The accessibility target has the wrong format or size.
    #[error("vertex AO target: {0}")]
    Target(String),
}

/// A scene's triangles on the GPU: one vertex and one index buffer, one index
/// range per object so objects can be shown or hidden per draw; optionally a
/// second per-vertex buffer of ambient occlusion ([`GpuScene::set_vertex_ao`]).
pub struct GpuScene {
    /// The scene's f64 origin; vertices are relative to it.
    pub origin: glam::DVec3,
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    /// Index range of each object, in `Scene::objects` order.
    pub ranges: Vec<std::ops::Range<u32>>,
    /// Vertices of each object in the vertex buffer.
    vertex_counts: Vec<usize>,
    /// Vertices in the vertex buffer (with the dummy one of an empty scene).
    buffer_vertices: usize,
    /// `[bent normal xyz, accessibility]` per vertex, when attached.
    vertex_ao: Option<wgpu::Buffer>,
}

impl GpuScene {
    /// Uploads every object of `scene` (no vertex AO). A scene whose vertex
    /// or index buffer would exceed the device's `max_buffer_size` is a
    /// [`GpuSceneError`], found before anything is allocated.
    pub fn new(device: &wgpu::Device, scene: &Scene) -> Result<Self, GpuSceneError> {
        let vertex_total: u64 = scene.objects.iter().map(|o| o.positions.len() as u64).sum();
        let index_total: u64 = scene.objects.iter().map(|o| o.indices.len() as u64).sum();
        for (what, count) in [("vertices", vertex_total), ("indices", index_total)] {
            if count > u64::from(u32::MAX) {
                return Err(GpuSceneError::TooMany { what, count });
            }
        }
        let limit = device.limits().max_buffer_size;
        let needs = [
            (
                "vertex",
                vertex_total.max(1) * std::mem::size_of::<Vertex>() as u64,
            ),
            ("index", index_total.max(3) * 4),
        ];
        for (buffer, bytes) in needs {
            if bytes > limit {
                return Err(GpuSceneError::TooLarge {
                    buffer,
                    bytes,
                    limit,
                });
            }
        }
        let mut vertices = Vec::with_capacity(vertex_total as usize);
        let mut indices = Vec::new();
        let mut ranges = Vec::new();
        let mut vertex_counts = Vec::new();
        for o in &scene.objects {
            let base = vertices.len() as u32;
            let start = indices.len() as u32;
            vertices.extend(o.positions.iter().zip(&o.normals).map(|(p, n)| Vertex {
                p: p.to_array(),
                n: n.to_array(),
            }));
            vertex_counts.push(vertices.len() - base as usize);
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
        Ok(Self {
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
            vertex_counts,
            buffer_vertices: vertices.len(),
            vertex_ao: None,
        })
    }

    /// Attaches per-vertex ambient occlusion: one array per scene object (in
    /// `Scene::objects` order), one `[bent normal x, y, z, accessibility]`
    /// per vertex of that object (the layout of `sao_vertex_ao`'s
    /// `VertexAo::interleaved`). Replaces what was attached before. Wrong
    /// counts, non-finite values or an accessibility outside `[0, 1]` are
    /// [`VertexAoError`]s and leave the scene as it was.
    pub fn set_vertex_ao(
        &mut self,
        device: &wgpu::Device,
        per_object: &[Vec<[f32; 4]>],
    ) -> Result<(), VertexAoError> {
        if per_object.len() != self.vertex_counts.len() {
            return Err(VertexAoError::ObjectCount {
                expected: self.vertex_counts.len(),
                got: per_object.len(),
            });
        }
        let mut data = Vec::with_capacity(self.buffer_vertices);
        for (object, (ao, &expected)) in per_object.iter().zip(&self.vertex_counts).enumerate() {
            if ao.len() != expected {
                return Err(VertexAoError::VertexCount {
                    object,
                    expected,
                    got: ao.len(),
                });
            }
            let bad =
                |v: &[f32; 4]| v.iter().any(|c| !c.is_finite()) || !(0.0..=1.0).contains(&v[3]);
            if let Some(vertex) = ao.iter().position(bad) {
                return Err(VertexAoError::BadValue { object, vertex });
            }
            data.extend_from_slice(ao);
        }
        // The dummy vertex of an empty scene: open, normal up.
        data.resize(self.buffer_vertices, [0.0, 1.0, 0.0, 1.0]);
        self.vertex_ao = Some(
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("scene vertex AO"),
                contents: bytemuck::cast_slice(&data),
                usage: wgpu::BufferUsages::VERTEX,
            }),
        );
        Ok(())
    }

    /// Drops the per-vertex AO buffer.
    pub fn clear_vertex_ao(&mut self) {
        self.vertex_ao = None;
    }

    /// Whether per-vertex AO is attached.
    pub fn has_vertex_ao(&self) -> bool {
        self.vertex_ao.is_some()
    }

    /// Vertices of each object as uploaded (what [`GpuScene::set_vertex_ao`]
    /// expects per object).
    pub fn vertex_counts(&self) -> &[usize] {
        &self.vertex_counts
    }
}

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
