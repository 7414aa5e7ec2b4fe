//! Reading GPU timings never waits for the GPU: `SaoNode::read_timings` and
//! `GpuTimer::try_read` return the latest frame the GPU has finished (a
//! frame or two late), and a ring of readback buffers keeps frames in flight
//! without a stall (frames beyond it are dropped, never waited for).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::common::gpu;
use sao::{SaoPass, SaoSettings, TIMER_FRAMES_IN_FLIGHT};
use sao_bench::Gpu;
use sao_bench::scenes::SceneRun;

fn has_timestamps() {
    assert!(
        gpu()
            .device
            .features()
            .contains(wgpu::Features::TIMESTAMP_QUERY),
        "this test needs TIMESTAMP_QUERY (lavapipe has it): {}",
        gpu().describe()
    );
}

fn wait(g: &Gpu) {
    g.device
        .poll(wgpu::PollType::wait_indefinitely())
        .expect("poll");
}

/// A device of the test's own: another test's `poll(wait)` on the shared
/// device could hold the device while this one checks that a read did not
/// wait.
fn own_gpu() -> Gpu {
    Gpu::expect()
}

#[test]
fn read_timings_returns_the_latest_finished_frame_without_waiting() {
    has_timestamps();
    let g = &own_gpu();
    let scene = sao_scene::procedural::courtyard();
    let mut run = SceneRun::of_scene(g, &scene, 1024, 1024, false, true).expect("scene");
    let settings = SaoSettings {
        radius: 1.5,
        samples: 24,
        ..Default::default()
    };
    // Frame 0 (prepass and node), finished before the first read.
    run.render(g, &settings, false).expect("render");
    wait(g);
    let first = run
        .node
        .read_timings(&g.device)
        .expect("read")
        .expect("a finished frame is readable");
    assert_eq!(first.frame, 0);
    assert!(
        first.passes.iter().any(|(p, _)| *p == SaoPass::Sampling)
            && first
                .passes
                .iter()
                .all(|(_, ms)| ms.is_finite() && *ms >= 0.0),
        "{first:?}"
    );

    // Frame 1: heavy work (the sampling pass eight more times, then the
    // node), submitted, then read at once. A read that waited would return
    // frame 1 and find the GPU done; this one returns nothing new while the
    // GPU is still busy.
    let mut encoder = g.device.create_command_encoder(&Default::default());
    for _ in 0..8 {
        run.node.encode_pass(&mut encoder, SaoPass::Sampling);
    }
    run.node.encode(&mut encoder);
    g.queue.submit([encoder.finish()]);
    let done = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&done);
    g.queue
        .on_submitted_work_done(move || flag.store(true, Ordering::SeqCst));
    let early = run.node.read_timings(&g.device).expect("read");
    let finished_during_read = done.load(Ordering::SeqCst);
    assert!(
        !finished_during_read,
        "the GPU had finished frame 1 when read_timings returned: the read waited for it"
    );
    assert_eq!(
        early, None,
        "nothing newer than frame 0 has finished, and frames only go forward"
    );

    // Once the GPU is done, the next read has frame 1.
    wait(g);
    let second = run
        .node
        .read_timings(&g.device)
        .expect("read")
        .expect("frame 1 finished");
    assert_eq!(second.frame, 1);
    assert!(second.passes.iter().all(|(_, ms)| ms.is_finite()));
}

#[test]
fn the_timer_ring_drops_frames_beyond_its_buffers_instead_of_stalling() {
    has_timestamps();
    let g = &own_gpu();
    let timer = sao::GpuTimer::new(&g.device, 1);
    let period = g.queue.get_timestamp_period();
    assert_eq!(
        timer.try_read(&g.device, period).expect("read"),
        None,
        "nothing resolved yet"
    );
    let frames = TIMER_FRAMES_IN_FLIGHT as u64 + 2;
    let mut resolved = Vec::new();
    for _ in 0..frames {
        let mut encoder = g.device.create_command_encoder(&Default::default());
        drop(encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("timed"),
            timestamp_writes: Some(timer.compute_writes(0)),
        }));
        resolved.push(timer.resolve(&mut encoder, 1));
        g.queue.submit([encoder.finish()]);
    }
    // Every buffer holds an unread frame: the last two are dropped.
    let expected: Vec<Option<u64>> = (0..frames)
        .map(|f| (f < TIMER_FRAMES_IN_FLIGHT as u64).then_some(f))
        .collect();
    assert_eq!(resolved, expected);
    assert_eq!(timer.dropped(), 2);
    // What a caller keeps per frame lives as long as its buffer.
    assert!((0..TIMER_FRAMES_IN_FLIGHT as u64).all(|f| timer.holds(f)));
    assert!(
        !timer.holds(TIMER_FRAMES_IN_FLIGHT as u64),
        "a dropped frame"
    );
    wait(g);
    let (frame, ms) = timer
        .try_read(&g.device, period)
        .expect("read")
        .expect("finished");
    assert_eq!(
        frame,
        TIMER_FRAMES_IN_FLIGHT as u64 - 1,
        "the latest finished"
    );
    assert!(ms.len() == 1 && ms[0].is_finite() && ms[0] >= 0.0, "{ms:?}");
    // The older finished frames were released, not returned later.
    assert_eq!(timer.try_read(&g.device, period).expect("read"), None);
    assert!((0..frames).all(|f| !timer.holds(f)));
    // The ring is free again: the next frame resolves and reads.
    let mut encoder = g.device.create_command_encoder(&Default::default());
    drop(encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
        label: Some("timed"),
        timestamp_writes: Some(timer.compute_writes(0)),
    }));
    assert_eq!(timer.resolve(&mut encoder, 1), Some(frames));
    g.queue.submit([encoder.finish()]);
    let blocking = timer.read_blocking(&g.device, period).expect("read");
    assert_eq!(blocking.map(|(f, _)| f), Some(frames));
}

/// The GPU benchmark's percentiles: nearest rank, NaN values left out,
/// NaN for an empty sample.
#[test]
fn the_frames_benchmark_percentiles_are_nearest_rank() {
    use sao_bench::frames::Percentiles;
    let v: Vec<f64> = (1..=10).map(f64::from).collect();
    let p = Percentiles::of(&v);
    assert_eq!((p.p10, p.p50, p.p90), (1.0, 5.0, 9.0));
    let p = Percentiles::of(&[3.0, f64::NAN, 1.0, 2.0]);
    assert_eq!((p.p10, p.p50, p.p90), (1.0, 2.0, 3.0));
    assert!(Percentiles::of(&[]).p50.is_nan());
}

/// The GPU benchmark's measurement (`cargo bench --bench frames`,
/// `scripts/gpu-bench.sh`) at a small size: every case it covers times
/// every pass the node runs in every measured frame, from timestamps.
#[test]
fn the_frames_benchmark_times_every_pass_of_every_standard_case() {
    use sao_bench::frames::{FrameCase, run};
    has_timestamps();
    let cases = FrameCase::standard(160, 96, 1.5);
    assert_eq!(
        cases.len(),
        5,
        "full, half, quarter, temporal, deinterleaved"
    );
    for case in &cases {
        let r = run(gpu(), case, 2, 5).expect("frames run");
        assert_eq!(r.measured, 5, "{}: frames measured", case.name());
        assert!(r.submitted >= r.measured, "{}", case.name());
        let expected: Vec<SaoPass> = sao::SaoPass::ALL
            .into_iter()
            .filter(|p| match p {
                SaoPass::Upsample => case.settings.resolution != sao::Resolution::Full,
                SaoPass::Output => false,
                _ => true,
            })
            .collect();
        let got: Vec<SaoPass> = r.passes.iter().map(|p| p.pass).collect();
        assert_eq!(got, expected, "{}: passes", case.name());
        let mut p50_sum = 0.0;
        for p in &r.passes {
            let ms = p.ms;
            assert!(
                ms.p10.is_finite() && ms.p10 > 0.0 && ms.p10 <= ms.p50 && ms.p50 <= ms.p90,
                "{}: {:?} {ms:?}",
                case.name(),
                p.pass
            );
            assert!(
                p.bytes > 0 && p.gb_per_s() > 0.0,
                "{}: {:?}",
                case.name(),
                p.pass
            );
            p50_sum += ms.p50;
        }
        // The node's frame time is the sum of its passes: between the
        // fastest and the slowest frame's sum of the passes' own spreads.
        let lo: f64 = r.passes.iter().map(|p| p.ms.p10).sum();
        let hi: f64 = r.passes.iter().map(|p| p.ms.p90).sum();
        assert!(
            r.node_ms.p50 >= 0.5 * lo && r.node_ms.p50 <= 2.0 * hi && p50_sum > 0.0,
            "{}: node {:?} against passes {lo}..{hi}",
            case.name(),
            r.node_ms
        );
    }
}
