//! The passes' shaders and pipelines on Bevy's asset and pipeline caches.
//! [`SaoShaders`] (main world, then cloned to the render world) holds one
//! `Shader` asset per variant, made from `sao-core`'s WGSL with its
//! `override` constants specialised into `const`s (Bevy 0.19's pipeline
//! descriptors cannot set overrides). [`SaoPipelines`] (render world) holds
//! the bind-group layouts, the output format, stand-in textures for unused
//! bindings and the pipelines queued so far, one per [`Key`].

use std::collections::HashMap;
use std::num::NonZeroU64;

use bevy::asset::{Assets, Handle};
use bevy::ecs::prelude::*;
use bevy::render::render_resource::binding_types::{
    texture_2d, texture_2d_multisampled, texture_depth_2d, texture_depth_2d_multisampled,
    texture_storage_2d, uniform_buffer_sized,
};
use bevy::render::render_resource::*;
use bevy::render::renderer::{RenderAdapter, RenderDevice};
use bevy::shader::Shader;
use sao_core::uniforms::{GpuParams, MAX_BLUR_RADIUS};
use sao_core::{Estimator, shaders};

use crate::viewport::{self, ViewportPipelines};

/// Temporal accumulation's history: (mean obscurance with the frame count
/// in its low bits, camera-space z) as f32 bits, as the wgpu node's.
pub(crate) const HISTORY_FORMAT: TextureFormat = TextureFormat::Rg32Uint;
/// Visibility through the chain (the blur's depth key is the pyramid's z).
pub(crate) const AO_FORMAT: TextureFormat = TextureFormat::R32Float;
/// Bent normals: view-space unit vector, `.w` 1 on geometry.
pub(crate) const BENT_FORMAT: TextureFormat = TextureFormat::Rgba16Float;

/// Which estimator variant of the sampling pass: the `ESTIMATOR` and
/// `HORIZON` overrides together.
pub(crate) fn estimator_code(e: Estimator) -> u8 {
    match e {
        Estimator::Paper => 0,
        Estimator::Reference => 1,
        Estimator::Horizon => 2,
    }
}

/// Temporal accumulation fused into the sampling pass: 0 off, 1 with the
/// camera's reprojection, 2 with Bevy's motion vectors (`MOTION_VECTORS`).
pub(crate) fn temporal_code(temporal: bool, motion_vectors: bool) -> u8 {
    match (temporal, motion_vectors) {
        (false, _) => 0,
        (true, false) => 1,
        (true, true) => 2,
    }
}

/// The sampling pass's variant: (normal buffer, multisampled normals,
/// estimator code, bent normals, temporal code).
type AoVariant = (bool, bool, u8, bool, u8);

/// One shader asset per pass variant.
#[derive(Resource, Clone)]
pub(crate) struct SaoShaders {
    linear_depth: [Handle<Shader>; 2],
    mip_pyramid: Handle<Shader>,
    sample_ao: HashMap<AoVariant, Handle<Shader>>,
    /// (axis, radius, bent normals).
    blur: HashMap<(u32, u32, bool), Handle<Shader>>,
    /// Without and with bent normals.
    upsample: [Handle<Shader>; 2],
    output: Handle<Shader>,
    viewport: Handle<Shader>,
}

impl SaoShaders {
    /// Adds every variant to the main world's shader assets.
    pub fn add_to(world: &mut World) -> Self {
        let mut assets = world.resource_mut::<Assets<Shader>>();
        let mut add = |name: String, source: &str, values: &[(&str, f64)]| {
            let wgsl =
                shaders::specialize(source, values).unwrap_or_else(|e| panic!("{name}: {e}"));
            assets.add(Shader::from_wgsl(wgsl, format!("bevy_sao/{name}.wgsl")))
        };
        let linear_depth = [false, true].map(|ms| {
            add(
                format!("linear_depth_ms{}", u8::from(ms)),
                &shaders::with_common(&shaders::linear_depth(ms)),
                &[],
            )
        });
        let mip_pyramid = add(
            "mip_pyramid".into(),
            &shaders::with_common(shaders::MIP_PYRAMID),
            &[],
        );
        let mut sample_ao = HashMap::new();
        for ms in [false, true] {
            // Each source once: without and with the temporal step fused in.
            let plain = shaders::sample_ao(ms);
            let sources = [
                shaders::with_common(&plain),
                shaders::with_common(&shaders::sample_ao_temporal(&plain)),
            ];
            // Multisampled normals only matter to variants that read them.
            let normals_read: &[bool] = if ms { &[true] } else { &[false, true] };
            let keys = normals_read.iter().flat_map(|&normals| {
                // The estimator codes of `estimator_code`.
                (0..3u8).flat_map(move |code| {
                    [false, true]
                        .into_iter()
                        .flat_map(move |bent| (0..3u8).map(move |t| (normals, code, bent, t)))
                })
            });
            for (normals, code, bent, temporal) in keys {
                let mut values = vec![
                    ("USE_NORMAL_BUFFER", f64::from(u8::from(normals))),
                    ("ESTIMATOR", f64::from(u8::from(code == 1))),
                    ("HORIZON", f64::from(u8::from(code == 2))),
                    ("BENT_NORMALS", f64::from(u8::from(bent))),
                ];
                if temporal > 0 {
                    values.push(("TEMPORAL", 1.0));
                    values.push(("MOTION_VECTORS", f64::from(u8::from(temporal == 2))));
                }
                let name = format!(
                    "sample_ao_n{}_ms{}_e{code}_b{}_t{temporal}",
                    u8::from(normals),
                    u8::from(ms),
                    u8::from(bent)
                );
                let handle = add(name, &sources[usize::from(temporal > 0)], &values);
                sample_ao.insert((normals, ms, code, bent, temporal), handle);
            }
        }
        let mut blur = HashMap::new();
        let blur_source = shaders::with_common(shaders::BILATERAL_BLUR);
        for axis in 0..2u32 {
            for radius in 1..=MAX_BLUR_RADIUS {
                for bent in [false, true] {
                    let handle = add(
                        format!("bilateral_blur_a{axis}_r{radius}_b{}", u8::from(bent)),
                        &blur_source,
                        &[
                            ("AXIS", f64::from(axis)),
                            ("BLUR_RADIUS", f64::from(radius)),
                            ("BENT_NORMALS", f64::from(u8::from(bent))),
                        ],
                    );
                    blur.insert((axis, radius, bent), handle);
                }
            }
        }
        let upsample_source = shaders::with_common(shaders::UPSAMPLE);
        let upsample = [false, true].map(|bent| {
            add(
                format!("upsample_b{}", u8::from(bent)),
                &upsample_source,
                &[("BENT_NORMALS", f64::from(u8::from(bent)))],
            )
        });
        let output = add("output".into(), shaders::OUTPUT, &[]);
        let viewport = viewport::add_shader(&mut assets);
        Self {
            linear_depth,
            mip_pyramid,
            sample_ao,
            blur,
            upsample,
            output,
            viewport,
        }
    }
}

/// A compute pipeline variant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Key {
    /// Multisampled depth input.
    LinearDepth(bool),
    MipPyramid,
    /// (normal buffer, multisampled normals, estimator, bent normals,
    /// temporal code: [`temporal_code`]).
    SampleAo(bool, bool, u8, bool, u8),
    /// (axis, radius, bent normals).
    Blur(u32, u32, bool),
    /// Bent normals.
    Upsample(bool),
}

/// The visibility texture's format: what Bevy's SSAO texture uses on this
/// adapter (R16Float where it is a storage format, else R32Float), so it can
/// stand in for it.
pub(crate) fn output_format(adapter: &RenderAdapter) -> TextureFormat {
    let r16 = adapter
        .get_texture_format_features(TextureFormat::R16Float)
        .allowed_usages
        .contains(TextureUsages::STORAGE_BINDING);
    if r16 {
        TextureFormat::R16Float
    } else {
        TextureFormat::R32Float
    }
}

#[derive(Resource)]
pub(crate) struct SaoPipelines {
    shaders: SaoShaders,
    pub linear_depth_layout: [BindGroupLayoutDescriptor; 2],
    pub mip_layout: BindGroupLayoutDescriptor,
    /// Single-sampled and multisampled normals.
    pub sample_ao_layout: [BindGroupLayoutDescriptor; 2],
    /// The same with temporal accumulation fused in: the history read
    /// (binding 6) and written (7), Bevy's motion vectors (8).
    pub sample_ao_temporal_layout: [BindGroupLayoutDescriptor; 2],
    pub blur_layout: BindGroupLayoutDescriptor,
    pub upsample_layout: BindGroupLayoutDescriptor,
    pub output_layout: BindGroupLayoutDescriptor,
    pub output_format: TextureFormat,
    pub output_pipeline: CachedRenderPipelineId,
    /// Crop and place, for viewports smaller than their target.
    pub viewport: ViewportPipelines,
    /// Bound where the sampling pass has no normal buffer.
    pub unused_normals: TextureView,
    /// Bound to the bent-normal slots of variants without bent normals and
    /// to the motion slot of temporal variants without motion vectors (never
    /// read or written there).
    pub unused_bent_src: TextureView,
    pub unused_bent_dst: TextureView,
    compute: HashMap<Key, CachedComputePipelineId>,
}

fn unused_texture(device: &RenderDevice, label: &'static str, usage: TextureUsages) -> TextureView {
    device
        .create_texture(&TextureDescriptor {
            label: Some(label),
            size: Extent3d {
                width: 1,
                height: 1,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: TextureDimension::D2,
            format: TextureFormat::Rgba16Float,
            usage,
            view_formats: &[],
        })
        .create_view(&TextureViewDescriptor::default())
}

impl FromWorld for SaoPipelines {
    fn from_world(world: &mut World) -> Self {
        let shaders = world.resource::<SaoShaders>().clone();
        let device = world.resource::<RenderDevice>();
        let output_format = output_format(world.resource::<RenderAdapter>());
        let float = TextureSampleType::Float { filterable: false };
        let uniform = uniform_buffer_sized(
            false,
            NonZeroU64::new(std::mem::size_of::<GpuParams>() as u64),
        );
        let write = |f| texture_storage_2d(f, StorageTextureAccess::WriteOnly);
        let layout = |label: &'static str, entries: &BindGroupLayoutEntries<5>| {
            BindGroupLayoutDescriptor::new(label, entries)
        };
        let c = ShaderStages::COMPUTE;
        let linear_depth_layout = [
            BindGroupLayoutDescriptor::new(
                "sao linear depth",
                &BindGroupLayoutEntries::sequential(
                    c,
                    (uniform, texture_depth_2d(), write(TextureFormat::R32Float)),
                ),
            ),
            BindGroupLayoutDescriptor::new(
                "sao linear depth (multisampled)",
                &BindGroupLayoutEntries::sequential(
                    c,
                    (
                        uniform,
                        texture_depth_2d_multisampled(),
                        write(TextureFormat::R32Float),
                    ),
                ),
            ),
        ];
        let mip_layout = BindGroupLayoutDescriptor::new(
            "sao mip pyramid",
            &BindGroupLayoutEntries::sequential(
                c,
                (uniform, texture_2d(float), write(TextureFormat::R32Float)),
            ),
        );
        let sample_ao_layout = [texture_2d(float), texture_2d_multisampled(float)].map(|normals| {
            layout(
                "sao sampling",
                &BindGroupLayoutEntries::sequential(
                    c,
                    (
                        uniform,
                        texture_2d(float),
                        normals,
                        write(AO_FORMAT),
                        write(TextureFormat::Rgba16Float),
                    ),
                ),
            )
        });
        let sample_ao_temporal_layout =
            [texture_2d(float), texture_2d_multisampled(float)].map(|normals| {
                BindGroupLayoutDescriptor::new(
                    "sao sampling (temporal)",
                    &BindGroupLayoutEntries::with_indices(
                        c,
                        (
                            (0, uniform),
                            (1, texture_2d(float)),
                            (2, normals),
                            (3, write(AO_FORMAT)),
                            (4, write(BENT_FORMAT)),
                            (6, texture_2d(TextureSampleType::Uint)),
                            (7, write(HISTORY_FORMAT)),
                            (8, texture_2d(float)),
                        ),
                    ),
                )
            });
        let blur_layout = BindGroupLayoutDescriptor::new(
            "sao bilateral blur",
            &BindGroupLayoutEntries::sequential(
                c,
                (
                    uniform,
                    texture_2d(float),
                    write(AO_FORMAT),
                    texture_2d(float),
                    write(TextureFormat::Rgba16Float),
                    texture_2d(float),
                ),
            ),
        );
        let upsample_layout = BindGroupLayoutDescriptor::new(
            "sao upsample",
            &BindGroupLayoutEntries::sequential(
                c,
                (
                    uniform,
                    texture_2d(float),
                    texture_2d(float),
                    texture_2d(float),
                    write(AO_FORMAT),
                    write(TextureFormat::Rgba16Float),
                ),
            ),
        );
        let output_layout = BindGroupLayoutDescriptor::new(
            "sao output",
            &BindGroupLayoutEntries::single(ShaderStages::FRAGMENT, texture_2d(float)),
        );
        let unused_normals =
            unused_texture(device, "sao unused normals", TextureUsages::TEXTURE_BINDING);
        let unused_bent_src = unused_texture(
            device,
            "sao unused bent normals",
            TextureUsages::TEXTURE_BINDING,
        );
        let unused_bent_dst = unused_texture(
            device,
            "sao unused bent output",
            TextureUsages::STORAGE_BINDING,
        );
        let viewport = ViewportPipelines::new(
            world.resource::<PipelineCache>(),
            &shaders.viewport,
            output_format,
        );
        let output_pipeline =
            world
                .resource::<PipelineCache>()
                .queue_render_pipeline(RenderPipelineDescriptor {
                    label: Some("sao output".into()),
                    layout: vec![output_layout.clone()],
                    vertex: VertexState {
                        shader: shaders.output.clone(),
                        entry_point: Some("vs".into()),
                        ..Default::default()
                    },
                    fragment: Some(FragmentState {
                        shader: shaders.output.clone(),
                        entry_point: Some("fs".into()),
                        targets: vec![Some(ColorTargetState {
                            format: output_format,
                            blend: None,
                            write_mask: ColorWrites::ALL,
                        })],
                        ..Default::default()
                    }),
                    ..Default::default()
                });
        Self {
            shaders,
            linear_depth_layout,
            mip_layout,
            sample_ao_layout,
            sample_ao_temporal_layout,
            blur_layout,
            upsample_layout,
            output_layout,
            output_format,
            output_pipeline,
            viewport,
            unused_normals,
            unused_bent_src,
            unused_bent_dst,
            compute: HashMap::new(),
        }
    }
}

impl SaoPipelines {
    /// Queues the pipeline for `key` the first time it is asked for.
    pub fn specialize(&mut self, cache: &PipelineCache, key: Key) -> CachedComputePipelineId {
        if let Some(id) = self.compute.get(&key) {
            return *id;
        }
        let (label, layout, shader) = match key {
            Key::LinearDepth(ms) => (
                "sao linear depth",
                &self.linear_depth_layout[usize::from(ms)],
                &self.shaders.linear_depth[usize::from(ms)],
            ),
            Key::MipPyramid => (
                "sao mip pyramid",
                &self.mip_layout,
                &self.shaders.mip_pyramid,
            ),
            Key::SampleAo(normals, ms, estimator, bent, temporal) => (
                "sao sampling",
                if temporal == 0 {
                    &self.sample_ao_layout[usize::from(ms)]
                } else {
                    &self.sample_ao_temporal_layout[usize::from(ms)]
                },
                &self.shaders.sample_ao[&(normals, ms, estimator, bent, temporal)],
            ),
            Key::Blur(axis, radius, bent) => (
                "sao bilateral blur",
                &self.blur_layout,
                &self.shaders.blur[&(axis, radius.clamp(1, MAX_BLUR_RADIUS), bent)],
            ),
            Key::Upsample(bent) => (
                "sao upsample",
                &self.upsample_layout,
                &self.shaders.upsample[usize::from(bent)],
            ),
        };
        let id = cache.queue_compute_pipeline(ComputePipelineDescriptor {
            label: Some(label.into()),
            layout: vec![layout.clone()],
            shader: shader.clone(),
            entry_point: Some("main".into()),
            ..Default::default()
        });
        self.compute.insert(key, id);
        id
    }
}
