//! GPU side of the viewer: the scene's prepass, the SAO node and the
//! viewer's composite ([`Renderer`]), into an offscreen Rgba8Unorm image that
//! egui shows through an sRGB view. Needs only a device and a queue, so the
//! app and the tests drive it alike. Pipelines and the node are built once
//! (per scene for the geometry); targets are reallocated only on resize.

use crate::effects::{EffectsRenderer, GraphFrame};
use crate::vertex_ao::AoMethod;
use crate::wgpu;
use glam::{DVec3, Vec3};
use sao::{DepthConvention, NormalEncoding, NormalInput, SaoCamera, SaoDescriptor, SaoError};
use sao::{SaoInputs, SaoNode, SaoSettings, SaoTimings};
use sao_graph::GraphError;
use sao_scene::Effects;
use sao_scene::clip::ClipPlanes;
use sao_scene::gpu::{GpuScene, GpuSceneError, VERTEX_AO_FORMAT, VertexAoError};
use sao_scene::oit::{Oit, OitFrame, OitTargets};
use sao_scene::peel::Peel;
use sao_scene::prepass::{Prepass, PrepassOutputs, PrepassTargets, SurfaceError, SurfaceTargets};
use sao_scene::{Scene, View};
use std::time::Instant;

const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// Direction to the sun in world space (the display and transparency passes).
const SUN_WORLD: DVec3 = DVec3::new(0.4, 0.8, 0.3);

/// What the view shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum ViewMode {
    /// Sun plus ambient, ambient times SAO visibility.
    #[default]
    WithAo,
    /// The same shading without AO.
    WithoutAo,
    /// Visibility alone, grey.
    AoOnly,
    /// Without AO left of the divider, with AO right of it.
    Split,
    /// Camera-space distance, log scale, near = white.
    #[value(name = "depth")]
    LinearDepth,
    /// Normals the node would reconstruct from depth (xyz * 0.5 + 0.5).
    Normals,
    /// One level of the node's z pyramid, upscaled.
    Mip,
    /// The scene's declared effects (after overrides) through the
    /// `sao_graph` render graph: only the passes they need run.
    #[value(name = "effects")]
    SceneEffects,
}

impl ViewMode {
    /// Every mode, in menu order.
    pub const ALL: [ViewMode; 8] = [
        Self::WithAo,
        Self::WithoutAo,
        Self::AoOnly,
        Self::Split,
        Self::LinearDepth,
        Self::Normals,
        Self::Mip,
        Self::SceneEffects,
    ];

    /// Menu label.
    pub fn label(self) -> &'static str {
        match self {
            Self::WithAo => "Shaded with AO",
            Self::WithoutAo => "Shaded without AO",
            Self::AoOnly => "AO only",
            Self::Split => "Split: before | after",
            Self::LinearDepth => "Linear depth",
            Self::Normals => "Reconstructed normals",
            Self::Mip => "Z mip level",
            Self::SceneEffects => "Scene effects (render graph)",
        }
    }

    fn code(self) -> u32 {
        self as u32
    }
}

/// Everything one frame depends on.
#[derive(Clone, Debug)]
pub struct FrameParams<'a> {
    /// The scene the renderer's geometry was uploaded from (the effects
    /// view clips its triangles on the CPU: [`ClipPlanes::clip_scene`]).
    pub scene: &'a Scene,
    /// Camera placement (world space).
    pub view: View,
    /// SAO settings; validated by the node.
    pub settings: &'a SaoSettings,
    /// Per object: drawn at all.
    pub visible: &'a [bool],
    /// Per object: drawn as its AO (grey visibility) instead of shaded.
    pub ao_only: &'a [bool],
    /// What to show.
    pub mode: ViewMode,
    /// Split view divider, fraction of the width from the left.
    pub split: f32,
    /// Mip level for [`ViewMode::Mip`] (clamped to the pyramid).
    pub mip: u32,
    /// Feed the prepass's normals to the node (else it reconstructs them).
    pub prepass_normals: bool,
    /// Render a second depth layer with the depth peel and feed it to the
    /// node (it then also sees surfaces the first layer hides).
    pub second_layer: bool,
    /// Distances shown white and black by the depth views, world units.
    pub depth_range: (f32, f32),
    /// What [`ViewMode::SceneEffects`] renders.
    pub effects: &'a Effects,
    /// What to clip away (world space), in the prepass (so in SAO's depth),
    /// the second layer and the transparency pass alike; the effects view's
    /// render graph draws the scene's triangles cut by it.
    pub clip: &'a ClipPlanes,
    /// Per object: opacity in `[0, 1]` (missing: 1). Below 1 the object is
    /// left out of the prepass (so out of SAO's depth) and drawn see-through
    /// over the shaded opaque frame (weighted blended OIT); 0 is hidden.
    /// The effects view too: its render graph sees the opaque objects only.
    pub opacity: &'a [f32],
    /// Per object: an override colour, linear RGB in xyz, used where w is 1
    /// (w 0: the object's own vertex colours). Missing entries: own colours.
    /// The effects view's picture (a grey material) is scaled by it.
    pub tints: &'a [[f32; 4]],
    /// Which visibility the shaded, AO-only and split views use. A vertex-AO
    /// method on a scene without vertex AO attached
    /// ([`Renderer::set_vertex_ao`]) draws SAO. The effects view ignores it.
    pub ao_method: AoMethod,
}

/// Measurements of one rendered frame.
#[derive(Clone, Debug, Default)]
pub struct FrameStats {
    /// GPU timestamps of the node's passes (None: adapter without timestamps).
    pub passes: Option<SaoTimings>,
    /// Wall-clock milliseconds from the start of recording until the GPU had
    /// finished the frame (prepass, SAO, composite), measured on the CPU.
    pub wall_ms: f64,
    /// Whether the targets were (re)allocated this frame.
    pub reallocated: bool,
    /// Whether the SAO node ran (it is skipped where the view shows neither
    /// its visibility nor its depth pyramid, e.g. vertex AO alone).
    pub sao_ran: bool,
    /// In [`ViewMode::SceneEffects`]: the passes the graph recorded (with
    /// their GPU times) and the nodes it culled.
    pub graph: Option<GraphFrame>,
}

/// Why a frame could not be rendered.
#[derive(Debug)]
pub enum RenderError {
    /// The SAO node rejected its inputs or settings.
    Sao(SaoError),
    /// The effects graph could not be built or run.
    Graph(GraphError),
    /// The vertex-AO prepass refused its target.
    VertexAo(VertexAoError),
    /// The surface prepass refused its targets.
    Surface(SurfaceError),
    /// The scene does not fit the device's buffers.
    Scene(GpuSceneError),
}

impl std::fmt::Display for RenderError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Sao(e) => write!(f, "SAO: {e}"),
            Self::Graph(e) => write!(f, "effects graph: {e}"),
            Self::VertexAo(e) => write!(f, "vertex AO: {e}"),
            Self::Surface(e) => write!(f, "prepass: {e}"),
            Self::Scene(e) => write!(f, "scene: {e}"),
        }
    }
}

impl std::error::Error for RenderError {}

impl From<SaoError> for RenderError {
    fn from(e: SaoError) -> Self {
        Self::Sao(e)
    }
}

struct Targets {
    main: PrepassTargets,
    /// Albedo and object id of the main prepass.
    surface: SurfaceTargets,
    mask: PrepassTargets,
    color: wgpu::Texture,
    /// The view egui samples: plain Rgba8Unorm, so the gamma-encoded values
    /// the display pass stores reach the window as they are (egui-wgpu wants
    /// gamma-space Rgba8Unorm textures; an sRGB view would decode them once
    /// more, darkening the window, and llvmpipe filters sRGB far slower).
    color_view: wgpu::TextureView,
    /// Interpolated per-vertex accessibility; allocated on the first frame
    /// that draws vertex AO.
    vertex_ao: Option<wgpu::Texture>,
    /// The second depth layer; allocated on the first frame that asks for it.
    second: Option<wgpu::Texture>,
    /// The transparency targets; allocated on the first frame with a see-through object.
    oit: Option<OitTargets>,
    /// The effects graph's picture, before the colours and the see-through
    /// objects are composited over it; allocated on the first effects frame.
    effects_lit: Option<wgpu::Texture>,
    /// The see-through objects' depth and ids, rendered only when a click
    /// picks ([`Renderer::probe`]).
    pick: Option<(PrepassTargets, SurfaceTargets)>,
}

/// The viewer's GPU pipeline for one scene.
pub struct Renderer {
    gpu_scene: GpuScene,
    prepass: Prepass,
    /// The prepass that also writes accessibility, built on first use.
    vertex_ao_prepass: Option<Prepass>,
    /// 1x1 stand-in bound where no accessibility target exists (never read then).
    no_vertex_ao: wgpu::TextureView,
    mask_prepass: Prepass,
    /// The depth peel behind `prepass`, built on first use.
    peel: Option<Peel>,
    /// The transparency pass, built on first use.
    oit: Option<Oit>,
    /// 1x1 stand-ins bound where no transparency targets exist (never read then).
    no_oit: (wgpu::TextureView, wgpu::TextureView),
    node: SaoNode,
    pipeline: wgpu::ComputePipeline,
    uniform: wgpu::Buffer,
    /// Per-object override colours (vec4 each), what the display pass reads.
    tints: wgpu::Buffer,
    /// What `tints` holds.
    tints_written: Vec<[f32; 4]>,
    targets: Option<Targets>,
    node_builds: u32,
    effects: Option<EffectsRenderer>,
    /// The last frame's camera and projection (what a pixel of it shows).
    last_camera: Option<(View, glam::DMat4)>,
    /// The last frame's see-through objects (what [`Renderer::probe`] draws
    /// into the pick targets).
    last_see_through: Vec<bool>,
    /// Reads one pixel of the object-id and depth targets ([`Renderer::probe`]).
    pick_pipeline: wgpu::ComputePipeline,
    /// The scene cut by the clipping planes, uploaded for the effects graph
    /// (whose prepass does not test planes), and the planes it was cut by.
    effects_scene: Option<(ClipPlanes, GpuScene)>,
    /// 1x1 stand-in for the effects picture outside the effects view.
    no_effects: wgpu::TextureView,
}

/// One surface under a pixel of the last frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelHit {
    /// Its object (index in `Scene::objects`).
    pub object: usize,
    /// Its depth (reversed-Z: larger is nearer, 0 is the far plane).
    pub depth: f32,
}

/// What lies under one pixel of the last frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PixelProbe {
    /// The nearest opaque surface (the object-id target's), if any.
    pub opaque: Option<PixelHit>,
    /// The nearest see-through surface (opacity between 0 and 1), whether
    /// in front of the opaque one or behind it, if any.
    pub see_through: Option<PixelHit>,
}

impl PixelProbe {
    /// The nearest surface under the pixel, see-through or opaque (a
    /// see-through one behind the opaque one is not drawn there).
    pub fn nearest(&self) -> Option<PixelHit> {
        match (self.opaque, self.see_through) {
            (Some(o), Some(s)) if s.depth > o.depth => Some(s),
            (Some(o), _) => Some(o),
            (None, s) => s,
        }
    }

    /// What a click picks: the nearest surface, or with `through` the
    /// first opaque one (through see-through surfaces in front of it).
    pub fn pick(&self, through: bool) -> Option<usize> {
        if through {
            self.opaque.map(|h| h.object)
        } else {
            self.nearest().map(|h| h.object)
        }
    }
}

impl Renderer {
    /// Compiles the pipelines, builds the SAO node (with timestamps when the
    /// device has `TIMESTAMP_QUERY`) and uploads `scene`.
    pub fn new(device: &wgpu::Device, scene: &Scene) -> Result<Self, RenderError> {
        let timestamps = device.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        let node = SaoNode::new(
            device,
            &SaoDescriptor {
                timestamps,
                ..Default::default()
            },
        )?;
        // A lost device (driver reset, GPU removed) then surfaces as
        // SaoError::DeviceLost from the next frame's prepare, shown in the
        // window; wgpu ignores every other call on a lost device.
        node.watch_device_loss(device);
        let module = sao_scene::shade::shading_module(
            device,
            "viewer display",
            include_str!("display.wgsl"),
        );
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("viewer display"),
            layout: None,
            module: &module,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        });
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("viewer display params"),
            size: 80,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let no_vertex_ao = stand_in(device, "no vertex AO", VERTEX_AO_FORMAT);
        let pick_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("viewer pick"),
            source: wgpu::ShaderSource::Wgsl(include_str!("pick.wgsl").into()),
        });
        let pick_pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("viewer pick"),
            layout: None,
            module: &pick_module,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        });
        let gpu_scene = GpuScene::new(device, scene).map_err(RenderError::Scene)?;
        Ok(Self {
            tints: tint_buffer(device, gpu_scene.object_count()),
            tints_written: vec![[0.0; 4]; gpu_scene.object_count()],
            gpu_scene,
            prepass: Prepass::with_outputs(
                device,
                DEPTH_FORMAT,
                true,
                PrepassOutputs {
                    surface: true,
                    clip: true,
                    ..Default::default()
                },
            ),
            vertex_ao_prepass: None,
            no_vertex_ao,
            mask_prepass: Prepass::with_outputs(
                device,
                DEPTH_FORMAT,
                true,
                PrepassOutputs {
                    clip: true,
                    ..Default::default()
                },
            ),
            peel: None,
            oit: None,
            no_oit: (
                stand_in(device, "stand-in", sao_scene::oit::ACCUM_FORMAT),
                stand_in(device, "stand-in", sao_scene::oit::REVEAL_FORMAT),
            ),
            node,
            pipeline,
            uniform,
            targets: None,
            node_builds: 1,
            effects: None,
            last_camera: None,
            last_see_through: Vec::new(),
            pick_pipeline,
            effects_scene: None,
            no_effects: stand_in(device, "no effects picture", COLOR_FORMAT),
        })
    }

    /// Frames the SAO node has accumulated since its last reset (0 without
    /// temporal accumulation).
    pub fn temporal_frames(&self) -> u64 {
        self.node.frames_accumulated()
    }

    /// The still frames the next frame will have if its camera is
    /// `world_to_view` (`SaoNode::still_frames_if`).
    pub fn still_frames_if(&self, world_to_view: &glam::DMat4) -> u64 {
        self.node.still_frames_if(world_to_view)
    }

    /// Replaces the geometry (without vertex AO); pipelines, node and targets
    /// stay. A scene too big for the device is an error and the current
    /// geometry stays.
    pub fn set_scene(&mut self, device: &wgpu::Device, scene: &Scene) -> Result<(), RenderError> {
        self.gpu_scene = GpuScene::new(device, scene).map_err(RenderError::Scene)?;
        self.effects_scene = None;
        self.tints = tint_buffer(device, self.gpu_scene.object_count());
        self.tints_written = vec![[0.0; 4]; self.gpu_scene.object_count()];
        Ok(())
    }

    /// Attaches the scene's per-vertex AO (per object, per vertex: bent
    /// normal xyz, accessibility; see `sao_vertex_ao::VertexAo::interleaved`).
    pub fn set_vertex_ao(
        &mut self,
        device: &wgpu::Device,
        per_object: &[Vec<[f32; 4]>],
    ) -> Result<(), VertexAoError> {
        self.gpu_scene.set_vertex_ao(device, per_object)
    }

    /// Whether the scene has vertex AO attached.
    pub fn has_vertex_ao(&self) -> bool {
        self.gpu_scene.has_vertex_ao()
    }

    /// Whether the accessibility target is allocated (only once a frame drew vertex AO).
    pub fn vertex_ao_target_allocated(&self) -> bool {
        self.targets.as_ref().is_some_and(|t| t.vertex_ao.is_some())
    }

    /// How many times the SAO node was built (stays 1: it is never rebuilt,
    /// `prepare` reallocates its targets on resize).
    pub fn node_builds(&self) -> u32 {
        self.node_builds
    }

    /// The camera a view is rendered with: reversed-Z, infinite far plane.
    pub fn camera(view: &View) -> SaoCamera {
        SaoCamera::perspective(
            view.fov_y,
            view.near,
            f64::INFINITY,
            DepthConvention::ReversedZ,
        )
    }

    /// Renders one frame at `width` x `height` and waits for the GPU.
    pub fn render(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        width: u32,
        height: u32,
        params: &FrameParams<'_>,
    ) -> Result<FrameStats, RenderError> {
        let start = Instant::now();
        let reallocated = self
            .targets
            .as_ref()
            .is_none_or(|t| (t.color.width(), t.color.height()) != (width, height));
        if reallocated {
            self.targets = Some(self.allocate(device, width, height));
        }
        let method = if self.gpu_scene.has_vertex_ao() {
            params.ao_method
        } else {
            AoMethod::Sao
        };
        let draws_vertex_ao = method.needs_vertex_ao() && params.mode != ViewMode::SceneEffects;
        if draws_vertex_ao {
            let prepass = self.vertex_ao_prepass.get_or_insert_with(|| {
                Prepass::with_outputs(
                    device,
                    DEPTH_FORMAT,
                    true,
                    PrepassOutputs {
                        surface: true,
                        vertex_ao: true,
                        clip: true,
                        ..Default::default()
                    },
                )
            });
            let t = self.targets.as_mut().expect("allocated above");
            if t.vertex_ao.is_none() {
                t.vertex_ao = prepass.vertex_ao_target(device, width, height);
            }
        }
        if params.second_layer && params.mode != ViewMode::SceneEffects {
            let peel = self
                .peel
                .get_or_insert_with(|| Peel::new(device, &self.prepass));
            let t = self.targets.as_mut().expect("allocated above");
            if t.second.is_none() {
                t.second = Some(peel.target(device, width, height));
            }
        }
        self.write_tints(queue, params.tints);
        self.prepass.set_clip_planes(params.clip);
        self.mask_prepass.set_clip_planes(params.clip);
        if let Some(p) = &mut self.vertex_ao_prepass {
            p.set_clip_planes(params.clip);
        }
        if let Some(p) = &mut self.peel {
            p.set_clip_planes(params.clip);
        }
        // Opaque objects go through the prepass (and SAO); see-through ones
        // (0 < opacity < 1) through the transparency pass only.
        let opacity = |i: usize| {
            let a = params.opacity.get(i).copied().unwrap_or(1.0);
            if a.is_nan() { 0.0 } else { a }
        };
        let opaque: Vec<bool> = (0..params.visible.len())
            .map(|i| params.visible[i] && opacity(i) >= 1.0)
            .collect();
        let see_through: Vec<bool> = (0..params.visible.len())
            .map(|i| params.visible[i] && opacity(i) > 0.0 && opacity(i) < 1.0)
            .collect();
        let has_oit = see_through.iter().any(|&b| b);
        if has_oit {
            let oit = self
                .oit
                .get_or_insert_with(|| Oit::new(device, DEPTH_FORMAT, true));
            let t = self.targets.as_mut().expect("allocated above");
            if t.oit.is_none() {
                t.oit = Some(oit.targets(device, width, height));
            }
        }
        let camera = Self::camera(&params.view);
        let effects = params.mode == ViewMode::SceneEffects;
        let graph = if effects {
            Some(self.render_effects(device, queue, params, &opaque, camera)?)
        } else {
            None
        };
        let t = self.targets.as_ref().expect("allocated above");
        let inputs = SaoInputs {
            depth: &t.main.depth,
            normals: t
                .main
                .normals
                .as_ref()
                .filter(|_| params.prepass_normals)
                .map(|texture| NormalInput {
                    texture,
                    encoding: NormalEncoding::Signed,
                    space: sao::NormalSpace::View,
                }),
            second_layer: t.second.as_ref().filter(|_| params.second_layer),
        };
        // The camera's transform, for temporal accumulation's reprojection.
        self.node.set_world_to_view(params.view.view_matrix());
        self.node
            .prepare(device, queue, &inputs, &camera, params.settings)?;

        let projection = camera.projection_matrix(width, height);
        self.last_camera = Some((params.view, projection));
        self.last_see_through.clone_from(&see_through);
        let mut encoder = device.create_command_encoder(&Default::default());
        let (prepass, vertex_ao) = match (
            draws_vertex_ao,
            &self.vertex_ao_prepass,
            t.vertex_ao.as_ref(),
        ) {
            (true, Some(prepass), Some(target)) => (prepass, Some(target)),
            _ => (&self.prepass, None),
        };
        prepass
            .encode_with_surface(
                queue,
                &mut encoder,
                &self.gpu_scene,
                &t.main,
                &t.surface,
                vertex_ao,
                &params.view,
                projection,
                &opaque,
            )
            .map_err(|e| match e {
                SurfaceError::VertexAo(e) => RenderError::VertexAo(e),
                e => RenderError::Surface(e),
            })?;
        let method = if draws_vertex_ao {
            method
        } else {
            AoMethod::Sao
        };
        // The node runs only when the view shows SAO or its depth pyramid
        // (the effects view's graph ran its own above).
        let runs_sao = match params.mode {
            ViewMode::WithAo | ViewMode::AoOnly | ViewMode::Split => method != AoMethod::Vertex,
            ViewMode::WithoutAo | ViewMode::SceneEffects => false,
            ViewMode::LinearDepth | ViewMode::Normals | ViewMode::Mip => true,
        };
        if let (true, true, Some(peel), Some(second)) =
            (runs_sao, params.second_layer, &self.peel, &t.second)
        {
            // Built for this prepass's targets: the checks cannot fail.
            let peeled = peel.encode(
                device,
                queue,
                &mut encoder,
                &self.gpu_scene,
                &t.main.depth,
                second,
                &params.view,
                projection,
                params.settings.layer_separation_world(),
                &opaque,
            );
            debug_assert!(peeled.is_ok(), "depth peel: {peeled:?}");
        }
        let mask: Vec<bool> = opaque
            .iter()
            .zip(params.ao_only)
            .map(|(&v, &a)| v && a)
            .collect();
        // (The effects view shades AO-only objects: the panel says so.)
        let has_mask = !effects && mask.iter().any(|&m| m);
        if has_mask {
            self.mask_prepass.encode(
                queue,
                &mut encoder,
                &self.gpu_scene,
                &t.mask,
                &params.view,
                projection,
                &mask,
            );
        }
        if runs_sao {
            self.node.encode(&mut encoder);
        }
        if let (true, Some(oit), Some(targets)) = (has_oit, &self.oit, &t.oit) {
            oit.encode(
                device,
                queue,
                &mut encoder,
                &self.gpu_scene,
                &t.main.depth,
                targets,
                &OitFrame {
                    view: &params.view,
                    projection,
                    sun_world: SUN_WORLD,
                    drawn: &see_through,
                    opacity: params.opacity,
                    tints: params.tints,
                    clip: params.clip,
                },
            );
        }
        let composite = Composite {
            has_mask,
            method,
            has_oit,
            effects,
        };
        self.write_params(queue, params, width, height, &composite);
        self.encode_display(device, &mut encoder, &composite);
        queue.submit([encoder.finish()]);
        let passes = if runs_sao {
            self.node.read_timings(device)?
        } else {
            None
        };
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Sao(SaoError::Readback(e.to_string())))?;
        Ok(FrameStats {
            passes,
            wall_ms: start.elapsed().as_secs_f64() * 1e3,
            reallocated,
            // The effects graph runs SAO where its effects ask for it.
            sao_ran: runs_sao || effects,
            graph,
        })
    }

    /// The effects view's graph into the effects picture: the opaque
    /// objects only (see-through ones are composited over it like in the
    /// other views), the scene's triangles cut by the clipping planes (the
    /// graph's prepass does not test planes; the cut scene is uploaded once
    /// per set of planes).
    fn render_effects(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        params: &FrameParams<'_>,
        opaque: &[bool],
        camera: SaoCamera,
    ) -> Result<GraphFrame, RenderError> {
        let t = self.targets.as_mut().expect("allocated");
        let lit = t.effects_lit.get_or_insert_with(|| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some("viewer effects picture"),
                size: t.color.size(),
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: COLOR_FORMAT,
                usage: wgpu::TextureUsages::TEXTURE_BINDING
                    | wgpu::TextureUsages::COPY_DST
                    | wgpu::TextureUsages::COPY_SRC,
                view_formats: &[],
            })
        });
        let scene = if params.clip.planes().is_empty() {
            &self.gpu_scene
        } else {
            if self
                .effects_scene
                .as_ref()
                .is_none_or(|(planes, _)| planes != params.clip)
            {
                let cut = params.clip.clip_scene(params.scene);
                let gpu = GpuScene::new(device, &cut).map_err(RenderError::Scene)?;
                self.effects_scene = Some((params.clip.clone(), gpu));
            }
            &self.effects_scene.as_ref().expect("uploaded above").1
        };
        EffectsRenderer::render(
            &mut self.effects,
            device,
            queue,
            scene,
            params.effects,
            params.view,
            camera,
            opaque,
            *params.settings,
            params.second_layer,
            lit,
        )
        .map_err(RenderError::Graph)
    }

    fn allocate(&self, device: &wgpu::Device, width: u32, height: u32) -> Targets {
        let color = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("viewer color"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: COLOR_FORMAT,
            usage: wgpu::TextureUsages::STORAGE_BINDING
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let color_view = color.create_view(&wgpu::TextureViewDescriptor {
            usage: Some(wgpu::TextureUsages::TEXTURE_BINDING),
            ..Default::default()
        });
        Targets {
            main: self.prepass.targets(device, width, height),
            surface: self
                .prepass
                .surface_targets(device, width, height)
                .expect("the main prepass writes the surface targets"),
            mask: self.mask_prepass.targets(device, width, height),
            color,
            color_view,
            vertex_ao: None,
            second: None,
            oit: None,
            effects_lit: None,
            pick: None,
        }
    }

    fn write_params(
        &self,
        queue: &wgpu::Queue,
        params: &FrameParams<'_>,
        width: u32,
        height: u32,
        composite: &Composite,
    ) {
        let view_matrix = params.view.view_matrix();
        let sun = view_matrix
            .transform_vector3(SUN_WORLD)
            .as_vec3()
            .normalize_or(Vec3::Z);
        let (w, h) = (f64::from(width), f64::from(height));
        let p11 = 1.0 / (0.5 * params.view.fov_y).tan();
        let p00 = p11 * h / w;
        let info = [2.0 / (w * p00), -2.0 / (h * p11), -1.0 / p00, 1.0 / p11].map(|v| v as f32);
        let split_x = (params.split.clamp(0.0, 1.0) * width as f32).round() as u32;
        let mip = params.mip.min(self.node.mip_levels() - 1);
        let mut data = [0u32; 20];
        let floats = [sun.x, sun.y, sun.z, 0.0, info[0], info[1], info[2], info[3]];
        for (d, f) in data.iter_mut().zip(floats) {
            *d = f.to_bits();
        }
        data[8] = params.mode.code();
        data[9] = split_x;
        data[10] = mip;
        data[11] = u32::from(composite.has_mask);
        let (near, far) = params.depth_range;
        let near = near.max(1e-6);
        data[12] = near.to_bits();
        data[13] = far.max(near * 1.001).to_bits();
        data[14] = composite.method.code();
        data[15] = u32::from(composite.has_oit);
        // The graph's environment lighting tone-maps; its plain shading does not.
        data[16] = u32::from(params.effects.environment.is_some());
        queue.write_buffer(&self.uniform, 0, bytemuck::cast_slice(&data));
    }

    fn encode_display(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        composite: &Composite,
    ) {
        let t = self.targets.as_ref().expect("allocated");
        let view = |tex: &wgpu::Texture| tex.create_view(&Default::default());
        let normals = view(t.main.normals.as_ref().expect("normal prepass"));
        let zpyr = self.node.linear_depth().create_view(&Default::default());
        let depth_all = view(&t.main.depth);
        let depth_mask = view(if composite.has_mask {
            &t.mask.depth
        } else {
            &t.main.depth
        });
        let out = view(&t.color);
        let albedo = view(&t.surface.albedo);
        let object_id = view(&t.surface.object_id);
        let oit_views = t
            .oit
            .as_ref()
            .filter(|_| composite.has_oit)
            .map(|o| (view(&o.accum), view(&o.reveal)));
        let vertex_ao = t
            .vertex_ao
            .as_ref()
            .filter(|_| composite.method.needs_vertex_ao())
            .map(view);
        let effects_lit = t
            .effects_lit
            .as_ref()
            .filter(|_| composite.effects)
            .map(view);
        use wgpu::BindingResource as R;
        let resources = [
            self.uniform.as_entire_binding(),
            R::TextureView(&normals),
            R::TextureView(self.node.output()),
            R::TextureView(&zpyr),
            R::TextureView(&depth_all),
            R::TextureView(&depth_mask),
            R::TextureView(&out),
            R::TextureView(vertex_ao.as_ref().unwrap_or(&self.no_vertex_ao)),
            R::TextureView(&albedo),
            R::TextureView(&object_id),
            self.tints.as_entire_binding(),
            R::TextureView(oit_views.as_ref().map_or(&self.no_oit.0, |v| &v.0)),
            R::TextureView(oit_views.as_ref().map_or(&self.no_oit.1, |v| &v.1)),
            R::TextureView(effects_lit.as_ref().unwrap_or(&self.no_effects)),
        ];
        let entries: Vec<wgpu::BindGroupEntry> = resources
            .into_iter()
            .enumerate()
            .map(|(i, resource)| wgpu::BindGroupEntry {
                binding: i as u32,
                resource,
            })
            .collect();
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("viewer display"),
            layout: &self.pipeline.get_bind_group_layout(0),
            entries: &entries,
        });
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("viewer display"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.dispatch_workgroups(t.color.width().div_ceil(8), t.color.height().div_ceil(8), 1);
    }

    /// Uploads the per-object override colours where they changed.
    fn write_tints(&mut self, queue: &wgpu::Queue, tints: &[[f32; 4]]) {
        let n = self.tints_written.len();
        let wanted = |i: usize| tints.get(i).copied().unwrap_or([0.0; 4]);
        if (0..n).all(|i| self.tints_written[i] == wanted(i)) {
            return;
        }
        self.tints_written = (0..n).map(wanted).collect();
        if n > 0 {
            queue.write_buffer(&self.tints, 0, bytemuck::cast_slice(&self.tints_written));
        }
    }

    /// What lies under pixel (`x`, `y`) of the last frame: the object-id
    /// and depth targets' texels there, read back (blocking), and, when the
    /// frame had see-through objects (which the prepass leaves out), theirs:
    /// they are drawn for this into pick targets of their own (the prepass
    /// with the frame's camera and clipping planes, see-through objects
    /// only), so picking costs nothing per frame. An empty probe on sky,
    /// outside the image, or after a frame that wrote no object ids (the
    /// effects view).
    pub fn probe(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        x: u32,
        y: u32,
    ) -> Result<PixelProbe, String> {
        let Some((view, projection)) = self.last_camera else {
            return Ok(PixelProbe::default());
        };
        let t = self.targets.as_mut().ok_or("nothing rendered yet")?;
        let (w, h) = (t.color.width(), t.color.height());
        if x >= w || y >= h {
            return Ok(PixelProbe::default());
        }
        let see_through = self.last_see_through.iter().any(|&b| b);
        if see_through && t.pick.is_none() {
            let surface = self
                .prepass
                .surface_targets(device, w, h)
                .expect("the main prepass writes the surface targets");
            t.pick = Some((self.prepass.targets(device, w, h), surface));
        }
        let t = self.targets.as_ref().expect("allocated");
        let opaque = (&t.surface.object_id, &t.main.depth);
        let behind = match (&t.pick, see_through) {
            (Some((depth, surface)), true) => {
                let mut encoder = device.create_command_encoder(&Default::default());
                // The frame's clipping planes are still set on the prepass.
                self.prepass
                    .encode_with_surface(
                        queue,
                        &mut encoder,
                        &self.gpu_scene,
                        depth,
                        surface,
                        None,
                        &view,
                        projection,
                        &self.last_see_through,
                    )
                    .map_err(|e| e.to_string())?;
                queue.submit([encoder.finish()]);
                Some((&surface.object_id, &depth.depth))
            }
            _ => None,
        };
        let [opaque, see_through] =
            self.read_hits(device, queue, [opaque, behind.unwrap_or(opaque)], x, y)?;
        Ok(PixelProbe {
            opaque,
            see_through: see_through.filter(|_| behind.is_some()),
        })
    }

    /// The object a click at pixel (`x`, `y`) of the last frame picks (its
    /// index in `Scene::objects`; [`PixelProbe::pick`]), or `None` on sky or
    /// outside the image.
    pub fn pick(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        x: u32,
        y: u32,
        through: bool,
    ) -> Result<Option<usize>, String> {
        Ok(self.probe(device, queue, x, y)?.pick(through))
    }

    /// The surface each (object id, depth) target pair holds at (`x`, `y`)
    /// (inside both), read by a one-invocation compute pass.
    fn read_hits(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        pairs: [(&wgpu::Texture, &wgpu::Texture); 2],
        x: u32,
        y: u32,
    ) -> Result<[Option<PixelHit>; 2], String> {
        let at = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("picked pixel"),
            size: 16,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        queue.write_buffer(&at, 0, bytemuck::cast_slice(&[x, y, 0u32, 0]));
        let out = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("picked texels"),
            size: 16,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let view = |t: &wgpu::Texture| t.create_view(&Default::default());
        let views = [
            view(pairs[0].0),
            view(pairs[0].1),
            view(pairs[1].0),
            view(pairs[1].1),
        ];
        use wgpu::BindingResource as R;
        let mut entries = vec![wgpu::BindGroupEntry {
            binding: 0,
            resource: at.as_entire_binding(),
        }];
        entries.extend(views.iter().enumerate().map(|(k, v)| wgpu::BindGroupEntry {
            binding: k as u32 + 1,
            resource: R::TextureView(v),
        }));
        entries.push(wgpu::BindGroupEntry {
            binding: 5,
            resource: out.as_entire_binding(),
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("pick"),
            layout: &self.pick_pipeline.get_bind_group_layout(0),
            entries: &entries,
        });
        let mut encoder = device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("pick"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.pick_pipeline);
            pass.set_bind_group(0, &bind_group, &[]);
            pass.dispatch_workgroups(1, 1, 1);
        }
        queue.submit([encoder.finish()]);
        let bytes = sao_testkit::read_buffer(device, queue, &out, 16)?;
        let words: Vec<u32> = bytes
            .chunks_exact(4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        let objects = self.gpu_scene.object_count();
        Ok(std::array::from_fn(|i| {
            let object = words[2 * i].checked_sub(1)? as usize;
            let depth = f32::from_bits(words[2 * i + 1]);
            (object < objects).then_some(PixelHit { object, depth })
        }))
    }

    /// The world point shown at pixel centre (`x`, `y`) of the last frame at
    /// `depth` (reversed-Z, as [`PixelHit::depth`]); `None` before a frame,
    /// after one without object ids, or for the far plane.
    pub fn unproject(&self, x: u32, y: u32, depth: f32) -> Option<DVec3> {
        let (view, projection) = self.last_camera?;
        let t = self.targets.as_ref()?;
        let (w, h) = (f64::from(t.color.width()), f64::from(t.color.height()));
        if !(depth > 0.0 && depth.is_finite()) {
            return None;
        }
        let ndc = glam::DVec4::new(
            2.0 * (f64::from(x) + 0.5) / w - 1.0,
            1.0 - 2.0 * (f64::from(y) + 0.5) / h,
            f64::from(depth),
            1.0,
        );
        let p = projection.inverse() * ndc;
        let p = p.truncate() / p.w;
        let world = view.view_matrix().inverse().transform_point3(p);
        world.is_finite().then_some(world)
    }

    /// The last frame's gamma-encoded image (what egui shows), if any.
    pub fn color_view(&self) -> Option<&wgpu::TextureView> {
        self.targets.as_ref().map(|t| &t.color_view)
    }

    /// Copies the effects graph's picture of the last effects-view frame to
    /// the CPU (gamma-encoded RGBA8): what the graph drew, before the
    /// colours and the see-through objects were composited over it.
    pub fn read_effects_picture(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
    ) -> Result<image::RgbaImage, String> {
        let t = self.targets.as_ref().ok_or("nothing rendered yet")?;
        let lit = t.effects_lit.as_ref().ok_or("no effects-view frame yet")?;
        crate::screenshot::read_rgba8(device, queue, lit)
    }

    /// Copies the last frame's image to the CPU (gamma-encoded RGBA8).
    pub fn read_color(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
    ) -> Result<image::RgbaImage, String> {
        let t = self.targets.as_ref().ok_or("nothing rendered yet")?;
        crate::screenshot::read_rgba8(device, queue, &t.color)
    }
}

/// The per-object override colour buffer (at least one entry: no empty bindings).
fn tint_buffer(device: &wgpu::Device, objects: usize) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("viewer object colours"),
        size: 16 * objects.max(1) as u64,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// What the display pass composites besides the view's own inputs.
#[derive(Clone, Copy)]
struct Composite {
    /// Some objects are drawn as AO only (the mask depth holds them).
    has_mask: bool,
    /// The visibility the AO views use.
    method: AoMethod,
    /// The transparency targets hold see-through objects.
    has_oit: bool,
    /// The effects picture holds this frame's effects graph output.
    effects: bool,
}

/// A 1x1 texture of `format` to bind where a pass's target does not exist.
fn stand_in(device: &wgpu::Device, label: &str, format: wgpu::TextureFormat) -> wgpu::TextureView {
    device
        .create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d::default(),
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        })
        .create_view(&Default::default())
}

#[cfg(test)]
mod tests {
    /// display.wgsl inverts the effects graph's display transform with
    /// EXPOSURE 1 and gamma 2.2; the graph's shader must still say so.
    #[test]
    fn the_effects_decode_follows_the_graphs_display_transform() {
        let graph = include_str!("../../sao-graph/src/shaders/common.wgsl");
        for line in [
            "const EXPOSURE: f32 = 1.0;",
            "const DISPLAY_GAMMA: f32 = 2.2;",
            "let mapped = vec3<f32>(1.0) - exp(-c * EXPOSURE);",
        ] {
            assert!(
                graph.contains(line),
                "sao-graph's display transform changed: {line}"
            );
        }
        let viewer = include_str!("display.wgsl");
        assert!(viewer.contains("-log(max(vec3<f32>(1.0) - m, vec3<f32>(1e-6)))"));
    }
}
