//! Support code shared by the workspace's examples, tests and benches: a
//! headless device, texture readback, and one call that renders a scene's
//! depth prepass and runs the SAO node over it.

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

/// What to tell someone whose machine has no adapter.
pub const NO_ADAPTER_HELP: &str = "no wgpu adapter found. On a machine without a GPU install Mesa's \
lavapipe (Vulkan on the CPU): `apt-get install -y libvulkan1 mesa-vulkan-drivers`, then run with \
WGPU_BACKEND=vulkan";

/// A headless device.
pub struct Gpu {
    /// The instance (for `generate_report`: live resource counts).
    pub instance: wgpu::Instance,
    /// The adapter.
    pub adapter: wgpu::Adapter,
    /// The device; every validation error panics (tests fail on them).
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
}

impl Gpu {
    /// The first adapter (backend from WGPU_BACKEND, else all compiled in),
    /// with TIMESTAMP_QUERY when it has it. Errors say how to install lavapipe.
    pub fn new() -> Result<Self, String> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter =
            pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions::default()))
                .map_err(|e| format!("{NO_ADAPTER_HELP} ({e})"))?;
        SaoNode::check_support(&adapter).map_err(|e| e.to_string())?;
        let optional = wgpu::Features::TIMESTAMP_QUERY | wgpu::Features::DEPTH32FLOAT_STENCIL8;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("sao headless"),
            required_features: SaoNode::required_features() | (adapter.features() & optional),
            required_limits: wgpu::Limits {
                max_texture_dimension_2d: adapter.limits().max_texture_dimension_2d,
                ..SaoNode::required_limits().using_resolution(wgpu::Limits::default())
            },
            ..Default::default()
        }))
        .map_err(|e| format!("request_device failed: {e}"))?;
        device.on_uncaptured_error(std::sync::Arc::new(|e: wgpu::Error| {
            panic!("wgpu validation error: {e}")
        }));
        Ok(Self {
            instance,
            adapter,
            device,
            queue,
        })
    }

    /// Like [`Gpu::new`] but panics with the install hint (for tests).
    pub fn expect() -> Self {
        Self::new().unwrap_or_else(|e| panic!("{e}"))
    }

    /// "name (driver, backend)".
    pub fn describe(&self) -> String {
        let i = self.adapter.get_info();
        format!(
            "{} ({} {}, {:?})",
            i.name, i.driver, i.driver_info, i.backend
        )
    }

    /// Copies mip `level` of a texture with `bytes_per_texel` bytes per texel
    /// (depth aspect for depth formats) and returns it tightly packed.
    pub fn read_texture(
        &self,
        texture: &wgpu::Texture,
        level: u32,
        bytes_per_texel: u32,
    ) -> Vec<u8> {
        let (w, h) = (
            (texture.width() >> level).max(1),
            (texture.height() >> level).max(1),
        );
        let row = (w * bytes_per_texel).div_ceil(256) * 256;
        let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: u64::from(row * h),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = self.device.create_command_encoder(&Default::default());
        let aspect = if texture.format().is_depth_stencil_format() {
            wgpu::TextureAspect::DepthOnly
        } else {
            wgpu::TextureAspect::All
        };
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture,
                mip_level: level,
                origin: wgpu::Origin3d::ZERO,
                aspect,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row),
                    rows_per_image: None,
                },
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        self.queue.submit([encoder.finish()]);
        buffer
            .slice(..)
            .map_async(wgpu::MapMode::Read, |r| r.expect("map readback"));
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .expect("poll");
        let mapped = buffer.slice(..).get_mapped_range().expect("mapped range");
        let mut out = Vec::with_capacity((w * h * bytes_per_texel) as usize);
        for y in 0..h {
            let start = (y * row) as usize;
            out.extend_from_slice(&mapped[start..start + (w * bytes_per_texel) as usize]);
        }
        out
    }

    /// Reads an f32-per-channel texture level as f32s.
    pub fn read_f32(&self, texture: &wgpu::Texture, level: u32, channels: u32) -> Vec<f32> {
        bytemuck::pod_collect_to_vec(&self.read_texture(texture, level, 4 * channels))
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
