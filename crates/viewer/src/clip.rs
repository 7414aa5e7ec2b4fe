//! The view's clipping planes: axis presets (a position across the scene's
//! bounds) or free planes (any normal, an offset from the scene's centre),
//! and the view gestures that move and orient them: a drag moves a plane
//! along its normal so that it follows the pointer ([`drag_distance`]), and
//! "face the camera" turns its normal to the view direction.
//!
//! Every plane ends up as a world-space `(n, d)` ([`ClipSetting::plane`]),
//! the form `sao_scene::clip::ClipPlanes` takes, so presets and free planes
//! clip the prepass, the depth peel, the transparency pass and the truth
//! (`ClipPlanes::clip_scene`) alike.

use glam::{DVec2, DVec3, DVec4};
use sao_scene::{Scene, View};

/// The axis a clipping plane is perpendicular to, or a free plane.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ClipAxis {
    /// Left-right (a sagittal cut for a standing body facing +z).
    #[default]
    X,
    /// Up-down (axial).
    Y,
    /// Front-back (coronal).
    Z,
    /// Any orientation: [`ClipSetting::normal`] and [`ClipSetting::offset`].
    Free,
}

impl ClipAxis {
    /// Every choice, in menu order.
    pub const ALL: [ClipAxis; 4] = [Self::X, Self::Y, Self::Z, Self::Free];

    /// Menu label.
    pub fn label(self) -> &'static str {
        match self {
            Self::X => "X",
            Self::Y => "Y",
            Self::Z => "Z",
            Self::Free => "free",
        }
    }

    /// The coordinate index of a preset axis (`None` for a free plane).
    fn index(self) -> Option<usize> {
        match self {
            Self::X => Some(0),
            Self::Y => Some(1),
            Self::Z => Some(2),
            Self::Free => None,
        }
    }
}

/// One of the view's three clipping planes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClipSetting {
    /// Whether it cuts.
    pub enabled: bool,
    /// The axis it is perpendicular to, or [`ClipAxis::Free`].
    pub axis: ClipAxis,
    /// Preset axes: where it lies along the axis, 0 at the scene's lower
    /// bound, 1 at its upper (clamped to 0..=1).
    pub at: f64,
    /// Preset axes: keep the lower side instead of the upper.
    pub flip: bool,
    /// Free plane: its normal (world space, any length); the side it points
    /// to is kept. A zero or non-finite normal cuts nothing.
    pub normal: DVec3,
    /// Free plane: its signed distance from the scene's centre along the
    /// unit normal, world units (the plane is `centre + offset * n`).
    pub offset: f64,
}

impl Default for ClipSetting {
    fn default() -> Self {
        Self {
            enabled: false,
            axis: ClipAxis::X,
            at: 0.5,
            flip: false,
            normal: DVec3::Z,
            offset: 0.0,
        }
    }
}

/// The centre of `scene`'s bounds in world space, and half their diagonal.
pub fn scene_centre(scene: &Scene) -> Option<(DVec3, f64)> {
    let (lo, hi) = scene.bounds()?;
    let centre = scene.origin + 0.5 * (lo + hi).as_dvec3();
    Some((centre, 0.5 * (hi - lo).as_dvec3().length()))
}

impl ClipSetting {
    /// The world-space plane `(n, d)` (kept where `n . x + d >= 0`, `n`
    /// unit) of the scene `scene`, or `None` when off, the scene is empty or
    /// the free plane has no usable normal ([`ClipSetting::problem`]).
    pub fn plane(&self, scene: &Scene) -> Option<DVec4> {
        if !self.enabled {
            return None;
        }
        self.placed(scene)
    }

    /// [`ClipSetting::plane`] whether enabled or not.
    fn placed(&self, scene: &Scene) -> Option<DVec4> {
        let Some(k) = self.axis.index() else {
            let (centre, _) = scene_centre(scene)?;
            let n = self.unit_normal()?;
            if !self.offset.is_finite() {
                return None;
            }
            return Some(n.extend(-(n.dot(centre) + self.offset)));
        };
        let (lo, hi) = scene.bounds()?;
        let t = if self.at.is_finite() {
            self.at.clamp(0.0, 1.0)
        } else {
            0.5
        };
        let (lo, hi) = (
            scene.origin[k] + f64::from(lo[k]),
            scene.origin[k] + f64::from(hi[k]),
        );
        let at = lo + t * (hi - lo);
        let sign = if self.flip { -1.0 } else { 1.0 };
        let mut n = DVec3::ZERO;
        n[k] = sign;
        Some(n.extend(-sign * at))
    }

    /// The free plane's unit normal, if it has one.
    fn unit_normal(&self) -> Option<DVec3> {
        let len = self.normal.length();
        (self.normal.is_finite() && len > 1e-12 && len.is_finite()).then(|| self.normal / len)
    }

    /// Why this plane cuts nothing although it is on, in words (`None`: it cuts).
    pub fn problem(&self) -> Option<&'static str> {
        if self.axis != ClipAxis::Free {
            return None;
        }
        if self.unit_normal().is_none() {
            Some("the normal is zero or not a number: this plane cuts nothing")
        } else if !self.offset.is_finite() {
            Some("the offset is not a number: this plane cuts nothing")
        } else {
            None
        }
    }

    /// Turns a preset into the free plane it is now (same normal, same
    /// place), so that switching to "free" moves nothing; a free plane, or a
    /// scene without geometry, is left as it is.
    pub fn make_free(&mut self, scene: &Scene) {
        if self.axis == ClipAxis::Free {
            return;
        }
        if let (Some(p), Some((centre, _))) = (self.placed(scene), scene_centre(scene)) {
            let n = p.truncate();
            self.normal = n;
            // n . (centre + offset n) + d = 0.
            self.offset = -(p.w + n.dot(centre));
        }
        self.axis = ClipAxis::Free;
    }

    /// Makes it a free plane whose normal is `forward` (the camera's view
    /// direction) through the world point `through`: everything between the
    /// camera and that point is cut away. Nothing changes for a zero or
    /// non-finite direction or point, or a scene without geometry.
    pub fn face(&mut self, scene: &Scene, forward: DVec3, through: DVec3) {
        let Some((centre, _)) = scene_centre(scene) else {
            return;
        };
        let len = forward.length();
        if !(forward.is_finite() && through.is_finite() && len > 1e-12) {
            return;
        }
        let n = forward / len;
        self.axis = ClipAxis::Free;
        self.normal = n;
        self.offset = n.dot(through - centre);
    }

    /// Moves the plane `distance` world units along its unit normal (toward
    /// the kept side for a positive distance), within the scene: a preset's
    /// position stays in 0..=1, a free plane's offset within the half
    /// diagonal of the scene's bounds. Returns the distance actually moved.
    pub fn move_along_normal(&mut self, scene: &Scene, distance: f64) -> f64 {
        if !distance.is_finite() {
            return 0.0;
        }
        let Some((_, radius)) = scene_centre(scene) else {
            return 0.0;
        };
        match self.axis.index() {
            None => {
                let before = self.offset;
                self.offset = (self.offset + distance).clamp(-radius, radius);
                self.offset - before
            }
            Some(k) => {
                let (lo, hi) = scene.bounds().expect("has a centre");
                let extent = f64::from(hi[k] - lo[k]);
                if extent <= 0.0 {
                    return 0.0;
                }
                let sign = if self.flip { -1.0 } else { 1.0 };
                let before = self.at.clamp(0.0, 1.0);
                self.at = (before + sign * distance / extent).clamp(0.0, 1.0);
                sign * (self.at - before) * extent
            }
        }
    }
}

/// How far (world units, along the plane's unit normal) a pointer drag of
/// `drag` points moves the plane `plane` (`(n, d)`, `n` unit) seen through
/// `view` in a view of `size` points, so that the plane follows the
/// pointer.
///
/// The plane's anchor is the camera target's foot on the plane. Where the
/// normal shows on screen (it is at least about 14 degrees off the view
/// axis), the drag's component along the normal's on-screen direction is
/// converted at the anchor's depth: dragging by the on-screen length of one
/// world unit of normal moves the plane one world unit. A plane seen nearly
/// edge-on to its normal (facing the camera) moves by the vertical drag
/// instead: up pushes it away from the camera, one view height moving it
/// the height the view spans at the anchor's depth.
pub fn drag_distance(plane: DVec4, view: &View, size: DVec2, drag: DVec2) -> f64 {
    let n = plane.truncate();
    if !(plane.is_finite() && drag.is_finite() && size.x >= 1.0 && size.y >= 1.0) {
        return 0.0;
    }
    let anchor = view.target - (n.dot(view.target) + plane.w) * n;
    let to_view = view.view_matrix();
    let q = to_view.transform_point3(anchor);
    let m = to_view.transform_vector3(n);
    // Depth in front of the camera; an anchor behind it uses the target's.
    let depth = if -q.z > view.near {
        -q.z
    } else {
        (view.target - view.eye).length().max(view.near)
    };
    // Points per world unit across the view at that depth.
    let f = 0.5 * size.y / (0.5 * view.fov_y).tan();
    let across = f / depth;
    // d/dt of the anchor's projection along the normal, in points (y down).
    let (qx, qy, qz) = (q.x, q.y, -depth);
    let du = (-m.x * qz + qx * m.z) / (qz * qz);
    let dv = (-m.y * qz + qy * m.z) / (qz * qz);
    let s = DVec2::new(f * du, -f * dv);
    if s.length() >= 0.25 * across {
        drag.dot(s) / s.length_squared()
    } else {
        // m.z < 0: the normal points away from the camera.
        let away = if m.z <= 0.0 { 1.0 } else { -1.0 };
        -drag.y / across * away
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> Scene {
        let mut scene = sao_scene::procedural::box_on_plane();
        scene.origin = DVec3::new(10.0, 0.0, 0.0);
        scene
    }

    #[test]
    fn a_preset_made_free_is_the_same_plane() {
        let scene = cube();
        for axis in [ClipAxis::X, ClipAxis::Y, ClipAxis::Z] {
            for flip in [false, true] {
                let preset = ClipSetting {
                    enabled: true,
                    axis,
                    at: 0.3,
                    flip,
                    ..Default::default()
                };
                let mut free = preset;
                free.make_free(&scene);
                assert_eq!(free.axis, ClipAxis::Free);
                let (a, b) = (preset.plane(&scene).unwrap(), free.plane(&scene).unwrap());
                assert!(
                    (a - b).abs().max_element() < 1e-9,
                    "{axis:?} {flip}: {a} vs {b}"
                );
            }
        }
    }

    #[test]
    fn a_free_plane_keeps_the_side_its_normal_points_to() {
        let scene = cube();
        let (centre, radius) = scene_centre(&scene).unwrap();
        let c = ClipSetting {
            enabled: true,
            axis: ClipAxis::Free,
            normal: DVec3::new(0.0, 2.0, 0.0),
            offset: 0.25,
            ..Default::default()
        };
        let planes = sao_scene::clip::ClipPlanes::new(&[c.plane(&scene).unwrap()]).unwrap();
        assert!(planes.keeps(centre + DVec3::Y * 0.26));
        assert!(!planes.keeps(centre + DVec3::Y * 0.24));
        // Moving along the normal moves the kept boundary; clamped to the scene.
        let mut m = c;
        assert!((m.move_along_normal(&scene, 0.5) - 0.5).abs() < 1e-12);
        assert!((m.offset - 0.75).abs() < 1e-12);
        let moved = m.move_along_normal(&scene, 1e9);
        assert!((m.offset - radius).abs() < 1e-12 && moved < 1e9);
        // No usable normal: no plane, and the reason.
        for bad in [DVec3::ZERO, DVec3::new(f64::NAN, 0.0, 1.0)] {
            let z = ClipSetting { normal: bad, ..c };
            assert_eq!(z.plane(&scene), None);
            assert!(z.problem().is_some());
        }
        assert!(c.problem().is_none());
    }

    #[test]
    fn a_preset_moves_along_its_signed_normal() {
        let scene = cube();
        let (lo, hi) = scene.bounds().unwrap();
        let extent = f64::from(hi.y - lo.y);
        let mut c = ClipSetting {
            enabled: true,
            axis: ClipAxis::Y,
            at: 0.5,
            flip: true,
            ..Default::default()
        };
        // Flipped: the normal is -y, so +0.1 along it lowers the plane.
        let moved = c.move_along_normal(&scene, 0.1 * extent);
        assert!((moved - 0.1 * extent).abs() < 1e-9);
        assert!((c.at - 0.4).abs() < 1e-9, "{}", c.at);
    }

    #[test]
    fn facing_the_camera_cuts_what_lies_in_front_of_the_point() {
        let scene = cube();
        let (centre, _) = scene_centre(&scene).unwrap();
        let forward = DVec3::new(0.0, -0.6, -0.8);
        let mut c = ClipSetting {
            enabled: true,
            ..Default::default()
        };
        let through = centre + DVec3::new(0.1, 0.2, 0.3);
        c.face(&scene, forward * 3.0, through);
        assert_eq!(c.axis, ClipAxis::Free);
        assert!((c.normal - forward).length() < 1e-12);
        let planes = sao_scene::clip::ClipPlanes::new(&[c.plane(&scene).unwrap()]).unwrap();
        assert!(planes.keeps(through + forward * 0.01));
        assert!(!planes.keeps(through - forward * 0.01));
        // A zero direction changes nothing.
        let before = c;
        c.face(&scene, DVec3::ZERO, through);
        assert_eq!(c, before);
    }

    #[test]
    fn a_drag_follows_the_pointer_along_the_normal() {
        let view = View {
            eye: DVec3::new(0.0, 0.0, 5.0),
            target: DVec3::ZERO,
            fov_y: 1.0,
            near: 0.1,
            far: f64::INFINITY,
        };
        let size = DVec2::new(400.0, 300.0);
        // Points per world unit at the target's depth (5).
        let across = 0.5 * 300.0 / 0.5f64.tan() / 5.0;
        // A plane x = 0 (normal +x, which shows on screen as +x).
        let plane = DVec4::new(1.0, 0.0, 0.0, 0.0);
        let d = drag_distance(plane, &view, size, DVec2::new(30.0, 7.0));
        assert!((d - 30.0 / across).abs() < 1e-9, "{d}");
        let d = drag_distance(-plane, &view, size, DVec2::new(30.0, 0.0));
        assert!((d + 30.0 / across).abs() < 1e-9, "{d}");
        // A plane facing the camera (normal -z, the view direction): up pushes it away.
        let facing = DVec4::new(0.0, 0.0, -1.0, 0.0);
        let d = drag_distance(facing, &view, size, DVec2::new(5.0, -20.0));
        assert!((d - 20.0 / across).abs() < 1e-9, "{d}");
        let d = drag_distance(-facing, &view, size, DVec2::new(0.0, -20.0));
        assert!((d + 20.0 / across).abs() < 1e-9, "{d}");
        // Non-finite input moves nothing.
        assert_eq!(drag_distance(plane, &view, size, DVec2::NAN), 0.0);
    }
}
