//! The accuracy-versus-time sweep behind `cargo bench --bench sweep`.
//!
//! Reads scenes (procedural names or glTF paths), renders each case with the
//! `sao` node, times it next to the copy floor in the same run, and measures
//! its error against the two references of `sao-truth`. Writes nothing itself:
//! [`crate::report`] turns the [`Report`] into JSON, Markdown and plots; its
//! types are [`crate::config`]'s and [`crate::results`]'.

use crate::config::{Case, Normals, SweepConfig};
pub use crate::converged::converged_parallel;
use crate::results::{
    Accuracy, CaseResult, PassTime, Report, SceneInfo, TimestampCheck, Timing, edge_band,
};
use crate::scenes::{COVERAGE_SCENE, SceneRun, load};
use crate::stats::Stats;
use crate::timer::{CopyFloor, time_submission};
use sao::{DepthConvention, Resolution, SaoSettings};
use sao_scene::Scene;
use sao_testkit::Gpu;
use sao_truth::metrics::{edge_mask, errors, flip_mean, ssim};
use sao_truth::{Falloff, RayTracer};
use std::collections::HashMap;
use std::sync::Arc;

/// Everything cached per scene at one size and radius.
struct Reference {
    screen: Vec<f32>,
    traced: Vec<f32>,
    /// The truth restricted to occluders in the first depth layer, and in
    /// the first two (separation: the default settings'), and each class's
    /// share of the occlusion over geometry pixels.
    ceilings: (Vec<f32>, Vec<f32>, [f64; 4]),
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
                        let one = errors(&r.ceilings.0, &r.traced, &r.geometry);
                        let two = errors(&r.ceilings.1, &r.traced, &r.geometry);
                        (
                            e.rmse,
                            e.bias,
                            covered as f64 / r.geometry.len().max(1) as f64,
                            [one.rmse, one.bias, two.rmse, two.bias],
                            r.ceilings.2,
                        )
                    });
                let nan4 = [f64::NAN; 4];
                let (gap, gap_bias, coverage, ceilings, shares) =
                    gap.unwrap_or((f64::NAN, f64::NAN, f64::NAN, nan4, nan4));
                SceneInfo {
                    name: name.into(),
                    triangles: scene.triangle_count(),
                    radius: scene.ao_radius,
                    median_depth: self.median_depth.get(name).copied().unwrap_or(f64::NAN),
                    reference_gap_rmse: gap,
                    reference_gap_bias: gap_bias,
                    coverage,
                    one_layer_ceiling: [ceilings[0], ceilings[1]],
                    two_layer_ceiling: [ceilings[2], ceilings[3]],
                    occlusion_shares: shares,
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
                one_layer_ceiling: [f64::NAN; 2],
                two_layer_ceiling: [f64::NAN; 2],
                occlusion_shares: [f64::NAN; 4],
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
        let layered = RayTracer::new(scene).layered_visibility_image(
            &scene.view,
            &camera,
            w,
            h,
            radius,
            self.config.rays,
            Falloff::of(settings.estimator),
            settings.layer_separation_world(),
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
        let geometry = sao_cpu::geometry_mask(&z);
        let edges = edge_band(&z, w, h);
        let ceilings = (
            layered.first_layer_ceiling(),
            layered.two_layer_ceiling(),
            layered.shares(&geometry),
        );
        let reference = Reference {
            screen,
            traced: layered.truth,
            ceilings,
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
        let read = |node: &sao::SaoNode| {
            crate::timer::finished_timings(gpu, node).map_err(|e| e.to_string())
        };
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
            let agree = timestamps && crate::timer::timestamps_agree(stamp, wall.median, empty);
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
