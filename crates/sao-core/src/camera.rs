//! The camera the depth buffer was rendered with, and the host-side constants
//! derived from it in f64 (cast to f32 only when written to the uniform).

use crate::SettingsError;
use glam::DMat4;
use glam::dcamera::rh::proj::directx as proj;

/// How the projection maps view space to the screen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// A symmetric perspective frustum. `fov_y`: full vertical field of view in
    /// radians, in (0, π).
    Perspective {
        /// Full vertical field of view, radians, in (0, π).
        fov_y: f64,
    },
    /// An orthographic box. `height`: the view's height in world units (> 0);
    /// the width follows from the target's aspect ratio.
    Orthographic {
        /// Height of the view volume in world units, > 0.
        height: f64,
    },
}

/// Which depth value is near.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum DepthConvention {
    /// Near plane at depth 0, far (and the sky's clear value) at 1.
    #[default]
    Standard,
    /// Near plane at depth 1, far (and the sky's clear value) at 0.
    ReversedZ,
}

/// The camera the depth buffer was rendered with. Right-handed view space,
/// looking down -z, WebGPU depth range [0, 1].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SaoCamera {
    /// Perspective or orthographic.
    pub projection: Projection,
    /// Distance to the near plane, world units, in
    /// [`SaoCamera::MIN_DISTANCE`, `SaoCamera::MAX_DISTANCE`] (1e-15 to 1e15).
    pub near: f64,
    /// Distance to the far plane, world units, > near and at most
    /// [`SaoCamera::MAX_FAR`] (1e20); `f64::INFINITY` for an infinite far
    /// plane (perspective only).
    pub far: f64,
    /// Standard or reversed-Z depth.
    pub depth: DepthConvention,
}

impl SaoCamera {
    /// Smallest near plane distance and orthographic height, world units: the
    /// constants the passes compute from them (squares, reciprocals) must stay
    /// normal f32 numbers, so a value valid in f64 (1e-40) is refused here.
    pub const MIN_DISTANCE: f64 = 1e-15;
    /// Largest near plane distance and orthographic height, world units.
    pub const MAX_DISTANCE: f64 = 1e15;
    /// Largest finite far plane, world units (well below the sky marker
    /// -1e30 the z pyramid stores).
    pub const MAX_FAR: f64 = 1e20;
    /// Narrowest and widest perspective field of view, radians: 1e-6 from 0
    /// and from pi (1 / tan(fov / 2) must fit an f32).
    pub const FOV_MARGIN: f64 = 1e-6;

    /// A perspective camera. See the field docs for valid ranges.
    pub fn perspective(fov_y: f64, near: f64, far: f64, depth: DepthConvention) -> Self {
        Self {
            projection: Projection::Perspective { fov_y },
            near,
            far,
            depth,
        }
    }

    /// An orthographic camera `height` world units tall.
    pub fn orthographic(height: f64, near: f64, far: f64, depth: DepthConvention) -> Self {
        Self {
            projection: Projection::Orthographic { height },
            near,
            far,
            depth,
        }
    }

    /// Checks the camera's parameters.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let bad = |reason: &'static str| Err(SettingsError::InvalidCamera { reason });
        let distance = Self::MIN_DISTANCE..=Self::MAX_DISTANCE;
        if !(self.near.is_finite() && self.near > 0.0) {
            return bad("near must be finite and > 0");
        }
        if !distance.contains(&self.near) {
            return bad("near must be in 1e-15..=1e15 world units (f32 range of the constants)");
        }
        if self.far.is_nan() || self.far <= self.near {
            return bad("far must be > near (or +infinity)");
        }
        if self.far.is_finite() && self.far > Self::MAX_FAR {
            return bad("a finite far must be <= 1e20 world units (or +infinity)");
        }
        match self.projection {
            Projection::Perspective { fov_y } => {
                if !(fov_y.is_finite() && fov_y > 0.0 && fov_y < std::f64::consts::PI) {
                    return bad("perspective fov_y must be in (0, pi) radians");
                }
                let m = Self::FOV_MARGIN;
                if !(m..=std::f64::consts::PI - m).contains(&fov_y) {
                    return bad("perspective fov_y must be in 1e-6..=pi - 1e-6 radians");
                }
            }
            Projection::Orthographic { height } => {
                if !(height.is_finite() && height > 0.0) {
                    return bad("orthographic height must be finite and > 0");
                }
                if !distance.contains(&height) {
                    return bad("orthographic height must be in 1e-15..=1e15 world units");
                }
                if self.far.is_infinite() {
                    return bad("an orthographic camera needs a finite far plane");
                }
            }
        }
        Ok(())
    }

    /// The projection matrix (f64) this camera describes for a `width` x
    /// `height` target: what a depth prepass should render with.
    pub fn projection_matrix(&self, width: u32, height: u32) -> DMat4 {
        let aspect = f64::from(width.max(1)) / f64::from(height.max(1));
        let (n, f) = (self.near, self.far);
        let reversed = self.depth == DepthConvention::ReversedZ;
        match self.projection {
            Projection::Perspective { fov_y } => match (reversed, f.is_infinite()) {
                (false, false) => proj::perspective(fov_y, aspect, n, f),
                (false, true) => proj::perspective_infinite(fov_y, aspect, n),
                (true, false) => proj::perspective(fov_y, aspect, f, n),
                (true, true) => proj::perspective_infinite_reverse(fov_y, aspect, n),
            },
            Projection::Orthographic { height: h } => {
                let (hw, hh) = (0.5 * h * aspect, 0.5 * h);
                if reversed {
                    proj::orthographic(-hw, hw, -hh, hh, f, n)
                } else {
                    proj::orthographic(-hw, hw, -hh, hh, n, f)
                }
            }
        }
    }
}

/// Host constants, f64 until the uniform is written.
pub struct CameraConstants {
    /// (near, near / far, far - near, reversed ? 1 : 0): see `linear_depth.wgsl`.
    pub depth_coef: [f64; 4],
    /// Camera-space xy = (pixel centre * xy + zw) * (perspective ? -z : 1).
    pub proj_info: [f64; 4],
    /// Pixels per world unit at unit depth (perspective) or per world unit (ortho).
    pub proj_scale: f64,
    /// A perspective (not orthographic) projection.
    pub perspective: bool,
    /// The far plane's distance (may be infinite).
    pub far: f64,
}

impl CameraConstants {
    /// The constants of `cam` for a `width` x `height` depth buffer.
    pub fn new(cam: &SaoCamera, width: u32, height: u32) -> Self {
        let (w, h) = (f64::from(width), f64::from(height));
        let (n, f) = (cam.near, cam.far);
        let n_over_f = if f.is_infinite() { 0.0 } else { n / f };
        let reversed = cam.depth == DepthConvention::ReversedZ;
        let (proj_info, proj_scale, perspective) = match cam.projection {
            Projection::Perspective { fov_y } => {
                let p11 = 1.0 / (0.5 * fov_y).tan();
                let p00 = p11 * h / w;
                // x_ndc = 2 (px + .5)/w - 1, y_ndc = 1 - 2 (py + .5)/h (WebGPU y down);
                // X = x_ndc * (-z) / P00, Y = y_ndc * (-z) / P11.
                let info = [2.0 / (w * p00), -2.0 / (h * p11), -1.0 / p00, 1.0 / p11];
                (info, 0.5 * h * p11, true)
            }
            Projection::Orthographic { height: oh } => {
                let ow = oh * w / h;
                let info = [ow / w, -oh / h, -0.5 * ow, 0.5 * oh];
                (info, h / oh, false)
            }
        };
        let f_minus_n = if f.is_infinite() { 0.0 } else { f - n };
        Self {
            depth_coef: [n, n_over_f, f_minus_n, if reversed { 1.0 } else { 0.0 }],
            proj_info,
            proj_scale,
            perspective,
            far: f,
        }
    }

    /// Disk radius in pixels for a point at view depth `z` (< 0).
    pub fn disk_radius_px(&self, radius: f64, z: f64) -> f64 {
        if self.perspective {
            self.proj_scale * radius / -z
        } else {
            self.proj_scale * radius
        }
    }
}
