//! Arbitrary settings and cameras: validation returns Ok or a typed error,
//! never panics.
#![no_main]

use sao::{DepthConvention, Estimator, SaoCamera, SaoSettings};

fn f32_at(d: &[u8], i: usize) -> f32 {
    let mut b = [0u8; 4];
    for (k, slot) in b.iter_mut().enumerate() {
        *slot = d.get(i * 4 + k).copied().unwrap_or(0);
    }
    f32::from_le_bytes(b)
}

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let u = |i: usize| f32_at(data, i).to_bits();
    let s = SaoSettings {
        radius: f32_at(data, 0),
        samples: u(1),
        spiral_turns: if u(2) & 1 == 1 { Some(u(2) >> 1) } else { None },
        intensity: f32_at(data, 3),
        bias: f32_at(data, 4),
        contrast: f32_at(data, 5),
        epsilon: f32_at(data, 6),
        log2_q: u(7),
        max_mip_level: u(8),
        mip_pyramid: u(9) & 1 == 1,
        estimator: if u(9) & 2 == 2 { Estimator::Paper } else { Estimator::Reference },
        blur: u(9) & 4 == 4,
        blur_radius: u(10),
        blur_stride: u(11),
        edge_sharpness: f32_at(data, 12),
    };
    let _ = s.validate();
    let _ = s.quality();
    let depth = if u(13) & 1 == 1 { DepthConvention::ReversedZ } else { DepthConvention::Standard };
    let (a, n, f) = (f64::from(f32_at(data, 14)), f64::from(f32_at(data, 15)), f64::from(f32_at(data, 16)));
    for cam in [SaoCamera::perspective(a, n, f, depth), SaoCamera::orthographic(a, n, f, depth)] {
        if cam.validate().is_ok() {
            // A valid camera must give a finite projection for any valid size.
            let m = cam.projection_matrix(1 + (u(17) % 16384), 1 + (u(18) % 16384));
            assert!(m.is_finite(), "{cam:?} gives a non-finite projection");
        }
    }
});
