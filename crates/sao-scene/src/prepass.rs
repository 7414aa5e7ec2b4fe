//! The depth + normal prepass (`prepass.wgsl`) of a [`GpuScene`]: reads its
//! vertex buffers (and per-vertex AO), writes depth, optionally view-space
//! normals ([`NORMAL_FORMAT`]) and the interpolated per-vertex accessibility
//! ([`VERTEX_AO_FORMAT`]); single-sampled or multisampled. A surface
//! prepass ([`Prepass::with_surface`]) also writes each pixel's albedo
//! ([`crate::gpu::ALBEDO_FORMAT`]) and object id
//! ([`crate::gpu::OBJECT_ID_FORMAT`]).

use crate::View;
use crate::clip::ClipPlanes;
use crate::gpu::{
    ALBEDO_FORMAT, GpuScene, NORMAL_FORMAT, OBJECT_ID_FORMAT, VERTEX_AO_FORMAT, VERTEX_AO_STRIDE,
    VertexAoError,
};
use crate::pipeline;
use glam::DMat4;

/// Depth (+ optional normals) targets of one size.
pub struct PrepassTargets {
    /// The depth buffer: the prepass's format, `RENDER_ATTACHMENT | TEXTURE_BINDING | COPY_SRC`.
    pub depth: wgpu::Texture,
    /// View-space normals ([`NORMAL_FORMAT`]), when the prepass writes them.
    pub normals: Option<wgpu::Texture>,
}

/// The albedo and object-id targets of a prepass built with
/// [`Prepass::with_surface`] (from [`Prepass::surface_targets`]).
pub struct SurfaceTargets {
    /// Each pixel's vertex colour ([`ALBEDO_FORMAT`]).
    pub albedo: wgpu::Texture,
    /// Each pixel's object index + 1, 0 on sky ([`OBJECT_ID_FORMAT`]).
    pub object_id: wgpu::Texture,
}

/// What can go wrong recording a surface prepass.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum SurfaceError {
    /// [`Prepass::encode_with_surface`] on a prepass built without it.
    #[error("this prepass was built without the surface targets (use Prepass::with_surface)")]
    NotEnabled,
    /// A target has the wrong format or size, or is no render attachment.
    #[error("surface target: {0}")]
    Target(String),
    /// The accessibility target was refused (or vertex AO was not enabled).
    #[error(transparent)]
    VertexAo(#[from] VertexAoError),
}

/// The pipelines of a prepass that writes albedo and object ids.
struct SurfacePipelines {
    /// Normals, albedo, id.
    plain: wgpu::RenderPipeline,
    /// Normals, accessibility, albedo, id (with [`Prepass::with_surface`]'s
    /// `vertex_ao`): reading the per-vertex AO buffer, and writing 1 for a
    /// scene without one.
    vertex_ao: Option<VertexAoPipelines>,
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
    surface: Option<SurfacePipelines>,
    uniform: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    /// Depth format it renders.
    pub depth_format: wgpu::TextureFormat,
    /// Whether it writes the normal target.
    pub with_normals: bool,
    /// Samples per pixel of its targets (1, or 4 for MSAA).
    pub samples: u32,
    reversed_z: bool,
    /// Whether its pipelines test clipping planes ([`PrepassOutputs::clip`]).
    clips: bool,
    /// The planes the next encode clips by.
    clip_planes: ClipPlanes,
}

/// What a prepass writes besides depth, and whether it clips
/// ([`Prepass::with_outputs`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PrepassOutputs {
    /// View-space normals ([`NORMAL_FORMAT`]).
    pub normals: bool,
    /// Can write the per-vertex accessibility (as [`Prepass::with_vertex_ao`]).
    pub vertex_ao: bool,
    /// Can write albedo and object ids (as [`Prepass::with_surface`]; implies normals).
    pub surface: bool,
    /// Tests the planes of [`Prepass::set_clip_planes`], discarding what
    /// lies outside them (a prepass built without it ignores the planes and
    /// keeps its fragment stage free of discards).
    pub clip: bool,
}

/// Everything that differs between the prepass's pipelines.
struct PipelineSpec<'a> {
    vs: &'a str,
    with_ao_attribute: bool,
    with_color: bool,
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
        Self::multisampled(device, depth_format, with_normals, reversed_z, 1)
    }

    /// A prepass with the given outputs (single-sampled).
    pub fn with_outputs(
        device: &wgpu::Device,
        depth_format: wgpu::TextureFormat,
        reversed_z: bool,
        outputs: PrepassOutputs,
    ) -> Self {
        Self::build(device, depth_format, reversed_z, outputs, 1)
    }

    /// The planes the following encodes clip by (world space); ignored by a
    /// prepass built without [`PrepassOutputs::clip`].
    pub fn set_clip_planes(&mut self, planes: &ClipPlanes) {
        self.clip_planes = planes.clone();
    }

    /// Whether it tests clipping planes.
    pub fn clips(&self) -> bool {
        self.clips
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
        let outputs = PrepassOutputs {
            normals: with_normals,
            ..Default::default()
        };
        Self::build(device, depth_format, reversed_z, outputs, samples)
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
        let outputs = PrepassOutputs {
            normals: with_normals,
            vertex_ao: true,
            ..Default::default()
        };
        Self::with_outputs(device, depth_format, reversed_z, outputs)
    }

    /// A prepass with normals that can also write each pixel's albedo (the
    /// scene's vertex colours) and object id ([`Prepass::surface_targets`],
    /// [`Prepass::encode_with_surface`]), for a composite that colours
    /// objects and for picking; with `vertex_ao`, also the accessibility
    /// (as [`Prepass::with_vertex_ao`]). Single-sampled. [`Prepass::encode`]
    /// and [`Prepass::encode_with_vertex_ao`] still work and write neither.
    pub fn with_surface(
        device: &wgpu::Device,
        depth_format: wgpu::TextureFormat,
        reversed_z: bool,
        vertex_ao: bool,
    ) -> Self {
        let outputs = PrepassOutputs {
            vertex_ao,
            surface: true,
            ..Default::default()
        };
        Self::with_outputs(device, depth_format, reversed_z, outputs)
    }

    /// The prepass of `outputs` (a surface prepass also writes normals).
    fn build(
        device: &wgpu::Device,
        depth_format: wgpu::TextureFormat,
        reversed_z: bool,
        outputs: PrepassOutputs,
        samples: u32,
    ) -> Self {
        let PrepassOutputs {
            vertex_ao,
            surface,
            clip,
            ..
        } = outputs;
        let with_normals = outputs.normals || surface;
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("prepass"),
            source: wgpu::ShaderSource::Wgsl(include_str!("prepass.wgsl").into()),
        });
        let uniform = pipeline::uniform_buffer(device, "prepass frame", 192);
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("prepass"),
            entries: &[pipeline::uniform_entry(0)],
        });
        let bind_group =
            pipeline::bind_group(device, "prepass", &layout, &[uniform.as_entire_binding()]);
        let pipeline_layout = pipeline::pipeline_layout(device, "prepass", &layout);
        let target = |format| {
            Some(wgpu::ColorTargetState {
                format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })
        };
        let constants: &[(&str, f64)] = &[("CLIP", if clip { 1.0 } else { 0.0 })];
        let make = |spec: PipelineSpec<'_>| {
            let vertex_layouts = [
                Some(pipeline::POSITION_NORMAL),
                Some(wgpu::VertexBufferLayout {
                    array_stride: VERTEX_AO_STRIDE,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![2 => Float32x4],
                }),
                Some(pipeline::COLOR),
                Some(pipeline::OBJECT_ID),
            ];
            let mut layouts = vertex_layouts.to_vec();
            if !spec.with_ao_attribute {
                layouts[1] = None;
            }
            if !spec.with_color {
                layouts.truncate(2);
            }
            while layouts.len() > 1 && layouts.last().is_some_and(Option::is_none) {
                layouts.pop();
            }
            pipeline::ScenePipeline {
                label: "prepass",
                layout: &pipeline_layout,
                module: &module,
                vs: spec.vs,
                fs: spec.fs,
                constants,
                buffers: &layouts,
                targets: spec.targets,
                depth: pipeline::depth_test(depth_format, true, reversed_z),
                samples,
            }
            .create(device)
        };
        let normals_only = [target(NORMAL_FORMAT)];
        let pipeline = make(PipelineSpec {
            vs: "vs",
            with_ao_attribute: false,
            with_color: false,
            fs: if with_normals {
                Some("fs")
            } else {
                clip.then_some("fs_depth")
            },
            targets: if with_normals { &normals_only } else { &[] },
        });
        let surface = surface.then(|| {
            let plain_targets = [
                target(NORMAL_FORMAT),
                target(ALBEDO_FORMAT),
                target(OBJECT_ID_FORMAT),
            ];
            let ao_targets = [
                target(NORMAL_FORMAT),
                target(VERTEX_AO_FORMAT),
                target(ALBEDO_FORMAT),
                target(OBJECT_ID_FORMAT),
            ];
            SurfacePipelines {
                plain: make(PipelineSpec {
                    vs: "vs_surface",
                    with_ao_attribute: false,
                    with_color: true,
                    fs: Some("fs_surface"),
                    targets: &plain_targets,
                }),
                vertex_ao: vertex_ao.then(|| VertexAoPipelines {
                    attribute: make(PipelineSpec {
                        vs: "vs_surface_ao",
                        with_ao_attribute: true,
                        with_color: true,
                        fs: Some("fs_surface_ao"),
                        targets: &ao_targets,
                    }),
                    open: make(PipelineSpec {
                        vs: "vs_surface",
                        with_ao_attribute: false,
                        with_color: true,
                        fs: Some("fs_surface_ao"),
                        targets: &ao_targets,
                    }),
                }),
            }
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
                    with_color: false,
                    fs: Some(fs_attribute),
                    targets,
                }),
                open: make(PipelineSpec {
                    vs: "vs",
                    with_ao_attribute: false,
                    with_color: false,
                    fs: Some(fs_open),
                    targets,
                }),
            }
        });
        Self {
            pipeline,
            vertex_ao,
            surface,
            uniform,
            bind_group,
            clips: clip,
            clip_planes: ClipPlanes::default(),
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

    /// Whether it can write albedo and object ids ([`Prepass::with_surface`]).
    pub fn writes_surface(&self) -> bool {
        self.surface.is_some()
    }

    /// The albedo and object-id targets of `width` x `height`
    /// (`RENDER_ATTACHMENT | TEXTURE_BINDING | COPY_SRC`), or `None`
    /// (nothing allocated) when this prepass was built without them.
    pub fn surface_targets(
        &self,
        device: &wgpu::Device,
        width: u32,
        height: u32,
    ) -> Option<SurfaceTargets> {
        self.surface.is_some().then(|| SurfaceTargets {
            albedo: pipeline::render_target(device, "albedo", ALBEDO_FORMAT, (width, height), 1),
            object_id: pipeline::render_target(
                device,
                "object id",
                OBJECT_ID_FORMAT,
                (width, height),
                1,
            ),
        })
    }

    /// [`Prepass::encode`] that also writes each pixel's albedo and object
    /// id into `surface` (from [`Prepass::surface_targets`], the size of
    /// `targets`) and, when `vertex_ao` is given, the accessibility as
    /// [`Prepass::encode_with_vertex_ao`] does (the prepass must have been
    /// built with `vertex_ao`).
    #[allow(clippy::too_many_arguments)]
    pub fn encode_with_surface(
        &self,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        scene: &GpuScene,
        targets: &PrepassTargets,
        surface: &SurfaceTargets,
        vertex_ao: Option<&wgpu::Texture>,
        view: &View,
        projection: DMat4,
        visible: &[bool],
    ) -> Result<(), SurfaceError> {
        let pipelines = self.surface.as_ref().ok_or(SurfaceError::NotEnabled)?;
        for (texture, format) in [
            (&surface.albedo, ALBEDO_FORMAT),
            (&surface.object_id, OBJECT_ID_FORMAT),
        ] {
            check_target(texture, format, targets).map_err(SurfaceError::Target)?;
        }
        let pipeline = match vertex_ao {
            None => &pipelines.plain,
            Some(target) => {
                check_vertex_ao_target(target, targets)?;
                let ao = pipelines
                    .vertex_ao
                    .as_ref()
                    .ok_or(VertexAoError::NotEnabled)?;
                if scene.vertex_ao.is_some() {
                    &ao.attribute
                } else {
                    &ao.open
                }
            }
        };
        let frame = Frame {
            queue,
            scene,
            targets,
            view,
            projection,
            visible,
        };
        self.record(encoder, &frame, vertex_ao, Some(surface), pipeline);
        Ok(())
    }

    /// Targets of `width` x `height` for this prepass.
    pub fn targets(&self, device: &wgpu::Device, width: u32, height: u32) -> PrepassTargets {
        PrepassTargets {
            depth: pipeline::render_target(
                device,
                "depth",
                self.depth_format,
                (width, height),
                self.samples,
            ),
            normals: self.with_normals.then(|| {
                pipeline::render_target(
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
            pipeline::render_target(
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
        self.record(encoder, &frame, None, None, &self.pipeline);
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
        check_vertex_ao_target(vertex_ao, targets)?;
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
        self.record(encoder, &frame, Some(vertex_ao), None, pipeline);
        Ok(())
    }

    fn record(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        frame: &Frame<'_>,
        vertex_ao: Option<&wgpu::Texture>,
        surface: Option<&SurfaceTargets>,
        pipeline: &wgpu::RenderPipeline,
    ) {
        let scene = frame.scene;
        let mut data = [0.0f32; 48];
        data[..32].copy_from_slice(&pipeline::matrices(scene, frame.view, frame.projection));
        data[32..].copy_from_slice(
            &self
                .clip_planes
                .uniform(scene.origin, frame.view.view_matrix()),
        );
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
        let surface_views = surface.map(|s| {
            (
                s.albedo.create_view(&Default::default()),
                s.object_id.create_view(&Default::default()),
            )
        });
        let attachment = pipeline::color_attachment;
        // Slot 0: normals (when this prepass writes them); then accessibility,
        // cleared to 1 (open) so sky reads as unoccluded.
        let mut colors = Vec::with_capacity(4);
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
        // Albedo and object id: 0 (sky).
        if let Some((albedo, id)) = &surface_views {
            colors.push(Some(attachment(albedo, wgpu::Color::TRANSPARENT)));
            colors.push(Some(attachment(id, wgpu::Color::TRANSPARENT)));
        }
        let mut pass = pipeline::begin_pass(
            encoder,
            "depth prepass",
            &colors,
            &depth_view,
            self.depth_format,
            Some(if self.reversed_z { 0.0 } else { 1.0 }),
        );
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &self.bind_group, &[]);
        if vertex_ao.is_some()
            && let Some(ao) = &scene.vertex_ao
        {
            pass.set_vertex_buffer(1, ao.slice(..));
        }
        if surface.is_some() {
            pass.set_vertex_buffer(2, scene.colors.slice(..));
            pass.set_vertex_buffer(3, scene.object_ids.slice(..));
        }
        pipeline::draw(&mut pass, scene, frame.visible);
    }
}

/// Checks an accessibility target against the depth target it goes with.
fn check_vertex_ao_target(
    vertex_ao: &wgpu::Texture,
    targets: &PrepassTargets,
) -> Result<(), VertexAoError> {
    check_target(vertex_ao, VERTEX_AO_FORMAT, targets).map_err(VertexAoError::Target)
}

/// Checks a colour target's format, size (the depth target's) and usage
/// (a render attachment); what is wrong, in words.
fn check_target(
    texture: &wgpu::Texture,
    format: wgpu::TextureFormat,
    targets: &PrepassTargets,
) -> Result<(), String> {
    if texture.format() != format {
        return Err(format!(
            "format {:?}, expected {format:?}",
            texture.format()
        ));
    }
    if texture.size() != targets.depth.size() {
        return Err(format!(
            "{}x{}, the depth target is {}x{}",
            texture.width(),
            texture.height(),
            targets.depth.width(),
            targets.depth.height()
        ));
    }
    if !texture
        .usage()
        .contains(wgpu::TextureUsages::RENDER_ATTACHMENT)
    {
        return Err("not a RENDER_ATTACHMENT".into());
    }
    Ok(())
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
