//! The scenes the harness runs on: procedural names, the coverage group's
//! grounds and glTF paths ([`load`]), and [`SceneRun`], one scene's prepass
//! and SAO node ready to render.

use glam::{DMat4, Vec3};
use sao::{DepthConvention, SaoCamera, SaoDescriptor, SaoInputs, SaoNode, SaoSettings};
use sao_scene::gpu::GpuScene;
use sao_scene::peel::Peel;
use sao_scene::prepass::{Prepass, PrepassTargets};
use sao_scene::{Scene, View};
use sao_testkit::Gpu;

/// Scene names starting with this are a square ground of the given half
/// side with three boxes, seen from 10 m straight above (the coverage group).
pub const COVERAGE_SCENE: &str = "ground from above, half side ";

fn coverage_scene(half: f32) -> Scene {
    let b = |x: f32, z: f32, h: f32| {
        (
            Vec3::new(x - 0.4, 0.0, z - 0.4),
            Vec3::new(x + 0.4, h, z + 0.4),
        )
    };
    let view = View {
        eye: glam::DVec3::new(0.0, 10.0, 0.0),
        target: glam::DVec3::ZERO,
        fov_y: 1.0,
        near: 0.05,
        far: 100.0,
    };
    let extent = 0.6 * half.min(5.0);
    let boxes = [
        b(-extent, 0.0, 1.0),
        b(extent, extent, 0.6),
        b(0.0, -extent, 1.5),
    ];
    sao_scene::procedural::boxes("ground from above", Some(half), &boxes, view)
}

/// Fraction of a glTF scene's vertices its harness view keeps in the frame
/// ([`sao_scene::Scene::filling_view`]): the view fills with geometry.
pub const FILL_FRACTION: f64 = 0.5;

/// A procedural scene by name, a coverage scene ([`COVERAGE_SCENE`]), or a
/// glTF file by path (`.glb` / `.gltf`), seen through its filling view
/// ([`FILL_FRACTION`]).
pub fn load(name: &str) -> Result<Scene, String> {
    if let Some(half) = name.strip_prefix(COVERAGE_SCENE) {
        let half: f32 = half.parse().map_err(|_| format!("{name}: bad half side"))?;
        return Ok(coverage_scene(half));
    }
    if name.ends_with(".glb") || name.ends_with(".gltf") {
        let mut scene = sao_scene::load_gltf(name).map_err(|e| format!("{name}: {e}"))?;
        scene.view = scene.filling_view(FILL_FRACTION);
        Ok(scene)
    } else {
        sao_scene::procedural::by_name(name).map_err(|e| e.to_string())
    }
}

/// A scene ready to draw: its GPU buffers and the prepass.
pub struct SceneRun {
    /// The uploaded scene.
    pub gpu_scene: GpuScene,
    /// Depth (+ normal) prepass.
    pub prepass: Prepass,
    /// Its targets.
    pub targets: PrepassTargets,
    /// The SAO node.
    pub node: SaoNode,
    /// Camera used for the prepass and the node.
    pub camera: SaoCamera,
    /// The placement.
    pub view: View,
    /// The depth peel and its second-layer target, when the node is fed a
    /// second depth layer ([`Self::set_second_layer`]).
    pub second: Option<(Peel, wgpu::Texture)>,
}

/// Why a [`SceneRun`] could not be built.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The node refused the device or descriptor.
    #[error(transparent)]
    Sao(#[from] sao::SaoError),
    /// The scene does not fit the device's buffers.
    #[error(transparent)]
    Scene(#[from] sao_scene::gpu::GpuSceneError),
}

impl SceneRun {
    /// Uploads `scene` and builds a prepass of `depth_format` at `width` x `height`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        gpu: &Gpu,
        scene: &Scene,
        view: View,
        camera: SaoCamera,
        depth_format: wgpu::TextureFormat,
        with_normals: bool,
        width: u32,
        height: u32,
        timestamps: bool,
    ) -> Result<Self, RunError> {
        let desc = SaoDescriptor {
            timestamps,
            ..Default::default()
        };
        Self::new_with(
            gpu,
            scene,
            view,
            camera,
            depth_format,
            with_normals,
            width,
            height,
            &desc,
        )
    }

    /// [`Self::new`] with the node built from `desc` (its output format,
    /// sampling pattern, timestamps).
    #[allow(clippy::too_many_arguments)]
    pub fn new_with(
        gpu: &Gpu,
        scene: &Scene,
        view: View,
        camera: SaoCamera,
        depth_format: wgpu::TextureFormat,
        with_normals: bool,
        width: u32,
        height: u32,
        desc: &SaoDescriptor,
    ) -> Result<Self, RunError> {
        // The prepass targets are created before the node sees the size:
        // refuse a bad one here with the node's own error (a texture of side
        // 0 or beyond the device's limit would be a wgpu validation error).
        let max = gpu.device.limits().max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(sao::SaoError::InvalidSize { width, height, max }.into());
        }
        let prepass = Prepass::new(
            &gpu.device,
            depth_format,
            with_normals,
            camera.depth == DepthConvention::ReversedZ,
        );
        let targets = prepass.targets(&gpu.device, width, height);
        let node = SaoNode::new(&gpu.device, desc)?;
        Ok(Self {
            gpu_scene: GpuScene::new(&gpu.device, scene)?,
            prepass,
            targets,
            node,
            camera,
            view,
            second: None,
        })
    }

    /// Renders (on) or stops rendering (off) a second depth layer with the
    /// depth peel every frame and feeds it to the node, at the separation
    /// of the settings each `render` gets.
    pub fn set_second_layer(&mut self, gpu: &Gpu, on: bool) {
        if on && self.second.is_none() {
            let peel = Peel::new(&gpu.device, &self.prepass);
            let target = peel.target(
                &gpu.device,
                self.targets.depth.width(),
                self.targets.depth.height(),
            );
            self.second = Some((peel, target));
        } else if !on {
            self.second = None;
        }
    }

    /// The common case: `scene` from its own suggested view, a reversed-Z
    /// perspective camera, a Depth32Float prepass.
    pub fn of_scene(
        gpu: &Gpu,
        scene: &Scene,
        width: u32,
        height: u32,
        with_normals: bool,
        timestamps: bool,
    ) -> Result<Self, RunError> {
        let desc = SaoDescriptor {
            timestamps,
            ..Default::default()
        };
        Self::of_scene_with(gpu, scene, width, height, with_normals, &desc)
    }

    /// [`Self::of_scene`] with the node built from `desc`.
    pub fn of_scene_with(
        gpu: &Gpu,
        scene: &Scene,
        width: u32,
        height: u32,
        with_normals: bool,
        desc: &SaoDescriptor,
    ) -> Result<Self, RunError> {
        let camera = Self::camera_for(&scene.view, DepthConvention::ReversedZ);
        let format = wgpu::TextureFormat::Depth32Float;
        Self::new_with(
            gpu,
            scene,
            scene.view,
            camera,
            format,
            with_normals,
            width,
            height,
            desc,
        )
    }

    /// The camera for a scene view with the given depth convention.
    pub fn camera_for(view: &View, depth: DepthConvention) -> SaoCamera {
        SaoCamera::perspective(view.fov_y, view.near, view.far, depth)
    }

    /// The projection matrix the prepass uses.
    pub fn projection(&self) -> DMat4 {
        self.camera
            .projection_matrix(self.targets.depth.width(), self.targets.depth.height())
    }

    /// Renders the prepass and the SAO passes in one submission. `use_normals`
    /// feeds the prepass normals to the node (requires a normal prepass).
    pub fn render(
        &mut self,
        gpu: &Gpu,
        settings: &SaoSettings,
        use_normals: bool,
    ) -> Result<(), sao::SaoError> {
        let world_to_view = self.view.view_matrix();
        self.render_with(gpu, settings, use_normals, world_to_view, None)
    }

    /// [`Self::render`] telling the node `world_to_view` as the camera (for
    /// temporal reprojection; the prepass still renders [`Self::view`]) and
    /// `motion` as this frame's motion vectors.
    pub fn render_with(
        &mut self,
        gpu: &Gpu,
        settings: &SaoSettings,
        use_normals: bool,
        world_to_view: DMat4,
        motion: Option<sao::MotionInput<'_>>,
    ) -> Result<(), sao::SaoError> {
        let normals = if use_normals {
            self.targets.normals.as_ref()
        } else {
            None
        };
        let inputs = SaoInputs {
            depth: &self.targets.depth,
            normals: normals.map(|texture| sao::NormalInput {
                texture,
                encoding: sao::NormalEncoding::Signed,
                space: sao::NormalSpace::View,
            }),
            second_layer: self.second.as_ref().map(|(_, t)| t),
        };
        // The camera's transform, for temporal accumulation's reprojection.
        self.node.set_world_to_view(world_to_view);
        self.node.set_motion_vectors(motion);
        self.node
            .prepare(&gpu.device, &gpu.queue, &inputs, &self.camera, settings)?;
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        self.prepass.encode(
            &gpu.queue,
            &mut encoder,
            &self.gpu_scene,
            &self.targets,
            &self.view,
            self.projection(),
            &[],
        );
        if let Some((peel, target)) = &self.second {
            peel.encode(
                &gpu.device,
                &gpu.queue,
                &mut encoder,
                &self.gpu_scene,
                &self.targets.depth,
                target,
                &self.view,
                self.projection(),
                settings.layer_separation_world(),
                &[],
            )
            .map_err(|e| sao::SaoError::Wgpu(format!("depth peel: {e}")))?;
        }
        self.node.encode(&mut encoder);
        gpu.queue.submit([encoder.finish()]);
        Ok(())
    }

    /// Which pixels of the last frame are geometry (not sky), from the
    /// node's linear depth: the mask for every metric.
    pub fn geometry(&self, gpu: &Gpu) -> Vec<bool> {
        sao_cpu::geometry_mask(&gpu.read_f32(self.node.linear_depth(), 0, 1))
    }

    /// The node's visibility channel, row-major.
    pub fn visibility(&self, gpu: &Gpu) -> Vec<f32> {
        gpu.read_f32(self.node.output_texture(), 0, 1)
    }
}
