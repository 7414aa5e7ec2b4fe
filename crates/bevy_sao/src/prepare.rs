//! Per-view preparation. Reads each view's [`ExtractedSao`], camera size and
//! transform; writes its uniform block (packed by `sao-core`), takes its
//! textures from Bevy's texture cache ([`SaoViewResources`], [`SaoOutput`]),
//! queues the pipelines it needs, then puts our visibility texture where
//! Bevy's PBR reads its SSAO result and keeps Bevy's SSAO passes from
//! running on the view.

use bevy::ecs::prelude::*;
use bevy::math::{DMat3, DMat4};
use bevy::pbr::{ScreenSpaceAmbientOcclusionResources, SsaoBindGroups};
use bevy::render::camera::ExtractedCamera;
use bevy::render::render_resource::*;
use bevy::render::renderer::{RenderDevice, RenderQueue};
use bevy::render::texture::{CachedTexture, TextureCache};
use bevy::render::view::ExtractedView;
use sao_core::uniforms::{Derived, derive};
use sao_core::{CameraConstants, DepthPrecision, NormalEncoding, SaoCamera, SaoSettings};

use crate::extract::{ExtractedSao, Warned};
use crate::pipelines::{Key, SaoPipelines, estimator_code};

/// What SAO computed for a render-world view this frame, written by the
/// passes in [`crate::SaoSystems`] (order your own `Core3d` systems after
/// it to read them). Both textures have the render target's size and usage
/// texture binding, storage binding and copy source.
#[derive(Component, Clone)]
pub struct SaoOutput {
    /// Visibility in [0, 1] in `.r` (1: unoccluded, and sky): `R16Float`, or
    /// `R32Float` where R16Float is not a storage format (the format of
    /// Bevy's SSAO texture; also a render attachment). On single-sampled
    /// cameras it is the texture `StandardMaterial` reads; with MSAA, bind it
    /// in your own shaders (`textureLoad`).
    pub visibility: CachedTexture,
    /// Camera-space z (negative, world units; sky is -1e30) as `R32Float`:
    /// level 0 is full resolution, the higher levels are SAO's
    /// rotated-grid point-sampled pyramid.
    pub linear_depth: CachedTexture,
}

/// A view's uniform buffer, textures and pipelines for this frame.
#[derive(Component)]
pub(crate) struct SaoViewResources {
    pub uniform: Buffer,
    /// The z pyramid (R32Float, camera-space z), all levels.
    pub pyramid: CachedTexture,
    /// (visibility, blur key) ping-pong pair, Rg32Float.
    pub ao: [CachedTexture; 2],
    pub output: CachedTexture,
    pub derived: DerivedSizes,
    pub pipelines: ViewPipelines,
}

/// The pass sizes of [`Derived`] this node uses.
#[derive(Clone, Copy, Debug)]
pub(crate) struct DerivedSizes {
    pub size: (u32, u32),
    pub max_mip: u32,
    pub blur: bool,
}

#[derive(Clone, Copy, Debug)]
pub(crate) struct ViewPipelines {
    /// Single-sampled and multisampled depth.
    pub linear_depth: [CachedComputePipelineId; 2],
    pub mip: CachedComputePipelineId,
    /// Single-sampled and multisampled normals.
    pub sample_ao: [CachedComputePipelineId; 2],
    pub blur: [CachedComputePipelineId; 2],
    /// The sampling variant reads the normal prepass.
    pub normals: bool,
}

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

/// The uniform block for `settings` and `camera` at `size`, without the
/// view transform, or why there is none.
pub(crate) fn params(
    settings: &SaoSettings,
    camera: &SaoCamera,
    size: (u32, u32),
    normals: bool,
) -> Result<Derived, &'static str> {
    let cam = CameraConstants::new(camera, size.0, size.1);
    let derived = derive(
        settings,
        &cam,
        camera.near,
        size.0,
        size.1,
        if normals {
            NormalEncoding::Unorm
        } else {
            NormalEncoding::Signed
        },
        DepthPrecision::Float32,
    );
    if derived.params.is_finite() {
        Ok(derived)
    } else {
        Err("this camera, size and radius give constants outside f32's range (no AO)")
    }
}

/// The uniform block for one view: [`params`] with the normal prepass's
/// world-to-view transform.
pub(crate) fn view_params(
    sao: &ExtractedSao,
    view: &ExtractedView,
    size: (u32, u32),
) -> Result<Derived, &'static str> {
    let mut derived = params(&sao.settings, &sao.camera, size, sao.normals)?;
    if sao.normals {
        // Bevy's normal prepass is world space: to view space with the
        // inverse transpose of the world-to-view rotation.
        let world_to_view = view.world_from_view.to_matrix().as_dmat4().inverse();
        let m = DMat3::from_mat4(world_to_view).inverse().transpose();
        derived.params.normal_to_view = DMat4::from_mat3(m).to_cols_array().map(|x| x as f32);
        if !derived.params.is_finite() {
            return Err("the camera's transform is not invertible (no AO)");
        }
    }
    Ok(derived)
}

#[allow(clippy::too_many_arguments)]
pub(crate) fn prepare_sao(
    mut commands: Commands,
    views: Query<(
        Entity,
        &ExtractedCamera,
        &ExtractedView,
        &ExtractedSao,
        Option<&SaoViewResources>,
    )>,
    device: Res<RenderDevice>,
    queue: Res<RenderQueue>,
    cache: Res<PipelineCache>,
    mut pipelines: ResMut<SaoPipelines>,
    mut textures: ResMut<TextureCache>,
    mut warned: ResMut<Warned>,
) {
    for (entity, camera, view, sao, previous) in &views {
        let (Some(target), Some(viewport)) =
            (camera.physical_target_size, camera.physical_viewport_size)
        else {
            continue;
        };
        if target != viewport || target.x == 0 || target.y == 0 {
            warned.once(entity, "viewport", || {
                format!(
                    "a viewport ({viewport}) smaller than its target ({target}) is not \
                     supported (no AO on this camera)"
                )
            });
            commands
                .entity(entity)
                .remove::<(SaoViewResources, SaoOutput)>();
            continue;
        }
        let size = (target.x, target.y);
        let normals = sao.normals;
        let derived = match view_params(sao, view, size) {
            Ok(d) => d,
            Err(reason) => {
                warned.once(entity, "constants", || reason.into());
                commands
                    .entity(entity)
                    .remove::<(SaoViewResources, SaoOutput)>();
                continue;
            }
        };
        let bytes = bytemuck::bytes_of(&derived.params);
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
            derived.max_mip + 1,
            TextureFormat::R32Float,
            storage | TextureUsages::COPY_SRC,
        );
        let ao = ["sao visibility a", "sao visibility b"].map(|label| {
            cached(
                &mut textures,
                &device,
                label,
                size,
                1,
                TextureFormat::Rg32Float,
                storage | TextureUsages::COPY_SRC,
            )
        });
        let output = cached(
            &mut textures,
            &device,
            "sao output",
            size,
            1,
            pipelines.output_format,
            storage | TextureUsages::RENDER_ATTACHMENT | TextureUsages::COPY_SRC,
        );
        // The node picks the single- or multisampled variants from the
        // prepass textures (not allocated yet here); both are queued.
        let s = &sao.settings;
        let radius = s.blur_radius;
        let mut id = |key| pipelines.specialize(&cache, key);
        let view_pipelines = ViewPipelines {
            linear_depth: [false, true].map(|ms| id(Key::LinearDepth(ms))),
            mip: id(Key::MipPyramid),
            sample_ao: [false, true]
                .map(|ms| id(Key::SampleAo(normals, ms, estimator_code(s.estimator)))),
            blur: [id(Key::Blur(0, radius)), id(Key::Blur(1, radius))],
            normals,
        };
        let pyramid_out = pyramid.clone();
        commands.entity(entity).insert((
            SaoViewResources {
                uniform,
                pyramid,
                ao,
                output: output.clone(),
                derived: DerivedSizes {
                    size,
                    max_mip: derived.max_mip,
                    blur: s.blur,
                },
                pipelines: view_pipelines,
            },
            SaoOutput {
                visibility: output,
                linear_depth: pyramid_out,
            },
        ));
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
