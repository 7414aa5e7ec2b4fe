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
use crate::clip::ClipPlanes;
use crate::gpu::GpuScene;
use crate::pipeline;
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
    clip_planes: ClipPlanes,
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
        let uniform = pipeline::uniform_buffer(device, "depth peel frame", 224);
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("depth peel"),
            entries: &[
                pipeline::uniform_entry(0),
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
        let pipeline_layout = pipeline::pipeline_layout(device, "depth peel", &layout);
        let reversed_z = prepass.reversed_z();
        // Two-sided: the back faces of closed shells are the hidden layer.
        let pipeline = pipeline::ScenePipeline {
            label: "depth peel",
            layout: &pipeline_layout,
            module: &module,
            vs: "vs",
            fs: Some("fs"),
            constants: &[],
            buffers: &[Some(pipeline::POSITION_NORMAL)],
            targets: &[],
            depth: pipeline::depth_test(prepass.depth_format, true, reversed_z),
            samples: prepass.samples,
        }
        .create(device);
        Self {
            pipeline,
            layout,
            uniform,
            depth_format: prepass.depth_format,
            samples: prepass.samples,
            reversed_z,
            clip_planes: ClipPlanes::default(),
        }
    }

    /// The planes the following encodes clip by (world space): a fragment
    /// outside one is not part of the second layer (as the prepass leaves
    /// it out of the first).
    pub fn set_clip_planes(&mut self, planes: &ClipPlanes) {
        self.clip_planes = planes.clone();
    }

    /// A second-layer target of `width` x `height`: the first layer's
    /// format and sample count, `RENDER_ATTACHMENT | TEXTURE_BINDING | COPY_SRC`.
    pub fn target(&self, device: &wgpu::Device, width: u32, height: u32) -> wgpu::Texture {
        pipeline::render_target(
            device,
            "second depth layer",
            self.depth_format,
            (width, height),
            self.samples,
        )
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
        let rows = [
            projection.z_axis.z,
            projection.w_axis.z,
            projection.z_axis.w,
            projection.w_axis.w,
        ];
        let clear = if self.reversed_z { 0.0 } else { 1.0 };
        let mut data = [0.0f32; 56];
        data[..32].copy_from_slice(&pipeline::matrices(scene, view, projection));
        for (slot, r) in data[32..36].iter_mut().zip(rows) {
            *slot = r as f32;
        }
        data[36] = separation;
        data[37] = clear;
        data[40..].copy_from_slice(&self.clip_planes.uniform(scene.origin, view.view_matrix()));
        queue.write_buffer(&self.uniform, 0, bytemuck::cast_slice(&data));
        let first_view = first.create_view(&wgpu::TextureViewDescriptor {
            aspect: wgpu::TextureAspect::DepthOnly,
            ..Default::default()
        });
        let bind_group = pipeline::bind_group(
            device,
            "depth peel",
            &self.layout,
            &[
                self.uniform.as_entire_binding(),
                wgpu::BindingResource::TextureView(&first_view),
            ],
        );
        let second_view = second.create_view(&Default::default());
        let mut pass = pipeline::begin_pass(
            encoder,
            "depth peel",
            &[],
            &second_view,
            self.depth_format,
            Some(clear),
        );
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pipeline::draw(&mut pass, scene, visible);
        Ok(())
    }
}
