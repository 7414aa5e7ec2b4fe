//! Error metrics between a visibility image and a reference, over a mask.

/// Error statistics over the pixels a mask selects.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Errors {
    /// Root mean square error.
    pub rmse: f64,
    /// Mean absolute error.
    pub mae: f64,
    /// 99th percentile of the absolute error (nearest rank).
    pub p99: f64,
    /// Pixels compared.
    pub count: usize,
}

/// Errors of `a` against `reference` where `mask` is true (all pixels if
/// `mask` is empty). An empty selection gives zeros with `count` 0.
pub fn errors(a: &[f32], reference: &[f32], mask: &[bool]) -> Errors {
    assert_eq!(a.len(), reference.len(), "images differ in size");
    let mut abs: Vec<f64> = a
        .iter()
        .zip(reference)
        .enumerate()
        .filter(|(i, _)| mask.is_empty() || mask[*i])
        .map(|(_, (x, y))| (f64::from(*x) - f64::from(*y)).abs())
        .collect();
    let count = abs.len();
    if count == 0 {
        return Errors {
            rmse: 0.0,
            mae: 0.0,
            p99: 0.0,
            count,
        };
    }
    let mae = abs.iter().sum::<f64>() / count as f64;
    let rmse = (abs.iter().map(|e| e * e).sum::<f64>() / count as f64).sqrt();
    abs.sort_by(f64::total_cmp);
    let rank = ((0.99 * count as f64).ceil() as usize).clamp(1, count);
    Errors {
        rmse,
        mae,
        p99: abs[rank - 1],
        count,
    }
}

/// Pixels within `radius` pixels (Chebyshev) of a depth discontinuity: two
/// 4-neighbours whose camera-space depths differ by more than `relative` times
/// the nearer one's distance, or a geometry/sky boundary. `is_sky` tells sky.
pub fn edge_mask(
    z: &[f32],
    width: u32,
    height: u32,
    relative: f32,
    radius: u32,
    is_sky: impl Fn(f32) -> bool,
) -> Vec<bool> {
    let (w, h) = (width as usize, height as usize);
    let mut edge = vec![false; w * h];
    let jump = |a: f32, b: f32| match (is_sky(a), is_sky(b)) {
        (true, true) => false,
        (false, false) => (a - b).abs() > relative * a.abs().min(b.abs()),
        _ => true,
    };
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            if (x + 1 < w && jump(z[i], z[i + 1])) || (y + 1 < h && jump(z[i], z[i + w])) {
                edge[i] = true;
                if x + 1 < w {
                    edge[i + 1] = true;
                }
                if y + 1 < h {
                    edge[i + w] = true;
                }
            }
        }
    }
    let r = radius as usize;
    let mut out = vec![false; w * h];
    for y in 0..h {
        for x in 0..w {
            if edge[y * w + x] {
                for yy in y.saturating_sub(r)..(y + r + 1).min(h) {
                    for xx in x.saturating_sub(r)..(x + r + 1).min(w) {
                        out[yy * w + xx] = true;
                    }
                }
            }
        }
    }
    out
}

/// Grey values in [0, 1] as an 8-bit image (what SSIM and FLIP compare).
fn to_grey8(values: &[f32]) -> Vec<u8> {
    values
        .iter()
        .map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
        .collect()
}

/// Mean structural similarity (8x8 windows, `image-compare`'s MSSIM) of two
/// `width` x `height` visibility images quantised to 8 bits: 1 = identical.
/// `None` when the sizes do not match the data.
pub fn ssim(a: &[f32], reference: &[f32], width: u32, height: u32) -> Option<f64> {
    let img = |v: &[f32]| image::GrayImage::from_raw(width, height, to_grey8(v));
    let (a, b) = (img(a)?, img(reference)?);
    image_compare::gray_similarity_structure(&image_compare::Algorithm::MSSIMSimple, &a, &b)
        .ok()
        .map(|s| s.score)
}

/// Mean FLIP error (NVIDIA's perceptual metric, `nv-flip`, at its default 67
/// pixels per degree) of a visibility image shown as grey against the
/// reference: 0 = indistinguishable, 1 = maximal. `None` when the sizes do
/// not match the data.
pub fn flip_mean(a: &[f32], reference: &[f32], width: u32, height: u32) -> Option<f64> {
    let n = (width as usize).checked_mul(height as usize)?;
    if a.len() != n || reference.len() != n || n == 0 {
        return None;
    }
    let rgb = |v: &[f32]| {
        let grey = to_grey8(v);
        let data: Vec<u8> = grey.iter().flat_map(|&g| [g, g, g]).collect();
        nv_flip::FlipImageRgb8::with_data(width, height, &data)
    };
    let map = nv_flip::flip(rgb(reference), rgb(a), nv_flip::DEFAULT_PIXELS_PER_DEGREE);
    Some(f64::from(nv_flip::FlipPool::from_image(&map).mean()))
}
