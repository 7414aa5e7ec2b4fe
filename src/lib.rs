//! Support code shared by the workspace's examples, tests and benches: the
//! benchmark harness (sweep, report, plots, calibration, vertex AO timing)
//! and one call that renders a scene's depth prepass and runs the SAO node
//! over it. The headless device and readback are sao-testkit's
//! (re-exported here as [`Gpu`]).

pub mod bench;
pub mod calibrate;
pub mod plots;
pub mod report;
pub mod sweep;
pub mod vertex_ao;

use glam::DMat4;
use sao::{DepthConvention, SaoCamera, SaoDescriptor, SaoInputs, SaoNode, SaoSettings};
use sao_scene::gpu::GpuScene;
use sao_scene::prepass::{Prepass, PrepassTargets};
use sao_scene::{Scene, View};

pub use sao_testkit::{Gpu, NO_ADAPTER_HELP};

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
        let prepass = Prepass::new(
            &gpu.device,
            depth_format,
            with_normals,
            camera.depth == DepthConvention::ReversedZ,
        );
        let targets = prepass.targets(&gpu.device, width, height);
        let node = SaoNode::new(
            &gpu.device,
            &SaoDescriptor {
                timestamps,
                ..Default::default()
            },
        )?;
        Ok(Self {
            gpu_scene: GpuScene::new(&gpu.device, scene)?,
            prepass,
            targets,
            node,
            camera,
            view,
        })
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
        let camera = Self::camera_for(&scene.view, DepthConvention::ReversedZ);
        let format = wgpu::TextureFormat::Depth32Float;
        Self::new(
            gpu,
            scene,
            scene.view,
            camera,
            format,
            with_normals,
            width,
            height,
            timestamps,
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
        };
        // The camera's transform, for temporal accumulation's reprojection.
        self.node.set_world_to_view(self.view.view_matrix());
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
        gpu.read_f32(self.node.output_texture(), 0, 2)
            .chunks_exact(2)
            .map(|c| c[0])
            .collect()
    }
}

/// Writes a grey PNG of values in [0, 1].
pub fn write_grey_png(
    path: &std::path::Path,
    width: u32,
    height: u32,
    values: &[f32],
) -> image::ImageResult<()> {
    let bytes: Vec<u8> = values
        .iter()
        .map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
        .collect();
    image::GrayImage::from_raw(width, height, bytes)
        .expect("size matches")
        .save(path)
}
