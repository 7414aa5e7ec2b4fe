//! [`SaoBudget`]: quality chosen from measured cost. Each frame it hands out
//! settings (a rung of [`LADDER`]: resolution, sample count, blur on or off),
//! reads back what the frame cost, refines a small per-pass cost model of the
//! adapter, and predicts every rung's cost from it, so it moves straight to
//! the most accurate rung that fits instead of stepping one sample at a time.
//! The rungs' accuracy is the adapter-independent half of the frontier
//! (measured once by the sweep); their cost is the adapter-dependent half
//! (measured here, every frame).

use crate::{Resolution, SaoPass, SaoSettings, SaoTimings, SettingsError};

/// One configuration the budget controller can pick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BudgetRung {
    /// Where sampling and the blur run.
    pub resolution: Resolution,
    /// Taps per pixel.
    pub samples: u32,
    /// Bilateral blur on (with the base settings' radius and stride).
    pub blur: bool,
    /// Mean RMSE against the ray-traced truth over the six sweep scenes at
    /// 640x360 (what the ladder is ordered by).
    pub rmse: f32,
}

const fn rung(resolution: Resolution, samples: u32, blur: bool, rmse: f32) -> BudgetRung {
    BudgetRung {
        resolution,
        samples,
        blur,
        rmse,
    }
}

/// The rungs, least accurate first, by their mean RMSE against the
/// ray-traced truth (reference falloff, geometry pixels) over the sweep's six
/// scenes (courtyard, box_on_plane, the medical body, the Japanese garden,
/// Sponza's curtains, dragon_res3) at 640x360 with the calibrated constants
/// and blur R = 2 x stride 1: `cargo bench --bench sweep -- --out docs/sweep`
/// (2026-12-15, docs/sweep/sweep.json; `tests/suite/ladder.rs` recomputes them from
/// that file). Settings whose mean differs from a listed one by less than the
/// truth's own noise (about 1e-4 here) are left out. Which of them is cheapest
/// for its accuracy depends on the adapter (on llvmpipe one blur pass costs
/// about 3.1 taps); the controller measures that and picks the most accurate
/// rung predicted to fit.
pub const LADDER: [BudgetRung; 17] = [
    rung(Resolution::Quarter, 5, true, 0.1130),
    rung(Resolution::Quarter, 11, true, 0.1069),
    rung(Resolution::Quarter, 24, true, 0.1041),
    rung(Resolution::Half, 5, true, 0.0980),
    rung(Resolution::Full, 8, false, 0.0968),
    rung(Resolution::Half, 8, true, 0.0948),
    rung(Resolution::Half, 11, true, 0.0939),
    rung(Resolution::Full, 11, false, 0.0932),
    rung(Resolution::Half, 24, true, 0.0923),
    rung(Resolution::Full, 16, false, 0.0906),
    rung(Resolution::Full, 8, true, 0.0880),
    rung(Resolution::Full, 11, true, 0.0876),
    rung(Resolution::Full, 16, true, 0.0873),
    rung(Resolution::Full, 32, false, 0.0868),
    rung(Resolution::Full, 24, true, 0.0866),
    rung(Resolution::Full, 48, false, 0.0861),
    rung(Resolution::Full, 64, false, 0.0858),
];

/// Per-pixel overhead of the sampling pass in units of one tap (load the
/// quad's depths, rebuild the normals, store): its time goes as
/// `(OVERHEAD + s)`. Measured on llvmpipe at 1080p (`cargo bench --bench
/// timings -- --runs 9 --samples 1|11|21`: 106.3, 226.1, 356.5 ms, 12.5 ms a
/// tap): 7.5.
const SAMPLING_OVERHEAD_TAPS: f64 = 7.5;

/// The cost model before any measurement, per megapixel of output: measured
/// on llvmpipe (LLVM 15.0.6, Mesa 22.3.6, 2-core AMD EPYC), courtyard at
/// 1920x1080, by `cargo bench --bench timings -- --runs 9` and
/// `-- --resolution half`: linear depth 16.7 ms, pyramid 5.5 ms, sampling
/// 226.1 ms at s = 11, one blur pass 38.3 ms, upsample 39.4 ms. Real GPUs are
/// one to two orders of magnitude faster, so without measurements the
/// controller is deliberately conservative: feed it measured times.
pub const PRIOR_MS_PER_MEGAPIXEL: PriorCosts = PriorCosts {
    linear_depth: 8.0,
    pyramid: 2.7,
    tap: 6.0,
    blur_pass_per_tap: 3.1,
    upsample_per_linear_depth: 2.4,
};

/// The controller's cost model (see [`PRIOR_MS_PER_MEGAPIXEL`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PriorCosts {
    /// Linear-depth pass, ms per megapixel.
    pub linear_depth: f64,
    /// Pyramid pass, ms per megapixel.
    pub pyramid: f64,
    /// Sampling pass per unit of `(overhead + s)` at full resolution, ms per megapixel.
    pub tap: f64,
    /// One blur pass in units of `tap` (same working area).
    pub blur_pass_per_tap: f64,
    /// The upsample in units of the linear-depth pass.
    pub upsample_per_linear_depth: f64,
}

/// Weight of a new frame in the running means.
const SMOOTHING: f64 = 0.3;
/// Frames measured at a rung before it is judged (the first after a change
/// may include allocation).
const SETTLE_FRAMES: u32 = 3;
/// Move up only to a rung predicted at most this fraction of the budget.
const UP_FRACTION: f64 = 0.8;
/// Over budget: move to the best rung predicted at most this fraction of it.
const DOWN_FRACTION: f64 = 0.9;
/// A rung measured over budget is not chosen again for this many frames.
const RETRY_FRAMES: u32 = 600;
/// Budgets below this many milliseconds are rejected as absurd.
const MIN_BUDGET_MS: f64 = 0.01;
/// The fewest taps a frame spread over a still view's history gets.
pub const MIN_STILL_SAMPLES: u32 = 3;

/// The learnt model, in ms at the current output size. Each term starts from
/// the prior and is replaced by its first measurement, then smoothed.
#[derive(Clone, Copy, Debug)]
struct Model {
    linear: Term,
    pyramid: Term,
    /// Sampling ms per unit of (overhead + s) at full resolution.
    tap: Term,
    blur_per_tap: Term,
    upsample_per_linear: Term,
}

/// A model term: its value and whether it has been measured yet.
#[derive(Clone, Copy, Debug)]
struct Term {
    value: f64,
    measured: bool,
}

impl Term {
    fn prior(value: f64) -> Self {
        Self {
            value,
            measured: false,
        }
    }

    /// Takes a measurement: the first replaces the prior, later ones are smoothed.
    fn observe(&mut self, new: f64) {
        if !new.is_finite() || new < 0.0 {
            return;
        }
        if self.measured {
            self.value += SMOOTHING * (new - self.value);
        } else {
            self.value = new;
            self.measured = true;
        }
    }
}

impl Model {
    fn prior(pixels: f64) -> Self {
        let p = PRIOR_MS_PER_MEGAPIXEL;
        let mp = pixels / 1e6;
        Self {
            linear: Term::prior(p.linear_depth * mp),
            pyramid: Term::prior(p.pyramid * mp),
            tap: Term::prior(p.tap * mp),
            blur_per_tap: Term::prior(p.blur_pass_per_tap),
            upsample_per_linear: Term::prior(p.upsample_per_linear_depth),
        }
    }

    fn predict(&self, r: &BudgetRung) -> f64 {
        let area = area(r.resolution);
        let (linear, tap) = (self.linear.value, self.tap.value);
        let sampling = tap * area * (SAMPLING_OVERHEAD_TAPS + f64::from(r.samples));
        let blur = if r.blur {
            2.0 * self.blur_per_tap.value * tap * area
        } else {
            0.0
        };
        let upsample = if r.resolution == Resolution::Full {
            0.0
        } else {
            self.upsample_per_linear.value * linear
        };
        linear + self.pyramid.value + sampling + blur + upsample
    }

    /// Multiplies the size-dependent terms by `k`.
    fn scale(&mut self, k: f64) {
        for t in [&mut self.linear, &mut self.pyramid, &mut self.tap] {
            t.value *= k;
        }
    }
}

fn area(resolution: Resolution) -> f64 {
    0.25f64.powi(resolution.level() as i32)
}

/// Keeps the node's GPU time under a budget by choosing [`BudgetRung`]s.
///
/// After 3 frames at a rung it judges the smoothed total: over the budget, it
/// moves to the most accurate rung predicted at <= 90% of it and does not
/// retry the one that was over for 600 frames; under, it moves up only to a
/// rung predicted at <= 80%. Budgets must be finite and >= 0.01 ms.
///
/// ```
/// # use sao_core::{SaoBudget, SaoSettings};
/// let mut budget = SaoBudget::new(4.0, 1920, 1080).unwrap(); // 4 ms
/// let base = SaoSettings { radius: 1.5, ..Default::default() };
/// let settings = budget.settings(&base); // this frame's settings
/// // ... prepare / encode / submit with `settings`, then, with timestamps:
/// // budget.observe(&node.read_timings(&device)?.unwrap());
/// # let _ = settings;
/// ```
#[derive(Clone, Debug)]
pub struct SaoBudget {
    budget_ms: f64,
    pixels: f64,
    current: usize,
    model: Model,
    /// Smoothed total of the current rung (None until measured there).
    measured: Option<f64>,
    frames_here: u32,
    /// Frames until each rung may be chosen again after it was measured over budget.
    retry: [u32; LADDER.len()],
    /// The taps [`Self::settings_with_history`] handed out for the frame the
    /// next `observe` measures, when fewer than the rung's.
    spread: Option<u32>,
}

impl SaoBudget {
    /// A controller for `budget_ms` milliseconds of GPU time at a
    /// `width` x `height` output; the first rung comes from the prior model.
    /// `budget_ms` must be finite and at least 0.01 ms; a budget
    /// smaller than the cheapest rung needs is valid and gives the cheapest.
    pub fn new(budget_ms: f64, width: u32, height: u32) -> Result<Self, SettingsError> {
        Self::check(budget_ms)?;
        let pixels = f64::from(width.max(1)) * f64::from(height.max(1));
        let mut b = Self {
            budget_ms,
            pixels,
            current: 0,
            model: Model::prior(pixels),
            measured: None,
            frames_here: 0,
            retry: [0; LADDER.len()],
            spread: None,
        };
        b.current = b.best_fitting(DOWN_FRACTION).unwrap_or(0);
        Ok(b)
    }

    fn check(budget_ms: f64) -> Result<(), SettingsError> {
        if budget_ms.is_finite() && budget_ms >= MIN_BUDGET_MS {
            Ok(())
        } else {
            Err(SettingsError::InvalidSetting {
                name: "budget_ms",
                value: budget_ms,
                valid: "finite and >= 0.01 ms",
            })
        }
    }

    /// The rung the prior model gives for a budget at a size, without
    /// measuring (adapters without timestamps). Same validation as [`Self::new`].
    pub fn fallback(budget_ms: f64, width: u32, height: u32) -> Result<BudgetRung, SettingsError> {
        Self::new(budget_ms, width, height).map(|b| b.rung())
    }

    /// Changes the budget (keeps the model, forgets which rungs were over).
    pub fn set_budget(&mut self, budget_ms: f64) -> Result<(), SettingsError> {
        Self::check(budget_ms)?;
        self.budget_ms = budget_ms;
        self.retry = [0; LADDER.len()];
        if self.measured.is_none() {
            self.current = self.best_fitting(DOWN_FRACTION).unwrap_or(0);
        }
        Ok(())
    }

    /// Changes the output size: the model scales with the pixel count and
    /// the rung is chosen again from it.
    pub fn resize(&mut self, width: u32, height: u32) {
        self.spread = None;
        let pixels = f64::from(width.max(1)) * f64::from(height.max(1));
        self.model.scale(pixels / self.pixels);
        self.pixels = pixels;
        self.measured = None;
        self.frames_here = 0;
        self.retry = [0; LADDER.len()];
        self.current = self.best_fitting(DOWN_FRACTION).unwrap_or(0);
    }

    /// The budget, milliseconds.
    pub fn budget_ms(&self) -> f64 {
        self.budget_ms
    }

    /// The rung the next frame runs.
    pub fn rung(&self) -> BudgetRung {
        LADDER[self.current]
    }

    /// `base` with the current rung's resolution, sample count and blur
    /// switch (spiral turns follow the sample count; blur radius and stride
    /// stay the base's).
    pub fn settings(&self, base: &SaoSettings) -> SaoSettings {
        let r = self.rung();
        SaoSettings {
            resolution: r.resolution,
            samples: r.samples,
            spiral_turns: None,
            blur: r.blur,
            ..*base
        }
    }

    /// [`Self::settings`] with the rung's taps spread over a still view's
    /// temporal history. `still_frames` is this frame's count of still
    /// frames, `sao::SaoNode::still_frames_if` with this frame's camera
    /// before its `prepare` (0 when the camera moved, on the first frame and
    /// after a reset). When `base.temporal` is `Some(cap)` the frame gets
    /// [`Self::spread_samples`]`(s, cap, still_frames)` taps, s the rung's:
    /// `ceil(s / min(still_frames + 1, cap))`, at least
    /// [`MIN_STILL_SAMPLES`], at most s. Without temporal accumulation, and
    /// on a frame whose camera moved, it is [`Self::settings`]. Stillness is
    /// the camera's: objects that move under a still camera get the spread
    /// taps where they uncover the background.
    ///
    /// Call [`Self::observe`] (or [`Self::observe_total_ms`]) for the frame
    /// before asking for the next frame's settings: the spread is recorded
    /// for that one measurement.
    ///
    /// The history keeps accumulating across these sample counts (the node
    /// resets it only for settings that change what is estimated), so the
    /// accumulated taps never fall below the rung's: after k still frames
    /// the running mean holds about `s (1 + 1/2 + ... + 1/k)` taps, and its
    /// noise variance, `(k + 1) / 2k` of one frame of s taps, stays below
    /// it; past the cap the exponential average holds about `2 cap - 1`
    /// frames. A still view costs less per frame while it converges.
    ///
    /// [`Self::observe`] accounts the thinner frame's sampling time by the
    /// taps it ran and judges the rung by its predicted full cost (the cost
    /// when the camera moves again), so a still view never moves the ladder.
    pub fn settings_with_history(&mut self, base: &SaoSettings, still_frames: u64) -> SaoSettings {
        let full = self.settings(base);
        let s = full.samples;
        let spread = base
            .temporal
            .map(|cap| Self::spread_samples(s, cap, still_frames));
        self.spread = spread.filter(|&n| n < s);
        SaoSettings {
            samples: self.spread.unwrap_or(s),
            ..full
        }
    }

    /// The taps [`Self::settings_with_history`] gives the frame after
    /// `still_frames` still ones, for `samples` taps a frame and a history
    /// cap of `cap` frames: `ceil(samples / min(still_frames + 1, cap))`,
    /// at least [`MIN_STILL_SAMPLES`] (or `samples` if fewer), at most
    /// `samples`. For 24 taps and a cap of 32: 24, 12, 8, 6, 5, 4, 4, 3, 3, ...
    pub fn spread_samples(samples: u32, cap: u32, still_frames: u64) -> u32 {
        let k = still_frames.saturating_add(1).min(u64::from(cap.max(1)));
        let per_frame = u64::from(samples).div_ceil(k);
        per_frame.clamp(
            u64::from(MIN_STILL_SAMPLES.min(samples)),
            u64::from(samples),
        ) as u32
    }

    /// The rung the frame being measured ran (the current one, with the taps
    /// [`Self::settings_with_history`] handed out) and whether its taps were
    /// spread; the spread is used up.
    fn take_ran(&mut self) -> (BudgetRung, bool) {
        let spread = self.spread.take();
        let ran = BudgetRung {
            samples: spread.unwrap_or(self.rung().samples),
            ..self.rung()
        };
        (ran, spread.is_some())
    }

    /// The smoothed time of the current rung, ms (`None` before a measurement
    /// there). Frames with their taps spread over a still view's history
    /// count as their measured time plus the predicted cost of the taps
    /// they left out (see [`Self::settings_with_history`]).
    pub fn measured_ms(&self) -> Option<f64> {
        self.measured
    }

    /// The model's predicted cost of `LADDER[index]`, ms.
    pub fn predicted_ms(&self, index: usize) -> f64 {
        self.model.predict(&LADDER[index.min(LADDER.len() - 1)])
    }

    /// Feeds the per-pass GPU times of a frame rendered with
    /// [`Self::settings`] or [`Self::settings_with_history`]
    /// (`sao::SaoNode::read_timings`); returns true if
    /// the rung changed for the next frame. Non-finite or negative times are
    /// ignored.
    pub fn observe(&mut self, timings: &SaoTimings) -> bool {
        let ms = |p: SaoPass| {
            timings
                .passes
                .iter()
                .find(|(q, v)| *q == p && v.is_finite() && *v >= 0.0)
                .map(|x| x.1)
        };
        let (r, spread) = self.take_ran();
        let (Some(linear), Some(sampling)) = (ms(SaoPass::LinearDepth), ms(SaoPass::Sampling))
        else {
            return false;
        };
        let m = &mut self.model;
        m.linear.observe(linear);
        m.pyramid.observe(ms(SaoPass::MipPyramid).unwrap_or(0.0));
        let units = area(r.resolution) * (SAMPLING_OVERHEAD_TAPS + f64::from(r.samples));
        // A frame with its taps spread over the history teaches the blur,
        // upsample and fixed terms but not the tap term: the model's
        // per-tap split is approximate (its overhead is fixed), and the
        // rung it must predict is the full one.
        let tap = if spread {
            m.tap.value
        } else {
            let tap = sampling / units;
            m.tap.observe(tap);
            tap
        };
        if let (true, Some(h), Some(v)) = (
            r.blur,
            ms(SaoPass::BlurHorizontal),
            ms(SaoPass::BlurVertical),
        ) && tap > 0.0
        {
            m.blur_per_tap
                .observe(0.5 * (h + v) / (tap * area(r.resolution)));
        }
        if let Some(up) = ms(SaoPass::Upsample)
            && linear > 0.0
        {
            m.upsample_per_linear.observe(up / linear);
        }
        let total: f64 = timings
            .passes
            .iter()
            .filter(|p| p.1.is_finite() && p.1 >= 0.0)
            .map(|p| p.1)
            .sum();
        self.judge(total, &r, spread)
    }

    /// Feeds a frame's total time from any other clock (e.g. the wall time
    /// of its submission) when there are no timestamps: the whole model is
    /// scaled toward it, keeping the prior's split between passes.
    pub fn observe_total_ms(&mut self, total_ms: f64) -> bool {
        if !total_ms.is_finite() || total_ms < 0.0 {
            return false;
        }
        let (ran, spread) = self.take_ran();
        let predicted = self.model.predict(&ran);
        // Spread frames do not rescale the model: its split between taps and
        // fixed passes is approximate, and the rung it must predict is the
        // full one (as `observe` keeps their taps out of the tap term).
        if predicted > 0.0 && !spread {
            // The first total replaces the prior's scale; later ones are smoothed.
            let k = total_ms / predicted;
            let step = if self.model.tap.measured {
                SMOOTHING
            } else {
                1.0
            };
            self.model.scale(1.0 + step * (k - 1.0));
            self.model.tap.measured = true;
        }
        self.judge(total_ms, &ran, spread)
    }

    /// The most accurate allowed rung predicted within `fraction` of the budget.
    fn best_fitting(&self, fraction: f64) -> Option<usize> {
        (0..LADDER.len())
            .rev()
            .find(|&i| self.retry[i] == 0 && self.predicted_ms(i) <= self.budget_ms * fraction)
    }

    /// Judges the current rung by a frame of `total` ms that ran `ran`: a
    /// frame with its taps spread over the history by what the rung costs in
    /// full, on the model it just refined.
    fn judge(&mut self, total: f64, ran: &BudgetRung, spread: bool) -> bool {
        let total = if spread {
            total + self.model.predict(&self.rung()) - self.model.predict(ran)
        } else {
            total
        };
        for r in &mut self.retry {
            *r = r.saturating_sub(1);
        }
        let smoothed = match self.measured {
            Some(m) => m + SMOOTHING * (total - m),
            None => total,
        };
        self.measured = Some(smoothed);
        self.frames_here += 1;
        if self.frames_here < SETTLE_FRAMES {
            return false;
        }
        let next = if smoothed > self.budget_ms {
            self.retry[self.current] = RETRY_FRAMES;
            self.best_fitting(DOWN_FRACTION).unwrap_or(0)
        } else {
            self.best_fitting(UP_FRACTION)
                .filter(|&i| i > self.current)
                .unwrap_or(self.current)
        };
        if next == self.current {
            return false;
        }
        self.current = next;
        self.measured = None;
        self.frames_here = 0;
        true
    }
}
