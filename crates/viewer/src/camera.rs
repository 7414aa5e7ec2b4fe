//! Orbit and fly camera: a target point, a yaw/pitch direction and a
//! distance; the eye sits `distance` behind the target. Orbit turns about the
//! target, fly turns about the eye and moves both.

use glam::DVec3;
use sao_scene::{Scene, View};

/// How mouse drags and keys move the camera.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum CameraMode {
    /// Drag: turn about the target; right/middle drag: pan; wheel: dolly.
    #[default]
    Orbit,
    /// Drag: look around; W/A/S/D/Q/E: move; wheel: speed.
    Fly,
}

/// The viewer's camera.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraController {
    /// Orbit or fly.
    pub mode: CameraMode,
    /// Point looked at (world space).
    pub target: DVec3,
    /// Heading in radians (0 looks down -z, positive turns toward +x).
    pub yaw: f64,
    /// Elevation in radians, within ±89°.
    pub pitch: f64,
    /// Eye-to-target distance, world units.
    pub distance: f64,
    /// Vertical field of view, radians.
    pub fov_y: f64,
    /// Fly speed, world units per second.
    pub speed: f64,
    home: View,
    extent: f64,
}

const MAX_PITCH: f64 = 89.0 * std::f64::consts::PI / 180.0;

impl CameraController {
    /// A camera at the scene's suggested view; "home" for [`Self::reset`].
    pub fn new(scene: &Scene) -> Self {
        let extent = scene
            .bounds()
            .map_or(1.0, |(lo, hi)| f64::from((hi - lo).length()))
            .max(1e-6);
        let mut cam = Self {
            mode: CameraMode::Orbit,
            target: DVec3::ZERO,
            yaw: 0.0,
            pitch: 0.0,
            distance: 1.0,
            fov_y: 1.0,
            speed: extent * 0.25,
            home: scene.view,
            extent,
        };
        cam.set_view(&scene.view);
        cam
    }

    /// Places the camera at `view`.
    pub fn set_view(&mut self, view: &View) {
        let d = view.target - view.eye;
        let distance = d.length();
        let dir = d.normalize_or(DVec3::NEG_Z);
        self.target = view.target;
        self.distance = if distance > 0.0 {
            distance
        } else {
            self.extent
        };
        self.pitch = dir.y.clamp(-1.0, 1.0).asin().clamp(-MAX_PITCH, MAX_PITCH);
        self.yaw = dir.x.atan2(-dir.z);
        self.fov_y = view.fov_y;
    }

    /// Back to the scene's suggested view.
    pub fn reset(&mut self) {
        let home = self.home;
        self.set_view(&home);
    }

    /// Frames the whole scene (the scene crate's framing view).
    pub fn frame(&mut self, scene: &Scene) {
        self.set_view(&scene.framing_view());
    }

    /// Looks at the box `lo`..`hi` (world space) from the current
    /// direction, at the distance where its bounding sphere fills the
    /// vertical field of view (10% margin). An empty or non-finite box
    /// changes nothing.
    pub fn frame_bounds(&mut self, lo: DVec3, hi: DVec3) {
        if !(lo.is_finite() && hi.is_finite()) || lo.cmpgt(hi).any() {
            return;
        }
        let radius = (0.5 * (hi - lo).length()).max(self.extent * 1e-4);
        self.target = 0.5 * (lo + hi);
        self.distance = 1.1 * radius / (0.5 * self.fov_y).sin().max(1e-3);
    }

    /// Unit view direction.
    pub fn direction(&self) -> DVec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        DVec3::new(cp * sy, sp, -cp * cy)
    }

    /// Eye position.
    pub fn eye(&self) -> DVec3 {
        self.target - self.direction() * self.distance
    }

    fn right_up(&self) -> (DVec3, DVec3) {
        let dir = self.direction();
        let right = dir.cross(DVec3::Y).normalize_or(DVec3::X);
        (right, right.cross(dir))
    }

    /// The scene-crate view. Near scales with the distance (bounded by the
    /// scene's extent); the renderer uses an infinite far plane.
    pub fn view(&self) -> View {
        let near = (self.distance * 0.01).clamp(self.extent * 1e-5, self.extent * 0.01);
        View {
            eye: self.eye(),
            target: self.target,
            fov_y: self.fov_y,
            near,
            far: f64::INFINITY,
        }
    }

    /// A mouse drag of (dx, dy) points: orbit turns about the target, fly looks around.
    pub fn rotate(&mut self, dx: f64, dy: f64) {
        let eye = self.eye();
        self.yaw += dx * 0.008;
        self.pitch = (self.pitch - dy * 0.008).clamp(-MAX_PITCH, MAX_PITCH);
        if self.mode == CameraMode::Fly {
            self.target = eye + self.direction() * self.distance;
        }
    }

    /// Moves target and eye across the view by (dx, dy) points of a
    /// `view_height`-point-tall view.
    pub fn pan(&mut self, dx: f64, dy: f64, view_height: f64) {
        let (right, up) = self.right_up();
        let scale = 2.0 * self.distance * (0.5 * self.fov_y).tan() / view_height.max(1.0);
        self.target += (-right * dx + up * dy) * scale;
    }

    /// Mouse wheel: orbit dollies toward the target, fly changes the speed.
    pub fn scroll(&mut self, amount: f64) {
        let factor = (-amount * 0.002).exp();
        match self.mode {
            CameraMode::Orbit => {
                self.distance =
                    (self.distance * factor).clamp(self.extent * 1e-4, self.extent * 20.0)
            }
            CameraMode::Fly => {
                self.speed = (self.speed / factor).clamp(self.extent * 1e-3, self.extent * 10.0)
            }
        }
    }

    /// Fly movement for `dt` seconds: forward, right, up in [-1, 1].
    pub fn fly(&mut self, forward: f64, right: f64, up: f64, dt: f64) {
        let (r, _) = self.right_up();
        let step = (self.direction() * forward + r * right + DVec3::Y * up) * self.speed * dt;
        self.target += step;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_view_round_trips() {
        let scene = sao_scene::procedural::courtyard();
        let cam = CameraController::new(&scene);
        let v = cam.view();
        assert!(
            (v.eye - scene.view.eye).length() < 1e-9,
            "{:?} vs {:?}",
            v.eye,
            scene.view.eye
        );
        assert!((v.target - scene.view.target).length() < 1e-9);
    }

    #[test]
    fn orbit_keeps_target_fly_keeps_eye() {
        let scene = sao_scene::procedural::courtyard();
        let mut cam = CameraController::new(&scene);
        let (target, eye) = (cam.target, cam.eye());
        cam.rotate(40.0, 10.0);
        assert!((cam.target - target).length() < 1e-12);
        assert!((cam.eye() - eye).length() > 0.1);
        cam.mode = CameraMode::Fly;
        let eye = cam.eye();
        cam.rotate(-30.0, 5.0);
        assert!((cam.eye() - eye).length() < 1e-9);
        cam.reset();
        assert!((cam.eye() - scene.view.eye).length() < 1e-9);
    }
}
