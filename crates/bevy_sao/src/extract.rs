//! Extraction: reads each main-world camera with [`Sao`] (its settings,
//! projection, transform, size, MSAA, prepasses), packs its uniform block
//! (once a frame) and writes the render-world view's [`ExtractedSao`], plus Bevy's `ScreenSpaceAmbientOcclusion` where
//! `StandardMaterial` can be given our result (single-sampled cameras).
//! Removes both from views that lost [`Sao`] or went inactive. Warns once
//! per camera about what it cannot do.

use bevy::camera::{Camera, Camera3d, Projection};
use bevy::core_pipeline::prepass::{DepthPrepass, MotionVectorPrepass, NormalPrepass};
use bevy::ecs::entity::EntityHashSet;
use bevy::ecs::prelude::*;
use bevy::math::UVec2;
use bevy::pbr::{ScreenSpaceAmbientOcclusion, ScreenSpaceAmbientOcclusionResources};
use bevy::render::Extract;
use bevy::render::sync_world::{MainEntity, RenderEntity};
use bevy::render::view::Msaa;
use bevy::transform::components::GlobalTransform;
use sao_core::{DepthConvention, SaoCamera, SaoSettings};

use crate::Sao;
use crate::temporal;
use crate::uniforms::pack;
use crate::view::{
    DerivedSizes, ExtractedSao, SaoHistory, SaoOutput, SaoViewResources, ViewportRect, Warned,
};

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

/// `sao.settings()` validated.
pub(crate) fn node_settings(sao: &Sao) -> Result<SaoSettings, String> {
    let settings = sao.settings();
    settings
        .validate()
        .map_err(|e| format!("{e} (no AO on this camera)"))?;
    Ok(settings)
}

type SaoCameraQuery<'w, 's> = Query<
    'w,
    's,
    (
        (Entity, RenderEntity, &'static Camera, &'static Sao),
        (&'static Projection, &'static Msaa, &'static GlobalTransform),
        (
            Has<ScreenSpaceAmbientOcclusion>,
            Has<DepthPrepass>,
            Has<NormalPrepass>,
            Has<MotionVectorPrepass>,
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
    mut histories: Query<&mut SaoHistory>,
    mut warned: ResMut<Warned>,
) {
    let mut live = EntityHashSet::default();
    for (
        (main, render, camera, sao),
        (projection, msaa, transform),
        (has_bevy_ssao, depth, normal, motion_prepass),
    ) in &cameras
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
        // No size yet (the target is not ready): nothing to run this frame.
        let (Some(target), Some(rect)) = (
            camera.physical_target_size(),
            camera.physical_viewport_rect(),
        ) else {
            continue;
        };
        let viewport = rect.size();
        if viewport.x == 0 || viewport.y == 0 {
            continue;
        }
        let crop = (rect.min != UVec2::ZERO || viewport != target).then_some(ViewportRect {
            origin: rect.min.to_array(),
            size: viewport.to_array(),
        });
        if crop.is_some() && (rect.max.x > target.x || rect.max.y > target.y) {
            warned.once(main, "viewport", || {
                format!(
                    "the viewport ({rect:?}) reaches outside its target ({target}): no AO on                      this camera"
                )
            });
            continue;
        }
        if crop.is_some() && *msaa != Msaa::Off {
            warned.once(main, "viewport msaa", || {
                format!(
                    "a viewport smaller than its target with Msaa::{msaa:?} is not supported                      (no AO on this camera): put Msaa::Off on it"
                )
            });
            continue;
        }
        let found = sao_camera(projection).and_then(|cam| Ok((cam, node_settings(sao)?)));
        let (sao_cam, settings) = match found {
            Ok(v) => v,
            Err(reason) => {
                warned.once(main, "invalid", || reason);
                continue;
            }
        };
        let normals = sao.use_normal_prepass && normal;
        let size = (viewport.x, viewport.y);
        let mut derived = match pack(&settings, &sao_cam, size, normals, transform.to_matrix()) {
            Ok(d) => d,
            Err(reason) => {
                warned.once(main, "constants", || reason.into());
                continue;
            }
        };
        let temporal = match settings.temporal {
            Some(cap) => {
                let world_to_view = transform.to_matrix().as_dmat4().inverse();
                let mut fresh = None;
                let history = match histories.get_mut(render) {
                    Ok(h) => h.into_inner(),
                    Err(_) => fresh.insert(SaoHistory::default()),
                };
                temporal::plan(
                    history,
                    &mut derived.params,
                    &settings,
                    &sao_cam,
                    size,
                    cap,
                    world_to_view,
                );
                let planned = (history.frames, history.parity);
                if motion_prepass && crop.is_none() && *msaa == Msaa::Off {
                    // Bevy's motion vectors are uv now - uv before: the
                    // shader's previous uv = uv - motion * this.
                    derived.params.motion_scale = [1.0, 1.0];
                }
                if let Some(h) = fresh {
                    commands.entity(render).insert(h);
                }
                if !derived.params.is_finite() {
                    warned.once(main, "constants", || {
                        "the camera's motion gives a non-finite reprojection (no AO)".into()
                    });
                    continue;
                }
                Some(planned)
            }
            None => {
                commands.entity(render).remove::<SaoHistory>();
                None
            }
        };
        // Bevy builds bind groups for every view with its SSAO component,
        // reading both prepass textures (and unwrapping them).
        let feeds_pbr = *msaa == Msaa::Off && normal;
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
                "StandardMaterial gets no AO from Sao on this camera: it has no NormalPrepass \
                 (removed after Sao inserted it), which Bevy's SSAO resources need (SaoOutput \
                 holds the result)"
                    .into()
            });
        }
        live.insert(render);
        let mut view = commands.entity(render);
        view.insert(ExtractedSao {
            sizes: DerivedSizes {
                size,
                max_mip: derived.max_mip,
                level: derived.level,
                work: derived.work,
                blur: settings.blur,
                bent: settings.bent_normals,
            },
            // Bevy's motion vectors are multisampled with MSAA: such a
            // camera reprojects with its own motion instead.
            motion_vectors: temporal.is_some()
                && motion_prepass
                && crop.is_none()
                && *msaa == Msaa::Off,
            temporal,
            params: derived.params,
            settings,
            normals,
            feeds_pbr,
            target: (target.x, target.y),
            crop,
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
        view.remove::<(ExtractedSao, SaoViewResources, SaoOutput, SaoHistory)>();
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
