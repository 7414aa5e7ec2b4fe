//! Order-2 real spherical harmonics (9 coefficients per colour channel):
//! projection of an environment, reconstruction, and the cone-limited
//! cosine convolution used for ambient lighting with a visibility cone.
//!
//! The cone: around an axis (the bent normal, else the surface normal),
//! half-angle `alpha` with `sin^2(alpha) = A` (A = SAO visibility), weight
//! `cos(theta)` inside. Its zonal coefficients, with `t = cos(alpha)`:
//! `a0 = pi (1 - t^2)`, `a1 = 2 pi (1 - t^3) / 3`, `a2 = pi (1 - t^2)(1 + 3 t^2) / 4`,
//! and `E(axis) = sum_l a_l sum_m L_lm Y_lm(axis)`. At A = 1 (t = 0) these are
//! the clamped-cosine values (pi, 2 pi / 3, pi / 4): irradiance.

use glam::{DVec3, Vec3};
use std::f64::consts::PI;

/// The basis constants `Y_lm` (Sloan's normalisation), bands 0, 1, 2.
const Y0: f64 = 0.282_094_791_773_878_1; // 1 / (2 sqrt(pi))
const Y1: f64 = 0.488_602_511_902_919_9; // sqrt(3 / (4 pi))
const Y2_OFF: f64 = 1.092_548_430_592_079_2; // sqrt(15 / (4 pi))
const Y2_ZZ: f64 = 0.315_391_565_252_520; // sqrt(5 / (16 pi))
const Y2_XY: f64 = 0.546_274_215_296_039_6; // sqrt(15 / (16 pi))

/// Which band each of the 9 coefficients belongs to.
pub const BAND: [usize; 9] = [0, 1, 1, 1, 2, 2, 2, 2, 2];

/// An environment as 9 RGB coefficients (index `l^2 + l + m`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sh9 {
    /// Coefficients, RGB.
    pub coeffs: [Vec3; 9],
}

/// The 9 basis functions at unit direction `d`.
pub fn basis(d: DVec3) -> [f64; 9] {
    let (x, y, z) = (d.x, d.y, d.z);
    [
        Y0,
        Y1 * y,
        Y1 * z,
        Y1 * x,
        Y2_OFF * x * y,
        Y2_OFF * y * z,
        Y2_ZZ * (3.0 * z * z - 1.0),
        Y2_OFF * x * z,
        Y2_XY * (x * x - y * y),
    ]
}

/// The cone's zonal weights `(a0, a1, a2)` for visibility `a` (clamped to [0, 1]; NaN counts as 0).
pub fn cone_weights(a: f64) -> [f64; 3] {
    let a = if a.is_nan() { 0.0 } else { a.clamp(0.0, 1.0) };
    let t = (1.0 - a).sqrt();
    [
        PI * a,
        2.0 * PI * (1.0 - t * t * t) / 3.0,
        PI * a * (1.0 + 3.0 * t * t) / 4.0,
    ]
}

impl Sh9 {
    /// Projects `radiance` (world direction to RGB) in f64 with `n`
    /// Gauss-Legendre nodes in cos(theta) and `2n` uniform steps in phi: exact
    /// for environments with no content above band `2n - 3`.
    pub fn project(radiance: impl Fn(DVec3) -> DVec3, n: u32) -> Self {
        let n = n.max(2);
        let cols = 2 * n;
        let mut acc = [DVec3::ZERO; 9];
        for (z, weight) in gauss_legendre(n) {
            let r = (1.0 - z * z).max(0.0).sqrt();
            let cell = weight * 2.0 * PI / f64::from(cols);
            for j in 0..cols {
                let phi = 2.0 * PI * (f64::from(j) + 0.5) / f64::from(cols);
                let d = DVec3::new(r * phi.cos(), r * phi.sin(), z);
                let l = radiance(d);
                for (a, y) in acc.iter_mut().zip(basis(d)) {
                    *a += l * y * cell;
                }
            }
        }
        Self {
            coeffs: acc.map(|c| c.as_vec3()),
        }
    }

    /// Sum of `weights[band] * L_lm * Y_lm(d)`.
    fn weighted(&self, d: DVec3, weights: [f64; 3]) -> DVec3 {
        let d = d.normalize_or(DVec3::Z);
        basis(d)
            .iter()
            .zip(self.coeffs)
            .zip(BAND)
            .map(|((y, c), band)| c.as_dvec3() * (y * weights[band]))
            .sum()
    }

    /// The reconstructed radiance towards `d`.
    pub fn radiance(&self, d: Vec3) -> Vec3 {
        self.weighted(d.as_dvec3(), [1.0; 3]).as_vec3()
    }

    /// Cosine-weighted integral over the cone around `axis` whose opening
    /// follows visibility `a` (see the module docs). Irradiance at `a = 1`.
    pub fn cone_irradiance(&self, axis: Vec3, a: f32) -> Vec3 {
        self.weighted(axis.as_dvec3(), cone_weights(f64::from(a)))
            .as_vec3()
    }
}

/// Nodes and weights of `n`-point Gauss-Legendre quadrature on [-1, 1]
/// (Newton's iteration on the Legendre recurrence from Chebyshev guesses).
fn gauss_legendre(n: u32) -> Vec<(f64, f64)> {
    const NEWTON_STEPS: usize = 100;
    const TOLERANCE: f64 = 1e-15;
    let nf = f64::from(n);
    (0..n)
        .map(|i| {
            let mut x = (PI * (f64::from(i) + 0.75) / (nf + 0.5)).cos();
            let mut derivative = 1.0;
            for _ in 0..NEWTON_STEPS {
                // P_n(x) and P_{n-1}(x) by the three-term recurrence.
                let (mut p, mut prev) = (1.0, 0.0);
                for k in 1..=n {
                    let kf = f64::from(k);
                    (p, prev) = (((2.0 * kf - 1.0) * x * p - (kf - 1.0) * prev) / kf, p);
                }
                derivative = nf * (x * p - prev) / (x * x - 1.0);
                let step = p / derivative;
                x -= step;
                if step.abs() < TOLERANCE {
                    break;
                }
            }
            (x, 2.0 / ((1.0 - x * x) * derivative * derivative))
        })
        .collect()
}
