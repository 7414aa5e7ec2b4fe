//! The per-view data, in the order it flows through the frame:
//! [`ExtractedSao`] (written by extraction) -> [`SaoViewResources`] and
//! [`SaoOutput`] (written by preparation) -> read by the passes. Also
//! [`Warned`], the once-per-camera warning list both stages write to.

use bevy::ecs::entity::Entity;
use bevy::ecs::prelude::*;
use bevy::log::warn;
use std::sync::atomic::AtomicU32;

use bevy::math::DMat4;
use bevy::render::render_resource::{Buffer, CachedComputePipelineId, Texture, TextureView};
use bevy::render::texture::CachedTexture;
use sao_core::uniforms::GpuParams;
use sao_core::{SaoCamera, SaoSettings};

/// What the passes need from a camera, on its render-world view: written
/// once per frame by extraction, with the uniform block already packed.
#[derive(Component, Clone)]
pub(crate) struct ExtractedSao {
    /// Validated, with the fields this node does not run turned off.
    pub settings: SaoSettings,
    /// The uniform block for this frame (packed once, in extraction).
    pub params: GpuParams,
    /// The pass sizes that go with it.
    pub sizes: DerivedSizes,
    /// Read the normal prepass.
    pub normals: bool,
    /// Our render-world `ScreenSpaceAmbientOcclusion` feeds StandardMaterial.
    pub feeds_pbr: bool,
    /// Temporal accumulation this frame: (frames accumulated, this one
    /// included; the history texture read), from the view's [`SaoHistory`].
    pub temporal: Option<(u32, usize)>,
    /// Temporal accumulation finds each pixel's history with Bevy's motion
    /// vectors (the camera has `MotionVectorPrepass` and `Msaa::Off`,
    /// temporal is on and the viewport is the whole target).
    pub motion_vectors: bool,
    /// The render target's size in pixels (the output's size).
    pub target: (u32, u32),
    /// The viewport rectangle, when it is not the whole target (the passes
    /// then crop the prepass to it and place the result back into it).
    pub crop: Option<ViewportRect>,
}

/// A viewport rectangle in its render target, as `viewport.wgsl`'s `Rect`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct ViewportRect {
    /// Top-left pixel in the target.
    pub origin: [u32; 2],
    /// Size in pixels.
    pub size: [u32; 2],
}

/// The textures and rectangle of a cropped view (viewport smaller than its
/// target): Bevy's prepass inside the rectangle, viewport-sized.
pub(crate) struct CropResources {
    /// The rectangle as a uniform buffer.
    pub rect_buffer: Buffer,
    pub rect: ViewportRect,
    /// Depth32Float.
    pub depth: CachedTexture,
    /// Bevy's normal prepass format.
    pub normals: CachedTexture,
}

/// What SAO computed for a render-world view this frame, written by the
/// passes in [`crate::SaoSystems`] (order your own `Core3d` systems after
/// it to read them). Both textures have usage texture binding, storage
/// binding and copy source. For a camera whose viewport is smaller than its
/// target (split screen), the passes run at the viewport's size:
/// `linear_depth` is viewport-sized and `visibility` target-sized with the
/// view's AO inside its viewport rectangle (1 outside), where PBR reads it.
#[derive(Component, Clone)]
pub struct SaoOutput {
    /// Visibility in [0, 1] in `.r` (1: unoccluded, and sky): `R16Float`, or
    /// `R32Float` where R16Float is not a storage format (the format of
    /// Bevy's SSAO texture; also a render attachment). On single-sampled
    /// cameras it is the texture `StandardMaterial` reads; with MSAA, bind it
    /// in your own shaders (`textureLoad`).
    pub visibility: CachedTexture,
    /// Camera-space z (negative, world units; sky is -1e30) as `R32Float`:
    /// level 0 is the viewport's full resolution, the higher levels are SAO's
    /// rotated-grid point-sampled pyramid.
    pub linear_depth: CachedTexture,
    /// With `SaoSettings::bent_normals` (`Custom` settings): `Rgba16Float`,
    /// the viewport's size, `.xyz` the unit view-space bent normal (the mean
    /// unoccluded direction; the camera looks down -z, +y up), `.w` 1 on
    /// geometry and 0 on sky (where `.xyz` is (0, 0, 1)). `None` otherwise
    /// (no texture is allocated).
    pub bent_normals: Option<CachedTexture>,
    /// The temporal history was found with Bevy's motion vectors this
    /// frame (the camera has `MotionVectorPrepass` and `Msaa::Off`, temporal
    /// accumulation is on and the viewport is the whole target); otherwise
    /// with the camera's motion alone.
    pub motion_vectors: bool,
    /// Frames of temporal accumulation in this frame's visibility (this one
    /// included; 1 right after a reset: a camera cut, a settings, projection
    /// or size change); 0 when temporal accumulation is off.
    pub temporal_frames: u32,
}

/// A view's uniform buffer, textures and pipelines for this frame.
#[derive(Component)]
pub(crate) struct SaoViewResources {
    pub uniform: Buffer,
    /// The z pyramid (R32Float, camera-space z), all levels.
    pub pyramid: CachedTexture,
    /// Visibility ping-pong pair, R32Float, at the working level's size (the
    /// blur takes its depth key from the pyramid).
    pub ao: [CachedTexture; 2],
    /// The upsampled visibility at the viewport's size, when the
    /// working level is reduced.
    pub ao_full: Option<CachedTexture>,
    /// Bent normals: the working pair and the upsampled one (as `ao`).
    pub bent: Option<([CachedTexture; 2], Option<CachedTexture>)>,
    pub output: CachedTexture,
    /// For a viewport smaller than its target.
    pub crop: Option<CropResources>,
    pub sizes: DerivedSizes,
    pub pipelines: ViewPipelines,
}

/// The pass sizes of `sao_core::uniforms::Derived` this node uses, and
/// which optional passes run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct DerivedSizes {
    /// The viewport's size.
    pub size: (u32, u32),
    pub max_mip: u32,
    /// The working level (0: full resolution; then no upsample) and its size.
    pub level: u32,
    pub work: (u32, u32),
    pub blur: bool,
    pub bent: bool,
}

/// What a view's temporal history was accumulated for; a change resets it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct HistoryKey {
    /// The settings with the fields that may change freely reset.
    pub settings: SaoSettings,
    pub camera: SaoCamera,
    pub size: (u32, u32),
}

/// A view's temporal accumulation state, kept on the render-world view
/// across frames while its camera has temporal accumulation on: planned by
/// extraction, its textures owned here (not the texture cache, which may
/// hand one camera's texture to another), marked written by the passes.
#[derive(Component, Default)]
pub(crate) struct SaoHistory {
    /// The camera's world-to-view matrix last frame.
    pub last_view: Option<DMat4>,
    pub key: Option<HistoryKey>,
    /// Frames accumulated, this one included.
    pub frames: u32,
    /// The history texture this frame reads (it writes the other).
    pub parity: usize,
    /// The `frames` value whose history the passes last wrote.
    pub written: AtomicU32,
    /// The two history textures (Rg32Uint) and their size.
    pub textures: Option<((u32, u32), [HistoryTexture; 2])>,
}

/// One history texture and its view.
pub(crate) type HistoryTexture = (Texture, TextureView);

/// The pipelines a view's passes use this frame.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ViewPipelines {
    /// Single-sampled and multisampled depth.
    pub linear_depth: [CachedComputePipelineId; 2],
    pub mip: CachedComputePipelineId,
    /// Single-sampled and multisampled normals (with temporal accumulation
    /// fused in when it is on).
    pub sample_ao: [CachedComputePipelineId; 2],
    pub blur: [CachedComputePipelineId; 2],
    pub upsample: CachedComputePipelineId,
    /// The sampling variant reads the normal prepass.
    pub normals: bool,
}

/// Cameras already warned about, per reason, so each says it once. Bounded:
/// an app that spawns and despawns cameras forever keeps at most
/// [`WARNED_MAX`] entries (the oldest half is forgotten when full; such a
/// camera, if still alive, may warn once more).
#[derive(Resource, Default)]
pub(crate) struct Warned(Vec<(Entity, &'static str)>);

/// Most (camera, reason) pairs [`Warned`] remembers.
pub(crate) const WARNED_MAX: usize = 1024;

impl Warned {
    /// Logs `message` the first time `(camera, reason)` is seen.
    pub fn once(&mut self, camera: Entity, reason: &'static str, message: impl FnOnce() -> String) {
        if !self.0.contains(&(camera, reason)) {
            if self.0.len() >= WARNED_MAX {
                self.0.drain(..WARNED_MAX / 2);
            }
            self.0.push((camera, reason));
            warn!("bevy_sao, camera {camera}: {}", message());
        }
    }
}
