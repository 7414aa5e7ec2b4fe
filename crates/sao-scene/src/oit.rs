//! See-through objects by weighted blended order-independent transparency
//! (`oit.wgsl`; McGuire and Bavoil, "Weighted Blended Order-Independent
//! Transparency", JCGT 2013). The objects drawn here are left out of the
//! depth prepass (so SAO sees only the opaque ones, and an object behind
//! glass keeps its own occlusion); they are depth-tested against the
//! opaque depth without writing it, into two targets
//! ([`OitTargets`]): `accum` (premultiplied colour times a depth weight,
//! summed) and `reveal` (the product of `1 - alpha`). The result does not
//! depend on the order the triangles are drawn in. A composite then takes
//! `opaque * reveal + accum.rgb / max(accum.a, 1e-5) * (1 - reveal)`.

use crate::View;
use crate::clip::ClipPlanes;
use crate::gpu::GpuScene;
use crate::pipeline;
use glam::{DMat4, DVec3};
use wgpu::util::DeviceExt;

/// The weighted colour sum: rgb = sum of w * alpha * colour (linear), a =
/// sum of w * alpha; cleared to 0.
pub const ACCUM_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// The revealage: the product of `1 - alpha` over the see-through surfaces
/// in front of the opaque one; cleared to 1.
pub const REVEAL_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R16Float;

/// The two targets of one size.
pub struct OitTargets {
    /// [`ACCUM_FORMAT`], `RENDER_ATTACHMENT | TEXTURE_BINDING | COPY_SRC`.
    pub accum: wgpu::Texture,
    /// [`REVEAL_FORMAT`], the same usages.
    pub reveal: wgpu::Texture,
}

/// The transparency pass.
pub struct Oit {
    pipeline: wgpu::RenderPipeline,
    uniform: wgpu::Buffer,
    layout: wgpu::BindGroupLayout,
    depth_format: wgpu::TextureFormat,
    reversed_z: bool,
}

/// One transparency pass call's inputs besides the scene and targets.
pub struct OitFrame<'a> {
    /// The camera.
    pub view: &'a View,
    /// Its projection (the prepass's).
    pub projection: DMat4,
    /// Direction to the sun, world space (normalised here).
    pub sun_world: DVec3,
    /// Per object: drawn here (the see-through ones).
    pub drawn: &'a [bool],
    /// Per object: opacity in `[0, 1]` (missing: 1).
    pub opacity: &'a [f32],
    /// Per object: an override colour (linear rgb in xyz) where w >= 0.5;
    /// else the vertex colours (missing: the vertex colours).
    pub tints: &'a [[f32; 4]],
    /// What to clip away (as the prepass does).
    pub clip: &'a ClipPlanes,
}

impl Oit {
    /// The pass for an opaque depth of `depth_format` (single-sampled);
    /// `reversed_z` as the prepass that wrote it.
    pub fn new(device: &wgpu::Device, depth_format: wgpu::TextureFormat, reversed_z: bool) -> Self {
        let module = crate::shade::shading_module(device, "oit", include_str!("oit.wgsl"));
        let uniform = pipeline::uniform_buffer(device, "oit frame", 208);
        let storage = |binding| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only: true },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("oit"),
            entries: &[pipeline::uniform_entry(0), storage(1), storage(2)],
        });
        let pipeline_layout = pipeline::pipeline_layout(device, "oit", &layout);
        let add = wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::One,
            dst_factor: wgpu::BlendFactor::One,
            operation: wgpu::BlendOperation::Add,
        };
        let reveal = wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::Zero,
            dst_factor: wgpu::BlendFactor::OneMinusSrc,
            operation: wgpu::BlendOperation::Add,
        };
        let targets = [
            Some(wgpu::ColorTargetState {
                format: ACCUM_FORMAT,
                blend: Some(wgpu::BlendState {
                    color: add,
                    alpha: add,
                }),
                write_mask: wgpu::ColorWrites::ALL,
            }),
            Some(wgpu::ColorTargetState {
                format: REVEAL_FORMAT,
                blend: Some(wgpu::BlendState {
                    color: reveal,
                    alpha: reveal,
                }),
                write_mask: wgpu::ColorWrites::ALL,
            }),
        ];
        let pipeline = pipeline::ScenePipeline {
            label: "oit",
            layout: &pipeline_layout,
            module: &module,
            vs: "vs",
            fs: Some("fs"),
            constants: &[],
            buffers: &[
                Some(pipeline::POSITION_NORMAL),
                Some(pipeline::COLOR),
                Some(pipeline::OBJECT_ID),
            ],
            targets: &targets,
            depth: pipeline::depth_test(depth_format, false, reversed_z),
            samples: 1,
        }
        .create(device);
        Self {
            pipeline,
            uniform,
            layout,
            depth_format,
            reversed_z,
        }
    }

    /// Targets of `width` x `height`.
    pub fn targets(&self, device: &wgpu::Device, width: u32, height: u32) -> OitTargets {
        let make =
            |label, format| pipeline::render_target(device, label, format, (width, height), 1);
        OitTargets {
            accum: make("oit accum", ACCUM_FORMAT),
            reveal: make("oit reveal", REVEAL_FORMAT),
        }
    }

    /// Whether it tests against reversed-Z depth.
    pub fn reversed_z(&self) -> bool {
        self.reversed_z
    }

    /// Clears `targets` and accumulates the objects `frame.drawn` marks,
    /// depth-tested against `opaque_depth` (the prepass's depth of the
    /// opaque objects, the targets' size, this pass's format; not written).
    /// With nothing marked the targets are only cleared (reveal 1: the
    /// composite gives the opaque picture unchanged).
    #[allow(clippy::too_many_arguments)]
    pub fn encode(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        scene: &GpuScene,
        opaque_depth: &wgpu::Texture,
        targets: &OitTargets,
        frame: &OitFrame<'_>,
    ) {
        debug_assert_eq!(opaque_depth.format(), self.depth_format);
        let sun = frame
            .view
            .view_matrix()
            .transform_vector3(frame.sun_world)
            .normalize_or(DVec3::Z)
            .as_vec3();
        let mut data = [0.0f32; 52];
        data[..32].copy_from_slice(&pipeline::matrices(scene, frame.view, frame.projection));
        data[32..35].copy_from_slice(&sun.to_array());
        data[36..].copy_from_slice(&frame.clip.uniform(scene.origin, frame.view.view_matrix()));
        queue.write_buffer(&self.uniform, 0, bytemuck::cast_slice(&data));
        let n = scene.object_count().max(1);
        let opacity: Vec<f32> = (0..n)
            .map(|i| {
                let a = frame.opacity.get(i).copied().unwrap_or(1.0);
                if a.is_nan() { 0.0 } else { a.clamp(0.0, 1.0) }
            })
            .collect();
        let tints: Vec<[f32; 4]> = (0..n)
            .map(|i| frame.tints.get(i).copied().unwrap_or([0.0; 4]))
            .collect();
        let buffer = |label, contents: &[u8]| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage: wgpu::BufferUsages::STORAGE,
            })
        };
        let tint_buffer = buffer("oit tints", bytemuck::cast_slice(&tints));
        let opacity_buffer = buffer("oit opacity", bytemuck::cast_slice(&opacity));
        let bind_group = pipeline::bind_group(
            device,
            "oit",
            &self.layout,
            &[
                self.uniform.as_entire_binding(),
                tint_buffer.as_entire_binding(),
                opacity_buffer.as_entire_binding(),
            ],
        );
        let accum = targets.accum.create_view(&Default::default());
        let reveal = targets.reveal.create_view(&Default::default());
        let depth = opaque_depth.create_view(&Default::default());
        let mut pass = pipeline::begin_pass(
            encoder,
            "oit",
            &[
                Some(pipeline::color_attachment(&accum, wgpu::Color::TRANSPARENT)),
                Some(pipeline::color_attachment(&reveal, wgpu::Color::WHITE)),
            ],
            &depth,
            self.depth_format,
            None,
        );
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.set_vertex_buffer(1, scene.colors.slice(..));
        pass.set_vertex_buffer(2, scene.object_ids.slice(..));
        let drawn: Vec<bool> = (0..scene.object_count())
            .map(|i| frame.drawn.get(i).copied().unwrap_or(false))
            .collect();
        pipeline::draw(&mut pass, scene, &drawn);
    }
}
