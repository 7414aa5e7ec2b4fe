//! Extraction: reads each main-world camera with [`Sao`] (its settings,
//! projection, MSAA, prepasses) and writes the render-world view's
//! [`ExtractedSao`], plus Bevy's `ScreenSpaceAmbientOcclusion` where
//! `StandardMaterial` can be given our result (single-sampled cameras).
//! Removes both from views that lost [`Sao`] or went inactive. Warns once
//! per camera about what it cannot do.

use bevy::camera::{Camera, Camera3d, Projection};
use bevy::core_pipeline::prepass::{DepthPrepass, NormalPrepass};
use bevy::ecs::entity::{Entity, EntityHashSet};
use bevy::ecs::prelude::*;
use bevy::log::warn;
use bevy::pbr::{ScreenSpaceAmbientOcclusion, ScreenSpaceAmbientOcclusionResources};
use bevy::render::Extract;
use bevy::render::sync_world::{MainEntity, RenderEntity};
use bevy::render::view::Msaa;
use sao_core::{DepthConvention, Resolution, SaoCamera, SaoSettings};

use crate::Sao;
use crate::prepare::{SaoOutput, SaoViewResources, params};

/// What the passes need from a camera, on its render-world view.
#[derive(Component, Clone, Debug)]
pub(crate) struct ExtractedSao {
    /// Validated, with the fields this node does not run turned off.
    pub settings: SaoSettings,
    pub camera: SaoCamera,
    /// Read the normal prepass.
    pub normals: bool,
    /// Our render-world `ScreenSpaceAmbientOcclusion` feeds StandardMaterial.
    pub feeds_pbr: bool,
}

/// Cameras already warned about, per reason, so each says it once.
#[derive(Resource, Default)]
pub(crate) struct Warned(Vec<(Entity, &'static str)>);

impl Warned {
    /// Logs `message` the first time `(camera, reason)` is seen.
    pub fn once(&mut self, camera: Entity, reason: &'static str, message: impl FnOnce() -> String) {
        if !self.0.contains(&(camera, reason)) {
            self.0.push((camera, reason));
            warn!("bevy_sao, camera {camera}: {}", message());
        }
    }
}

/// The SAO camera for a Bevy projection: perspective is reversed-Z with an
/// infinite far plane (`perspective_infinite_reverse_rh`), orthographic is
/// reversed-Z between its near and far planes.
pub(crate) fn sao_camera(projection: &Projection) -> Result<SaoCamera, String> {
    let camera = match projection {
        Projection::Perspective(p) => SaoCamera::perspective(
            f64::from(p.fov),
            f64::from(p.near),
            f64::INFINITY,
            DepthConvention::ReversedZ,
        ),
        Projection::Orthographic(o) => SaoCamera::orthographic(
            f64::from(o.area.height()),
            f64::from(o.near),
            f64::from(o.far),
            DepthConvention::ReversedZ,
        ),
        Projection::Custom(_) => {
            return Err("a custom projection is not supported (no AO on this camera)".into());
        }
    };
    camera
        .validate()
        .map_err(|e| format!("{e} (no AO on this camera)"))?;
    Ok(camera)
}

/// `sao.settings()` validated, with temporal accumulation, reduced
/// resolution and bent normals turned off (with a reason when any was on).
pub(crate) fn node_settings(sao: &Sao) -> Result<(SaoSettings, Option<String>), String> {
    let asked = sao.settings();
    asked
        .validate()
        .map_err(|e| format!("{e} (no AO on this camera)"))?;
    let settings = SaoSettings {
        temporal: None,
        resolution: Resolution::Full,
        bent_normals: false,
        ..asked
    };
    let dropped = (settings != asked).then(|| {
        format!(
            "temporal accumulation, half / quarter resolution and bent normals are not run \
             by the Bevy node; running at full resolution without them (asked: temporal \
             {:?}, resolution {:?}, bent normals {})",
            asked.temporal, asked.resolution, asked.bent_normals
        )
    });
    Ok((settings, dropped))
}

/// Whether Bevy's SSAO plugin runs on this device (it bails out below 5
/// storage textures per shader stage, and then no view may carry
/// `ScreenSpaceAmbientOcclusion`: the PBR layout would expect a texture
/// nobody binds).
#[derive(Resource, Clone, Copy)]
pub(crate) struct BevySsaoAvailable(pub bool);

type SaoCameraQuery<'w, 's> = Query<
    'w,
    's,
    (
        (Entity, RenderEntity, &'static Camera, &'static Sao),
        (&'static Projection, &'static Msaa),
        (
            Has<ScreenSpaceAmbientOcclusion>,
            Has<DepthPrepass>,
            Has<NormalPrepass>,
        ),
    ),
    With<Camera3d>,
>;

/// Main-world cameras Bevy's own SSAO extraction keeps (active, no MSAA).
type BevySsaoQuery<'w, 's> =
    Query<'w, 's, (&'static Camera, &'static Msaa), With<ScreenSpaceAmbientOcclusion>>;

pub(crate) fn extract_sao(
    mut commands: Commands,
    cameras: Extract<SaoCameraQuery>,
    bevy_ssao: Extract<BevySsaoQuery>,
    extracted: Query<(Entity, &MainEntity), With<ExtractedSao>>,
    available: Res<BevySsaoAvailable>,
    mut warned: ResMut<Warned>,
) {
    let mut live = EntityHashSet::default();
    for ((main, render, camera, sao), (projection, msaa), (has_bevy_ssao, depth, normal)) in
        &cameras
    {
        if !camera.is_active {
            continue;
        }
        if has_bevy_ssao {
            warned.once(main, "both", || {
                "has both Bevy's ScreenSpaceAmbientOcclusion and Sao: only Sao's result is \
                 used (Bevy's SSAO passes are suppressed); remove one of them"
                    .into()
            });
        }
        if !depth {
            warned.once(main, "prepass", || {
                "has no DepthPrepass (removed after Sao inserted it): no AO on this camera".into()
            });
            continue;
        }
        let (target, viewport) = (
            camera.physical_target_size(),
            camera.physical_viewport_size(),
        );
        if target != viewport {
            warned.once(main, "viewport", || {
                format!(
                    "a viewport ({viewport:?}) smaller than its target ({target:?}) is not \
                     supported (no AO on this camera)"
                )
            });
            continue;
        }
        let found = sao_camera(projection).and_then(|cam| Ok((cam, node_settings(sao)?)));
        let (sao_cam, (settings, dropped)) = match found {
            Ok(v) => v,
            Err(reason) => {
                warned.once(main, "invalid", || reason);
                continue;
            }
        };
        if let Some(reason) = dropped {
            warned.once(main, "unsupported", || reason);
        }
        let normals = sao.use_normal_prepass && normal;
        if let Some(size) = target
            && let Err(reason) = params(&settings, &sao_cam, (size.x, size.y), normals)
        {
            warned.once(main, "constants", || reason.into());
            continue;
        }
        // Bevy builds bind groups for every view with its SSAO component,
        // reading both prepass textures (and unwrapping them).
        let feeds_pbr = *msaa == Msaa::Off && normal && available.0;
        if *msaa != Msaa::Off {
            warned.once(main, "msaa", || {
                format!(
                    "Sao runs with Msaa::{msaa:?} (SaoOutput holds the result) but \
                     StandardMaterial gets no AO from it: Bevy 0.19 binds its SSAO texture \
                     only for single-sampled prepasses. Put Msaa::Off on the camera."
                )
            });
        } else if !feeds_pbr {
            warned.once(main, "feed", || {
                "StandardMaterial gets no AO from Sao on this camera: it has no NormalPrepass, \
                 or Bevy's SSAO is unavailable on this device (SaoOutput holds the result)"
                    .into()
            });
        }
        live.insert(render);
        let mut view = commands.entity(render);
        view.insert(ExtractedSao {
            settings,
            camera: sao_cam,
            normals,
            feeds_pbr,
        });
        if feeds_pbr {
            view.insert(ScreenSpaceAmbientOcclusion::default());
        } else if !has_bevy_ssao {
            view.remove::<(
                ScreenSpaceAmbientOcclusion,
                ScreenSpaceAmbientOcclusionResources,
            )>();
        }
    }
    // Views whose camera lost Sao or went inactive: back to Bevy's state.
    // Where Bevy's own extraction keeps its SSAO (it re-inserts it every
    // frame, in no fixed order with this system), its components stay.
    for (render, main) in &extracted {
        if live.contains(&render) {
            continue;
        }
        let mut view = commands.entity(render);
        view.remove::<(ExtractedSao, SaoViewResources, SaoOutput)>();
        let bevy_keeps = bevy_ssao
            .get(main.id())
            .is_ok_and(|(camera, msaa)| camera.is_active && *msaa == Msaa::Off);
        if !bevy_keeps {
            view.remove::<(
                ScreenSpaceAmbientOcclusion,
                ScreenSpaceAmbientOcclusionResources,
            )>();
        }
    }
}
