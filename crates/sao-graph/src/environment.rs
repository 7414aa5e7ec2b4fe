//! The named environments of [`sao_scene::effects::Environment`], generated
//! in code as radiance functions of a world direction (+y up) and projected
//! to [`Sh9`] once.

use crate::sh::Sh9;
use glam::DVec3;
use sao_scene::effects::Environment;

/// Grid rows for the projection (x 2 columns): far finer than order 2 needs.
const PROJECTION_ROWS: u32 = 96;

/// Radiance of `env` towards unit world direction `d` (linear RGB, >= 0).
pub fn radiance(env: Environment, d: DVec3) -> DVec3 {
    let lobe =
        |towards: DVec3, sharpness: f64| (sharpness * (d.dot(towards.normalize()) - 1.0)).exp();
    match env {
        Environment::Sky => {
            let up = d.y.clamp(-1.0, 1.0);
            let zenith = DVec3::new(0.25, 0.45, 0.95);
            let horizon = DVec3::new(0.85, 0.9, 1.0);
            let ground = DVec3::new(0.32, 0.28, 0.25);
            let sky = if up >= 0.0 {
                horizon.lerp(zenith, up.sqrt())
            } else {
                ground.lerp(horizon, (1.0 + up).powi(2))
            };
            sky + DVec3::new(1.2, 1.1, 0.9) * lobe(DVec3::new(0.4, 0.8, 0.3), 4.0)
        }
        Environment::Studio => {
            let walls = DVec3::splat(0.35) * (0.75 + 0.25 * d.y);
            let key = DVec3::new(1.6, 1.55, 1.45) * lobe(DVec3::new(-0.5, 0.75, 0.45), 3.0);
            let fill = DVec3::new(0.4, 0.45, 0.6) * lobe(DVec3::new(0.8, 0.3, 0.5), 3.0);
            walls + key + fill
        }
    }
}

/// `env` projected to order-2 spherical harmonics.
pub fn sh(env: Environment) -> Sh9 {
    Sh9::project(|d| radiance(env, d), PROJECTION_ROWS)
}
