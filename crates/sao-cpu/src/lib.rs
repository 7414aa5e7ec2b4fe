//! A plain-Rust f64 implementation of the `sao` crate's four passes, written
//! from the formulas (not from the shaders' code paths) so tests can check
//! the GPU against it pass by pass. Slow and simple on purpose. With a second
//! depth layer ([`run_layers`]), each tap also evaluates the estimator at the
//! point the second layer holds at the same pixel and combines the two terms
//! by [`SaoSettings::layer_combine`].

use sao::{
    DepthConvention, Estimator, LayerCombine, Projection, SamplingPattern, SaoCamera, SaoSettings,
};

/// Camera-space z written for sky pixels (the GPU's sentinel).
pub const SKY_Z: f64 = -1.0e30;

/// True for the sky sentinel.
pub fn is_sky(z: f64) -> bool {
    z <= 0.5 * SKY_Z
}

/// Which pixels of a camera-space z image (the node's linear depth, f32)
/// are geometry: the mask every metric applies so sky never counts.
pub fn geometry_mask(z: &[f32]) -> Vec<bool> {
    z.iter().map(|&v| !is_sky(f64::from(v))).collect()
}

/// One image of f64 values, row-major, y down.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// width * height values.
    pub data: Vec<f64>,
}

impl Image {
    /// The value at (x, y).
    pub fn at(&self, x: i64, y: i64) -> f64 {
        self.data[(y * i64::from(self.width) + x) as usize]
    }
    fn from_fn(width: u32, height: u32, f: impl Fn(i64, i64) -> f64) -> Self {
        let data = (0..i64::from(height))
            .flat_map(|y| (0..i64::from(width)).map(move |x| (x, y)))
            .map(|(x, y)| f(x, y))
            .collect();
        Self {
            width,
            height,
            data,
        }
    }
}

/// The camera quantities every pass needs, in f64.
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    /// Image size.
    pub width: u32,
    /// Image size.
    pub height: u32,
    /// Pixels per world unit at unit depth (perspective) or per world unit (ortho).
    pub proj_scale: f64,
    perspective: bool,
    /// Half extents of the view at unit depth (perspective) or absolute (ortho).
    half: (f64, f64),
    near: f64,
    far: f64,
    reversed: bool,
    /// How the depth buffer stores d.
    pub storage: DepthStorage,
}

/// How the input depth buffer stores d (sets the precision-aware bias).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum DepthStorage {
    /// Depth16Unorm.
    Unorm16,
    /// Depth24Plus (and its stencil variant).
    Unorm24,
    /// Depth32Float (and its stencil variant).
    #[default]
    Float32,
}

impl Frame {
    /// Derives the frame of a `width` x `height` image seen by `camera`.
    pub fn new(camera: &SaoCamera, width: u32, height: u32) -> Self {
        let aspect = f64::from(width) / f64::from(height);
        let (proj_scale, perspective, half) = match camera.projection {
            Projection::Perspective { fov_y } => {
                let t = (0.5 * fov_y).tan();
                (0.5 * f64::from(height) / t, true, (t * aspect, t))
            }
            Projection::Orthographic { height: oh } => {
                (f64::from(height) / oh, false, (0.5 * oh * aspect, 0.5 * oh))
            }
        };
        Self {
            width,
            height,
            proj_scale,
            perspective,
            half,
            near: camera.near,
            far: camera.far,
            reversed: camera.depth == DepthConvention::ReversedZ,
            storage: DepthStorage::Float32,
        }
    }

    /// The same frame for a depth buffer stored as `storage`.
    pub fn with_storage(self, storage: DepthStorage) -> Self {
        Self { storage, ..self }
    }

    /// Bound on |stored z - true z| at view depth z: half the storage step
    /// times the slope |dz/dd| of the projection, plus f32 rounding (2^-22 |z|).
    pub fn depth_error(&self, z: f64) -> f64 {
        let (n, f) = (self.near, self.far);
        let k = if f.is_infinite() { 0.0 } else { n / f };
        let rounding = 2f64.powi(-22) * z.abs();
        let half_step = match self.storage {
            DepthStorage::Unorm16 => Some(0.5 / 65535.0),
            DepthStorage::Unorm24 => Some(0.5 / 16_777_215.0),
            DepthStorage::Float32 => None,
        };
        // Half an f32 ulp of d: 2^-25 for d in [0.5, 1), d 2^-24 below.
        let stored = if self.perspective {
            let slope = z * z * (1.0 - k) / n;
            match half_step {
                Some(h) => slope * h,
                None if self.reversed => (1.0 - k) * 2f64.powi(-24) * z.abs(),
                None => slope * 2f64.powi(-25),
            }
        } else {
            (f - n) * half_step.unwrap_or(2f64.powi(-25))
        };
        stored + rounding
    }

    /// Camera-space z of raw depth `d`, or [`SKY_Z`] at the clear value.
    pub fn linearize(&self, d: f64) -> f64 {
        let (n, f) = (self.near, self.far);
        // Depth of the point at distance t along -z, inverted analytically.
        let sky = if self.reversed { d <= 0.0 } else { d >= 1.0 };
        if sky {
            return SKY_Z;
        }
        let t = if self.perspective {
            // Standard: d = f (t - n) / (t (f - n)); reversed: d = n (f - t) / (t (f - n)).
            if f.is_infinite() {
                if self.reversed { n / d } else { n / (1.0 - d) }
            } else if self.reversed {
                n * f / (d * (f - n) + n)
            } else {
                n * f / (f - d * (f - n))
            }
        } else if self.reversed {
            f - d * (f - n)
        } else {
            n + d * (f - n)
        };
        -t.min(1.0e29)
    }

    /// Camera-space position of pixel centre (px, py) (pixels, y down) at depth z.
    pub fn position(&self, px: f64, py: f64, z: f64) -> [f64; 3] {
        let ndc_x = 2.0 * px / f64::from(self.width) - 1.0;
        let ndc_y = 1.0 - 2.0 * py / f64::from(self.height);
        let s = if self.perspective { -z } else { 1.0 };
        [ndc_x * self.half.0 * s, ndc_y * self.half.1 * s, z]
    }

    /// Screen-space disk radius in pixels at depth z, capped at the larger image side.
    pub fn disk_px(&self, radius: f64, z: f64) -> f64 {
        let r = if self.perspective {
            self.proj_scale * radius / -z
        } else {
            self.proj_scale * radius
        };
        r.min(f64::from(self.width.max(self.height)))
    }

    /// Depth at which the blur key reaches 1.
    pub fn key_far(&self, radius: f64) -> f64 {
        if self.perspective {
            -self.far.min(self.proj_scale * radius)
        } else {
            -self.far
        }
    }

    /// Highest mip level the pyramid holds for these settings.
    pub fn max_mip(&self, s: &SaoSettings) -> u32 {
        let disk = self.disk_px(f64::from(s.radius), -self.near);
        if !s.mip_pyramid || disk < 1.0 {
            return 0;
        }
        let by_disk = (disk.log2().floor() - f64::from(s.log2_q)).max(0.0) as u32;
        let by_size = f64::from(self.width.min(self.height)).log2().floor() as u32;
        by_disk.min(by_size).min(s.max_mip_level)
    }
}

/// Pass 1: raw depth (row-major) to camera-space z.
pub fn linear_depth(frame: &Frame, raw: &[f32]) -> Image {
    Image::from_fn(frame.width, frame.height, |x, y| {
        frame.linearize(f64::from(raw[(y * i64::from(frame.width) + x) as usize]))
    })
}

/// Pass 2: levels 0..=max_mip, level m+1 point-sampled from level m.
pub fn pyramid(level0: Image, max_mip: u32) -> Vec<Image> {
    let mut levels = vec![level0];
    for _ in 0..max_mip {
        let src = levels.last().expect("level 0");
        let (w, h) = ((src.width / 2).max(1), (src.height / 2).max(1));
        let next = Image::from_fn(w, h, |x, y| {
            let sx = (2 * x + ((y & 1) ^ 1)).min(i64::from(src.width) - 1);
            let sy = (2 * y + ((x & 1) ^ 1)).min(i64::from(src.height) - 1);
            src.at(sx, sy)
        });
        levels.push(next);
    }
    levels
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn normalize(v: [f64; 3], fallback: [f64; 3]) -> [f64; 3] {
    let l = dot(v, v).sqrt();
    if l > 1e-18 {
        [v[0] / l, v[1] / l, v[2] / l]
    } else {
        fallback
    }
}

/// Camera-space normal at (x, y) from neighbouring depths: on each axis the
/// side with the smaller depth difference; sky or off-image neighbours lose.
pub fn normal_from_depth(frame: &Frame, z: &Image, x: i64, y: i64) -> [f64; 3] {
    let zc = z.at(x, y);
    let step = |dx: i64, dy: i64| -> [f64; 3] {
        let dz = |sx: i64, sy: i64| {
            let (qx, qy) = (x + sx, y + sy);
            if qx < 0
                || qy < 0
                || qx >= i64::from(z.width)
                || qy >= i64::from(z.height)
                || is_sky(z.at(qx, qy))
            {
                None
            } else {
                Some(z.at(qx, qy) - zc)
            }
        };
        let (fwd, back) = (dz(dx, dy), dz(-dx, -dy));
        let use_fwd = match (fwd, back) {
            (Some(f), Some(b)) => f.abs() <= b.abs(),
            (None, Some(_)) => false,
            _ => true,
        };
        let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
        let here = frame.position(px, py, zc);
        if use_fwd {
            sub(
                frame.position(px + dx as f64, py + dy as f64, zc + fwd.unwrap_or(0.0)),
                here,
            )
        } else {
            sub(
                here,
                frame.position(px - dx as f64, py - dy as f64, zc + back.unwrap_or(0.0)),
            )
        }
    };
    let c = frame.position(x as f64 + 0.5, y as f64 + 0.5, zc);
    let eye = normalize([-c[0], -c[1], -c[2]], [0.0, 0.0, 1.0]);
    normalize(cross(step(0, 1), step(1, 0)), eye)
}

/// The spiral rotation of working texel (x, y) under `pattern`, in turns:
/// [`rotation_turns`] when hashed; deinterleaved, 4 k + l sixteenths, k the
/// texel's place in its 2x2 quad and l its quad's place in the 2x2 block of
/// quads (`sample_ao.wgsl`'s `rotation_turns`).
pub fn pattern_rotation_turns(pattern: SamplingPattern, x: i64, y: i64) -> f64 {
    match pattern {
        SamplingPattern::Hashed => rotation_turns(x, y),
        SamplingPattern::Deinterleaved => {
            let k = (x & 1) + 2 * (y & 1);
            let l = ((x >> 1) & 1) + 2 * ((y >> 1) & 1);
            (4 * k + l) as f64 / 16.0
        }
    }
}

/// The per-pixel spiral rotation, in turns: the reference's hash mod 2^16,
/// times 10 / (2 pi), fractional part, in f32 as the GPU computes it.
pub fn rotation_turns(x: i64, y: i64) -> f64 {
    let (x32, y32) = (x as i32, y as i32);
    let hash =
        ((3i32.wrapping_mul(x32)) ^ (y32.wrapping_add(x32.wrapping_mul(y32)))) as u32 & 0xffff;
    f64::from((hash as f32 * 1.591_549_4_f32).fract())
}

/// The level-0 pixel whose depth the pyramid copied into texel (x, y) of level m.
pub fn source_pixel(levels: &[Image], x: i64, y: i64, m: usize) -> (i64, i64) {
    (1..=m).rev().fold((x, y), |(x, y), k| {
        let below = &levels[k - 1];
        (
            (2 * x + ((y & 1) ^ 1)).min(i64::from(below.width) - 1),
            (2 * y + ((x & 1) ^ 1)).min(i64::from(below.height) - 1),
        )
    })
}

/// What every tap at one pixel shares: its position, normal and bias terms.
struct PixelTaps {
    estimator: Estimator,
    c: [f64; 3],
    normal: [f64; 3],
    zc: f64,
    r: f64,
    bias: f64,
    eps: f64,
    /// Precision-aware bias: C and each tap may be off by the storage error,
    /// and a normal from depths tilts by twice that over one pixel's footprint.
    precision: f64,
    scale: f64,
    contrast: f64,
    /// 1 / thickness (units of r); 0: infinitely thick.
    inv_thickness: f64,
    /// Disk radius in pixels.
    r_px: f64,
}

impl PixelTaps {
    /// The taps of pixel (x, y) at depth zc, or None when its disk is at most
    /// 3 px (visibility 1: the small-disk cut-off).
    fn at(
        frame: &Frame,
        s: &SaoSettings,
        zc: f64,
        normal: [f64; 3],
        from_depth: bool,
        x: i64,
        y: i64,
    ) -> Option<Self> {
        let r_px = frame.disk_px(f64::from(s.radius), zc);
        if r_px <= 3.0 {
            return None;
        }
        let c = frame.position(x as f64 + 0.5, y as f64 + 0.5, zc);
        Some(Self {
            r_px,
            ..Self::new(frame, s, c, zc, normal, from_depth)
        })
    }

    fn new(
        frame: &Frame,
        s: &SaoSettings,
        c: [f64; 3],
        zc: f64,
        normal: [f64; 3],
        from_depth: bool,
    ) -> Self {
        let r = f64::from(s.radius);
        let dz = frame.depth_error(zc);
        let footprint = if frame.perspective {
            -zc / frame.proj_scale
        } else {
            1.0 / frame.proj_scale
        };
        let tilt = if from_depth {
            2.0 * dz / footprint
        } else {
            0.0
        };
        let k = match s.estimator {
            Estimator::Paper => 2.0,
            Estimator::Reference => 5.0,
            Estimator::Horizon => 1.0,
        };
        Self {
            estimator: s.estimator,
            c,
            normal,
            zc,
            r,
            bias: f64::from(s.bias),
            eps: f64::from(s.epsilon),
            precision: 2.0 * dz / r + tilt,
            scale: k * f64::from(s.intensity),
            contrast: f64::from(s.contrast),
            inv_thickness: s.thickness.map_or(0.0, |t| 1.0 / f64::from(t)),
            r_px: 0.0,
        }
    }

    /// The estimator's term for a tap at camera-space point q.
    fn term(&self, q: [f64; 3]) -> f64 {
        let v = sub(q, self.c).map(|e| e / self.r);
        let (vv, vn) = (dot(v, v), dot(v, self.normal));
        // Thickness: full weight up to t r in front of C, none from 2 t r.
        let thick = (2.0 - v[2] * self.inv_thickness).clamp(0.0, 1.0);
        thick
            * match self.estimator {
                Estimator::Paper => {
                    (vn + self.zc / self.r * self.bias - self.precision).max(0.0) / (vv + self.eps)
                }
                Estimator::Reference | Estimator::Horizon => {
                    (1.0 - vv).max(0.0).powi(3) * (vn - self.bias - self.precision).max(0.0)
                        / (vv + self.eps)
                }
            }
    }

    /// The camera-space point a tap at pixel offset `off` (rounded to the
    /// nearest pixel) from (x, y) reads, at the mip its distance h selects;
    /// None on sky or off the image.
    fn tap_point(
        frame: &Frame,
        s: &SaoSettings,
        levels: &[Image],
        (x, y): (i64, i64),
        off: (f64, f64),
        h: f64,
    ) -> Option<[f64; 3]> {
        // Rounded to the nearest pixel, so h >= 1 never lands on (x, y).
        let qx0 = x + (off.0 + 0.5).floor() as i64;
        let qy0 = y + (off.1 + 0.5).floor() as i64;
        let qx = qx0.clamp(0, i64::from(frame.width) - 1);
        let qy = qy0.clamp(0, i64::from(frame.height) - 1);
        // Off the image: a clamped tap would not lie on the slice.
        if (qx, qy) != (qx0, qy0) {
            return None;
        }
        pyramid_point(frame, s, levels, (qx, qy), h)
    }

    /// [`Estimator::Horizon`]: 1 - the cosine-weighted visible fraction over
    /// `slices` slices of `steps` steps each way (the node: `ceil(s / 6)` and
    /// 3; see `horizon` in sample_ao.wgsl). `levels` may hold mip 0 only.
    #[allow(clippy::too_many_arguments)]
    fn horizon(
        &self,
        frame: &Frame,
        s: &SaoSettings,
        levels: &[Image],
        second: Option<&[Image]>,
        x: i64,
        y: i64,
        rot: f64,
        slices: u32,
        steps: u32,
    ) -> f64 {
        use std::f64::consts::PI;
        let view = if frame.perspective {
            normalize(self.c.map(|e| -e), [0.0, 0.0, 1.0])
        } else {
            [0.0, 0.0, 1.0]
        };
        let jitter = (rot * 7.0 + 0.5).fract();
        let n = self.normal;
        let bias = self.bias + self.precision;
        let (mut occluded, mut weight) = (0.0, 0.0);
        for j in 0..slices {
            let phi = PI * (f64::from(j) + rot) / f64::from(slices);
            let dir = (phi.cos(), phi.sin());
            let p1 = frame.position(x as f64 + 0.5 + dir.0, y as f64 + 0.5 + dir.1, self.zc);
            let along = sub(p1, self.c);
            let d = dot(along, view);
            let ortho = normalize(sub(along, view.map(|e| e * d)), [1.0, 0.0, 0.0]);
            let axis = cross(ortho, view);
            let na = dot(n, axis);
            let np = sub(n, axis.map(|e| e * na));
            let np_len = dot(np, np).sqrt();
            if np_len < 1e-6 {
                continue;
            }
            let cos_n = (dot(np, view) / np_len).clamp(-1.0, 1.0);
            let gamma = if dot(ortho, np) >= 0.0 { 1.0 } else { -1.0 } * cos_n.acos();
            // Each side's horizon as the cosine of its angle from the
            // projected normal (0: the tangent, open; 1: the normal).
            let mut cos_h = [0.0f64; 2];
            for (side, sgn) in [(0usize, 1.0f64), (1, -1.0)] {
                for k in 0..steps {
                    let h = (self.r_px * (f64::from(k) + jitter) / f64::from(steps)).max(1.0);
                    let off = (sgn * dir.0 * h, sgn * dir.1 * h);
                    // The step's candidate in each layer (0: sky, off the
                    // image or at C); the higher horizon wins.
                    let candidate = |pyr: &[Image]| -> f64 {
                        let Some(q) = Self::tap_point(frame, s, pyr, (x, y), off, h) else {
                            return 0.0;
                        };
                        let v = [0, 1, 2].map(|i| (q[i] - self.c[i]) / self.r - bias * n[i]);
                        let vv = dot(v, v);
                        if vv < 1e-12 {
                            return 0.0;
                        }
                        let thick = (2.0 - v[2] * self.inv_thickness).clamp(0.0, 1.0);
                        let w = (1.0 - vv).max(0.0).powi(3) * thick;
                        w * (dot(v, n) / vv.sqrt() / np_len).clamp(0.0, 1.0)
                    };
                    let mut cand = candidate(levels);
                    if let Some(pyr) = second {
                        cand = cand.max(candidate(pyr));
                    }
                    cos_h[side] = cos_h[side].max(cand);
                }
            }
            let arc =
                |h: f64| 0.25 * (gamma.cos() + 2.0 * h * gamma.sin() - (2.0 * h - gamma).cos());
            let h0 = gamma + cos_h[0].acos();
            let h1 = gamma - cos_h[1].acos();
            let full = np_len * (cos_n + gamma * gamma.sin());
            let visible = np_len * (arc(h0) + arc(h1));
            occluded += (full - visible).max(0.0);
            weight += full;
        }
        if weight > 1e-6 {
            occluded / weight
        } else {
            0.0
        }
    }

    /// The combined term of a tap whose first layer holds `q1` and whose
    /// second layer holds `q2` (`None`: sky / nothing behind).
    fn layered_term(
        &self,
        combine: LayerCombine,
        q1: Option<[f64; 3]>,
        q2: Option<[f64; 3]>,
    ) -> f64 {
        let t1 = q1.map_or(0.0, |q| self.term(q));
        let t2 = q2.map_or(0.0, |q| self.term(q));
        match combine {
            LayerCombine::Sum => t1 + t2,
            LayerCombine::Max => t1.max(t2),
        }
    }

    /// Visibility from the mean term, with the small-disk fade.
    fn finish(&self, mean: f64) -> f64 {
        let r_px = self.r_px;
        let a = (1.0 - self.scale * mean)
            .max(0.0)
            .powf(self.contrast)
            .clamp(0.0, 1.0);
        1.0 + (a - 1.0) * (r_px - 3.0).clamp(0.0, 1.0)
    }
}

/// The camera-space point a tap at pixel q (in the image), h px from its
/// pixel's centre, reads: pyramid level `floor(log2 h) - log2 q` (0 below
/// 1 px), placed at the mip-0 pixel that texel's depth came from (the pyramid
/// is point-sampled). None on sky.
fn pyramid_point(
    frame: &Frame,
    s: &SaoSettings,
    levels: &[Image],
    (qx, qy): (i64, i64),
    h: f64,
) -> Option<[f64; 3]> {
    let max_mip = (levels.len() - 1) as i64;
    let m = if h < 1.0 {
        0
    } else {
        (h.floor().log2().floor() as i64 - i64::from(s.log2_q)).clamp(0, max_mip)
    };
    let lvl = &levels[m as usize];
    let (tx, ty) = (
        (qx >> m).min(i64::from(lvl.width) - 1),
        (qy >> m).min(i64::from(lvl.height) - 1),
    );
    let zq = lvl.at(tx, ty);
    if is_sky(zq) {
        return None;
    }
    let (sx, sy) = source_pixel(levels, tx, ty, m as usize);
    Some(frame.position(sx as f64 + 0.5, sy as f64 + 0.5, zq))
}

/// Steps per side of a slice of the horizon estimator.
pub const HORIZON_STEPS: u32 = 3;

/// Pass 3 before the 2x2 smoothing: visibility at one non-sky pixel.
/// `from_depth`: the normal was reconstructed from depth (adds the tilt bias).
#[allow(clippy::too_many_arguments)]
pub fn visibility(
    frame: &Frame,
    s: &SaoSettings,
    levels: &[Image],
    normal: [f64; 3],
    from_depth: bool,
    x: i64,
    y: i64,
) -> f64 {
    visibility_layers(
        frame,
        s,
        levels,
        None,
        normal,
        from_depth,
        x,
        y,
        SamplingPattern::Hashed,
    )
}

/// [`visibility`] with an optional second layer's pyramid (same sizes) and
/// the spiral rotated by `pattern`'s rotation.
#[allow(clippy::too_many_arguments)]
pub fn visibility_layers(
    frame: &Frame,
    s: &SaoSettings,
    levels: &[Image],
    second: Option<&[Image]>,
    normal: [f64; 3],
    from_depth: bool,
    x: i64,
    y: i64,
    pattern: SamplingPattern,
) -> f64 {
    let Some(taps) = PixelTaps::at(frame, s, levels[0].at(x, y), normal, from_depth, x, y) else {
        return 1.0;
    };
    let rot = pattern_rotation_turns(pattern, x, y);
    if s.estimator == Estimator::Horizon {
        let slices = s.samples.div_ceil(2 * HORIZON_STEPS);
        return taps.finish(taps.horizon(
            frame,
            s,
            levels,
            second,
            x,
            y,
            rot,
            slices,
            HORIZON_STEPS,
        ));
    }
    let r_px = taps.r_px;
    let phi = std::f64::consts::TAU * rot;
    let turns = f64::from(s.turns());
    let n_taps = f64::from(s.samples);
    let mut sum = 0.0;
    for i in 0..s.samples {
        let alpha = (f64::from(i) + 0.5) / n_taps;
        let theta = std::f64::consts::TAU * alpha * turns + phi;
        let h = alpha * r_px;
        let qx = (x + (theta.cos() * h).trunc() as i64).clamp(0, i64::from(frame.width) - 1);
        let qy = (y + (theta.sin() * h).trunc() as i64).clamp(0, i64::from(frame.height) - 1);
        let q1 = pyramid_point(frame, s, levels, (qx, qy), h);
        let q2 = second.and_then(|pyr| pyramid_point(frame, s, pyr, (qx, qy), h));
        sum += taps.layered_term(s.layer_combine, q1, q2);
    }
    taps.finish(sum / n_taps)
}

/// The estimator's converged value at one non-sky pixel: `alpha_steps` x
/// `angle_steps` stratified taps over the same disk (radius fraction and angle
/// each on a regular grid), all read from mip 0 at the tap pixel, no 2x2
/// smoothing, no blur. What SAO's few spiral taps, mips and blur approximate.
#[allow(clippy::too_many_arguments)]
pub fn converged_visibility(
    frame: &Frame,
    s: &SaoSettings,
    z0: &Image,
    normal: [f64; 3],
    from_depth: bool,
    x: i64,
    y: i64,
    steps: (u32, u32),
) -> f64 {
    converged_visibility_layers(frame, s, z0, None, normal, from_depth, x, y, steps)
}

/// [`converged_visibility`] with an optional second layer (its linear depth).
#[allow(clippy::too_many_arguments)]
pub fn converged_visibility_layers(
    frame: &Frame,
    s: &SaoSettings,
    z0: &Image,
    second: Option<&Image>,
    normal: [f64; 3],
    from_depth: bool,
    x: i64,
    y: i64,
    (alpha_steps, angle_steps): (u32, u32),
) -> f64 {
    let Some(taps) = PixelTaps::at(frame, s, z0.at(x, y), normal, from_depth, x, y) else {
        return 1.0;
    };
    if s.estimator == Estimator::Horizon {
        // Slices x steps each way from mip 0 (h >= 1 px, so the mip-0
        // pyramid of one level is what the tap reads).
        let levels = std::slice::from_ref(z0);
        let second = second.map(std::slice::from_ref);
        let o = taps.horizon(
            frame,
            s,
            levels,
            second,
            x,
            y,
            rotation_turns(x, y),
            angle_steps,
            alpha_steps,
        );
        return taps.finish(o);
    }
    let r_px = taps.r_px;
    let mut sum = 0.0;
    for i in 0..alpha_steps {
        let h = (f64::from(i) + 0.5) / f64::from(alpha_steps) * r_px;
        for j in 0..angle_steps {
            let theta = std::f64::consts::TAU * (f64::from(j) + 0.5) / f64::from(angle_steps);
            let qx = (x + (theta.cos() * h).trunc() as i64).clamp(0, i64::from(frame.width) - 1);
            let qy = (y + (theta.sin() * h).trunc() as i64).clamp(0, i64::from(frame.height) - 1);
            let point = |z: &Image| {
                let zq = z.at(qx, qy);
                (!is_sky(zq)).then(|| frame.position(qx as f64 + 0.5, qy as f64 + 0.5, zq))
            };
            sum += taps.layered_term(s.layer_combine, point(z0), second.and_then(point));
        }
    }
    taps.finish(sum / f64::from(alpha_steps * angle_steps))
}

/// [`converged_visibility`] for every pixel (sky = 1), normals from depth.
pub fn converged(frame: &Frame, s: &SaoSettings, z0: &Image, steps: (u32, u32)) -> Image {
    converged_layers(frame, s, z0, None, steps)
}

/// [`converged`] with an optional second layer (its linear depth).
pub fn converged_layers(
    frame: &Frame,
    s: &SaoSettings,
    z0: &Image,
    second: Option<&Image>,
    steps: (u32, u32),
) -> Image {
    Image::from_fn(frame.width, frame.height, |x, y| {
        if is_sky(z0.at(x, y)) {
            return 1.0;
        }
        let n = normal_from_depth(frame, z0, x, y);
        converged_visibility_layers(frame, s, z0, second, n, true, x, y, steps)
    })
}

/// Pass 3: (visibility, key) images from the pyramid; `normals` replaces the
/// depth-derived normals when given (camera space, row-major).
pub fn sample(
    frame: &Frame,
    s: &SaoSettings,
    levels: &[Image],
    normals: Option<&[[f64; 3]]>,
) -> (Image, Image) {
    sample_layers(frame, s, levels, None, normals, SamplingPattern::Hashed)
}

/// [`sample`] with an optional second layer's pyramid (same sizes as
/// `levels`) and each pixel's spiral rotated by `pattern`.
pub fn sample_layers(
    frame: &Frame,
    s: &SaoSettings,
    levels: &[Image],
    second: Option<&[Image]>,
    normals: Option<&[[f64; 3]]>,
    pattern: SamplingPattern,
) -> (Image, Image) {
    let z = &levels[0];
    let (w, h) = (frame.width, frame.height);
    let raw = Image::from_fn(w, h, |x, y| {
        if is_sky(z.at(x, y)) {
            return 1.0;
        }
        let n = match normals {
            Some(ns) => ns[(y * i64::from(w) + x) as usize],
            None => normal_from_depth(frame, z, x, y),
        };
        visibility_layers(
            frame,
            s,
            levels,
            second,
            n,
            normals.is_none(),
            x,
            y,
            pattern,
        )
    });
    // 2x2 smoothing: pairs (x, x^1) then (y, y^1) where depth differs by less
    // than 0.02 m per 1.5 m of radius and neither pixel is sky.
    let thr = 0.02 / 1.5 * f64::from(s.radius);
    let pair = |img: &Image, x: i64, y: i64, ox: i64, oy: i64| {
        let (nx, ny) = (x ^ ox, y ^ oy);
        let zc = z.at(x, y);
        if is_sky(zc)
            || nx >= i64::from(w)
            || ny >= i64::from(h)
            || (z.at(nx, ny) - zc).abs() >= thr
        {
            img.at(x, y)
        } else {
            0.5 * (img.at(x, y) + img.at(nx, ny))
        }
    };
    let ax = Image::from_fn(w, h, |x, y| pair(&raw, x, y, 1, 0));
    let a = Image::from_fn(w, h, |x, y| pair(&ax, x, y, 0, 1));
    let kf = frame.key_far(f64::from(s.radius));
    let key = Image::from_fn(w, h, |x, y| (z.at(x, y) / kf).clamp(0.0, 1.0));
    (a, key)
}

/// Normalised Gaussian weights g[0..=R], sigma = 0.75 R.
pub fn gaussian(radius: u32) -> Vec<f64> {
    let sigma = 0.75 * f64::from(radius);
    let g: Vec<f64> = (0..=radius)
        .map(|k| (-f64::from(k * k) / (2.0 * sigma * sigma)).exp())
        .collect();
    let total: f64 = g[0] + 2.0 * g[1..].iter().sum::<f64>();
    g.into_iter().map(|v| v / total).collect()
}

/// Pass 4, one axis (0 horizontal, 1 vertical): returns the blurred visibility.
pub fn blur(s: &SaoSettings, a: &Image, key: &Image, axis: u32) -> Image {
    let g = gaussian(s.blur_radius);
    let stride = i64::from(s.blur_stride);
    let sharp = f64::from(s.edge_sharpness) * 2000.0;
    Image::from_fn(a.width, a.height, |x, y| {
        let k0 = key.at(x, y);
        if k0 >= 1.0 {
            return a.at(x, y);
        }
        let (mut sum, mut total) = (a.at(x, y) * g[0], g[0]);
        for k in 1..=i64::from(s.blur_radius) {
            for side in [-1, 1] {
                let d = k * stride * side;
                let (qx, qy) = if axis == 0 { (x + d, y) } else { (x, y + d) };
                if qx < 0 || qy < 0 || qx >= i64::from(a.width) || qy >= i64::from(a.height) {
                    continue;
                }
                let wgt =
                    (0.3 + g[k as usize]) * (1.0 - sharp * (key.at(qx, qy) - k0).abs()).max(0.0);
                sum += a.at(qx, qy) * wgt;
                total += wgt;
            }
        }
        (sum / total).clamp(0.0, 1.0)
    })
}

/// Every intermediate of a full CPU run.
pub struct Output {
    /// The z pyramid (level 0 = linear depth).
    pub levels: Vec<Image>,
    /// Visibility after sampling and 2x2 smoothing, before blur.
    pub raw: Image,
    /// The blur key.
    pub key: Image,
    /// The final visibility (equals `raw` when blur is off).
    pub visibility: Image,
}

/// All four passes from raw depth.
pub fn run(
    camera: &SaoCamera,
    s: &SaoSettings,
    width: u32,
    height: u32,
    raw_depth: &[f32],
) -> Output {
    run_layers(camera, s, width, height, raw_depth, None)
}

/// [`run`] with an optional second depth layer (raw depth, same size and
/// convention; the far value where nothing lies behind the first layer).
pub fn run_layers(
    camera: &SaoCamera,
    s: &SaoSettings,
    width: u32,
    height: u32,
    raw_depth: &[f32],
    raw_second: Option<&[f32]>,
) -> Output {
    let frame = Frame::new(camera, width, height);
    let max_mip = frame.max_mip(s);
    let levels = pyramid(linear_depth(&frame, raw_depth), max_mip);
    let second = raw_second.map(|d| pyramid(linear_depth(&frame, d), max_mip));
    let (raw, key) = sample_layers(
        &frame,
        s,
        &levels,
        second.as_deref(),
        None,
        SamplingPattern::Hashed,
    );
    let visibility = if s.blur {
        blur(s, &blur(s, &raw, &key, 0), &key, 1)
    } else {
        raw.clone()
    };
    Output {
        levels,
        raw,
        key,
        visibility,
    }
}
