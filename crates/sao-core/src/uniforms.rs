//! The uniform block every pass reads (`Params` in `common.wgsl`), built
//! from the public settings and camera: what a host uploads at group 0,
//! binding 0 (`bytemuck::bytes_of(&derive(..).params)`). Its layout matches
//! the WGSL (checked by a test against naga's layout). Hosts fill the
//! temporal, reprojection and normal-space fields themselves (the wgpu node
//! does so in `prepare`).

use crate::camera::CameraConstants;
use crate::{DepthPrecision, NormalEncoding, SaoSettings};

/// Largest blur radius the uniform has weights for (`blur_weights`: 16 floats).
pub const MAX_BLUR_RADIUS: u32 = 15;
/// Quad-smoothing depth threshold per unit of radius: the paper's 0.02 m at r = 1.5 m.
const QUAD_DZ_PER_RADIUS: f64 = 0.02 / 1.5;

/// The uniform block, field for field the `Params` struct of `common.wgsl`
/// (same names, same offsets: `wgsl_params_match_the_rust_layout` checks
/// it with naga). Lengths are world units, angles radians; flags are 0.0 or
/// 1.0. Symbols are the paper's where it has one.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuParams {
    /// Near plane distance n.
    pub near: f32,
    /// n / f (0 for an infinite far plane).
    pub near_over_far: f32,
    /// f - n (orthographic depth).
    pub far_minus_near: f32,
    /// 1 for reversed-Z depth.
    pub reversed_z: f32,
    /// Camera-space xy of pixel centre p: (p * xy + zw) * s, with s = -z
    /// for a perspective camera and 1 for an orthographic one.
    pub proj_info: [f32; 4],
    /// projScale: pixels per world unit at unit depth (per world unit if
    /// orthographic).
    pub proj_scale: f32,
    /// 1 for a perspective camera, 0 for an orthographic one.
    pub perspective: f32,
    /// a, b, c of the stored-depth error model dz(z) = a z^2 + b |z| + c.
    pub depth_error_a: f32,
    pub depth_error_b: f32,
    pub depth_error_c: f32,
    /// r and 1 / r.
    pub radius: f32,
    pub inv_radius: f32,
    /// sigma, the intensity.
    pub intensity: f32,
    /// beta, the bias.
    pub bias: f32,
    /// epsilon, as a fraction of r^2.
    pub epsilon: f32,
    /// k, the contrast.
    pub contrast: f32,
    /// The 2x2 quad smoothing's depth threshold.
    pub quad_dz: f32,
    /// The camera-space z (negative) where the blur key reaches 1.
    pub key_far: f32,
    /// The blur's edge sharpness.
    pub edge_sharpness: f32,
    /// 1 when the normal buffer stores n * 0.5 + 0.5.
    pub normals_unorm: f32,
    /// Largest disk radius in pixels.
    pub max_disk_px: f32,
    /// 1 / thickness in units of r (0: infinitely thick surfaces).
    pub inv_thickness: f32,
    /// s, the tap count.
    pub samples: i32,
    /// log2 q, the mip switch.
    pub log2_q: i32,
    /// Highest pyramid level.
    pub max_mip: i32,
    /// The blur's tap stride (its radius R is compiled into the pass).
    pub blur_stride: i32,
    /// The pyramid level L sampling and the blur run on (0 = full size).
    pub level: i32,
    /// Full-resolution size (the depth input's).
    pub image_size: [i32; 2],
    /// The working level's size.
    pub work_size: [i32; 2],
    /// Temporal accumulation (all 0 when off): this frame's spiral rotation
    /// (turns) and radius shift (in alpha, within +-0.5 / s), 1 to ignore
    /// the history this frame, and the cap N on accumulated frames.
    pub temporal_rotation: f32,
    pub temporal_shift: f32,
    pub temporal_reset: f32,
    pub temporal_cap: f32,
    /// The disocclusion test's relative and absolute depth tolerance.
    pub reject_rel: f32,
    pub reject_abs: f32,
    /// Motion vectors (when given): previous uv = uv - motion.xy * this.
    pub motion_scale: [f32; 2],
    /// 1: a tap adds its two layers' terms; 0: it takes the larger
    /// ([`crate::LayerCombine`]). Read only by the two-layer sampling variants.
    pub layer_sum: f32,
    /// Unused: keeps the matrix below 16-byte aligned (named in WGSL too).
    pub _pad_layers: f32,
    /// Current camera space to the previous frame's (column-major).
    pub reprojection: [f32; 16],
    /// The normal buffer's space to camera space (column-major).
    pub normal_to_view: [f32; 16],
    /// Normalised Gaussian weights g[0..16).
    pub blur_weights: [f32; 16],
    /// Spiral taps at phi = 0: unit direction xy, alpha = (i + 0.5) / s.
    pub taps: [[f32; 4]; 99],
}

impl GpuParams {
    /// Whether every float field is finite (the camera's and settings' f64
    /// values can overflow f32 even when each is valid on its own).
    pub fn is_finite(&self) -> bool {
        let floats: &[f32] = bytemuck::cast_slice(bytemuck::bytes_of(self));
        // The i32 fields' bit patterns are small non-negative integers,
        // which read as f32 are finite denormals or zero.
        floats.iter().all(|v| v.is_finite())
    }
}

/// Everything the passes need to know, derived once per `prepare`.
pub struct Derived {
    /// The uniform block, temporal fields zero, matrices identity.
    pub params: GpuParams,
    /// Highest mip level the pyramid needs (0: no pyramid pass).
    pub max_mip: u32,
    /// The pyramid level sampling and the blur run on (0: full resolution).
    pub level: u32,
    /// That level's size.
    pub work: (u32, u32),
}

/// log2 of the smaller side: the highest level that is at least 1 texel on
/// each side.
fn size_cap(width: u32, height: u32) -> u32 {
    31 - width.min(height).leading_zeros()
}

/// The level a resolution runs on for this input: the asked one, or lower if
/// the input is too small for it to be at least 2 texels on each side.
pub fn working_level(s: &SaoSettings, width: u32, height: u32) -> u32 {
    s.resolution
        .level()
        .min(size_cap(width, height).saturating_sub(1))
}

/// Highest pyramid level any tap can read: taps at h px read floor(log2 h) - log2 q,
/// and h never exceeds the largest disk (capped at the larger image side).
/// Also capped at log2 of the smaller side, so every level is at least 2
/// texels wide (the sampling pass relies on it to locate a texel's source pixel).
pub fn needed_max_mip(s: &SaoSettings, largest_disk_px: f64, width: u32, height: u32) -> u32 {
    if !s.mip_pyramid || largest_disk_px < 1.0 {
        return 0;
    }
    let by_disk = (largest_disk_px.log2().floor() as i64 - i64::from(s.log2_q)).max(0) as u32;
    let by_size = size_cap(width, height);
    by_disk.min(by_size).min(s.max_mip_level)
}

/// How far a stored depth can be from the true one at view depth z:
/// `dz(z) = a z^2 + b |z| + c` (world units): half the depth format's step
/// times the projection's slope dz/dd, plus f32 rounding of z itself. The sampling
/// pass widens its bias by this so quantization steps are not taken for
/// occluders (16-bit depth with a small near plane is a staircase).
pub fn depth_error_model(cam: &CameraConstants, precision: DepthPrecision) -> [f64; 3] {
    let [n, k, f_minus_n, reversed] = cam.depth_coef;
    // Half the spacing of stored d values: unorm steps, or half an f32 ulp
    // (2^-25 for d in [0.5, 1), d 2^-24 below).
    let half_step = match precision {
        DepthPrecision::Unorm16 => Some(0.5 / 65535.0),
        DepthPrecision::Unorm24 => Some(0.5 / 16_777_215.0),
        DepthPrecision::Float32 => None,
    };
    let half_ulp_top = 2f64.powi(-25);
    let rounding = 2f64.powi(-22); // z and positions carry a few f32 roundings
    if cam.perspective {
        // |dz/dd| = z^2 (1 - n/f) / n.
        let slope = (1.0 - k) / n;
        match half_step {
            Some(h) => [slope * h, rounding, 0.0],
            // Reversed float: d ~ n / |z|, its half ulp d 2^-24 gives |z| 2^-24.
            None if reversed > 0.5 => [0.0, (1.0 - k) * 2f64.powi(-24) + rounding, 0.0],
            // Standard float: d ~ 1.
            None => [slope * half_ulp_top, rounding, 0.0],
        }
    } else {
        // |dz/dd| = f - n.
        [0.0, rounding, f_minus_n * half_step.unwrap_or(half_ulp_top)]
    }
}

/// The normalised Gaussian weights g[0..=R], sigma = 0.75 R (R = 4 gives the
/// reference's 0.153170, 0.144893, 0.122649, 0.092902, 0.062970).
pub fn gaussian_weights(radius: u32) -> Vec<f64> {
    let sigma = 0.75 * f64::from(radius);
    let raw: Vec<f64> = (0..=radius)
        .map(|k| (-(f64::from(k).powi(2)) / (2.0 * sigma * sigma)).exp())
        .collect();
    let total = raw[0] + 2.0 * raw[1..].iter().sum::<f64>();
    raw.iter().map(|g| g / total).collect()
}

/// The depth at which the blur key reaches 1: the far plane, or for a
/// perspective camera where the disk has shrunk to one pixel if that is nearer.
pub fn key_far(cam: &CameraConstants, radius: f64) -> f64 {
    if cam.perspective {
        -cam.far.min(cam.proj_scale * radius)
    } else {
        -cam.far
    }
}

/// The uniform block and the pass sizes for settings `s` (validated),
/// camera constants `cam` (of the camera whose near plane is `near`), a
/// `width` x `height` depth buffer of `depth` precision and a normal buffer
/// encoded as `normals` (ignored without one).
pub fn derive(
    s: &SaoSettings,
    cam: &CameraConstants,
    near: f64,
    width: u32,
    height: u32,
    normals: NormalEncoding,
    depth: DepthPrecision,
) -> Derived {
    let r = f64::from(s.radius);
    let err = depth_error_model(cam, depth);
    let max_disk = f64::from(width.max(height));
    let largest_disk_px = cam.disk_radius_px(r, -near).min(max_disk);
    let level = working_level(s, width, height);
    // The working level must exist even when taps need no pyramid.
    let max_mip = needed_max_mip(s, largest_disk_px, width, height).max(level);
    let work = ((width >> level).max(1), (height >> level).max(1));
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
        near: f(cam.depth_coef[0]),
        near_over_far: f(cam.depth_coef[1]),
        far_minus_near: f(cam.depth_coef[2]),
        reversed_z: f(cam.depth_coef[3]),
        proj_info: cam.proj_info.map(f),
        proj_scale: f(cam.proj_scale),
        perspective: if cam.perspective { 1.0 } else { 0.0 },
        depth_error_a: f(err[0]),
        depth_error_b: f(err[1]),
        depth_error_c: f(err[2]),
        radius: s.radius,
        inv_radius: f(1.0 / r),
        intensity: s.intensity,
        bias: s.bias,
        epsilon: s.epsilon,
        contrast: s.contrast,
        quad_dz: f(QUAD_DZ_PER_RADIUS * r),
        key_far: f(key_far(cam, r)),
        edge_sharpness: s.edge_sharpness,
        normals_unorm: match normals {
            NormalEncoding::Signed => 0.0,
            NormalEncoding::Unorm => 1.0,
        },
        max_disk_px: f(max_disk),
        inv_thickness: s.thickness.map_or(0.0, |t| 1.0 / t),
        samples: s.samples as i32,
        log2_q: s.log2_q as i32,
        max_mip: max_mip as i32,
        blur_stride: s.blur_stride as i32,
        level: level as i32,
        image_size: [width as i32, height as i32],
        work_size: [work.0 as i32, work.1 as i32],
        temporal_rotation: 0.0,
        temporal_shift: 0.0,
        temporal_reset: 0.0,
        temporal_cap: 0.0,
        reject_rel: 0.01,
        reject_abs: f(0.1 * r),
        motion_scale: [0.0; 2],
        layer_sum: match s.layer_combine {
            crate::LayerCombine::Sum => 1.0,
            crate::LayerCombine::Max => 0.0,
        },
        _pad_layers: 0.0,
        reprojection: glam::Mat4::IDENTITY.to_cols_array(),
        normal_to_view: glam::Mat4::IDENTITY.to_cols_array(),
        blur_weights,
        taps,
    };
    Derived {
        params,
        max_mip,
        level,
        work,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// (name, offset, size) of each field, in declaration order.
    macro_rules! rust_layout {
        ($($field:ident),* $(,)?) => {{
            let z: GpuParams = bytemuck::Zeroable::zeroed();
            vec![$((
                stringify!($field),
                std::mem::offset_of!(GpuParams, $field),
                std::mem::size_of_val(&z.$field),
            )),*]
        }};
    }

    #[test]
    fn wgsl_params_match_the_rust_layout() {
        let module = naga::front::wgsl::parse_str(include_str!("../shaders/common.wgsl"))
            .expect("common.wgsl parses");
        let mut layouter = naga::proc::Layouter::default();
        layouter.update(module.to_ctx()).expect("layout");
        let ty = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some("Params"))
            .expect("struct Params")
            .1;
        let naga::TypeInner::Struct { members, span } = &ty.inner else {
            panic!("Params is not a struct");
        };
        let rust = rust_layout!(
            near,
            near_over_far,
            far_minus_near,
            reversed_z,
            proj_info,
            proj_scale,
            perspective,
            depth_error_a,
            depth_error_b,
            depth_error_c,
            radius,
            inv_radius,
            intensity,
            bias,
            epsilon,
            contrast,
            quad_dz,
            key_far,
            edge_sharpness,
            normals_unorm,
            max_disk_px,
            inv_thickness,
            samples,
            log2_q,
            max_mip,
            blur_stride,
            level,
            image_size,
            work_size,
            temporal_rotation,
            temporal_shift,
            temporal_reset,
            temporal_cap,
            reject_rel,
            reject_abs,
            motion_scale,
            layer_sum,
            _pad_layers,
            reprojection,
            normal_to_view,
            blur_weights,
            taps,
        );
        let wgsl: Vec<(&str, usize, usize)> = members
            .iter()
            .map(|m| {
                (
                    m.name.as_deref().unwrap_or("?"),
                    m.offset as usize,
                    layouter[m.ty].size as usize,
                )
            })
            .collect();
        assert_eq!(wgsl, rust);
        assert_eq!(*span as usize, std::mem::size_of::<GpuParams>());
        // Every Rust field is in the list above (no field the WGSL lacks).
        let listed: usize = rust.iter().map(|f| f.2).sum();
        assert_eq!(listed, std::mem::size_of::<GpuParams>());
    }
    use crate::{DepthConvention, Estimator, Resolution, SaoCamera};
    use proptest::prelude::*;

    /// Mostly log-uniform magnitudes from 1e-20 to 1e20 (the valid range
    /// of distances and radii and two decades either side, boundaries hit
    /// often), sometimes an arbitrary bit pattern.
    fn magnitude_f32() -> impl Strategy<Value = f32> {
        prop_oneof![
            4 => (-20.0f32..20.0).prop_map(|e| 10f32.powf(e)),
            1 => prop_oneof![Just(1e-15f32), Just(1e15f32), Just(f32::MAX), Just(f32::MIN_POSITIVE)],
            1 => any::<f32>(),
        ]
    }

    fn magnitude_f64() -> impl Strategy<Value = f64> {
        prop_oneof![
            4 => (-20.0f64..21.0).prop_map(|e| 10f64.powf(e)),
            1 => prop_oneof![Just(1e-15), Just(1e15), Just(1e20), Just(1e-40), Just(1e300)],
            1 => any::<f64>(),
        ]
    }

    fn fov() -> impl Strategy<Value = f64> {
        prop_oneof![
            3 => 1e-7f64..std::f64::consts::PI,
            1 => prop_oneof![Just(1e-6), Just(std::f64::consts::PI - 1e-6), Just(1e-300)],
            1 => magnitude_f64(),
        ]
    }

    /// Every field, each drawn over (and at the ends of) its valid range.
    fn settings() -> impl Strategy<Value = SaoSettings> {
        (
            (
                magnitude_f32(),
                1u32..=99,
                proptest::option::of(1u32..=1000),
                0.0f32..=100.0,
            ),
            (
                0.0f32..0.9999,
                0.1f32..=10.0,
                1e-6f32..=1.0,
                3u32..=5,
                0u32..=12,
            ),
            (any::<bool>(), 0usize..3, any::<bool>(), 1u32..=15, 1u32..=8),
            (
                0.0f32..=100.0,
                0usize..3,
                any::<bool>(),
                proptest::option::of(0.01f32..=1000.0),
                proptest::option::of(2u32..=256),
            ),
            (0.01f32..=10.0, any::<bool>()),
        )
            .prop_map(|(a, b, c, d, e)| SaoSettings {
                radius: a.0,
                samples: a.1,
                spiral_turns: a.2,
                intensity: a.3,
                bias: b.0,
                contrast: b.1,
                epsilon: b.2,
                log2_q: b.3,
                max_mip_level: b.4,
                mip_pyramid: c.0,
                estimator: [Estimator::Paper, Estimator::Reference, Estimator::Horizon][c.1],
                blur: c.2,
                blur_radius: c.3,
                blur_stride: c.4,
                edge_sharpness: d.0,
                resolution: [Resolution::Full, Resolution::Half, Resolution::Quarter][d.1],
                bent_normals: d.2,
                thickness: d.3,
                temporal: d.4,
                layer_separation: e.0,
                layer_combine: if e.1 {
                    crate::LayerCombine::Sum
                } else {
                    crate::LayerCombine::Max
                },
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 4000, ..ProptestConfig::default() })]

        /// Whatever passes validation gives a uniform block of finite f32
        /// values: what each pass divides by or multiplies with cannot be
        /// inf or NaN (a near plane of 1e-40 is valid f64 but 0 in f32).
        #[test]
        fn valid_settings_and_cameras_give_finite_uniforms(
            s in settings(), ortho in any::<bool>(), reversed in any::<bool>(),
            fov in fov(), height in magnitude_f64(), near in magnitude_f64(),
            far_ratio in prop_oneof![3 => (0.0f64..12.0).prop_map(|e| 10f64.powf(e)), 1 => Just(f64::INFINITY)],
            w in 1u32..16385, h in 1u32..16385, format in 0usize..3,
        ) {
            let depth = if reversed { DepthConvention::ReversedZ } else { DepthConvention::Standard };
            let far = near * far_ratio;
            let cam = if ortho {
                SaoCamera::orthographic(height, near, far, depth)
            } else {
                SaoCamera::perspective(fov, near, far, depth)
            };
            // Out-of-range draws must be refused; the rest must be safe.
            if s.validate().is_err() || cam.validate().is_err() {
                return Ok(());
            }
            let constants = CameraConstants::new(&cam, w, h);
            let formats = [
                DepthPrecision::Unorm16,
                DepthPrecision::Unorm24,
                DepthPrecision::Float32,
            ];
            let d = derive(&s, &constants, cam.near, w, h, NormalEncoding::Signed, formats[format]);
            prop_assert!(d.params.is_finite(), "{s:?} {cam:?} {w}x{h}");
            // Nothing the passes divide by may round to zero in f32.
            let divisors = [d.params.near, d.params.proj_scale, d.params.radius, d.params.inv_radius];
            prop_assert!(divisors.iter().all(|v| v.abs() >= f32::MIN_POSITIVE), "{divisors:?}");
            prop_assert!(d.params.proj_info.iter().all(|v| *v == 0.0 || v.abs() >= f32::MIN_POSITIVE));
        }
    }
}
