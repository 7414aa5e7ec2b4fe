//! What the harness measured: the sweep's results (times beside the copy
//! floor, errors against the ray-traced truth), the vertex AO group's, and
//! the labels and frontier that report and plots read them by. Plain data.

use crate::config::{Case, Device, Sum, SweepConfig};
use sao::SaoPass;
use serde::Serialize;
use std::fmt::Write as _;

/// A pass's median time.
#[derive(Clone, Debug, Serialize)]
pub struct PassTime {
    /// The pass's debug label.
    pub pass: &'static str,
    /// Median milliseconds.
    pub ms: f64,
}

/// Times of one case, all from the same run as the copy floor beside them.
#[derive(Clone, Debug, Serialize)]
pub struct Timing {
    /// Whole node in one submission, wall ms: median.
    pub total_ms: f64,
    /// Its minimum.
    pub total_min_ms: f64,
    /// Its maximum.
    pub total_max_ms: f64,
    /// The copy floor at the same size, interleaved with the runs: median ms.
    pub floor_ms: f64,
    /// `total_ms / floor_ms`.
    pub x_floor: f64,
    /// Per pass (see [`Report::pass_source`] for how they were measured).
    pub passes: Vec<PassTime>,
    /// Median of the node's own timestamps summed over its passes (0 without
    /// `TIMESTAMP_QUERY`).
    pub timestamp_total_ms: f64,
    /// GPU memory the node holds for this case ([`sao::SaoNode::allocated_bytes`]:
    /// every target and buffer it allocated).
    pub node_bytes: u64,
    /// `node_bytes` per input pixel.
    pub bytes_per_pixel: f64,
}

/// The edge band of [`Accuracy::edge_rmse`]: geometry pixels within 2 px
/// (Chebyshev) of a depth edge, a jump of more than 5% between neighbours
/// or a geometry/sky boundary ([`sao_truth::metrics::edge_mask`]), from
/// the node's linear depth `z` (row-major, `width` x `height`). Sky is never
/// in it.
pub fn edge_band(z: &[f32], width: u32, height: u32) -> Vec<bool> {
    let sky = |v: f32| sao_cpu::is_sky(f64::from(v));
    sao_truth::metrics::edge_mask(z, width, height, 0.05, 2, sky)
        .into_iter()
        .zip(z)
        .map(|(edge, &v)| edge && !sky(v))
        .collect()
}

/// Errors of one case, geometry pixels only (sky is masked out of every
/// figure). The truth is the ray-traced obscurance of the real geometry with
/// the reference falloff `(1 - t^2/r^2)^3` ([`sao_truth::Falloff::Reference`]).
#[derive(Clone, Debug, Serialize)]
pub struct Accuracy {
    /// RMSE against the ray-traced truth.
    pub rmse: f64,
    /// Signed mean error against it (negative: darker than the truth).
    pub bias: f64,
    /// Mean absolute error against it.
    pub mae: f64,
    /// 99th-percentile absolute error against it.
    pub p99: f64,
    /// Mean SSIM against it over geometry pixels (8-bit).
    pub ssim: f64,
    /// Mean FLIP against it over geometry pixels (8-bit grey).
    pub flip: f64,
    /// RMSE against it on geometry pixels within 2 px of depth edges (halos,
    /// silhouette lines, sky bleed).
    pub edge_rmse: f64,
    /// Geometry pixels in that edge band.
    pub edge_pixels: usize,
    /// Estimator noise: RMSE against the same estimator converged (2048
    /// stratified taps from mip 0, no blur), which is not the truth.
    pub noise_rmse: f64,
    /// Geometry pixels compared.
    pub pixels: usize,
}

/// One case and what happened to it.
#[derive(Clone, Debug, Serialize)]
pub struct CaseResult {
    /// The configuration.
    pub case: Case,
    /// World radius used.
    pub radius: f32,
    /// Times (absent if the case failed).
    pub timing: Option<Timing>,
    /// Errors (absent if not asked for or failed).
    pub accuracy: Option<Accuracy>,
    /// Reduced-resolution cases of the `reduced` group: RMSE against the same
    /// settings at full resolution, more than 3 px from depth edges.
    pub rmse_vs_full: Option<f64>,
    /// Fraction of pixels covered by geometry (not sky).
    pub coverage: f64,
    /// Why the case failed; the sweep goes on.
    pub error: Option<String>,
}

/// A scene of the sweep.
#[derive(Clone, Debug, Serialize)]
pub struct SceneInfo {
    /// Name or path given.
    pub name: String,
    /// Triangles (0 if it failed to load).
    pub triangles: usize,
    /// Its AO radius (world units).
    pub radius: f32,
    /// Median camera-space depth of its geometry pixels at the accuracy size.
    pub median_depth: f64,
    /// RMSE of the converged estimator against the truth at its own radius:
    /// what no number of taps can remove (the estimator's form, geometry
    /// hidden from the depth buffer).
    pub reference_gap_rmse: f64,
    /// Signed mean of the same difference.
    pub reference_gap_bias: f64,
    /// Fraction of the accuracy frame covered by geometry.
    pub coverage: f64,
    /// (RMSE, bias) against the truth of the truth restricted to occluders in
    /// the first depth layer: what any one-layer estimator can reach
    /// ([`sao_truth::LayeredVisibility`]).
    pub one_layer_ceiling: [f64; 2],
    /// The same for the first two layers (separation: the default
    /// `layer_separation`, 0.25 r).
    pub two_layer_ceiling: [f64; 2],
    /// Share of the truth's occlusion (geometry pixels) whose occluder is in
    /// the first layer, the second, hidden deeper, off screen.
    pub occlusion_shares: [f64; 4],
    /// Why it could not be used.
    pub error: Option<String>,
}

/// The whole sweep.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// Adapter, backend and driver.
    pub adapter: String,
    /// The host CPU and its core count (what a software adapter runs on).
    pub cpu: String,
    /// Seconds since the Unix epoch when the sweep started.
    pub unix_time_s: u64,
    /// What was asked.
    pub config: SweepConfig,
    /// How per-pass times were measured on this adapter.
    pub pass_source: String,
    /// The check behind it: whole-node wall ms, its timestamp sum, an empty
    /// submission's wall ms (medians), and whether the timestamps agree.
    pub timestamp_check: TimestampCheck,
    /// The scenes.
    pub scenes: Vec<SceneInfo>,
    /// Every case, in sweep order.
    pub cases: Vec<CaseResult>,
    /// The vertex AO group, per scene ([`crate::sweep::Sweep::run`] leaves it empty: fill
    /// it with [`crate::vertex_ao::run`]).
    pub vertex_ao: Vec<VertexAoResult>,
}

/// Are this adapter's timestamps real? Compared on the first timed case.
#[derive(Clone, Debug, Default, Serialize)]
pub struct TimestampCheck {
    /// Whole node in one submission, wall ms (median).
    pub wall_ms: f64,
    /// Sum of its per-pass timestamps, ms (median; 0 without timestamps).
    pub timestamp_ms: f64,
    /// An empty submission's wall ms (median): the submit-and-wait overhead.
    pub empty_submission_ms: f64,
    /// Timestamps within 20% of the wall time less that overhead.
    pub agree: bool,
}

// The vertex AO group.

/// One build step.
#[derive(Clone, Debug, Serialize)]
pub struct Build {
    /// Wall milliseconds.
    pub ms: f64,
    /// Bytes held by the result.
    pub bytes: usize,
    /// Elements or nodes built.
    pub count: usize,
}

/// The hierarchy against the exact sum on evenly spaced receivers, pass 1
/// accessibility (`1 - shadow`, clamped to [0, 1]).
#[derive(Clone, Debug, Serialize)]
pub struct HierarchyCheck {
    /// Receivers compared.
    pub receivers: usize,
    /// RMSE of hierarchical minus exact.
    pub rmse: f64,
    /// Largest absolute difference.
    pub max: f64,
    /// Mean of hierarchical minus exact.
    pub bias: f64,
    /// Mean tree nodes the hierarchical walk visits per receiver.
    pub mean_visits: f64,
    /// Wall ms of the exact `cpu::gather` on these receivers.
    pub exact_ms: f64,
    /// Wall ms of the hierarchical `cpu::gather` on them.
    pub hierarchical_ms: f64,
}

/// Wall times of whole computations (no warm-up run).
#[derive(Clone, Debug, Serialize)]
pub struct WallTime {
    /// Median ms.
    pub median_ms: f64,
    /// Fastest run, ms.
    pub min_ms: f64,
    /// Slowest run, ms.
    pub max_ms: f64,
    /// Runs timed.
    pub runs: usize,
}

/// One sum on one device.
#[derive(Clone, Debug, Serialize)]
pub struct Measurement {
    /// Which sum.
    pub sum: Sum,
    /// Where.
    pub device: Device,
    /// Estimated seconds of one computation, made before running it.
    pub estimate_s: Option<f64>,
    /// How the estimate was obtained.
    pub estimate_how: Option<String>,
    /// The estimate exceeded the limit: not run, `time` is absent.
    pub extrapolated: bool,
    /// Measured wall times (absent when extrapolated or failed).
    pub time: Option<WallTime>,
    /// Host bytes it holds: elements plus the tree it walks (the flat list
    /// for the exact sum).
    pub host_bytes: usize,
    /// GPU buffer bytes it allocates (0 on the CPU); see [`crate::vertex_ao::gpu_buffer_bytes`].
    pub device_bytes: usize,
    /// Mean accessibility of the last run (a sanity figure).
    pub mean_accessibility: Option<f64>,
    /// Why it could not be estimated or run.
    pub error: Option<String>,
}

/// One scene of the group.
#[derive(Clone, Debug, Serialize)]
pub struct VertexAoResult {
    /// Name or path given.
    pub scene: String,
    /// Triangles (0 if it failed to load).
    pub triangles: usize,
    /// `Elements::from_scene`: time, `elements.bytes()`, elements.
    pub elements: Option<Build>,
    /// `Tree::build`: time, `tree.bytes()`, nodes.
    pub tree: Option<Build>,
    /// `Tree::flat` (the exact sum's list): time, bytes, nodes.
    pub flat: Option<Build>,
    /// The hierarchy's error against the exact sum.
    pub check: Option<HierarchyCheck>,
    /// Hierarchical and exact on the CPU, then on the GPU.
    pub measurements: Vec<Measurement>,
    /// Why the scene could not be used; the group goes on.
    pub error: Option<String>,
}

// Labels and the frontier.

/// Pareto-optimal cases (no other case is both faster and more accurate),
/// by increasing time, among `cases` that have timing and accuracy.
pub fn frontier<'a>(cases: impl Iterator<Item = &'a CaseResult>) -> Vec<&'a CaseResult> {
    let mut v: Vec<&CaseResult> = cases
        .filter(|c| c.timing.is_some() && c.accuracy.is_some())
        .collect();
    v.sort_by(|a, b| time(a).total_cmp(&time(b)));
    let mut best = f64::INFINITY;
    v.into_iter()
        .filter(|c| {
            let e = rmse(c);
            let keep = e < best;
            best = best.min(e);
            keep
        })
        .collect()
}

/// Median whole-node ms of a timed case.
pub fn time(c: &CaseResult) -> f64 {
    c.timing.as_ref().map_or(f64::NAN, |t| t.total_ms)
}

/// RMSE against the ray-traced truth (reference falloff, geometry pixels)
/// of a scored case.
pub fn rmse(c: &CaseResult) -> f64 {
    c.accuracy.as_ref().map_or(f64::NAN, |a| a.rmse)
}

/// Signed mean error against the truth of a scored case.
pub fn bias(c: &CaseResult) -> f64 {
    c.accuracy.as_ref().map_or(f64::NAN, |a| a.bias)
}

/// Is `c` the default configuration (s = 11, blur, full resolution, the
/// calibrated constants)?
pub fn is_default(c: &CaseResult) -> bool {
    let d = sao::SaoSettings::default();
    let k = &c.case;
    k.samples == d.samples
        && k.blur == d.blur
        && k.resolution == d.resolution
        && k.pyramid
        && (k.blur_radius, k.blur_stride) == (d.blur_radius, d.blur_stride)
        && k.thickness == d.thickness
        && k.estimator == d.estimator
        && !k.authors
        && !k.bent_normals
}

/// A short label of the settings that vary in the sweep.
pub fn label(c: &CaseResult) -> String {
    let k = &c.case;
    let defaults = sao::SaoSettings::default();
    let mut s = format!("s={}", k.samples);
    if !k.blur {
        s += " no blur";
    } else if (k.blur_radius, k.blur_stride) != (defaults.blur_radius, defaults.blur_stride) {
        let _ = write!(s, " blur R{}x{}", k.blur_radius, k.blur_stride);
    }
    if !k.pyramid {
        s += " no pyramid";
    }
    match k.resolution {
        sao::Resolution::Full => {}
        sao::Resolution::Half => s += " half res",
        sao::Resolution::Quarter => s += " quarter res",
    }
    if k.bent_normals {
        s += " + bent normals";
    }
    if k.estimator == sao::Estimator::Horizon {
        s += " horizon";
    }
    if k.authors {
        s += " authors' constants";
    } else if k.estimator == defaults.estimator && k.thickness != defaults.thickness {
        match k.thickness {
            Some(t) => {
                let _ = write!(s, " thickness {t}r");
            }
            None => s += " thickness inf",
        }
    }
    s
}

/// Whether `c` is a point of the frontier named `group`: its own cases, and
/// for the accuracy-size frontier also the horizon estimator's (measured on
/// the same scenes and size).
pub fn on_frontier(group: &str, c: &CaseResult) -> bool {
    c.case.group == group || (group == "frontier" && c.case.group == "horizon")
}

/// The file name of a path-like scene name.
pub fn short(name: &str) -> &str {
    name.rsplit('/').next().unwrap_or(name)
}

/// File-name stem of a scene name or path: its file name up to the first
/// dot, every other non-alphanumeric character as `_`.
pub fn stem(name: &str) -> String {
    short(name)
        .split('.')
        .next()
        .unwrap_or(name)
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect()
}

/// The passes in the order the node records them (for tables and plots).
pub fn pass_order() -> Vec<&'static str> {
    SaoPass::ALL.iter().map(|p| p.label()).collect()
}
