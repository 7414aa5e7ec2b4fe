//! [`SaoBudget`]: quality chosen from measured cost. Each frame it hands out
//! settings (a rung of a ladder of sample count x resolution), reads back what
//! that frame cost, and predicts every other rung's cost from the per-pass
//! times with a small pass model, so it moves straight to the best rung that
//! fits instead of stepping one sample at a time.

use crate::{Resolution, SaoError, SaoPass, SaoSettings, SaoTimings};

/// One quality level the budget controller can pick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BudgetRung {
    /// Where sampling and the blur run.
    pub resolution: Resolution,
    /// Taps per pixel.
    pub samples: u32,
}

const fn rung(resolution: Resolution, samples: u32) -> BudgetRung {
    BudgetRung {
        resolution,
        samples,
    }
}

/// The rungs, cheapest first, each more accurate than the one before: the
/// Pareto frontier of error against time measured by the sweep
/// (`cargo bench --bench sweep -- --groups frontier --scenes courtyard,box_on_plane`,
/// RMSE against the converged screen-space reference at 640x360). Dominated
/// settings (slower and less accurate than another) are left out.
pub const LADDER: [BudgetRung; 8] = [
    rung(Resolution::Quarter, 6),
    rung(Resolution::Quarter, 11),
    rung(Resolution::Half, 6),
    rung(Resolution::Half, 11),
    rung(Resolution::Full, 6),
    rung(Resolution::Full, 11),
    rung(Resolution::Full, 20),
    rung(Resolution::Full, 40),
];

/// Per-pixel overhead of the sampling pass in units of one tap (fetch the
/// tile, rebuild the normal, store): its time goes as `(OVERHEAD + s)`.
/// llvmpipe measures about 17 (the ladder timings: 12.9 ms a tap at 1080p);
/// a smaller value over-predicts what more taps cost, so moves up are
/// cautious; a move down may land a rung too high, which the next
/// measurements correct.
const SAMPLING_OVERHEAD_TAPS: f64 = 6.0;
/// The upsample's cost relative to the linear-depth pass (both one thread per
/// full-resolution pixel; the upsample reads five texels instead of one).
const UPSAMPLE_PER_LINEAR_DEPTH: f64 = 2.0;
/// Weight of a new frame in the running mean of each pass's time.
const SMOOTHING: f64 = 0.3;
/// Frames measured at a rung before it is judged (the first after a change
/// may include allocation).
const SETTLE_FRAMES: u32 = 3;
/// Move up only when the predicted cost is at most this fraction of the budget.
pub const UP_FRACTION: f64 = 0.8;
/// Move down when the smoothed cost exceeds the budget; go to a rung predicted
/// at most this fraction of it.
pub const DOWN_FRACTION: f64 = 0.9;
/// Frames spent below a learnt ceiling before it is lifted by one rung.
pub const CEILING_FRAMES: u32 = 600;
/// Budgets below this many milliseconds are rejected as absurd.
pub const MIN_BUDGET_MS: f64 = 0.01;

/// Milliseconds per megapixel of each rung of [`LADDER`], used before any
/// measurement and by [`SaoBudget::fallback`] when the adapter has no
/// timestamps: whole node, wall clock, medians of 7 runs on llvmpipe (LLVM
/// 15.0.6, Mesa 22.3.6, 2-core AMD EPYC) at 1920x1080 on the courtyard, by
/// `cargo bench --bench timings -- --ladder`. Real GPUs are one to two orders
/// of magnitude faster, so the table is deliberately conservative: feed
/// measured times whenever there are any.
pub const FALLBACK_MS_PER_MEGAPIXEL: [f64; 8] =
    [48.8, 50.5, 103.0, 108.8, 292.5, 322.7, 374.8, 503.8];

/// Keeps the node's GPU time under a budget by choosing [`BudgetRung`]s.
///
/// ```
/// # use sao::{SaoBudget, SaoSettings};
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
    /// Smoothed ms per pass at the current rung (index = `SaoPass as usize`).
    passes: [Option<f64>; 6],
    frames_here: u32,
    /// Lowest rung index found over budget by measurement: never predicted
    /// back into (no oscillation), until the budget or the size changes.
    ceiling: usize,
}

impl SaoBudget {
    /// A controller for `budget_ms` milliseconds of GPU time at a
    /// `width` x `height` output. The first rung comes from
    /// [`FALLBACK_MS_PER_MEGAPIXEL`]. `budget_ms` must be finite and at
    /// least [`MIN_BUDGET_MS`]; a budget smaller than the cheapest rung needs
    /// is valid and gives the cheapest rung.
    pub fn new(budget_ms: f64, width: u32, height: u32) -> Result<Self, SaoError> {
        Self::check(budget_ms)?;
        let pixels = f64::from(width.max(1)) * f64::from(height.max(1));
        Ok(Self {
            budget_ms,
            pixels,
            current: Self::fallback_index(budget_ms, pixels),
            passes: [None; 6],
            frames_here: 0,
            ceiling: LADDER.len(),
        })
    }

    fn check(budget_ms: f64) -> Result<(), SaoError> {
        if budget_ms.is_finite() && budget_ms >= MIN_BUDGET_MS {
            Ok(())
        } else {
            Err(SaoError::InvalidSetting {
                name: "budget_ms",
                value: budget_ms,
                valid: "finite and >= 0.01 ms",
            })
        }
    }

    fn fallback_index(budget_ms: f64, pixels: f64) -> usize {
        let mp = pixels / 1e6;
        (0..LADDER.len())
            .rev()
            .find(|&i| FALLBACK_MS_PER_MEGAPIXEL[i] * mp <= budget_ms * DOWN_FRACTION)
            .unwrap_or(0)
    }

    /// The rung the table gives for a budget at a size, without measuring
    /// (adapters without timestamps). Same validation as [`Self::new`].
    pub fn fallback(budget_ms: f64, width: u32, height: u32) -> Result<BudgetRung, SaoError> {
        Self::check(budget_ms)?;
        let pixels = f64::from(width.max(1)) * f64::from(height.max(1));
        Ok(LADDER[Self::fallback_index(budget_ms, pixels)])
    }

    /// Changes the budget (keeps what was measured, forgets the ceiling).
    pub fn set_budget(&mut self, budget_ms: f64) -> Result<(), SaoError> {
        Self::check(budget_ms)?;
        self.budget_ms = budget_ms;
        self.ceiling = LADDER.len();
        if self.measured_ms().is_none() {
            self.current = Self::fallback_index(budget_ms, self.pixels);
        }
        Ok(())
    }

    /// Changes the output size: predictions restart from the table.
    pub fn resize(&mut self, width: u32, height: u32) {
        let pixels = f64::from(width.max(1)) * f64::from(height.max(1));
        *self = Self {
            budget_ms: self.budget_ms,
            pixels,
            current: Self::fallback_index(self.budget_ms, pixels),
            passes: [None; 6],
            frames_here: 0,
            ceiling: LADDER.len(),
        };
    }

    /// The budget, milliseconds.
    pub fn budget_ms(&self) -> f64 {
        self.budget_ms
    }

    /// The rung the next frame runs.
    pub fn rung(&self) -> BudgetRung {
        LADDER[self.current]
    }

    /// `base` with the current rung's resolution and sample count (spiral
    /// turns follow the sample count).
    pub fn settings(&self, base: &SaoSettings) -> SaoSettings {
        let r = self.rung();
        SaoSettings {
            resolution: r.resolution,
            samples: r.samples,
            spiral_turns: None,
            ..*base
        }
    }

    /// The smoothed time of the current rung, ms (`None` before a measurement).
    pub fn measured_ms(&self) -> Option<f64> {
        let total: f64 = self.passes.iter().flatten().sum();
        self.passes.iter().any(Option::is_some).then_some(total)
    }

    /// The predicted cost of `LADDER[index]`, ms, from the current rung's
    /// measured passes; `None` before any measurement.
    pub fn predicted_ms(&self, index: usize) -> Option<f64> {
        self.measured_ms()?;
        let ms = |p: SaoPass| self.passes[p as usize].unwrap_or(0.0);
        let (from, to) = (LADDER[self.current], LADDER[index]);
        let area = |r: BudgetRung| 0.25f64.powi(r.resolution.level() as i32);
        let work = area(to) / area(from);
        let taps = (SAMPLING_OVERHEAD_TAPS + f64::from(to.samples))
            / (SAMPLING_OVERHEAD_TAPS + f64::from(from.samples));
        let upsample = match (from.resolution, to.resolution) {
            (_, Resolution::Full) => 0.0,
            (Resolution::Full, _) => UPSAMPLE_PER_LINEAR_DEPTH * ms(SaoPass::LinearDepth),
            _ => ms(SaoPass::Upsample),
        };
        Some(
            ms(SaoPass::LinearDepth)
                + ms(SaoPass::MipPyramid)
                + ms(SaoPass::Sampling) * work * taps
                + (ms(SaoPass::BlurHorizontal) + ms(SaoPass::BlurVertical)) * work
                + upsample,
        )
    }

    /// Feeds the per-pass GPU times of a frame rendered with
    /// [`Self::settings`] ([`crate::SaoNode::read_timings`]); returns true if
    /// the rung changed for the next frame.
    pub fn observe(&mut self, timings: &SaoTimings) -> bool {
        let mut frame = [None; 6];
        for &(pass, ms) in &timings.passes {
            if ms.is_finite() && ms >= 0.0 {
                frame[pass as usize] = Some(ms);
            }
        }
        self.absorb(frame)
    }

    /// Feeds a frame's total time from any other clock (e.g. the wall time
    /// of its submission) when there are no timestamps. It is split over the
    /// passes as the table's rungs split theirs, so predictions are coarser.
    pub fn observe_total_ms(&mut self, total_ms: f64) -> bool {
        if !total_ms.is_finite() || total_ms < 0.0 {
            return false;
        }
        // Typical split at full resolution (llvmpipe, 1080p, s = 11):
        // linear depth 4%, pyramid 1%, sampling 51%, blurs 22% each; reduced
        // levels shrink sampling and blurs by the area and add the upsample.
        let r = self.rung();
        let area = 0.25f64.powi(r.resolution.level() as i32);
        let taps =
            (SAMPLING_OVERHEAD_TAPS + f64::from(r.samples)) / (SAMPLING_OVERHEAD_TAPS + 11.0);
        let upsample = if r.resolution == Resolution::Full {
            0.0
        } else {
            0.08
        };
        let shares = [
            0.04,
            0.01,
            0.51 * area * taps,
            0.22 * area,
            0.22 * area,
            upsample,
        ];
        let sum: f64 = shares.iter().sum();
        self.absorb(shares.map(|s| Some(total_ms * s / sum)))
    }

    fn absorb(&mut self, frame: [Option<f64>; 6]) -> bool {
        for (smoothed, new) in self.passes.iter_mut().zip(frame) {
            *smoothed = match (*smoothed, new) {
                (Some(old), Some(new)) => Some(old + SMOOTHING * (new - old)),
                (None, new) => new,
                (old, None) => old,
            };
        }
        self.frames_here += 1;
        if self.frames_here < SETTLE_FRAMES {
            return false;
        }
        // A ceiling learnt long ago may no longer hold (the scene changed):
        // allow one more try of the rung above every CEILING_FRAMES frames.
        if self.frames_here.is_multiple_of(CEILING_FRAMES) && self.ceiling < LADDER.len() {
            self.ceiling += 1;
        }
        let measured = self.measured_ms().unwrap_or(0.0);
        let next = if measured > self.budget_ms {
            // Over budget: remember it, and go to the best rung predicted to fit well.
            self.ceiling = self.ceiling.min(self.current);
            (0..self.current)
                .rev()
                .find(|&i| self.fits(i, DOWN_FRACTION))
                .unwrap_or(0)
        } else {
            (self.current + 1..self.ceiling)
                .rev()
                .find(|&i| self.fits(i, UP_FRACTION))
                .unwrap_or(self.current)
        };
        if next == self.current {
            return false;
        }
        self.current = next;
        self.passes = [None; 6];
        self.frames_here = 0;
        true
    }

    fn fits(&self, index: usize, fraction: f64) -> bool {
        self.predicted_ms(index)
            .is_some_and(|ms| ms <= self.budget_ms * fraction)
    }
}
