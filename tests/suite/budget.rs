//! The time-budget controller against a fake GPU whose pass costs
//! follow a model other than the controller's own, with frame-to-frame noise.

use sao::{LADDER, Resolution, SaoBudget, SaoPass, SaoSettings, SaoTimings, SettingsError};

/// Per-pass costs of a made-up adapter at 1080p: sampling pays 3 taps of
/// overhead (the controller assumes 7.5), the upsample 1.5x the linear-depth pass
/// (it assumes 2x), and everything can be scaled (`load`).
struct FakeGpu {
    load: f64,
    frame: u32,
    /// ms of one blur pass at full resolution.
    blur: f64,
}

impl Default for FakeGpu {
    fn default() -> Self {
        Self {
            load: 1.0,
            frame: 0,
            blur: 2.5,
        }
    }
}

impl FakeGpu {
    fn cost(&self, resolution: Resolution, samples: u32, blur: bool) -> Vec<(SaoPass, f64)> {
        let area = 0.25f64.powi(resolution.level() as i32);
        let mut passes = vec![
            (SaoPass::LinearDepth, 2.0),
            (SaoPass::MipPyramid, 0.5),
            (SaoPass::Sampling, 0.9 * area * (3.0 + f64::from(samples))),
        ];
        if blur {
            passes.push((SaoPass::BlurHorizontal, self.blur * area));
            passes.push((SaoPass::BlurVertical, self.blur * area));
        }
        if resolution != Resolution::Full {
            passes.push((SaoPass::Upsample, 3.0));
        }
        passes.iter().map(|&(p, ms)| (p, ms * self.load)).collect()
    }

    fn total(&self, index: usize) -> f64 {
        let r = LADDER[index];
        self.cost(r.resolution, r.samples, r.blur)
            .iter()
            .map(|p| p.1)
            .sum()
    }

    /// One frame at `settings`: +-4 % deterministic noise per pass.
    fn run(&mut self, settings: &SaoSettings) -> SaoTimings {
        self.frame += 1;
        let passes = self
            .cost(settings.resolution, settings.samples, settings.blur)
            .into_iter()
            .enumerate()
            .map(|(i, (p, ms))| {
                let wobble = ((self.frame * 7 + i as u32 * 13) % 9) as f64 / 8.0 - 0.5;
                (p, ms * (1.0 + 0.08 * wobble))
            })
            .collect();
        SaoTimings {
            passes,
            ..Default::default()
        }
    }
}

fn index_of(budget: &SaoBudget) -> usize {
    LADDER.iter().position(|&r| r == budget.rung()).unwrap()
}

/// Runs `frames` frames; returns the rung index after each.
fn drive(budget: &mut SaoBudget, gpu: &mut FakeGpu, frames: usize) -> Vec<usize> {
    let base = SaoSettings::default();
    (0..frames)
        .map(|_| {
            let settings = budget.settings(&base);
            let t = gpu.run(&settings);
            budget.observe(&t);
            index_of(budget)
        })
        .collect()
}

#[test]
fn converges_within_a_few_frames_stays_under_budget_and_does_not_oscillate() {
    for budget_ms in [6.0, 8.0, 10.0, 14.0, 20.0, 25.0, 30.0, 45.0, 80.0] {
        let mut gpu = FakeGpu::default();
        let mut budget = SaoBudget::new(budget_ms, 1920, 1080).unwrap();
        let path = drive(&mut budget, &mut gpu, 300);
        // Converged: the rung at frame 15 is kept for the remaining frames.
        let settled = path[15];
        let changes = path[15..].windows(2).filter(|w| w[0] != w[1]).count();
        assert_eq!(changes, 0, "{budget_ms} ms: oscillates: {:?}", &path[..40]);
        let cost = gpu.total(settled);
        // Stated margin: once converged the (noise-free) cost is within the budget,
        // and single noisy frames within 4 % above it.
        let fits_cheapest = gpu.total(0) <= budget_ms;
        if fits_cheapest {
            assert!(
                cost <= budget_ms,
                "{budget_ms} ms: rung {settled} costs {cost}"
            );
        } else {
            assert_eq!(settled, 0, "nothing fits: the cheapest rung");
        }
        // It uses the budget: no rung that fits with 30 % to spare is skipped.
        let good = (0..LADDER.len())
            .rev()
            .find(|&i| gpu.total(i) <= 0.7 * budget_ms)
            .unwrap_or(0);
        assert!(
            settled >= good,
            "{budget_ms} ms: settled on rung {settled} ({cost:.2} ms) though rung {good} costs {:.2}",
            gpu.total(good)
        );
        println!("{budget_ms} ms -> {:?} ({cost:.2} ms)", LADDER[settled]);
    }
}

#[test]
fn heavier_frames_move_it_down_promptly_and_it_stays_there() {
    let mut gpu = FakeGpu::default();
    let mut budget = SaoBudget::new(20.0, 1920, 1080).unwrap();
    let before = drive(&mut budget, &mut gpu, 40)[39];
    gpu.load = 2.5;
    let after = drive(&mut budget, &mut gpu, 200);
    assert_ne!(after[10], before, "{before} -> {:?}", &after[..12]);
    assert!(gpu.total(after[10]) <= 20.0, "{:?}", &after[..12]);
    assert_eq!(after[10..].windows(2).filter(|w| w[0] != w[1]).count(), 0);
}

#[test]
fn wall_clock_totals_work_without_timestamps() {
    let mut gpu = FakeGpu::default();
    let mut budget = SaoBudget::new(12.0, 1920, 1080).unwrap();
    let base = SaoSettings::default();
    let mut path = Vec::new();
    for _ in 0..200 {
        let t = gpu.run(&budget.settings(&base));
        budget.observe_total_ms(t.total_ms());
        path.push(index_of(&budget));
    }
    // Totals alone move the model more slowly than per-pass times (every
    // term is scaled together): with the llvmpipe priors it settles at frame 21.
    assert_eq!(
        path[25..].windows(2).filter(|w| w[0] != w[1]).count(),
        0,
        "{path:?}"
    );
    assert!(gpu.total(path[25]) <= 12.0);
}

#[test]
fn bad_budgets_are_typed_errors_and_tiny_ones_give_the_cheapest_rung() {
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e-9] {
        match SaoBudget::new(bad, 1920, 1080) {
            Err(SettingsError::InvalidSetting { name, .. }) => assert_eq!(name, "budget_ms"),
            other => panic!("{bad}: {other:?}"),
        }
        assert!(SaoBudget::fallback(bad, 1920, 1080).is_err());
        let mut ok = SaoBudget::new(5.0, 1920, 1080).unwrap();
        assert!(ok.set_budget(bad).is_err());
        assert_eq!(ok.budget_ms(), 5.0, "a rejected budget leaves the old one");
    }
    let mut tiny = SaoBudget::new(0.01, 1920, 1080).unwrap();
    assert_eq!(tiny.rung(), LADDER[0]);
    let mut gpu = FakeGpu::default();
    assert!(drive(&mut tiny, &mut gpu, 30).iter().all(|&i| i == 0));
    // Garbage measurements are ignored, not trusted.
    let t = SaoTimings {
        passes: vec![(SaoPass::Sampling, f64::NAN), (SaoPass::LinearDepth, -3.0)],
        ..Default::default()
    };
    for _ in 0..10 {
        tiny.observe(&t);
        tiny.observe_total_ms(f64::NAN);
    }
    assert_eq!(tiny.rung(), LADDER[0]);
    // Zero-sized outputs are treated as one pixel.
    assert!(SaoBudget::new(1.0, 0, 0).is_ok());
}

#[test]
fn the_fallback_table_grows_with_the_budget_and_shrinks_with_the_size() {
    let index = |r| LADDER.iter().position(|&x| x == r).unwrap();
    let mut last = 0;
    for budget in [1.0, 10.0, 50.0, 100.0, 200.0, 400.0, 800.0, 2000.0] {
        let i = index(SaoBudget::fallback(budget, 1920, 1080).unwrap());
        assert!(i >= last, "{budget} ms gave a lower rung");
        last = i;
    }
    assert_eq!(last, LADDER.len() - 1);
    let small = index(SaoBudget::fallback(50.0, 640, 360).unwrap());
    let big = index(SaoBudget::fallback(50.0, 3840, 2160).unwrap());
    assert!(small > big);
    // Settings carry the rung and keep everything else.
    let b = SaoBudget::new(50.0, 1920, 1080).unwrap();
    let base = SaoSettings {
        radius: 2.5,
        spiral_turns: Some(7),
        ..Default::default()
    };
    let s = b.settings(&base);
    assert_eq!(
        (s.resolution, s.samples, s.blur),
        (b.rung().resolution, b.rung().samples, b.rung().blur)
    );
    assert_eq!((s.radius, s.spiral_turns), (2.5, None));
    assert!(s.validate().is_ok());
}

#[test]
fn the_choice_follows_the_adapter_not_a_fixed_order() {
    // Same budget, two adapters: where the blur is cheap the most accurate
    // rung that fits keeps it at full resolution; where it costs as much as
    // many taps (as on llvmpipe) the controller spends the time elsewhere. At
    // 18.5 ms the fake's full s = 11 with blur costs 15.7 ms with a cheap blur
    // (the next more accurate rung, full s = 16 with blur, 20.2 ms, does not
    // fit); with an 8 ms blur pass full s = 11 with blur costs 31.1 ms, and the
    // most accurate rung that fits is half resolution s = 24 (15.6 ms), more
    // accurate against the truth than full s = 11 without blur (15.1 ms).
    let settle = |blur: f64| {
        let mut gpu = FakeGpu {
            blur,
            ..FakeGpu::default()
        };
        let mut budget = SaoBudget::new(18.5, 1920, 1080).unwrap();
        let path = drive(&mut budget, &mut gpu, 100);
        let i = path[99];
        assert!(gpu.total(i) <= 18.5);
        LADDER[i]
    };
    let cheap = settle(0.3);
    let dear = settle(8.0);
    println!("cheap blur: {cheap:?}; expensive blur: {dear:?}");
    assert_eq!(cheap.resolution, Resolution::Full);
    assert!(cheap.blur, "cheap blur: {cheap:?}");
    assert_ne!(cheap, dear);
    assert!(
        !(dear.resolution == Resolution::Full && dear.blur),
        "expensive blur: {dear:?}"
    );
}

/// Like [`drive`], with the taps spread over a still view's history: the
/// camera is still for frames `still.0..still.1` (counted as the node
/// counts them) and moving otherwise. Returns (rung index, taps) of each
/// frame.
fn drive_with_history(
    budget: &mut SaoBudget,
    gpu: &mut FakeGpu,
    frames: usize,
    still: std::ops::Range<usize>,
    wall_clock: bool,
) -> Vec<(usize, u32)> {
    let base = SaoSettings {
        temporal: Some(32),
        ..Default::default()
    };
    let mut still_frames = 0u64;
    (0..frames)
        .map(|f| {
            let rung = index_of(budget);
            let settings = budget.settings_with_history(&base, still_frames);
            let t = gpu.run(&settings);
            if wall_clock {
                budget.observe_total_ms(t.total_ms());
            } else {
                budget.observe(&t);
            }
            // What the node's still_frames_if says before the next frame:
            // one more when it is still too, 0 when it moves.
            still_frames = if still.contains(&(f + 1)) && still.contains(&f) {
                still_frames + 1
            } else {
                0
            };
            (rung, settings.samples)
        })
        .collect()
}

#[test]
fn a_still_view_spreads_the_rungs_taps_over_its_history() {
    let base = SaoSettings {
        temporal: Some(32),
        ..Default::default()
    };
    // A budget whose rung has 24 taps.
    let mut budget = SaoBudget::new(1e6, 64, 36).unwrap();
    let s = budget.rung().samples;
    assert!(s >= 24, "{:?}", budget.rung());
    let taps: Vec<u32> = (0..12)
        .map(|still| budget.settings_with_history(&base, still).samples)
        .collect();
    // ceil(s / k), never below 3, never above s.
    for (k, &n) in taps.iter().enumerate() {
        let expected = s.div_ceil(k as u32 + 1).max(sao::MIN_STILL_SAMPLES);
        assert_eq!(n, expected, "still frame {k}: {taps:?}");
    }
    assert_eq!(taps[0], s);
    assert!(taps.windows(2).all(|w| w[1] <= w[0]), "{taps:?}");
    // The accumulated taps never fall below one frame of the rung's.
    let mut acc = 0.0;
    for (k, &n) in taps.iter().enumerate() {
        acc += f64::from(n);
        let mean_taps = acc / (k as f64 + 1.0);
        // Noise variance of the running mean, in units of one frame of s taps.
        let var: f64 = taps[..=k]
            .iter()
            .map(|&m| f64::from(s) / f64::from(m))
            .sum::<f64>()
            / ((k + 1) * (k + 1)) as f64;
        assert!(
            var <= 1.0 + 1e-9,
            "frame {k}: variance {var} x one frame of {s} (mean taps {mean_taps})"
        );
    }
    // The cap bounds the spreading: with a cap of 4 no frame gets fewer than s / 4.
    let capped = SaoSettings {
        temporal: Some(4),
        ..base
    };
    assert_eq!(
        budget.settings_with_history(&capped, 100).samples,
        s.div_ceil(4)
    );
    // Without temporal accumulation it is the rung's settings.
    let plain = SaoSettings::default();
    assert_eq!(
        budget.settings_with_history(&plain, 100),
        budget.settings(&plain)
    );
}

#[test]
fn spread_frames_neither_fool_the_cost_model_nor_move_the_ladder() {
    for wall_clock in [false, true] {
        for budget_ms in [10.0, 20.0, 45.0] {
            // The same adapter, once always moving, once still from frame 20 on.
            let (mut g1, mut g2) = (FakeGpu::default(), FakeGpu::default());
            let mut moving = SaoBudget::new(budget_ms, 1920, 1080).unwrap();
            let mut still = SaoBudget::new(budget_ms, 1920, 1080).unwrap();
            let a = drive_with_history(&mut moving, &mut g1, 200, 0..0, wall_clock);
            let b = drive_with_history(&mut still, &mut g2, 200, 20..200, wall_clock);
            let rungs = |v: &[(usize, u32)]| v.iter().map(|x| x.0).collect::<Vec<_>>();
            // The same rung at the end, and no change once settled.
            assert_eq!(
                a[199].0,
                b[199].0,
                "{budget_ms} ms, wall {wall_clock}: {:?}",
                rungs(&b)
            );
            assert_eq!(
                b[40..].windows(2).filter(|w| w[0].0 != w[1].0).count(),
                0,
                "{budget_ms} ms, wall {wall_clock}: the still view moves the ladder: {:?}",
                rungs(&b)
            );
            // The moving camera always ran the rung's taps, the still one
            // fewer at the end.
            assert!(
                a.iter().all(|&(i, n)| n == LADDER[i].samples),
                "{budget_ms} ms, wall {wall_clock}: a moving camera got spread taps: {:?}",
                &a[..20]
            );
            let full = LADDER[b[199].0].samples;
            assert!(
                b[199].1 < full || full <= sao::MIN_STILL_SAMPLES,
                "{:?}",
                &b[190..]
            );
            // The model predicts every rung as it does without spreading (to
            // the noise of the fake adapter's timings).
            for i in 0..LADDER.len() {
                let (p, q) = (moving.predicted_ms(i), still.predicted_ms(i));
                assert!(
                    (p - q).abs() <= 0.1 * p,
                    "{budget_ms} ms, wall {wall_clock}: rung {i} predicted {p:.3} moving, {q:.3} still"
                );
            }
            // Moving again: the rung's full taps on the first frame.
            let again = still.settings_with_history(
                &SaoSettings {
                    temporal: Some(32),
                    ..Default::default()
                },
                0,
            );
            assert_eq!(again.samples, full);
        }
    }
}
