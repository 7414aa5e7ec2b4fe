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
    /// Signed mean error `mean(a - reference)`: negative = darker than the
    /// reference.
    pub bias: f64,
    /// Pixels compared.
    pub count: usize,
}

/// Errors of `a` against `reference` where `mask` is true (all pixels if
/// `mask` is empty). An empty selection gives zeros with `count` 0.
pub fn errors(a: &[f32], reference: &[f32], mask: &[bool]) -> Errors {
    assert_eq!(a.len(), reference.len(), "images differ in size");
    let signed: Vec<f64> = a
        .iter()
        .zip(reference)
        .enumerate()
        .filter(|(i, _)| mask.is_empty() || mask[*i])
        .map(|(_, (x, y))| f64::from(*x) - f64::from(*y))
        .collect();
    let count = signed.len();
    if count == 0 {
        return Errors {
            rmse: 0.0,
            mae: 0.0,
            p99: 0.0,
            bias: 0.0,
            count,
        };
    }
    let bias = signed.iter().sum::<f64>() / count as f64;
    let mut abs: Vec<f64> = signed.iter().map(|e| e.abs()).collect();
    let mae = abs.iter().sum::<f64>() / count as f64;
    let rmse = (abs.iter().map(|e| e * e).sum::<f64>() / count as f64).sqrt();
    abs.sort_by(f64::total_cmp);
    let rank = ((0.99 * count as f64).ceil() as usize).clamp(1, count);
    Errors {
        rmse,
        mae,
        p99: abs[rank - 1],
        bias,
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

/// Mean of `values` where `mask` is true (all if `mask` is empty); NaN when
/// nothing is selected or the sizes differ.
fn masked_mean(values: &[f32], mask: &[bool]) -> f64 {
    if !mask.is_empty() && mask.len() != values.len() {
        return f64::NAN;
    }
    let (sum, n) = values
        .iter()
        .enumerate()
        .filter(|(i, _)| mask.is_empty() || mask[*i])
        .fold((0.0f64, 0usize), |(s, n), (_, &v)| {
            (s + f64::from(v), n + 1)
        });
    if n == 0 { f64::NAN } else { sum / n as f64 }
}

/// Structural similarity (Wang et al. 2004, over non-overlapping 8x8
/// windows, standard constants on 8-bit values) of two `width` x `height`
/// visibility images quantised to 8 bits, averaged over the pixels `mask`
/// selects (all pixels if `mask` is empty; each pixel scores its window, so
/// a window counts by how many of its pixels are selected): 1 = identical.
/// `None` when the sizes do not match the data; NaN when the mask selects
/// nothing.
///
/// Written here rather than taken from `image-compare` (0.5): its MSSIM
/// sums the window's (co)variances instead of averaging them, which is not
/// SSIM's formula, and its per-pixel map is of a type it does not export,
/// so a masked mean cannot be taken from it.
pub fn ssim(a: &[f32], reference: &[f32], width: u32, height: u32, mask: &[bool]) -> Option<f64> {
    let img = |v: &[f32]| image::GrayImage::from_raw(width, height, to_grey8(v));
    let (a, b) = (img(a)?, img(reference)?);
    if mask.is_empty() {
        return Some(masked_ssim(&a, &b, &vec![true; a.len()]));
    }
    if mask.len() != a.len() {
        return None;
    }
    Some(masked_ssim(&a, &b, mask))
}

/// SSIM over non-overlapping 8x8 windows (standard constants on 8-bit
/// values), each window weighted by how many
/// of its pixels `mask` selects; NaN if none is selected.
fn masked_ssim(a: &image::GrayImage, b: &image::GrayImage, mask: &[bool]) -> f64 {
    const WINDOW: u32 = 8;
    let (c1, c2) = ((0.01f64 * 255.0).powi(2), (0.03f64 * 255.0).powi(2));
    let (w, h) = a.dimensions();
    let (mut total, mut weight) = (0.0f64, 0usize);
    for y0 in (0..h).step_by(WINDOW as usize) {
        for x0 in (0..w).step_by(WINDOW as usize) {
            let pixels: Vec<(u32, u32)> = (y0..(y0 + WINDOW).min(h))
                .flat_map(|y| (x0..(x0 + WINDOW).min(w)).map(move |x| (x, y)))
                .collect();
            let selected = pixels
                .iter()
                .filter(|(x, y)| mask[(y * w + x) as usize])
                .count();
            if selected == 0 {
                continue;
            }
            let n = pixels.len() as f64;
            let va = |x: u32, y: u32| f64::from(a.get_pixel(x, y).0[0]);
            let vb = |x: u32, y: u32| f64::from(b.get_pixel(x, y).0[0]);
            let ma = pixels.iter().map(|&(x, y)| va(x, y)).sum::<f64>() / n;
            let mb = pixels.iter().map(|&(x, y)| vb(x, y)).sum::<f64>() / n;
            let (mut saa, mut sbb, mut sab) = (0.0, 0.0, 0.0);
            for &(x, y) in &pixels {
                let (da, db) = (va(x, y) - ma, vb(x, y) - mb);
                saa += da * da;
                sbb += db * db;
                sab += da * db;
            }
            let (saa, sbb, sab) = (saa / n, sbb / n, sab / n);
            let ssim = ((2.0 * ma * mb + c1) * (2.0 * sab + c2))
                / ((ma * ma + mb * mb + c1) * (saa + sbb + c2));
            total += ssim * selected as f64;
            weight += selected;
        }
    }
    if weight == 0 {
        f64::NAN
    } else {
        total / weight as f64
    }
}

/// Mean FLIP error (NVIDIA's perceptual metric, `nv-flip`, at its default 67
/// pixels per degree) of a visibility image shown as grey against the
/// reference, averaged over the pixels `mask` selects (all if empty):
/// 0 = indistinguishable, 1 = maximal. `None` when the sizes do not match the data.
pub fn flip_mean(
    a: &[f32],
    reference: &[f32],
    width: u32,
    height: u32,
    mask: &[bool],
) -> Option<f64> {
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
    if mask.is_empty() {
        return Some(f64::from(nv_flip::FlipPool::from_image(&map).mean()));
    }
    Some(masked_mean(&map.to_vec(), mask))
}
