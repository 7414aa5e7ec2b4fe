//! Scalable Ambient Obscurance (McGuire, Mara, Luebke, HPG 2012) for Bevy
//! 0.19, in place of Bevy's SSAO: put [`Sao`] on a 3D camera and
//! `StandardMaterial` is occluded by it, with the same formulas and WGSL as
//! the `sao` wgpu node (both come from `sao-core`).
//!
//! ```no_run
//! use bevy::prelude::*;
//! use bevy_sao::{Sao, SaoPlugin, SaoQuality};
//!
//! fn setup(mut commands: Commands) {
//!     commands.spawn((
//!         Camera3d::default(),
//!         Msaa::Off, // see "MSAA" below
//!         Sao { quality: SaoQuality::High, radius: 0.5, ..default() },
//!         Transform::from_xyz(4.0, 3.0, 6.0).looking_at(Vec3::ZERO, Vec3::Y),
//!     ));
//! }
//!
//! App::new()
//!     .add_plugins((DefaultPlugins, SaoPlugin))
//!     .add_systems(Startup, setup)
//!     .run();
//! ```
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
//! 4. our passes run in `Core3d` after the prepass and before the main pass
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
//! - **Viewports** smaller than the render target, custom projections and
//!   settings out of range: the camera is skipped with a warning (no AO).
//! - **Not run by this node**: temporal accumulation, half / quarter
//!   resolution and bent normals of [`SaoSettings`] (the wgpu node has them);
//!   a `Custom` setting asking for them runs without them, with a warning.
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
//! third-party AO hook, steps 1-3 above become one insert.

mod extract;
mod node;
mod pipelines;
mod prepare;

use bevy::app::{App, Plugin};
use bevy::core_pipeline::Core3dSystems;
use bevy::core_pipeline::prepass::{DepthPrepass, NormalPrepass};
use bevy::core_pipeline::schedule::Core3d;
use bevy::ecs::component::Component;
use bevy::ecs::schedule::{IntoScheduleConfigs, SystemSet};
use bevy::render::renderer::{RenderDevice, render_system};
use bevy::render::{ExtractSchedule, GpuResourceAppExt, Render, RenderApp, RenderSystems};

pub use prepare::SaoOutput;
pub use sao_core::{Estimator, SaoSettings};

/// Adds [`Sao`] support: extraction, the pipelines and the passes. Add it
/// after `DefaultPlugins` (it needs the render app).
pub struct SaoPlugin;

impl Plugin for SaoPlugin {
    fn build(&self, _app: &mut App) {}

    fn finish(&self, app: &mut App) {
        if app.get_sub_app(RenderApp).is_none() {
            return;
        }
        let shaders = pipelines::SaoShaders::add_to(app.world_mut());
        let Some(render_app) = app.get_sub_app_mut(RenderApp) else {
            return;
        };
        // Bevy's SSAO plugin needs 5 storage textures a stage (our passes 2).
        let available = render_app
            .world()
            .get_resource::<RenderDevice>()
            .is_some_and(|d| d.limits().max_storage_textures_per_shader_stage >= 5);
        render_app
            .insert_resource(extract::BevySsaoAvailable(available))
            .insert_resource(shaders)
            .init_resource::<extract::Warned>()
            .init_gpu_resource::<pipelines::SaoPipelines>()
            .add_systems(ExtractSchedule, extract::extract_sao)
            .add_systems(
                Render,
                (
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

/// The quality presets, named like Bevy's
/// `ScreenSpaceAmbientOcclusionQualityLevel`: `sao-core`'s presets of the
/// same names (calibrated constants, blur radius 2), or your own settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SaoQuality {
    /// 6 taps a pixel.
    Low,
    /// 11 taps (the paper's count and `sao`'s default).
    Medium,
    /// 20 taps.
    High,
    /// 40 taps.
    Ultra,
    /// Every field by hand; [`Sao::radius`] is ignored (the settings carry
    /// their own). Validated on extraction: a value out of range skips the
    /// camera with a warning naming the field.
    Custom(SaoSettings),
}

/// SAO on a 3D camera, in place of Bevy's `ScreenSpaceAmbientOcclusion`.
/// Requires (and inserts) `DepthPrepass` and `NormalPrepass`. See the crate
/// documentation for MSAA, several cameras and what is not supported.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
#[require(DepthPrepass, NormalPrepass)]
pub struct Sao {
    /// The preset, or `Custom` settings. Default [`SaoQuality::Medium`].
    pub quality: SaoQuality,
    /// World-space sampling radius `r` (Bevy's units, usually metres) for
    /// the presets. Default 1.0; 1e-15..=1e15.
    pub radius: f32,
    /// Read the normal prepass (world space) instead of reconstructing
    /// normals from depth. Default true (sharper at creases).
    pub use_normal_prepass: bool,
}

impl Default for Sao {
    fn default() -> Self {
        Self {
            quality: SaoQuality::Medium,
            radius: 1.0,
            use_normal_prepass: true,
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
