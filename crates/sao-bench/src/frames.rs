//! Frames back to back: the node run as an engine runs it (prepare, encode,
//! submit, every frame, two frames in flight), each pass timed by its GPU
//! timestamps (the node's [`sao::GpuTimer`] ring, read without waiting), and
//! reported as p10 / p50 / p90 over the frames measured, with the bytes each
//! pass must move at least and the bandwidth that implies.
//!
//! The GPU benchmark (`cargo bench --bench frames`, `scripts/gpu-bench.sh`)
//! is a command-line front of [`run`]; a test runs it at a small size.

use std::collections::VecDeque;
use std::time::Instant;

use sao::{Resolution, SamplingPattern, SaoPass, SaoSettings};

use crate::Gpu;
use crate::scenes::SceneRun;

/// One configuration of the node to time.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameCase {
    /// Full-resolution size, pixels.
    pub width: u32,
    /// Full-resolution size, pixels.
    pub height: u32,
    /// The node's settings.
    pub settings: SaoSettings,
    /// The sampling pass's pattern.
    pub pattern: SamplingPattern,
}

impl FrameCase {
    /// A short name: size, resolution, temporal.
    pub fn name(&self) -> String {
        let res = match self.settings.resolution {
            Resolution::Full => "full",
            Resolution::Half => "half",
            Resolution::Quarter => "quarter",
        };
        let temporal = if self.settings.temporal.is_some() {
            ", temporal"
        } else {
            ""
        };
        let pattern = match self.pattern {
            SamplingPattern::Hashed => "",
            SamplingPattern::Deinterleaved => ", deinterleaved",
        };
        format!(
            "{}x{} {res}{temporal}{pattern}, s = {}",
            self.width, self.height, self.settings.samples
        )
    }

    /// The cases the GPU benchmark covers at one size: the defaults at full,
    /// half and quarter resolution, full resolution with temporal
    /// accumulation (8 frames), all with the hashed sampling pattern, and
    /// the defaults with the deinterleaved one.
    pub fn standard(width: u32, height: u32, radius: f32) -> Vec<Self> {
        let base = SaoSettings {
            radius,
            ..Default::default()
        };
        [
            base,
            SaoSettings {
                resolution: Resolution::Half,
                ..base
            },
            SaoSettings {
                resolution: Resolution::Quarter,
                ..base
            },
            SaoSettings {
                temporal: Some(8),
                ..base
            },
        ]
        .into_iter()
        .map(|settings| (settings, SamplingPattern::Hashed))
        .chain([(base, SamplingPattern::Deinterleaved)])
        .map(|(settings, pattern)| Self {
            width,
            height,
            settings,
            pattern,
        })
        .collect()
    }
}

/// 10th, 50th and 90th percentiles (nearest rank) of a sample, ms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Percentiles {
    /// 10th percentile.
    pub p10: f64,
    /// Median.
    pub p50: f64,
    /// 90th percentile.
    pub p90: f64,
}

impl Percentiles {
    /// Nearest-rank percentiles of `values`; NaN for an empty sample.
    pub fn of(values: &[f64]) -> Self {
        let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
        v.sort_by(f64::total_cmp);
        let at = |p: f64| {
            if v.is_empty() {
                return f64::NAN;
            }
            let rank = (p * v.len() as f64).ceil() as usize;
            v[rank.clamp(1, v.len()) - 1]
        };
        Self {
            p10: at(0.1),
            p50: at(0.5),
            p90: at(0.9),
        }
    }
}

/// One pass over the frames measured.
#[derive(Clone, Debug)]
pub struct PassFrames {
    /// The pass.
    pub pass: SaoPass,
    /// Its GPU time per frame, ms.
    pub ms: Percentiles,
    /// Bytes it must move at least (each texel it reads or writes counted
    /// once, caches assumed perfect), per frame.
    pub bytes: u64,
}

impl PassFrames {
    /// `bytes` over the median time, GB/s (1e9 bytes a second).
    pub fn gb_per_s(&self) -> f64 {
        self.bytes as f64 / (self.ms.p50 * 1e-3) / 1e9
    }
}

/// What [`run`] measured for one case.
#[derive(Clone, Debug)]
pub struct FramesReport {
    /// The case.
    pub case: FrameCase,
    /// Frames submitted after the warm-up.
    pub submitted: usize,
    /// Frames whose timestamps were read (the ring drops a frame whose
    /// successor finished before it was read).
    pub measured: usize,
    /// The node's passes, in recording order.
    pub passes: Vec<PassFrames>,
    /// Sum of the passes' timestamps per frame, ms.
    pub node_ms: Percentiles,
    /// Wall time from the first to the last submission after warm-up,
    /// divided by the frames submitted, ms: the throughput, CPU included.
    pub wall_ms_per_frame: f64,
    /// The node's GPU memory, bytes.
    pub node_bytes: u64,
}

/// Why [`run`] could not measure.
#[derive(Debug, thiserror::Error)]
pub enum FramesError {
    /// The node or the scene refused.
    #[error(transparent)]
    Run(#[from] crate::scenes::RunError),
    /// The node refused a frame.
    #[error(transparent)]
    Sao(#[from] sao::SaoError),
    /// The device has no `TIMESTAMP_QUERY`.
    #[error("the adapter has no TIMESTAMP_QUERY: per-pass timings need it")]
    NoTimestamps,
    /// Waiting for a frame failed.
    #[error("waiting for the GPU: {0}")]
    Poll(String),
}

/// Frames kept in flight: the GPU always has the next frame queued while
/// the CPU waits for the one before the current.
const IN_FLIGHT: usize = 2;

/// Runs `case` on the procedural courtyard: `warmup` frames, then frames
/// until `frames` have been measured (at most `3 * frames` submitted).
pub fn run(
    gpu: &Gpu,
    case: &FrameCase,
    warmup: usize,
    frames: usize,
) -> Result<FramesReport, FramesError> {
    if !gpu
        .device
        .features()
        .contains(wgpu::Features::TIMESTAMP_QUERY)
    {
        return Err(FramesError::NoTimestamps);
    }
    let scene = sao_scene::procedural::courtyard();
    let desc = sao::SaoDescriptor {
        timestamps: true,
        sampling: case.pattern,
        ..Default::default()
    };
    let mut run = SceneRun::of_scene_with(gpu, &scene, case.width, case.height, false, &desc)?;
    // The prepass once (the depth does not change); then the node alone.
    run.render(gpu, &case.settings, false)?;
    gpu.device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| FramesError::Poll(e.to_string()))?;
    let depth = &run.targets.depth;
    let inputs = sao::SaoInputs {
        depth,
        normals: None,
        second_layer: None,
    };
    let world_to_view = run.view.view_matrix();
    let passes = run.node.passes();
    let mut per_pass: Vec<Vec<f64>> = vec![Vec::new(); passes.len()];
    let mut totals = Vec::new();
    let mut in_flight = VecDeque::new();
    let mut last_frame = None;
    let mut submitted = 0;
    let mut start = None;
    let limit = warmup + 3 * frames.max(1);
    for i in 0..limit {
        if i == warmup {
            start = Some(Instant::now());
        }
        // A still camera (temporal accumulation reprojects with it).
        run.node.set_world_to_view(world_to_view);
        run.node.prepare(
            &gpu.device,
            &gpu.queue,
            &inputs,
            &run.camera,
            &case.settings,
        )?;
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        run.node.encode(&mut encoder);
        in_flight.push_back(gpu.queue.submit([encoder.finish()]));
        if i >= warmup {
            submitted += 1;
        }
        if in_flight.len() > IN_FLIGHT {
            let oldest = in_flight.pop_front();
            gpu.device
                .poll(wgpu::PollType::Wait {
                    submission_index: oldest,
                    timeout: None,
                })
                .map_err(|e| FramesError::Poll(e.to_string()))?;
        }
        if let Some(t) = run.node.read_timings(&gpu.device)? {
            // Frames are counted from the node's first timed frame: those
            // recorded during the warm-up are not measured.
            if last_frame != Some(t.frame) && t.frame > warmup as u64 {
                for (k, pass) in passes.iter().enumerate() {
                    let ms = t
                        .passes
                        .iter()
                        .find(|(p, _)| p == pass)
                        .map_or(f64::NAN, |x| x.1);
                    per_pass[k].push(ms);
                }
                totals.push(t.total_ms());
            }
            last_frame = Some(t.frame);
        }
        if totals.len() >= frames {
            break;
        }
    }
    gpu.device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| FramesError::Poll(e.to_string()))?;
    let wall = start.map_or(f64::NAN, |s| s.elapsed().as_secs_f64() * 1e3);
    let shape = Shape::of(&run.node, case);
    Ok(FramesReport {
        case: case.clone(),
        submitted,
        measured: totals.len(),
        passes: passes
            .iter()
            .zip(&per_pass)
            .map(|(&pass, ms)| PassFrames {
                pass,
                ms: Percentiles::of(ms),
                bytes: shape.bytes(pass),
            })
            .collect(),
        node_ms: Percentiles::of(&totals),
        wall_ms_per_frame: wall / submitted.max(1) as f64,
        node_bytes: run.node.allocated_bytes(),
    })
}

/// What the byte counts depend on.
struct Shape {
    full: u64,
    work: u64,
    /// Texels of the pyramid's levels above 0.
    upper: u64,
    bent: bool,
    /// Temporal accumulation, fused into the sampling pass.
    temporal: bool,
}

/// Bytes a texel of each target holds (the node's formats).
const Z: u64 = 4; // R32Float
const AO: u64 = 4; // R32Float (visibility; the blur's key is the pyramid's z)
const BENT: u64 = 8; // Rgba16Float
const HISTORY: u64 = 8; // Rg32Uint
const DEPTH: u64 = 4; // Depth32Float (the bench's prepass)

impl Shape {
    fn of(node: &sao::SaoNode, case: &FrameCase) -> Self {
        let (w, h) = (u64::from(case.width), u64::from(case.height));
        let (ww, wh) = node.working_size();
        let upper = (1..node.mip_levels())
            .map(|m| (w >> m).max(1) * (h >> m).max(1))
            .sum();
        Self {
            full: w * h,
            work: u64::from(ww) * u64::from(wh),
            upper,
            bent: case.settings.bent_normals,
            temporal: case.settings.temporal.is_some(),
        }
    }

    /// Each texel a pass reads or writes, counted once.
    fn bytes(&self, pass: SaoPass) -> u64 {
        let bent = if self.bent { BENT } else { 0 };
        match pass {
            SaoPass::LinearDepth => self.full * (DEPTH + Z),
            // Each upper texel reads one texel below and writes itself.
            SaoPass::MipPyramid => self.upper * 2 * Z,
            // The pyramid at and above the working level, once; the result.
            // With temporal accumulation (fused here) also the history in and out.
            SaoPass::Sampling => {
                let history = if self.temporal { 2 * HISTORY } else { 0 };
                (self.work + self.upper) * Z + self.work * (AO + bent + history)
            }
            // Visibility in and out, and the working level's z for the keys.
            SaoPass::BlurHorizontal | SaoPass::BlurVertical => self.work * (2 * (AO + bent) + Z),
            // The working level's result and z, full-resolution z, the result.
            SaoPass::Upsample => self.work * (AO + Z + bent) + self.full * (Z + AO + bent),
            SaoPass::Output => self.full * (AO + 2),
        }
    }
}
