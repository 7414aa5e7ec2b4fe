//! Per-view preparation. Reads each view's [`ExtractedSao`] and camera size;
//! uploads its uniform block (packed in extraction), takes its
//! textures from Bevy's texture cache ([`SaoViewResources`], [`SaoOutput`]),
//! queues the pipelines it needs, then puts our visibility texture where
//! Bevy's PBR reads its SSAO result and keeps Bevy's SSAO passes from
//! running on the view.

use bevy::ecs::prelude::*;
use bevy::pbr::{
    ScreenSpaceAmbientOcclusion, ScreenSpaceAmbientOcclusionResources, SsaoBindGroups,
};
use bevy::render::camera::ExtractedCamera;
use bevy::render::render_resource::*;
use bevy::render::renderer::{RenderDevice, RenderQueue};
use bevy::render::texture::{CachedTexture, TextureCache};

use crate::pipelines::{
    AO_FORMAT, BENT_FORMAT, HISTORY_FORMAT, Key, SaoPipelines, estimator_code, temporal_code,
};
use crate::view::{
    CropResources, ExtractedSao, SaoHistory, SaoOutput, SaoViewResources, ViewPipelines,
    ViewportRect, Warned,
};
use crate::viewport::{CROP_DEPTH_FORMAT, CROP_NORMAL_FORMAT};

fn cached(
    cache: &mut TextureCache,
    device: &RenderDevice,
    label: &'static str,
    (width, height): (u32, u32),
    mips: u32,
    format: TextureFormat,
    usage: TextureUsages,
) -> CachedTexture {
    cache.get(
        device,
        TextureDescriptor {
            label: Some(label),
            size: Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: mips,
            sample_count: 1,
            dimension: TextureDimension::D2,
            format,
            usage,
            view_formats: &[],
        },
    )
}

/// The views with SAO this frame: camera, extracted data, last frame's
/// resources and the temporal history.
type ViewsToPrepare<'a> = (
    Entity,
    &'a ExtractedCamera,
    &'a ExtractedSao,
    Option<&'a SaoViewResources>,
    Option<&'a mut SaoHistory>,
);

pub(crate) fn prepare_sao(
    mut commands: Commands,
    mut views: Query<ViewsToPrepare>,
    device: Res<RenderDevice>,
    queue: Res<RenderQueue>,
    cache: Res<PipelineCache>,
    mut pipelines: ResMut<SaoPipelines>,
    mut textures: ResMut<TextureCache>,
) {
    for (entity, camera, sao, previous, history) in &mut views {
        let (Some(target), Some(viewport)) =
            (camera.physical_target_size, camera.physical_viewport_size)
        else {
            continue;
        };
        let size = (viewport.x, viewport.y);
        if sao.sizes.size != size || sao.target != (target.x, target.y) {
            // Extraction packed the block for another size: not this frame's.
            commands
                .entity(entity)
                .remove::<(SaoViewResources, SaoOutput)>();
            continue;
        }
        let normals = sao.normals;
        let bytes = bytemuck::bytes_of(&sao.params);
        let uniform = match previous {
            Some(p) => p.uniform.clone(),
            None => device.create_buffer(&BufferDescriptor {
                label: Some("sao uniforms"),
                size: bytes.len() as u64,
                usage: BufferUsages::UNIFORM | BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
        };
        queue.write_buffer(&uniform, 0, bytes);

        let storage = TextureUsages::STORAGE_BINDING | TextureUsages::TEXTURE_BINDING;
        let pyramid = cached(
            &mut textures,
            &device,
            "sao z pyramid",
            size,
            sao.sizes.max_mip + 1,
            TextureFormat::R32Float,
            storage | TextureUsages::COPY_SRC,
        );
        let d = sao.sizes;
        let mut chain = |name: &'static [&'static str; 3], format| {
            let work = [name[0], name[1]].map(|label| {
                cached(
                    &mut textures,
                    &device,
                    label,
                    d.work,
                    1,
                    format,
                    storage | TextureUsages::COPY_SRC,
                )
            });
            let full = (d.level > 0).then(|| {
                cached(
                    &mut textures,
                    &device,
                    name[2],
                    size,
                    1,
                    format,
                    storage | TextureUsages::COPY_SRC,
                )
            });
            (work, full)
        };
        let (ao, ao_full) = chain(
            &[
                "sao visibility a",
                "sao visibility b",
                "sao visibility full",
            ],
            AO_FORMAT,
        );
        let bent = d.bent.then(|| {
            chain(
                &[
                    "sao bent normals a",
                    "sao bent normals b",
                    "sao bent normals full",
                ],
                BENT_FORMAT,
            )
        });
        if let Some(mut history) = history {
            // Owned, not from the texture cache (which may hand them to
            // another camera); a new size reallocates (extraction reset it).
            if history.textures.as_ref().is_none_or(|(s, _)| *s != d.work) {
                let texture = |label| {
                    let t = device.create_texture(&TextureDescriptor {
                        label: Some(label),
                        size: Extent3d {
                            width: d.work.0,
                            height: d.work.1,
                            depth_or_array_layers: 1,
                        },
                        mip_level_count: 1,
                        sample_count: 1,
                        dimension: TextureDimension::D2,
                        format: HISTORY_FORMAT,
                        usage: storage,
                        view_formats: &[],
                    });
                    let v = t.create_view(&TextureViewDescriptor::default());
                    (t, v)
                };
                history.textures =
                    Some((d.work, [texture("sao history a"), texture("sao history b")]));
            }
        }
        // Target-sized: PBR reads it at framebuffer coordinates.
        let output = cached(
            &mut textures,
            &device,
            "sao output",
            sao.target,
            1,
            pipelines.output_format,
            storage | TextureUsages::RENDER_ATTACHMENT | TextureUsages::COPY_SRC,
        );
        let crop = sao.crop.map(|rect| {
            let rect_buffer = match previous.and_then(|p| p.crop.as_ref()) {
                Some(c) => c.rect_buffer.clone(),
                None => device.create_buffer(&BufferDescriptor {
                    label: Some("sao viewport rect"),
                    size: std::mem::size_of::<ViewportRect>() as u64,
                    usage: BufferUsages::UNIFORM | BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                }),
            };
            queue.write_buffer(&rect_buffer, 0, bytemuck::bytes_of(&rect));
            let attachment = TextureUsages::RENDER_ATTACHMENT | TextureUsages::TEXTURE_BINDING;
            CropResources {
                rect_buffer,
                rect,
                depth: cached(
                    &mut textures,
                    &device,
                    "sao viewport depth",
                    size,
                    1,
                    CROP_DEPTH_FORMAT,
                    attachment,
                ),
                normals: cached(
                    &mut textures,
                    &device,
                    "sao viewport normals",
                    size,
                    1,
                    CROP_NORMAL_FORMAT,
                    attachment,
                ),
            }
        });
        // The node picks the single- or multisampled variants from the
        // prepass textures (not allocated yet here); both are queued.
        let s = &sao.settings;
        let radius = s.blur_radius;
        let temporal = temporal_code(sao.temporal.is_some(), sao.motion_vectors);
        let mut id = |key| pipelines.specialize(&cache, key);
        let view_pipelines = ViewPipelines {
            linear_depth: [false, true].map(|ms| id(Key::LinearDepth(ms))),
            mip: id(Key::MipPyramid),
            // Without the normal buffer both entries are one variant.
            sample_ao: [false, true].map(|ms| {
                id(Key::SampleAo(
                    normals,
                    ms && normals,
                    estimator_code(s.estimator),
                    d.bent,
                    temporal,
                ))
            }),
            blur: [
                id(Key::Blur(0, radius, d.bent)),
                id(Key::Blur(1, radius, d.bent)),
            ],
            upsample: id(Key::Upsample(d.bent)),
            normals,
        };
        let pyramid_out = pyramid.clone();
        let bent_out = bent
            .as_ref()
            .map(|(work, full)| full.clone().unwrap_or_else(|| work[0].clone()));
        commands.entity(entity).insert((
            SaoViewResources {
                uniform,
                pyramid,
                ao,
                ao_full,
                bent,
                output: output.clone(),
                crop,
                sizes: sao.sizes,
                pipelines: view_pipelines,
            },
            SaoOutput {
                visibility: output,
                linear_depth: pyramid_out,
                bent_normals: bent_out,
                temporal_frames: sao.temporal.map_or(0, |(frames, _)| frames),
                motion_vectors: sao.motion_vectors,
            },
        ));
    }
}

/// Keeps Bevy's SSAO preparation off our views: its pipeline, texture and
/// uniform systems (`RenderSystems::Prepare` and `PrepareResources`) run on
/// every view with `ScreenSpaceAmbientOcclusion`, and PBR needs that
/// component only in `RenderSystems::PrepareAssets` (its pipeline key) and
/// the resources component in `PrepareBindGroups` (the texture we put in
/// it). So once a view holds Bevy's resources (made on its first frame), the
/// component extraction gave it is taken off again between the two
/// (`RenderSystems::PhaseSort`) every frame.
/// Views with Bevy's SSAO component and the resources it prepared.
type HoldsBevySsao = (
    With<ScreenSpaceAmbientOcclusion>,
    With<ScreenSpaceAmbientOcclusionResources>,
);

pub(crate) fn withhold_bevy_ssao(
    mut commands: Commands,
    views: Query<(Entity, &ExtractedSao), HoldsBevySsao>,
) {
    for (entity, sao) in &views {
        if sao.feeds_pbr {
            commands
                .entity(entity)
                .remove::<ScreenSpaceAmbientOcclusion>();
        }
    }
}

/// Puts our visibility texture where Bevy's PBR reads its SSAO result
/// (`RenderSystems::PrepareResourcesFlush`: after Bevy allocates it, before
/// the bind groups that read it are built).
pub(crate) fn swap_ssao_texture(
    mut views: Query<(
        Entity,
        &SaoOutput,
        &ExtractedSao,
        &mut ScreenSpaceAmbientOcclusionResources,
    )>,
    mut warned: ResMut<Warned>,
) {
    for (entity, ours, sao, mut bevy) in &mut views {
        if !sao.feeds_pbr {
            continue;
        }
        let theirs = bevy.screen_space_ambient_occlusion_texture.texture.format();
        let format = ours.visibility.texture.format();
        if theirs != format {
            warned.once(entity, "format", || {
                format!("Bevy's SSAO texture is {theirs:?}, ours {format:?}: not substituted")
            });
            continue;
        }
        bevy.screen_space_ambient_occlusion_texture = ours.visibility.clone();
    }
}

/// Removes Bevy's SSAO bind groups from our views before the render graph
/// runs, so Bevy's SSAO system (whose view query needs them) skips them.
/// Only views our passes run on this frame (a view `prepare_sao` skipped
/// keeps Bevy's SSAO rather than reading a texture nobody writes).
pub(crate) fn suppress_bevy_ssao(
    mut commands: Commands,
    views: Query<Entity, (With<SaoOutput>, With<SsaoBindGroups>)>,
) {
    for entity in &views {
        commands.entity(entity).remove::<SsaoBindGroups>();
    }
}
