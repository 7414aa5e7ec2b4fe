//! The private uniform block every pass reads (`Params` in `common.wgsl`),
//! built from the public settings and camera. Layout must match the WGSL.

use crate::camera::CameraConstants;
use crate::{NormalEncoding, SaoSettings};

/// Largest blur radius the uniform has weights for (`blur_weights`: 16 floats).
pub(crate) const MAX_BLUR_RADIUS: u32 = 15;
/// Quad-smoothing depth threshold per unit of radius: the paper's 0.02 m at r = 1.5 m.
const QUAD_DZ_PER_RADIUS: f64 = 0.02 / 1.5;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct GpuParams {
    depth_coef: [f32; 4],
    proj_info: [f32; 4],
    camera: [f32; 4],
    ao: [f32; 4],
    ao2: [f32; 4],
    counts: [i32; 4],
    counts2: [i32; 4],
    blur: [f32; 4],
    blur_weights: [f32; 16],
    taps: [[f32; 4]; 99],
}

/// Everything the passes need to know, derived once per `prepare`.
pub(crate) struct Derived {
    pub params: GpuParams,
    /// Highest mip level the pyramid needs (0: no pyramid pass).
    pub max_mip: u32,
}

/// Highest pyramid level any tap can read: taps at h px read floor(log2 h) - log2 q,
/// and h never exceeds the largest disk (capped at the larger image side).
/// Also capped at log2 of the smaller side, so every level is at least 2
/// texels wide (the sampling pass relies on it to locate a texel's source pixel).
pub(crate) fn needed_max_mip(
    s: &SaoSettings,
    largest_disk_px: f64,
    width: u32,
    height: u32,
) -> u32 {
    if !s.mip_pyramid || largest_disk_px < 1.0 {
        return 0;
    }
    let by_disk = (largest_disk_px.log2().floor() as i64 - i64::from(s.log2_q)).max(0) as u32;
    let by_size = 31 - width.min(height).leading_zeros();
    by_disk.min(by_size).min(s.max_mip_level)
}

/// The normalised Gaussian weights g[0..=R], sigma = 0.75 R (R = 4 gives the
/// reference's 0.153170, 0.144893, 0.122649, 0.092902, 0.062970).
pub(crate) fn gaussian_weights(radius: u32) -> Vec<f64> {
    let sigma = 0.75 * f64::from(radius);
    let raw: Vec<f64> = (0..=radius)
        .map(|k| (-(f64::from(k).powi(2)) / (2.0 * sigma * sigma)).exp())
        .collect();
    let total = raw[0] + 2.0 * raw[1..].iter().sum::<f64>();
    raw.iter().map(|g| g / total).collect()
}

/// The depth at which the blur key reaches 1: the far plane, or for a
/// perspective camera where the disk has shrunk to one pixel if that is nearer.
pub(crate) fn key_far(cam: &CameraConstants, radius: f64) -> f64 {
    if cam.perspective {
        -cam.far.min(cam.proj_scale * radius)
    } else {
        -cam.far
    }
}

pub(crate) fn derive(
    s: &SaoSettings,
    cam: &CameraConstants,
    near: f64,
    width: u32,
    height: u32,
    normals: NormalEncoding,
) -> Derived {
    let r = f64::from(s.radius);
    let max_disk = f64::from(width.max(height));
    let largest_disk_px = cam.disk_radius_px(r, -near).min(max_disk);
    let max_mip = needed_max_mip(s, largest_disk_px, width, height);
    let f = |v: f64| v as f32;
    let mut blur_weights = [0.0f32; 16];
    for (slot, g) in blur_weights
        .iter_mut()
        .zip(gaussian_weights(s.blur_radius.min(MAX_BLUR_RADIUS)))
    {
        *slot = g as f32;
    }
    let mut taps = [[0.0f32; 4]; 99];
    let turns = f64::from(s.turns());
    for (i, tap) in taps.iter_mut().take(s.samples as usize).enumerate() {
        let alpha = (i as f64 + 0.5) / f64::from(s.samples);
        let theta = std::f64::consts::TAU * (alpha * turns).fract();
        *tap = [f(theta.cos()), f(theta.sin()), f(alpha), 0.0];
    }
    let params = GpuParams {
        depth_coef: cam.depth_coef.map(f),
        proj_info: cam.proj_info.map(f),
        camera: [
            f(cam.proj_scale),
            if cam.perspective { 1.0 } else { 0.0 },
            0.0,
            0.0,
        ],
        ao: [s.radius, f(1.0 / r), s.intensity, s.bias],
        ao2: [
            s.epsilon,
            s.contrast,
            f(QUAD_DZ_PER_RADIUS * r),
            f(key_far(cam, r)),
        ],
        counts: [s.samples as i32, s.log2_q as i32, max_mip as i32, 0],
        counts2: [
            s.blur_radius as i32,
            s.blur_stride as i32,
            width as i32,
            height as i32,
        ],
        blur: [
            s.edge_sharpness,
            match normals {
                NormalEncoding::Signed => 0.0,
                NormalEncoding::Unorm => 1.0,
            },
            f(max_disk),
            0.0,
        ],
        blur_weights,
        taps,
    };
    Derived { params, max_mip }
}
