//! The estimator's converged value over a whole image, on all cores: what
//! SAO's few spiral taps, mips and blur approximate (the screen-space
//! reference of the sweep, and the converged figures of the calibration).

use rayon::prelude::*;
use sao::{SaoCamera, SaoSettings};

/// `sao_cpu::converged` (normals from depth) on all cores, row by row: the same
/// values, as f32, from the node's linear depth `z` (row-major).
pub fn converged_parallel(
    camera: &SaoCamera,
    settings: &SaoSettings,
    z: &[f32],
    w: u32,
    h: u32,
    steps: (u32, u32),
) -> Vec<f32> {
    converged_layers_parallel(camera, settings, z, None, w, h, steps)
}

/// [`converged_parallel`] with an optional second depth layer (its linear
/// depth, sky where nothing lies behind the first): the two-layer
/// estimator's converged value.
pub fn converged_layers_parallel(
    camera: &SaoCamera,
    settings: &SaoSettings,
    z: &[f32],
    second: Option<&[f32]>,
    w: u32,
    h: u32,
    steps: (u32, u32),
) -> Vec<f32> {
    let frame = sao_cpu::Frame::new(camera, w, h);
    let z0 = sao_cpu::Image {
        width: w,
        height: h,
        data: z.iter().map(|&v| f64::from(v)).collect(),
    };
    let z1 = second.map(|z| sao_cpu::Image {
        width: w,
        height: h,
        data: z.iter().map(|&v| f64::from(v)).collect(),
    });
    (0..h as i64)
        .into_par_iter()
        .flat_map_iter(|y| {
            let (frame, z0, z1) = (&frame, &z0, z1.as_ref());
            (0..w as i64).map(move |x| {
                if sao_cpu::is_sky(z0.at(x, y)) {
                    return 1.0;
                }
                let n = sao_cpu::normal_from_depth(frame, z0, x, y);
                sao_cpu::converged_visibility_layers(frame, settings, z0, z1, n, true, x, y, steps)
                    as f32
            })
        })
        .collect()
}
