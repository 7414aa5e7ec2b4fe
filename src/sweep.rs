//! The accuracy-versus-time sweep behind `cargo bench --bench sweep`.
//!
//! Reads scenes (procedural names or glTF paths), renders each case with the
//! `sao` node, times it next to the copy floor in the same run, and measures
//! its error against the two references of `sao-truth`. Writes nothing itself:
//! [`crate::report`] turns the [`Report`] into JSON, Markdown and plots.

use crate::bench::{CopyFloor, Stats, time_submission};
use crate::vertex_ao::{VertexAoConfig, VertexAoResult};
use crate::{Gpu, SceneRun};
use glam::Vec3;
use rayon::prelude::*;
use sao::{DepthConvention, Resolution, SaoCamera, SaoPass, SaoSettings};
use sao_scene::{Scene, View};
use sao_truth::metrics::{edge_mask, errors, flip_mean, ssim};
use sao_truth::{Falloff, RayTracer};
use serde::Serialize;
use std::collections::HashMap;
use std::sync::Arc;

/// What to sweep and how hard to measure.
#[derive(Clone, Debug, Serialize)]
pub struct SweepConfig {
    /// Procedural scene names (`courtyard`, `box_on_plane`, ...) or glTF paths.
    /// The first is the scene of the radius, resolution, blur and precision groups.
    pub scenes: Vec<String>,
    /// Size at which errors (and the time of the error cases) are measured.
    pub accuracy_size: (u32, u32),
    /// Scenes whose frontier is also measured at [`SweepConfig::large_size`]
    /// (group `frontier_large`).
    pub large_scenes: Vec<String>,
    /// The larger accuracy size.
    pub large_size: (u32, u32),
    /// Size of the radius sweep (the paper's claim is made at 1920x1080).
    pub timing_size: (u32, u32),
    /// Sizes of the resolution group.
    pub resolutions: Vec<(u32, u32)>,
    /// Sample counts of the frontier group.
    pub samples: Vec<u32>,
    /// Disk radii in pixels (at the scene's median depth) of the radius group.
    pub radii_px: Vec<f32>,
    /// (blur radius R, stride) pairs of the blur group.
    pub blurs: Vec<(u32, u32)>,
    /// Depth formats of the precision group.
    #[serde(serialize_with = "ser_debug_list")]
    pub depth_formats: Vec<wgpu::TextureFormat>,
    /// Timed runs per case (after the warm-up).
    pub runs: usize,
    /// Untimed runs before them.
    pub warmup: usize,
    /// Stratified taps of the converged screen-space reference (radial, angular).
    pub reference_steps: (u32, u32),
    /// Rays per pixel of the ray-traced reference.
    pub rays: u32,
    /// Sample counts of the horizon group (every scene, blur on; the
    /// estimator reads 6 taps a slice).
    pub horizon_samples: Vec<u32>,
    /// Thickness values (units of r, `None`: infinite) of the thickness group,
    /// run on every scene at the default taps.
    pub thicknesses: Vec<Option<f32>>,
    /// Half sides (m) of the square ground of the coverage group, seen from
    /// 10 m straight above: the rest of the view is sky.
    pub ground_halves: Vec<f32>,
    /// The vertex AO group (its own scenes; run after the SAO cases).
    pub vertex_ao: VertexAoConfig,
}

impl SweepConfig {
    /// The full sweep of the issue: every axis, the shared scenes, 1080p timings.
    pub fn full(shared_scenes: &str) -> Self {
        let shared = |p: &str| format!("{shared_scenes}/{p}");
        Self {
            scenes: vec![
                "courtyard".into(),
                "box_on_plane".into(),
                shared("medical/hra_vh_male_organs.glb"),
                shared("real/japanese-bridge-garden_plain.glb"),
                shared("real/sponza_curtains_notex.gltf"),
                shared("classic/dragon_res3.glb"),
            ],
            accuracy_size: (640, 360),
            large_scenes: vec![
                "courtyard".into(),
                shared("real/japanese-bridge-garden_plain.glb"),
            ],
            large_size: (1280, 720),
            timing_size: (1920, 1080),
            resolutions: vec![(640, 360), (1280, 720), (1920, 1080), (3840, 2160)],
            samples: vec![3, 5, 8, 11, 16, 24, 32, 48, 64],
            radii_px: vec![16.0, 32.0, 64.0, 128.0, 256.0, 512.0],
            blurs: vec![(2, 1), (4, 1), (6, 1), (2, 2), (4, 2), (4, 3)],
            depth_formats: vec![
                wgpu::TextureFormat::Depth16Unorm,
                wgpu::TextureFormat::Depth24Plus,
                wgpu::TextureFormat::Depth32Float,
            ],
            runs: 7,
            warmup: 2,
            reference_steps: (32, 64),
            rays: 256,
            thicknesses: vec![None, Some(0.5), Some(0.25), Some(0.1)],
            horizon_samples: vec![6, 12, 24, 48],
            ground_halves: vec![30.0, 7.0, 5.0, 3.5, 2.5, 1.5],
            vertex_ao: VertexAoConfig {
                scenes: vec![
                    shared("classic/dragon_res4.glb"),
                    shared("classic/dragon_res3.glb"),
                    shared("medical/hra_vh_male_organs.glb"),
                ],
                ..Default::default()
            },
        }
    }

    /// A sweep that finishes in a few minutes on lavapipe: two procedural
    /// scenes, fewer values per axis, 640x360 timings.
    pub fn quick() -> Self {
        Self {
            scenes: vec!["courtyard".into(), "box_on_plane".into()],
            accuracy_size: (320, 180),
            large_scenes: vec!["courtyard".into()],
            large_size: (640, 360),
            timing_size: (640, 360),
            resolutions: vec![(320, 180), (640, 360), (1280, 720)],
            samples: vec![3, 6, 11, 24, 48],
            radii_px: vec![16.0, 64.0, 256.0],
            blurs: vec![(2, 1), (4, 1), (4, 2)],
            depth_formats: vec![
                wgpu::TextureFormat::Depth16Unorm,
                wgpu::TextureFormat::Depth32Float,
            ],
            runs: 3,
            warmup: 1,
            reference_steps: (16, 32),
            rays: 32,
            thicknesses: vec![None, Some(0.25)],
            horizon_samples: vec![6, 12],
            ground_halves: vec![30.0, 4.0, 2.0],
            vertex_ao: VertexAoConfig {
                scenes: vec!["courtyard".into()],
                limit_s: 30.0,
                ..Default::default()
            },
        }
    }

    /// The smallest sweep that still exercises every group (the CI test).
    pub fn tiny() -> Self {
        Self {
            scenes: vec!["box_on_plane".into()],
            accuracy_size: (64, 36),
            large_scenes: vec!["box_on_plane".into()],
            large_size: (96, 54),
            timing_size: (64, 36),
            resolutions: vec![(32, 18), (64, 36)],
            samples: vec![3, 11],
            radii_px: vec![4.0, 16.0],
            blurs: vec![(4, 1)],
            depth_formats: vec![wgpu::TextureFormat::Depth16Unorm],
            runs: 2,
            warmup: 1,
            reference_steps: (8, 16),
            rays: 8,
            thicknesses: vec![None, Some(0.25)],
            horizon_samples: vec![6],
            ground_halves: vec![30.0, 2.0],
            vertex_ao: VertexAoConfig {
                scenes: vec!["box_on_plane".into()],
                runs: 2,
                limit_s: 10.0,
                ..Default::default()
            },
        }
    }
}

/// Where normals come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Normals {
    /// Reconstructed from depth by the node.
    FromDepth,
    /// The prepass's view-space normal buffer.
    Buffer,
}

/// One configuration to render, time and (optionally) score.
#[derive(Clone, Debug, Serialize)]
pub struct Case {
    /// Which sweep it belongs to: frontier, radius, resolution, blur, precision.
    pub group: &'static str,
    /// Scene name or path.
    pub scene: String,
    /// Render width.
    pub width: u32,
    /// Render height.
    pub height: u32,
    /// Taps per pixel.
    pub samples: u32,
    /// Radius in world units; `None`: the scene's own radius. Resolved in the report.
    pub radius: Option<f32>,
    /// Wanted disk radius in pixels at the scene's median depth (radius group).
    pub radius_px: Option<f32>,
    /// Mip pyramid on (off: every tap from mip 0, the naive variant).
    pub pyramid: bool,
    /// Bilateral reconstruction on.
    pub blur: bool,
    /// Blur taps each side, R.
    pub blur_radius: u32,
    /// Blur stride.
    pub blur_stride: u32,
    /// Normal source.
    pub normals: Normals,
    /// The prepass depth format.
    #[serde(serialize_with = "ser_debug")]
    pub depth_format: wgpu::TextureFormat,
    /// Far plane at infinity (otherwise the scene's far distance).
    pub infinite_far: bool,
    /// Score against the references.
    pub accuracy: bool,
    /// Where sampling and the blur run.
    #[serde(serialize_with = "ser_debug")]
    pub resolution: Resolution,
    /// Bent normals written too.
    pub bent_normals: bool,
    /// Assumed surface thickness in units of r (`None`: infinitely thick).
    pub thickness: Option<f32>,
    /// The original authors' constants ([`sao::AUTHORS`]) instead of the
    /// calibrated ones.
    pub authors: bool,
    /// The estimator; [`sao::Estimator::Horizon`] runs with its own
    /// calibrated constants ([`sao::CALIBRATED_HORIZON`]).
    #[serde(serialize_with = "ser_debug")]
    pub estimator: sao::Estimator,
}

pub(crate) fn ser_debug_list<T: std::fmt::Debug, S: serde::Serializer>(
    v: &[T],
    s: S,
) -> Result<S::Ok, S::Error> {
    s.collect_seq(v.iter().map(|x| format!("{x:?}")))
}

pub(crate) fn ser_debug<T: std::fmt::Debug, S: serde::Serializer>(
    v: &T,
    s: S,
) -> Result<S::Ok, S::Error> {
    s.serialize_str(&format!("{v:?}"))
}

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
    /// The vertex AO group, per scene ([`Sweep::run`] leaves it empty: fill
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

/// Everything cached per scene at one size and radius.
struct Reference {
    screen: Vec<f32>,
    traced: Vec<f32>,
    geometry: Vec<bool>,
    edges: Vec<bool>,
}

/// The sweep's state.
pub struct Sweep<'a> {
    gpu: &'a Gpu,
    config: SweepConfig,
    scenes: HashMap<String, Result<Arc<Scene>, String>>,
    references: HashMap<(String, u32, u32, u32), Reference>,
    median_depth: HashMap<String, f64>,
    run: Option<(RunKey, SceneRun)>,
    floors: HashMap<(u32, u32), CopyFloor>,
    trusted: Option<bool>,
    check: TimestampCheck,
}

#[derive(Clone, PartialEq)]
struct RunKey(String, u32, u32, wgpu::TextureFormat, bool);

impl<'a> Sweep<'a> {
    /// Loads every scene (a failure is recorded, not fatal).
    pub fn new(gpu: &'a Gpu, config: SweepConfig) -> Self {
        let scenes = config
            .scenes
            .iter()
            .map(|name| (name.clone(), load(name).map(Arc::new)))
            .collect();
        Self {
            gpu,
            config,
            scenes,
            references: HashMap::new(),
            median_depth: HashMap::new(),
            run: None,
            floors: HashMap::new(),
            trusted: None,
            check: TimestampCheck::default(),
        }
    }

    /// The cases the configuration asks for, grouped so that cases sharing a
    /// prepass are adjacent.
    pub fn cases(&self) -> Vec<Case> {
        let c = &self.config;
        let base = |group, scene: &str, (width, height): (u32, u32)| Case {
            group,
            scene: scene.to_string(),
            width,
            height,
            samples: 11,
            radius: None,
            radius_px: None,
            pyramid: true,
            blur: true,
            blur_radius: SaoSettings::default().blur_radius,
            blur_stride: SaoSettings::default().blur_stride,
            normals: Normals::FromDepth,
            depth_format: wgpu::TextureFormat::Depth32Float,
            infinite_far: false,
            accuracy: true,
            resolution: Resolution::Full,
            bent_normals: false,
            thickness: SaoSettings::default().thickness,
            authors: false,
            estimator: SaoSettings::default().estimator,
        };
        // Every sample count with blur, without, at half and at quarter resolution.
        let frontier = |group, scene: &str, size| -> Vec<Case> {
            c.samples
                .iter()
                .flat_map(|&samples| {
                    [
                        (true, Resolution::Full),
                        (false, Resolution::Full),
                        (true, Resolution::Half),
                        (true, Resolution::Quarter),
                    ]
                    .map(|(blur, resolution)| Case {
                        samples,
                        blur,
                        resolution,
                        ..base(group, scene, size)
                    })
                })
                .collect()
        };
        let mut out = Vec::new();
        for scene in &c.scenes {
            out.extend(frontier("frontier", scene, c.accuracy_size));
            // The authors' constants at the default taps, for comparison.
            out.push(Case {
                authors: true,
                thickness: sao::AUTHORS.thickness,
                ..base("authors", scene, c.accuracy_size)
            });
            for &thickness in &c.thicknesses {
                out.push(Case {
                    thickness,
                    ..base("thickness", scene, c.accuracy_size)
                });
            }
            // The horizon estimator on the same frontier, with its constants.
            for &samples in &c.horizon_samples {
                out.push(Case {
                    samples,
                    estimator: sao::Estimator::Horizon,
                    thickness: sao::CALIBRATED_HORIZON.thickness,
                    ..base("horizon", scene, c.accuracy_size)
                });
            }
        }
        for scene in &c.large_scenes {
            out.extend(frontier("frontier_large", scene, c.large_size));
        }
        let Some(first) = c.scenes.first() else {
            return out;
        };
        for &(r, stride) in &c.blurs {
            out.push(Case {
                blur_radius: r,
                blur_stride: stride,
                ..base("blur", first, c.accuracy_size)
            });
        }
        out.push(Case {
            normals: Normals::Buffer,
            ..base("precision", first, c.accuracy_size)
        });
        for &format in &c.depth_formats {
            for infinite_far in [false, true] {
                out.push(Case {
                    depth_format: format,
                    infinite_far,
                    ..base("precision", first, c.accuracy_size)
                });
            }
        }
        for &px in &c.radii_px {
            for pyramid in [true, false] {
                out.push(Case {
                    radius_px: Some(px),
                    pyramid,
                    accuracy: false,
                    ..base("radius", first, c.timing_size)
                });
            }
        }
        for &size in &c.resolutions {
            out.push(Case {
                accuracy: false,
                ..base("resolution", first, size)
            });
        }
        for resolution in [Resolution::Half, Resolution::Quarter] {
            out.push(Case {
                resolution,
                accuracy: false,
                ..base("reduced", first, c.timing_size)
            });
        }
        for resolution in [Resolution::Full, Resolution::Half] {
            for bent_normals in [false, true] {
                out.push(Case {
                    resolution,
                    bent_normals,
                    accuracy: false,
                    ..base("bent", first, c.timing_size)
                });
            }
        }
        for &half in &c.ground_halves {
            let scene = format!("{COVERAGE_SCENE}{half}");
            out.push(Case {
                accuracy: false,
                ..base("coverage", &scene, c.timing_size)
            });
        }
        out
    }

    /// Runs `cases`, calling `progress` after each; never stops on a failure.
    pub fn run(mut self, cases: Vec<Case>, mut progress: impl FnMut(&CaseResult)) -> Report {
        let unix_time_s = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        let mut results = Vec::with_capacity(cases.len());
        for case in cases {
            let result = self.run_case(case);
            progress(&result);
            results.push(result);
        }
        let scenes = self
            .config
            .scenes
            .iter()
            .map(|name| self.scene_info(name))
            .collect();
        let timestamps = self
            .gpu
            .device
            .features()
            .contains(wgpu::Features::TIMESTAMP_QUERY);
        let pass_source = match (timestamps, self.trusted) {
            (true, Some(true)) => "GPU timestamps, whole node in one submission",
            (true, _) => {
                "wall clock, each pass in its own submission (this adapter's timestamps disagree with the wall clock)"
            }
            (false, _) => "wall clock, each pass in its own submission (no TIMESTAMP_QUERY)",
        };
        Report {
            adapter: self.gpu.describe(),
            cpu: host_cpu(),
            unix_time_s,
            config: self.config,
            pass_source: pass_source.into(),
            timestamp_check: self.check,
            scenes,
            cases: results,
            vertex_ao: Vec::new(),
        }
    }

    fn scene_info(&self, name: &str) -> SceneInfo {
        match &self.scenes[name] {
            Ok(scene) => {
                let gap = self
                    .references
                    .iter()
                    .find(|((n, w, h, r), _)| {
                        n == name
                            && (*w, *h) == self.config.accuracy_size
                            && *r == scene.ao_radius.to_bits()
                    })
                    .map(|(_, r)| {
                        let e = errors(&r.screen, &r.traced, &r.geometry);
                        let covered = r.geometry.iter().filter(|&&g| g).count();
                        (
                            e.rmse,
                            e.bias,
                            covered as f64 / r.geometry.len().max(1) as f64,
                        )
                    });
                let (gap, gap_bias, coverage) = gap.unwrap_or((f64::NAN, f64::NAN, f64::NAN));
                SceneInfo {
                    name: name.into(),
                    triangles: scene.triangle_count(),
                    radius: scene.ao_radius,
                    median_depth: self.median_depth.get(name).copied().unwrap_or(f64::NAN),
                    reference_gap_rmse: gap,
                    reference_gap_bias: gap_bias,
                    coverage,
                    error: None,
                }
            }
            Err(e) => SceneInfo {
                name: name.into(),
                triangles: 0,
                radius: 0.0,
                median_depth: f64::NAN,
                reference_gap_rmse: f64::NAN,
                reference_gap_bias: f64::NAN,
                coverage: f64::NAN,
                error: Some(e.clone()),
            },
        }
    }

    fn run_case(&mut self, case: Case) -> CaseResult {
        let mut result = CaseResult {
            radius: 0.0,
            timing: None,
            accuracy: None,
            rmse_vs_full: None,
            coverage: 0.0,
            error: None,
            case,
        };
        if let Err(e) = self.try_case(&mut result) {
            result.error = Some(e);
        }
        result
    }

    fn try_case(&mut self, out: &mut CaseResult) -> Result<(), String> {
        let case = out.case.clone();
        let scene = self
            .scenes
            .entry(case.scene.clone())
            .or_insert_with(|| load(&case.scene).map(Arc::new))
            .clone()?;
        let radius = match (case.radius, case.radius_px) {
            (Some(r), _) => r,
            (None, Some(px)) => {
                // r' = r * (h / (2 tan(fov / 2))) / z at the median depth.
                let z = self.median_depth(&scene, &case.scene)?;
                let scale = f64::from(case.height) / (2.0 * (0.5 * scene.view.fov_y).tan());
                (f64::from(px) * z / scale) as f32
            }
            (None, None) => scene.ao_radius,
        };
        out.radius = radius;
        let settings = SaoSettings {
            radius,
            samples: case.samples,
            mip_pyramid: case.pyramid,
            blur: case.blur,
            blur_radius: case.blur_radius,
            blur_stride: case.blur_stride,
            resolution: case.resolution,
            bent_normals: case.bent_normals,
            thickness: case.thickness,
            ..if case.authors {
                SaoSettings::preset(sao::Quality::Authors)
            } else if case.estimator == sao::Estimator::Horizon {
                sao::CALIBRATED_HORIZON.apply(SaoSettings::default())
            } else {
                SaoSettings::default()
            }
        };
        settings.validate().map_err(|e| e.to_string())?;
        let reference = if case.accuracy {
            Some(self.reference(&scene, &case.scene, case.width, case.height, radius)?)
        } else {
            None
        };
        let key = RunKey(
            case.scene.clone(),
            case.width,
            case.height,
            case.depth_format,
            case.infinite_far,
        );
        let gpu = self.gpu;
        let run = self.scene_run(&scene, key)?;
        let normals = case.normals == Normals::Buffer;
        // Reduced cases are also scored against the same settings at full
        // resolution, rendered first on the same prepass.
        let full_vis = if case.group == "reduced" {
            let full = SaoSettings {
                resolution: Resolution::Full,
                ..settings
            };
            run.render(gpu, &full, normals).map_err(|e| e.to_string())?;
            Some(run.visibility(gpu))
        } else {
            None
        };
        run.render(gpu, &settings, normals)
            .map_err(|e| e.to_string())?;
        let vis = run.visibility(gpu);
        let z = gpu.read_f32(run.node.linear_depth(), 0, 1);
        let sky = |v: f32| sao_cpu::is_sky(f64::from(v));
        if let Some(full_vis) = full_vis {
            let edges = edge_mask(&z, case.width, case.height, 0.05, 3, sky);
            let away: Vec<bool> = z.iter().zip(&edges).map(|(&v, &e)| !e && !sky(v)).collect();
            out.rmse_vs_full = Some(errors(&vis, &full_vis, &away).rmse);
        }
        out.coverage = z.iter().filter(|&&v| !sky(v)).count() as f64 / z.len().max(1) as f64;
        if let Some(key) = reference {
            let r = &self.references[&key];
            let e = errors(&vis, &r.traced, &r.geometry);
            let edges = errors(&vis, &r.traced, &r.edges);
            let (w, h) = (case.width, case.height);
            out.accuracy = Some(Accuracy {
                rmse: e.rmse,
                bias: e.bias,
                mae: e.mae,
                p99: e.p99,
                ssim: ssim(&vis, &r.traced, w, h, &r.geometry).unwrap_or(f64::NAN),
                flip: flip_mean(&vis, &r.traced, w, h, &r.geometry).unwrap_or(f64::NAN),
                edge_rmse: edges.rmse,
                edge_pixels: edges.count,
                noise_rmse: errors(&vis, &r.screen, &r.geometry).rmse,
                pixels: e.count,
            });
        }
        out.timing = Some(self.time(case.width, case.height)?);
        Ok(())
    }

    /// The prepass + node for `key`, rebuilt only when the key changes.
    fn scene_run(&mut self, scene: &Scene, key: RunKey) -> Result<&mut SceneRun, String> {
        if self.run.as_ref().is_none_or(|(k, _)| *k != key) {
            self.run = None; // free the previous targets first
            let mut camera = SceneRun::camera_for(&scene.view, DepthConvention::ReversedZ);
            if key.4 {
                camera.far = f64::INFINITY;
            }
            let timestamps = self
                .gpu
                .device
                .features()
                .contains(wgpu::Features::TIMESTAMP_QUERY);
            let run = SceneRun::new(
                self.gpu, scene, scene.view, camera, key.3, true, key.1, key.2, timestamps,
            )
            .map_err(|e| e.to_string())?;
            self.run = Some((key, run));
        }
        Ok(&mut self.run.as_mut().expect("just built").1)
    }

    /// Median |z| of the scene's geometry at the accuracy size (recorded when
    /// its reference there is computed).
    fn median_depth(&mut self, scene: &Scene, name: &str) -> Result<f64, String> {
        if !self.median_depth.contains_key(name) {
            let (w, h) = self.config.accuracy_size;
            self.reference(scene, name, w, h, scene.ao_radius)?;
        }
        self.median_depth
            .get(name)
            .copied()
            .ok_or_else(|| format!("{name}: no geometry in view"))
    }

    /// Linear depth of the base configuration (Depth32Float, finite far).
    fn base_depth(
        &mut self,
        scene: &Scene,
        name: &str,
        w: u32,
        h: u32,
        radius: f32,
    ) -> Result<Vec<f32>, String> {
        let key = RunKey(name.into(), w, h, wgpu::TextureFormat::Depth32Float, false);
        let gpu = self.gpu;
        let run = self.scene_run(scene, key)?;
        let settings = SaoSettings {
            radius,
            ..Default::default()
        };
        run.render(gpu, &settings, false)
            .map_err(|e| e.to_string())?;
        Ok(gpu.read_f32(run.node.linear_depth(), 0, 1))
    }

    /// Computes (once) the references of `scene` at this size and radius.
    fn reference(
        &mut self,
        scene: &Scene,
        name: &str,
        w: u32,
        h: u32,
        radius: f32,
    ) -> Result<(String, u32, u32, u32), String> {
        let key = (name.to_string(), w, h, radius.to_bits());
        if self.references.contains_key(&key) {
            return Ok(key);
        }
        let z = self.base_depth(scene, name, w, h, radius)?;
        let camera = SceneRun::camera_for(&scene.view, DepthConvention::ReversedZ);
        let settings = SaoSettings {
            radius,
            ..Default::default()
        };
        let screen = converged_parallel(&camera, &settings, &z, w, h, self.config.reference_steps);
        let traced = RayTracer::new(scene).visibility_image(
            &scene.view,
            &camera,
            w,
            h,
            radius,
            self.config.rays,
            Falloff::of(settings.estimator),
        );
        let sky = |v: f32| sao_cpu::is_sky(f64::from(v));
        if (w, h) == self.config.accuracy_size && !self.median_depth.contains_key(name) {
            let depths: Vec<f64> = z
                .iter()
                .filter(|&&v| !sky(v))
                .map(|&v| f64::from(v).abs())
                .collect();
            if !depths.is_empty() {
                self.median_depth
                    .insert(name.into(), Stats::of(&depths).median);
            }
        }
        let geometry: Vec<bool> = z.iter().map(|&v| !sky(v)).collect();
        let edges = edge_mask(&z, w, h, 0.05, 2, sky)
            .into_iter()
            .zip(&geometry)
            .map(|(e, &g)| e && g)
            .collect();
        let reference = Reference {
            screen,
            traced,
            geometry,
            edges,
        };
        self.references.insert(key.clone(), reference);
        Ok(key)
    }

    /// Times the current run's node next to the copy floor at `w` x `h`.
    fn time(&mut self, w: u32, h: u32) -> Result<Timing, String> {
        let gpu = self.gpu;
        let floor = self
            .floors
            .entry((w, h))
            .or_insert_with(|| CopyFloor::new(gpu, w, h));
        let run = &self.run.as_ref().ok_or("no run")?.1;
        let node = &run.node;
        let timestamps = gpu
            .device
            .features()
            .contains(wgpu::Features::TIMESTAMP_QUERY);
        let passes = node.passes();
        let (mut walls, mut stamps, mut floors, mut empties) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut per_pass: Vec<Vec<f64>> = vec![Vec::new(); passes.len()];
        let mut stamped: Vec<Vec<f64>> = vec![Vec::new(); passes.len()];
        let read = |node: &sao::SaoNode| node.read_timings(&gpu.device).map_err(|e| e.to_string());
        for i in 0..self.config.warmup + self.config.runs {
            let mut encoder = gpu.device.create_command_encoder(&Default::default());
            node.encode(&mut encoder);
            let wall = time_submission(gpu, encoder);
            let t = if timestamps { read(node)? } else { None };
            // Each pass alone, unless this adapter's timestamps are trusted.
            let mut alone = Vec::new();
            if self.trusted != Some(true) {
                for &pass in &passes {
                    let mut encoder = gpu.device.create_command_encoder(&Default::default());
                    node.encode_pass(&mut encoder, pass);
                    alone.push(time_submission(gpu, encoder));
                }
            }
            let (_, floor_wall) = floor.run(gpu);
            let empty =
                time_submission(gpu, gpu.device.create_command_encoder(&Default::default()));
            if i < self.config.warmup {
                continue;
            }
            walls.push(wall);
            floors.push(floor_wall);
            empties.push(empty);
            stamps.push(t.as_ref().map_or(0.0, |t| t.total_ms()));
            for (k, &pass) in passes.iter().enumerate() {
                if let Some(ms) = alone.get(k) {
                    per_pass[k].push(*ms);
                }
                let ms = t
                    .as_ref()
                    .and_then(|t| t.passes.iter().find(|(p, _)| *p == pass))
                    .map_or(0.0, |x| x.1);
                stamped[k].push(ms);
            }
        }
        let wall = Stats::of(&walls);
        let stamp = Stats::of(&stamps).median;
        if self.trusted.is_none() {
            let empty = Stats::of(&empties).median;
            let busy = (wall.median - empty).max(1e-9);
            let agree = timestamps && (stamp - busy).abs() <= 0.2 * busy;
            self.check = TimestampCheck {
                wall_ms: wall.median,
                timestamp_ms: stamp,
                empty_submission_ms: empty,
                agree,
            };
            self.trusted = Some(agree);
        }
        let source = if self.trusted == Some(true) && per_pass.iter().all(Vec::is_empty) {
            &stamped
        } else if per_pass.iter().all(|v| !v.is_empty()) {
            &per_pass
        } else {
            &stamped
        };
        let floor_ms = Stats::of(&floors).median;
        Ok(Timing {
            total_ms: wall.median,
            total_min_ms: wall.min,
            total_max_ms: wall.max,
            floor_ms,
            x_floor: wall.median / floor_ms,
            passes: passes
                .iter()
                .zip(source)
                .map(|(p, v)| PassTime {
                    pass: p.label(),
                    ms: Stats::of(v).median,
                })
                .collect(),
            timestamp_total_ms: stamp,
            node_bytes: node.allocated_bytes(),
            bytes_per_pixel: node.allocated_bytes() as f64
                / (f64::from(node.output_texture().width())
                    * f64::from(node.output_texture().height())),
        })
    }
}

/// The CPU model (from /proc/cpuinfo where there is one) and the core count.
pub fn host_cpu() -> String {
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!("{model}, {cores} cores")
}

/// Scene names starting with this are a square ground of the given half
/// side with three boxes, seen from 10 m straight above (the coverage group).
pub const COVERAGE_SCENE: &str = "ground from above, half side ";

fn coverage_scene(half: f32) -> Scene {
    let b = |x: f32, z: f32, h: f32| {
        (
            Vec3::new(x - 0.4, 0.0, z - 0.4),
            Vec3::new(x + 0.4, h, z + 0.4),
        )
    };
    let view = View {
        eye: glam::DVec3::new(0.0, 10.0, 0.0),
        target: glam::DVec3::ZERO,
        fov_y: 1.0,
        near: 0.05,
        far: 100.0,
    };
    let extent = 0.6 * half.min(5.0);
    let boxes = [
        b(-extent, 0.0, 1.0),
        b(extent, extent, 0.6),
        b(0.0, -extent, 1.5),
    ];
    sao_scene::procedural::boxes("ground from above", Some(half), &boxes, view)
}

/// Fraction of a glTF scene's vertices its harness view keeps in the frame
/// ([`sao_scene::Scene::filling_view`]): the view fills with geometry.
pub const FILL_FRACTION: f64 = 0.5;

/// A procedural scene by name, a coverage scene ([`COVERAGE_SCENE`]), or a
/// glTF file by path (`.glb` / `.gltf`), seen through its filling view
/// ([`FILL_FRACTION`]).
pub fn load(name: &str) -> Result<Scene, String> {
    if let Some(half) = name.strip_prefix(COVERAGE_SCENE) {
        let half: f32 = half.parse().map_err(|_| format!("{name}: bad half side"))?;
        return Ok(coverage_scene(half));
    }
    if name.ends_with(".glb") || name.ends_with(".gltf") {
        let mut scene = sao_scene::load_gltf(name).map_err(|e| format!("{name}: {e}"))?;
        scene.view = scene.filling_view(FILL_FRACTION);
        Ok(scene)
    } else {
        sao_scene::procedural::by_name(name).map_err(|e| e.to_string())
    }
}

/// `sao_cpu::converged` (normals from depth) on all cores, row by row: the same
/// values, as f32, from the node's linear depth `z` (row-major).
pub fn converged_parallel(
    camera: &SaoCamera,
    settings: &SaoSettings,
    z: &[f32],
    w: u32,
    h: u32,
    steps: (u32, u32),
) -> Vec<f32> {
    let frame = sao_cpu::Frame::new(camera, w, h);
    let z0 = sao_cpu::Image {
        width: w,
        height: h,
        data: z.iter().map(|&v| f64::from(v)).collect(),
    };
    (0..h as i64)
        .into_par_iter()
        .flat_map_iter(|y| {
            let (frame, z0) = (&frame, &z0);
            (0..w as i64).map(move |x| {
                if sao_cpu::is_sky(z0.at(x, y)) {
                    return 1.0;
                }
                let n = sao_cpu::normal_from_depth(frame, z0, x, y);
                sao_cpu::converged_visibility(frame, settings, z0, n, true, x, y, steps) as f32
            })
        })
        .collect()
}

/// The passes in the order the node records them (for tables and plots).
pub fn pass_order() -> Vec<&'static str> {
    SaoPass::ALL.iter().map(|p| p.label()).collect()
}
