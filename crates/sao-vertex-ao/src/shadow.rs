//! The element-to-element shadow term in its two published forms.

use glam::Vec3;
use std::f32::consts::PI;

/// Bunnell's receiver gain: the 4 of `min(1, 4 cos θ_R)` / `max(1, 4 cos θ_R)`.
pub(crate) const RECEIVER_GAIN: f32 = 4.0;

/// Which shadow term to sum (see the crate docs for the comparison).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ShadowForm {
    /// The printed equation `r cos θ_E max(1, 4 cos θ_R) / sqrt(A/π + r²)`:
    /// unbounded in sum, vanishes as r → 0; for comparison only.
    Printed,
    /// The book's code `(1 - r / sqrt(r² + A/π)) cos θ_E min(1, 4 cos θ_R)`:
    /// the on-axis disk solid angle over 2π, each term in `[0, 1]`. Default.
    #[default]
    SolidAngle,
}

impl ShadowForm {
    /// The form's index in the GPU kernel (`FORM` override constant).
    pub(crate) fn code(self) -> u32 {
        match self {
            Self::Printed => 0,
            Self::SolidAngle => 1,
        }
    }

    /// Shadow cast on a receiver at `p` with unit normal `n` by a disk at `e`
    /// with unit normal `n_e` and area `area`, and the unit vector from `p`
    /// towards `e`. Zero (and `v = 0`) when the disk is behind the receiver's
    /// tangent plane, faces away, or coincides with the receiver (distance
    /// below 1e-4 sqrt(area), e.g. a duplicated seam vertex).
    pub fn term(self, p: Vec3, n: Vec3, e: Vec3, n_e: Vec3, area: f32) -> (f32, Vec3) {
        let d = e - p;
        let r2 = d.length_squared();
        if r2.is_nan() || r2 <= COINCIDENT * area || area <= 0.0 {
            return (0.0, Vec3::ZERO);
        }
        let r = r2.sqrt();
        let v = d / r;
        let cos_r = n.dot(v);
        let cos_e = -n_e.dot(v);
        if cos_r <= 0.0 || cos_e <= 0.0 {
            return (0.0, Vec3::ZERO);
        }
        let cos_e = cos_e.min(1.0);
        let a_over_pi = area / PI;
        let s = (r2 + a_over_pi).sqrt();
        let shadow = match self {
            // 1 - r/s = (s² - r²) / (s (s + r)): no cancellation when A << r².
            Self::SolidAngle => {
                a_over_pi / (s * (s + r)) * cos_e * (RECEIVER_GAIN * cos_r).min(1.0)
            }
            Self::Printed => r / s * cos_e * (RECEIVER_GAIN * cos_r).max(1.0),
        };
        (shadow, v)
    }
}

/// Squared distance, relative to the emitter's area, below which an emitter
/// counts as the receiver itself: (1e-4)².
pub(crate) const COINCIDENT: f32 = 1e-8;
