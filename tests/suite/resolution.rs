//! Half- and quarter-resolution AO: the joint bilateral upsample
//! against the full-resolution result of the same node, on box_on_plane.

use crate::common;

use common::{Frame, camera, run};
use sao::{DepthConvention, Resolution, SaoPass, SaoSettings};
use sao_scene::procedural;

fn frame(resolution: Resolution, w: u32, h: u32) -> Frame {
    let scene = procedural::box_on_plane();
    let settings = SaoSettings {
        radius: scene.ao_radius,
        resolution,
        ..Default::default()
    };
    let view = scene.view;
    run(
        &scene,
        view,
        camera(&view, DepthConvention::ReversedZ),
        &settings,
        w,
        h,
    )
}

fn sky(f: &Frame, i: usize) -> bool {
    sao_cpu::is_sky(f64::from(f.levels[0][i]))
}

/// Depth-edge bands: pixels beside a depth jump of more than 5 % (or a sky
/// boundary) are `near[0]`; `near[r]` adds every pixel within r of those.
fn edge_bands(f: &Frame, radius: u32) -> Vec<bool> {
    sao_truth::metrics::edge_mask(&f.levels[0], f.width, f.height, 0.05, radius, |z| {
        sao_cpu::is_sky(f64::from(z))
    })
}

/// RMSE and mean |a - b| of visibility over covered pixels where `keep`.
fn errors(a: &Frame, b: &Frame, keep: &[bool]) -> (f64, f64, usize) {
    let (mut sq, mut abs, mut n) = (0.0, 0.0, 0usize);
    for (i, &kept) in keep.iter().enumerate() {
        if kept && !sky(a, i) {
            let d = f64::from(a.ao[i][0] - b.ao[i][0]);
            sq += d * d;
            abs += d.abs();
            n += 1;
        }
    }
    assert!(n > 100, "too few pixels to compare ({n})");
    ((sq / n as f64).sqrt(), abs / n as f64, n)
}

#[test]
fn reduced_outputs_are_finite_in_range_with_sky_exactly_one() {
    let (w, h) = (161, 91); // odd on purpose
    for (resolution, level) in [(Resolution::Half, 1), (Resolution::Quarter, 2)] {
        let f = frame(resolution, w, h);
        assert_eq!(f.working, (w >> level, h >> level), "{resolution:?}");
        assert!(f.passes.contains(&SaoPass::Upsample), "{:?}", f.passes);
        assert_eq!(
            f.ao.len(),
            (w * h) as usize,
            "the output is full resolution"
        );
        let mut covered = 0;
        for (i, [a, _]) in f.ao.iter().copied().enumerate() {
            assert!(
                a.is_finite() && (0.0..=1.0).contains(&a),
                "{resolution:?} A = {a}"
            );
            if sky(&f, i) {
                assert_eq!(a, 1.0, "sky pixel {i} at {resolution:?}");
            } else {
                covered += 1;
            }
        }
        assert!(covered > 1000);
    }
    let full = frame(Resolution::Full, w, h);
    assert_eq!(full.working, (w, h));
    assert!(!full.passes.contains(&SaoPass::Upsample));
}

#[test]
fn reduced_resolution_tracks_full_resolution_away_from_edges() {
    let (w, h) = (320, 180);
    let full = frame(Resolution::Full, w, h);
    let interior: Vec<bool> = edge_bands(&full, 3).iter().map(|e| !e).collect();
    // Stated bounds (measured: see the closing note / README): half 0.03, quarter 0.05.
    for (resolution, bound) in [(Resolution::Half, 0.03), (Resolution::Quarter, 0.05)] {
        let reduced = frame(resolution, w, h);
        let (rmse, mean, n) = errors(&reduced, &full, &interior);
        println!("{resolution:?}: RMSE {rmse:.4}, mean {mean:.4} over {n} px");
        assert!(
            rmse <= bound,
            "{resolution:?}: RMSE {rmse} > {bound} away from edges"
        );
    }
}

#[test]
fn no_halo_wider_than_one_pixel_at_depth_edges() {
    let (w, h) = (320, 180);
    let full = frame(Resolution::Full, w, h);
    let beside = edge_bands(&full, 0);
    let within3 = edge_bands(&full, 3);
    // Pixels 2 or 3 px from a depth edge, and pixels farther than that.
    let band: Vec<bool> = (0..beside.len())
        .map(|i| within3[i] && !beside[i])
        .collect();
    let interior: Vec<bool> = within3.iter().map(|e| !e).collect();
    for resolution in [Resolution::Half, Resolution::Quarter] {
        let reduced = frame(resolution, w, h);
        let (_, band_mean, n) = errors(&reduced, &full, &band);
        let (_, interior_mean, _) = errors(&reduced, &full, &interior);
        println!(
            "{resolution:?}: mean |error| {band_mean:.4} 2-3 px from edges ({n} px), {interior_mean:.4} elsewhere"
        );
        // A halo (visibility carried across the edge) would put the band's error far
        // above the interior's; the band may be somewhat worse (contact creases sit there).
        assert!(
            band_mean <= 2.0 * interior_mean + 0.01,
            "{resolution:?}: halo: {band_mean} beside edges vs {interior_mean} elsewhere"
        );
    }
}

/// The sub-pixel shift d with `moved(p) ~ reference(p - d)`, by least squares
/// on the reference's gradient (`moved - reference ~ -d . grad`), over the
/// pixels where `keep` (away from depth edges) in the rectangle `area`
/// (x0, y0, x1, y1). Noise uncorrelated with the gradient averages out.
fn shift(moved: &[f32], reference: &[f32], w: u32, keep: &[bool], area: [u32; 4]) -> (f64, f64) {
    let w = w as usize;
    let at = |v: &[f32], x: usize, y: usize| f64::from(v[y * w + x]);
    let (mut xx, mut xy, mut yy, mut ex, mut ey) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for y in area[1].max(1) as usize..area[3] as usize - 1 {
        for x in area[0].max(1) as usize..area[2] as usize - 1 {
            let i = y * w + x;
            let around = [i, i - 1, i + 1, i - w, i + w];
            if !around.iter().all(|&j| keep[j]) {
                continue;
            }
            let gx = (at(reference, x + 1, y) - at(reference, x - 1, y)) / 2.0;
            let gy = (at(reference, x, y + 1) - at(reference, x, y - 1)) / 2.0;
            let e = at(moved, x, y) - at(reference, x, y);
            xx += gx * gx;
            xy += gx * gy;
            yy += gy * gy;
            ex += e * gx;
            ey += e * gy;
        }
    }
    let det = xx * yy - xy * xy;
    assert!(det > 1e-9, "no gradient to measure a shift on");
    ((-(yy * ex - xy * ey)) / det, (-(xx * ey - xy * ex)) / det)
}

/// The shifts of the half and quarter results against full resolution at
/// `w` x `h`: over the whole image and the right and bottom halves (where a
/// scale error would add up), after checking the estimator on a known shift.
fn shifts(w: u32, h: u32) -> Vec<(f64, f64)> {
    let full = frame(Resolution::Full, w, h);
    let keep: Vec<bool> = edge_bands(&full, 3)
        .iter()
        .enumerate()
        .map(|(i, &e)| !e && !sky(&full, i))
        .collect();
    let a = full.visibility();
    let areas = [[0, 0, w, h], [w / 2, 0, w, h], [0, h / 2, w, h]];
    // The estimator sees a known shift: the full picture moved by one pixel.
    let mut moved = a.clone();
    for y in 0..h as usize {
        for x in (1..w as usize).rev() {
            moved[y * w as usize + x] = a[y * w as usize + x - 1];
        }
    }
    let (sx, sy) = shift(&moved, &a, w, &keep, areas[0]);
    assert!(
        (sx - 1.0).abs() < 0.1 && sy.abs() < 0.1,
        "self-check: ({sx}, {sy})"
    );
    let mut out = Vec::new();
    for (resolution, level) in [(Resolution::Half, 1), (Resolution::Quarter, 2)] {
        let reduced = frame(resolution, w, h);
        assert_eq!(reduced.working, (w >> level, h >> level));
        let b = reduced.visibility();
        for area in areas {
            let (dx, dy) = shift(&b, &a, w, &keep, area);
            println!("{w}x{h} {resolution:?} {area:?}: shift ({dx:.3}, {dy:.3}) px");
            out.push((dx, dy));
        }
        // The last column and row (beyond the last whole texel) carry the
        // picture, not a stale or empty edge.
        for i in [
            (w - 1) as usize,
            ((h - 1) * w) as usize,
            (h * w - 1) as usize,
        ] {
            assert!((b[i] - a[i]).abs() < 0.2, "pixel {i}: {} vs {}", b[i], a[i]);
        }
    }
    out
}

#[test]
fn odd_sizes_do_not_drift() {
    // 1919x1079: half = 959x539 texels, quarter = 479x269, neither divides.
    // A half-texel drift would show as >= 0.5 px; what remains (up to ~0.3 px
    // at quarter resolution, where the rotated-grid samples are up to 1.5 px
    // off their block's centre) is the same at the even size next to it, so
    // the odd size adds no drift of its own.
    let odd = shifts(1919, 1079);
    let even = shifts(1920, 1080);
    for ((dx, dy), (ex, ey)) in odd.into_iter().zip(even) {
        assert!(dx.abs() < 0.35 && dy.abs() < 0.35, "drift ({dx}, {dy}) px");
        assert!(
            (dx - ex).abs() < 0.1 && (dy - ey).abs() < 0.1,
            "1919x1079 drifts ({dx}, {dy}) px where 1920x1080 gives ({ex}, {ey})"
        );
    }
}

#[test]
fn inputs_too_small_for_the_level_fall_back() {
    for ((w, h), resolution, working) in [
        ((3, 3), Resolution::Quarter, (3, 3)),
        ((5, 5), Resolution::Quarter, (2, 2)),
        ((9, 4), Resolution::Quarter, (4, 2)),
        ((1, 7), Resolution::Half, (1, 7)),
    ] {
        let f = frame(resolution, w, h);
        assert_eq!(f.working, working, "{w}x{h} at {resolution:?}");
        assert!(
            f.ao.iter()
                .all(|a| a[0].is_finite() && (0.0..=1.0).contains(&a[0]))
        );
    }
}
