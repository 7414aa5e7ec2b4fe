#![doc = include_str!("../README.md")]
//!
//! # How it plugs into Bevy
//! Bevy 0.19 has no render-graph nodes: passes are systems in the camera's
//! `Core3d` schedule. Bevy's PBR shader reads ambient occlusion from one
//! place, the view's `ScreenSpaceAmbientOcclusionResources`
//! texture (view binding 17), and only when the render-world view carries
//! `ScreenSpaceAmbientOcclusion`; that resources type cannot be built
//! outside `bevy_pbr`. So, for each camera with [`Sao`] and `Msaa::Off`:
//! 1. extraction gives the render-world view a `ScreenSpaceAmbientOcclusion`
//!    (the main-world camera does not need one), so Bevy compiles the PBR
//!    variant that reads AO and allocates its resources;
//! 2. in `RenderSystems::PrepareResourcesFlush` the resources' result
//!    texture is replaced by ours (same format, R16Float or R32Float);
//! 3. before the render graph runs, Bevy's `SsaoBindGroups` is removed from
//!    the view, so Bevy's own SSAO system skips it (its `ViewQuery` no longer
//!    matches): its three passes never run;
//! 4. once the view holds Bevy's resources (from its first frame), the
//!    `ScreenSpaceAmbientOcclusion` of step 1 is taken off the view again
//!    each frame after PBR has read it (`RenderSystems::PhaseSort`, before
//!    `Prepare`), so Bevy's SSAO pipeline specialisation, texture
//!    allocation and per-frame uniform buffer are not prepared for it. What
//!    remains of Bevy's SSAO on a replaced view: the resources made on the
//!    first frame (a 5-mip depth texture, a noisy-AO texture and an R32Uint
//!    depth-difference texture at that frame's viewport size, held by the
//!    resources component, which `bevy_pbr` alone can build) and the four
//!    bind groups its bind-group system still builds from them every frame
//!    (it needs only the resources, which PBR needs too);
//! 5. our passes run in `Core3d` after the prepass and before the main pass
//!    (where Bevy's SSAO runs), on the prepass depth (Depth32Float,
//!    reversed-Z, infinite far) and normals (world space, `n * 0.5 + 0.5`),
//!    through Bevy's pipeline cache and texture cache.
//!
//! # Behaviour a Bevy user should know
//! - **MSAA**: Bevy 0.19 binds the SSAO texture only for single-sampled
//!   prepasses (its SSAO refuses MSAA, and the bind groups it builds for the
//!   view would be invalid with multisampled prepass textures). With
//!   `Msaa::Sample4` (Bevy's default) our passes still run and read the
//!   multisampled prepass correctly (sample 0), the result is on the view as
//!   [`SaoOutput`] for your own shaders, but `StandardMaterial` gets no AO
//!   from it: a warning says so once per camera. Put `Msaa::Off` on the
//!   camera (and TAA or FXAA for edges), as with Bevy's SSAO.
//! - **Bevy's SSAO and `Sao` on one camera**: a warning, and only `Sao`'s
//!   result is used (Bevy's passes are suppressed as above): never two AO terms.
//! - **Prepass**: [`Sao`] requires `DepthPrepass` and `NormalPrepass` (Bevy
//!   inserts them when `Sao` is added). With `Sao::use_normal_prepass =
//!   false` the normals are reconstructed from depth instead. A camera whose
//!   `DepthPrepass` was removed gets no AO; one whose `NormalPrepass` was
//!   removed gets normals from depth and, since Bevy's SSAO resources need
//!   the normal prepass, its result only in [`SaoOutput`] (warned).
//! - **Resizes** reallocate the textures through Bevy's texture cache on the
//!   next frame; nothing to do.
//! - **Several cameras**: each camera with [`Sao`] gets its own textures and
//!   passes; cameras without it are untouched.
//! - **Viewports** (split screen): a camera whose viewport is smaller than
//!   its target gets AO computed at the viewport's size. Bevy's prepass
//!   textures are target-sized and PBR reads AO at framebuffer
//!   coordinates, so two small passes of this crate (`viewport.wgsl`) crop
//!   the viewport's depth and normals to viewport-sized textures first and
//!   place the visibility into the viewport's rectangle of a target-sized
//!   output last. Such a camera needs `Msaa::Off` (with MSAA it is skipped
//!   with a warning), and a viewport reaching outside its target is skipped.
//! - Custom projections and settings out of range: the camera is skipped
//!   with a warning (no AO).
//! - **Half / quarter resolution, temporal accumulation, bent normals**
//!   ([`Sao::resolution`] and [`Sao::temporal`] with the presets; the
//!   `Custom` settings' `resolution`, `temporal` and `bent_normals`) run as
//!   in the wgpu node, with the same WGSL: sampling,
//!   accumulation and blur at pyramid level 1 or 2, then the joint
//!   bilateral upsample; each pixel's history is found through Bevy's
//!   motion vectors when the camera has `MotionVectorPrepass` (its
//!   viewport the whole target, `Msaa::Off`), so objects that move on their own keep
//!   theirs, else through the camera's motion between frames (such objects
//!   then leave trails until rejected by the depth test); [`SaoOutput::motion_vectors`]
//!   says which. The history is reset on a cut
//!   (a move of more than 10 radii or a turn of more than 0.35 rad), a
//!   settings, projection or size change, and after a frame whose passes did
//!   not run; [`SaoOutput::temporal_frames`] says how many frames the
//!   visibility holds. Bent normals are in [`SaoOutput::bent_normals`] for
//!   your own materials (`StandardMaterial` does not read them). Bevy's
//!   `TemporalJitter` is not compensated: with TAA the history sees the
//!   jitter as a sub-pixel camera motion.
//! - The first frames after a camera gets [`Sao`], while the pipelines
//!   compile, have no occlusion (visibility 1), never garbage.
//!
//! # A second depth layer (not here)
//! The wgpu node can also read a second depth layer (`sao::SaoInputs::second_layer`,
//! the surfaces the first layer hides). Bevy 0.19's prepass writes one depth
//! texture per view, so this node does not. It would take: a render-graph
//! node after the prepass that draws the view's opaque phase again into a
//! second depth attachment (cleared to the far value, two-sided), with a
//! prepass-pipeline specialisation whose fragment shader reads the first
//! layer's depth and discards fragments nearer than it plus
//! `SaoSettings::layer_separation_world`; then the second layer through the
//! same linear-depth and pyramid passes into a second pyramid, and the
//! sampling pass built from `sao_core::shaders::sample_ao_two_layers` with
//! `TWO_LAYERS` on and that pyramid at binding 5.
//!
//! # Moving to Bevy 0.20
//! It needs rustc 1.97. What would change: the `bevy` version here; the
//! wgpu version it brings (sao-core has no wgpu, so nothing in it); and
//! whatever 0.20 renames among the items this crate names (`Core3dSystems`,
//! `ViewQuery`, `RenderContext`, `ScreenSpaceAmbientOcclusionResources`,
//! `SsaoBindGroups`, the descriptor types). If 0.20 makes
//! `ScreenSpaceAmbientOcclusionResources` constructible or adds a
//! third-party AO hook, steps 1-4 above become one insert.

// Data flows extract -> prepare -> node; `view` holds the per-view types
// they hand on, `uniforms` the block's packing, `pipelines` the shaders.
mod extract;
mod node;
mod pipelines;
mod prepare;
mod reflect;
mod temporal;
mod uniforms;
mod view;
mod viewport;

use bevy::app::{App, Plugin};
use bevy::core_pipeline::Core3dSystems;
use bevy::core_pipeline::prepass::{DepthPrepass, NormalPrepass};
use bevy::core_pipeline::schedule::Core3d;
use bevy::ecs::component::Component;
use bevy::ecs::reflect::ReflectComponent;
use bevy::ecs::schedule::{IntoScheduleConfigs, SystemSet};
use bevy::log::warn;
use bevy::reflect::{Reflect, std_traits::ReflectDefault};
use bevy::render::renderer::{RenderDevice, render_system};
use bevy::render::{ExtractSchedule, GpuResourceAppExt, Render, RenderApp, RenderSystems};

pub use sao_core::{Estimator, LayerCombine, Resolution, SaoSettings};
pub use view::SaoOutput;

/// Adds [`Sao`] support: extraction, the pipelines and the passes. Add it
/// after `DefaultPlugins` (it needs the render app). On a device below
/// [`REQUIRED_STORAGE_TEXTURES`] storage textures per shader stage (WebGPU's
/// default limits, WebGL2) it warns and stays unloaded, as Bevy's own SSAO
/// plugin does there: cameras with [`Sao`] render without AO.
pub struct SaoPlugin;

/// The `max_storage_textures_per_shader_stage` a device needs for
/// [`SaoPlugin`] to load: Bevy 0.19's SSAO plugin (whose resources carry
/// the AO texture `StandardMaterial` reads) needs 5; SAO's own passes
/// write at most 3 (sampling: visibility, bent normals, temporal history).
pub const REQUIRED_STORAGE_TEXTURES: u32 = 5;

impl Plugin for SaoPlugin {
    fn build(&self, app: &mut App) {
        // For inspectors and scenes (Bevy registers its own SSAO the same way).
        app.register_type::<Sao>().register_type::<SaoQuality>();
    }

    fn finish(&self, app: &mut App) {
        if app.get_sub_app(RenderApp).is_none() {
            return;
        }
        // Bevy's PBR takes AO only from its SSAO plugin's resources, which
        // that plugin builds only on devices with 5 storage textures per
        // shader stage (our passes need 3): below that, do what Bevy's SSAO
        // does, warn and stay unloaded (StandardMaterial gets no AO).
        let storage = app
            .get_sub_app(RenderApp)
            .and_then(|r| r.world().get_resource::<RenderDevice>())
            .map(|d| d.limits().max_storage_textures_per_shader_stage);
        if let Some(have) = storage
            && have < REQUIRED_STORAGE_TEXTURES
        {
            warn!(
                "bevy_sao: SaoPlugin not loaded (no AO on any camera with Sao): this device allows \
                 {have} storage textures per shader stage (Limits::max_storage_textures_per_shader_stage; \
                 WebGPU's default is 4) and Bevy's SSAO resources, through which StandardMaterial \
                 reads AO, need {REQUIRED_STORAGE_TEXTURES}. Ask the device for more (WgpuSettings::limits) \
                 where the adapter allows it."
            );
            return;
        }
        let shaders = pipelines::SaoShaders::add_to(app.world_mut());
        let Some(render_app) = app.get_sub_app_mut(RenderApp) else {
            return;
        };
        render_app
            .insert_resource(shaders)
            .init_resource::<view::Warned>()
            .init_gpu_resource::<pipelines::SaoPipelines>()
            .add_systems(ExtractSchedule, extract::extract_sao)
            .add_systems(
                Render,
                (
                    prepare::withhold_bevy_ssao.in_set(RenderSystems::PhaseSort),
                    prepare::prepare_sao.in_set(RenderSystems::PrepareResources),
                    prepare::swap_ssao_texture.in_set(RenderSystems::PrepareResourcesFlush),
                    prepare::suppress_bevy_ssao
                        .in_set(RenderSystems::Render)
                        .before(render_system),
                ),
            )
            .add_systems(
                Core3d,
                node::sao
                    .in_set(SaoSystems)
                    .after(Core3dSystems::Prepass)
                    .before(Core3dSystems::MainPass),
            );
    }
}

/// The set of the system that records SAO's passes in each camera's
/// `Core3d` schedule (after `Core3dSystems::Prepass`, before
/// `Core3dSystems::MainPass`): order a system after it to read
/// [`SaoOutput`].
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SaoSystems;

/// The quality presets, named and ordered like Bevy's
/// `ScreenSpaceAmbientOcclusionQualityLevel` (default `High`, as there):
/// `sao-core`'s presets of the same names (calibrated constants, blur
/// radius 2), or your own settings.
#[derive(Clone, Copy, Debug, PartialEq, Default, Reflect)]
#[reflect(Debug, PartialEq, Default, Clone)]
pub enum SaoQuality {
    /// 6 taps a pixel.
    Low,
    /// 11 taps (the paper's count and `sao`'s default).
    Medium,
    /// 20 taps (the default, like Bevy's).
    #[default]
    High,
    /// 40 taps.
    Ultra,
    /// Every field by hand; [`Sao::radius`], [`Sao::thickness`],
    /// [`Sao::resolution`] and [`Sao::temporal`] are ignored (the settings
    /// carry their own). Validated on extraction: a
    /// value out of range skips the camera with a warning naming the field.
    /// Reflected field by field (an inspector edits each setting).
    Custom(#[reflect(remote = reflect::SaoSettingsReflect)] SaoSettings),
}

/// SAO on a 3D camera, in place of Bevy's `ScreenSpaceAmbientOcclusion`.
/// Requires (and inserts) `DepthPrepass` and `NormalPrepass`. See the crate
/// documentation for MSAA, several cameras and what is not supported.
/// Reflected and registered by [`SaoPlugin`] (inspectors, scenes).
#[derive(Component, Clone, Copy, Debug, PartialEq, Reflect)]
#[reflect(Component, Debug, PartialEq, Default, Clone)]
#[require(DepthPrepass, NormalPrepass)]
pub struct Sao {
    /// The preset, or `Custom` settings. Default [`SaoQuality::High`].
    pub quality: SaoQuality,
    /// World-space sampling radius `r` (Bevy's units, usually metres) for
    /// the presets. Default 1.0; 1e-15..=1e15.
    pub radius: f32,
    /// How thick a surface of the depth buffer is assumed to be, in units
    /// of [`Self::radius`] (SAO's counterpart of Bevy's
    /// `constant_object_thickness`, which is in world units): a tap more than
    /// `thickness * radius` in front of the receiver counts less, nothing
    /// from twice that on, so thin objects far in front of a wall darken it
    /// less. `None` (default, the calibrated value): infinitely thick.
    /// `Some(t)`: 0.01..=1000 (1 or more changes nothing). For the presets.
    pub thickness: Option<f32>,
    /// Read the normal prepass (world space) instead of reconstructing
    /// normals from depth. Default true (sharper at creases).
    pub use_normal_prepass: bool,
    /// Where sampling and the blur run: [`Resolution::Full`] (default),
    /// `Half` or `Quarter` (pyramid level 1 or 2, then a depth-aware
    /// upsample to the viewport's size). For the presets.
    #[reflect(remote = reflect::ResolutionReflect)]
    pub resolution: Resolution,
    /// Temporal accumulation: `Some(n)` blends each frame into a running
    /// mean of up to `n` frames (2..=256), reprojected with the camera's
    /// motion and reset on cuts; `None` (default) is off. For the presets.
    pub temporal: Option<u32>,
}

impl Default for Sao {
    fn default() -> Self {
        Self {
            quality: SaoQuality::High,
            radius: 1.0,
            thickness: None,
            use_normal_prepass: true,
            resolution: Resolution::Full,
            temporal: None,
        }
    }
}

impl Sao {
    /// The settings the passes use (before the unsupported fields are
    /// turned off: see the crate documentation).
    pub fn settings(&self) -> SaoSettings {
        use sao_core::Quality;
        let preset = |q| SaoSettings {
            radius: self.radius,
            thickness: self.thickness,
            resolution: self.resolution,
            temporal: self.temporal,
            ..SaoSettings::preset(q)
        };
        match self.quality {
            SaoQuality::Low => preset(Quality::Low),
            SaoQuality::Medium => preset(Quality::Medium),
            SaoQuality::High => preset(Quality::High),
            SaoQuality::Ultra => preset(Quality::Ultra),
            SaoQuality::Custom(s) => s,
        }
    }
}
