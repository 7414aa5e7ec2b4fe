//! Fits the estimator's free constants to the truth: `cargo bench --bench
//! sweep -- --calibrate`.
//!
//! For every scene (a named training set and a held-out set the fit never
//! sees) it renders the depth prepass once, traces the truth (cosine-weighted
//! rays bounded at r, reference falloff), and runs the full node (s = 11,
//! blur, full resolution) at every point of a grid of intensity `σ`,
//! contrast `k` and thickness `t`. The fit is the grid point with the lowest
//! mean RMSE over the training scenes; the report gives, per scene, the
//! authors' constants and the fitted ones (RMSE and bias against the truth,
//! geometry pixels only) and the ray-count check (N against 4N rays).

use crate::{Gpu, SceneRun};
use sao::{Quality, SaoSettings};
use sao_truth::metrics::errors;
use sao_truth::{Falloff, RayTracer};
use serde::Serialize;

/// What to fit on and how hard to measure.
#[derive(Clone, Debug, Serialize)]
pub struct CalibrationConfig {
    /// Scenes the fit minimises the mean RMSE over.
    pub training: Vec<String>,
    /// Scenes only evaluated with the fitted constants.
    pub held_out: Vec<String>,
    /// Image size.
    pub size: (u32, u32),
    /// Rays per pixel of the truth.
    pub rays: u32,
    /// Scenes on which the truth is also traced with 4x the rays.
    pub ray_check: Vec<String>,
    /// Intensities `σ` tried.
    pub intensities: Vec<f32>,
    /// Contrasts `k` tried.
    pub contrasts: Vec<f32>,
    /// Thicknesses tried (units of r; `None`: infinite).
    pub thicknesses: Vec<Option<f32>>,
}

impl CalibrationConfig {
    /// The calibration behind [`sao::CALIBRATED`]: procedural scenes and
    /// one real mesh for training, two procedural and three real glTF scenes held out.
    pub fn full(shared_scenes: &str) -> Self {
        let shared = |p: &str| format!("{shared_scenes}/{p}");
        Self {
            training: vec![
                "courtyard".into(),
                "box_on_plane".into(),
                "sphere_on_plane".into(),
                "crease".into(),
                "fence".into(),
                shared("classic/dragon_res3.glb"),
            ],
            held_out: vec![
                "inside_corner".into(),
                "thin_wall".into(),
                shared("medical/hra_vh_male_organs.glb"),
                shared("real/japanese-bridge-garden_plain.glb"),
                shared("real/sponza_curtains_notex.gltf"),
            ],
            size: (640, 360),
            rays: 256,
            ray_check: vec!["courtyard".into(), shared("classic/dragon_res3.glb")],
            intensities: (1..=20).map(|i| 0.05 * i as f32).collect(),
            contrasts: vec![0.5, 0.7, 0.85, 1.0, 1.25, 1.5],
            thicknesses: vec![None, Some(0.5), Some(0.3), Some(0.2), Some(0.1)],
        }
    }

    /// A small calibration for tests: two procedural scenes, 64x36.
    pub fn tiny() -> Self {
        Self {
            training: vec!["box_on_plane".into()],
            held_out: vec!["inside_corner".into()],
            size: (64, 36),
            rays: 16,
            ray_check: vec!["box_on_plane".into()],
            intensities: vec![0.5, 1.0],
            contrasts: vec![1.0],
            thicknesses: vec![None, Some(0.25)],
        }
    }
}

/// One point of the grid.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Constants {
    /// Intensity `σ`.
    pub intensity: f32,
    /// Contrast `k`.
    pub contrast: f32,
    /// Thickness (units of r; `None`: infinite).
    pub thickness: Option<f32>,
}

impl Constants {
    fn settings(&self, radius: f32) -> SaoSettings {
        SaoSettings {
            radius,
            intensity: self.intensity,
            contrast: self.contrast,
            thickness: self.thickness,
            ..SaoSettings::preset(Quality::Authors)
        }
    }
}

/// Error against the truth (geometry pixels).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Score {
    /// RMSE.
    pub rmse: f64,
    /// Signed mean error (negative: too dark).
    pub bias: f64,
}

/// One scene's result.
#[derive(Clone, Debug, Serialize)]
pub struct SceneFit {
    /// Name or path.
    pub name: String,
    /// In the training set (else held out).
    pub training: bool,
    /// Fraction of pixels covered by geometry.
    pub coverage: f64,
    /// The authors' constants (σ = 1, k = 1, infinitely thick).
    pub authors: Score,
    /// The fitted constants.
    pub fitted: Score,
    /// The best constants for this scene alone (what one global fit gives up).
    pub own_best: (Constants, Score),
    /// RMSE between the truth at N and at 4N rays, when checked.
    pub ray_check_rmse: Option<f64>,
    /// Why the scene could not be used.
    pub error: Option<String>,
}

/// The whole calibration.
#[derive(Clone, Debug, Serialize)]
pub struct CalibrationReport {
    /// Adapter.
    pub adapter: String,
    /// What was asked.
    pub config: CalibrationConfig,
    /// The grid point with the lowest mean training RMSE.
    pub fitted: Constants,
    /// Its mean training RMSE.
    pub fitted_train_rmse: f64,
    /// The authors' mean training RMSE.
    pub authors_train_rmse: f64,
    /// Per scene.
    pub scenes: Vec<SceneFit>,
    /// Seconds the run took.
    pub seconds: f64,
}

/// Every grid point, in a fixed order.
fn grid(c: &CalibrationConfig) -> Vec<Constants> {
    let mut out = Vec::new();
    for &thickness in &c.thicknesses {
        for &contrast in &c.contrasts {
            for &intensity in &c.intensities {
                out.push(Constants {
                    intensity,
                    contrast,
                    thickness,
                });
            }
        }
    }
    out
}

/// Scores of every grid point on one scene, plus the authors' score and the
/// ray check.
struct Scored {
    coverage: f64,
    grid: Vec<Score>,
    authors: Score,
    ray_check_rmse: Option<f64>,
}

fn score_scene(
    gpu: &Gpu,
    c: &CalibrationConfig,
    name: &str,
    points: &[Constants],
    log: &mut impl FnMut(&str),
) -> Result<Scored, String> {
    let scene = crate::sweep::load(name)?;
    let (w, h) = c.size;
    let mut run = SceneRun::of_scene(gpu, &scene, w, h, false, false).map_err(|e| e.to_string())?;
    let r = scene.ao_radius;
    run.render(gpu, &Constants::settings(&AUTHORS_POINT, r), false)
        .map_err(|e| e.to_string())?;
    let z = gpu.read_f32(run.node.linear_depth(), 0, 1);
    let geometry: Vec<bool> = z.iter().map(|&v| !sao_cpu::is_sky(f64::from(v))).collect();
    let coverage = geometry.iter().filter(|&&g| g).count() as f64 / geometry.len().max(1) as f64;
    if coverage == 0.0 {
        return Err(format!("{name}: no geometry in view"));
    }
    let started = std::time::Instant::now();
    let tracer = RayTracer::new(&scene);
    let trace =
        |rays| tracer.visibility_image(&scene.view, &run.camera, w, h, r, rays, Falloff::Reference);
    let truth = trace(c.rays);
    log(&format!(
        "{name}: truth at {} rays in {:.1} s, {:.1}% covered",
        c.rays,
        started.elapsed().as_secs_f64(),
        100.0 * coverage
    ));
    let ray_check_rmse = if c.ray_check.iter().any(|s| s == name) {
        let fine = trace(4 * c.rays);
        let e = errors(&truth, &fine, &geometry).rmse;
        log(&format!(
            "{name}: {} vs {} rays: RMSE {e:.4}",
            c.rays,
            4 * c.rays
        ));
        Some(e)
    } else {
        None
    };
    let mut score = |k: &Constants| -> Result<Score, String> {
        run.render(gpu, &k.settings(r), false)
            .map_err(|e| e.to_string())?;
        let e = errors(&run.visibility(gpu), &truth, &geometry);
        Ok(Score {
            rmse: e.rmse,
            bias: e.bias,
        })
    };
    let authors = score(&AUTHORS_POINT)?;
    let grid = points
        .iter()
        .map(&mut score)
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Scored {
        coverage,
        grid,
        authors,
        ray_check_rmse,
    })
}

const AUTHORS_POINT: Constants = Constants {
    intensity: sao::AUTHORS.intensity,
    contrast: sao::AUTHORS.contrast,
    thickness: sao::AUTHORS.thickness,
};

/// Runs the calibration; `log` gets a line per step.
pub fn run(gpu: &Gpu, c: CalibrationConfig, mut log: impl FnMut(&str)) -> CalibrationReport {
    let started = std::time::Instant::now();
    let points = grid(&c);
    let names: Vec<(String, bool)> = c
        .training
        .iter()
        .map(|s| (s.clone(), true))
        .chain(c.held_out.iter().map(|s| (s.clone(), false)))
        .collect();
    let scored: Vec<(String, bool, Result<Scored, String>)> = names
        .into_iter()
        .map(|(name, training)| {
            let s = score_scene(gpu, &c, &name, &points, &mut log);
            if let Err(e) = &s {
                log(&format!("{name}: failed: {e}"));
            }
            (name, training, s)
        })
        .collect();
    let train: Vec<&Scored> = scored
        .iter()
        .filter(|(_, t, _)| *t)
        .filter_map(|(_, _, s)| s.as_ref().ok())
        .collect();
    let mean = |f: &dyn Fn(&Scored) -> f64| -> f64 {
        train.iter().map(|s| f(s)).sum::<f64>() / train.len().max(1) as f64
    };
    let (best, best_rmse) = (0..points.len())
        .map(|i| (i, mean(&|s: &Scored| s.grid[i].rmse)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap_or((0, f64::NAN));
    let authors_train_rmse = mean(&|s: &Scored| s.authors.rmse);
    let scenes = scored
        .into_iter()
        .map(|(name, training, s)| match s {
            Ok(s) => {
                let own = (0..points.len())
                    .min_by(|&a, &b| s.grid[a].rmse.total_cmp(&s.grid[b].rmse))
                    .unwrap_or(0);
                SceneFit {
                    name,
                    training,
                    coverage: s.coverage,
                    authors: s.authors,
                    fitted: s.grid[best],
                    own_best: (points[own], s.grid[own]),
                    ray_check_rmse: s.ray_check_rmse,
                    error: None,
                }
            }
            Err(e) => {
                let nan = Score {
                    rmse: f64::NAN,
                    bias: f64::NAN,
                };
                SceneFit {
                    name,
                    training,
                    coverage: f64::NAN,
                    authors: nan,
                    fitted: nan,
                    own_best: (AUTHORS_POINT, nan),
                    ray_check_rmse: None,
                    error: Some(e),
                }
            }
        })
        .collect();
    CalibrationReport {
        adapter: gpu.describe(),
        fitted: points.get(best).copied().unwrap_or(AUTHORS_POINT),
        fitted_train_rmse: best_rmse,
        authors_train_rmse,
        config: c,
        scenes,
        seconds: started.elapsed().as_secs_f64(),
    }
}

fn thickness(t: Option<f32>) -> String {
    t.map_or_else(|| "inf".to_string(), |t| format!("{t}"))
}

/// The report as Markdown.
pub fn markdown(r: &CalibrationReport) -> String {
    use std::fmt::Write as _;
    let mut md = String::new();
    let c = &r.config;
    let _ = writeln!(md, "# SAO calibration against the ray-traced truth\n");
    let _ = writeln!(md, "adapter: {}  ", r.adapter);
    let _ = writeln!(
        md,
        "{}x{}, s = 11 with blur (R = 2, stride 1), full resolution; truth: {} cosine-weighted rays a pixel bounded at r, reference falloff (1 - t^2/r^2)^3; geometry pixels only. {} grid points (σ {:?}, k {:?}, t {:?}); {:.0} s.\n",
        c.size.0,
        c.size.1,
        c.rays,
        c.intensities.len() * c.contrasts.len() * c.thicknesses.len(),
        c.intensities,
        c.contrasts,
        c.thicknesses
            .iter()
            .map(|t| thickness(*t))
            .collect::<Vec<_>>(),
        r.seconds
    );
    let f = r.fitted;
    let _ = writeln!(
        md,
        "**Fitted** (lowest mean RMSE over the training scenes): intensity σ = {}, contrast k = {}, thickness t = {} r. Mean training RMSE {:.4} (the authors' constants: {:.4}).\n",
        f.intensity,
        f.contrast,
        thickness(f.thickness),
        r.fitted_train_rmse,
        r.authors_train_rmse
    );
    let _ = writeln!(
        md,
        "| scene | set | covered | authors: RMSE | bias | fitted: RMSE | bias | fitted / authors | best for this scene alone (σ, k, t): RMSE | N vs 4N rays: RMSE |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|");
    for s in &r.scenes {
        let name = crate::report::short(&s.name);
        let set = if s.training { "training" } else { "held out" };
        if let Some(e) = &s.error {
            let _ = writeln!(md, "| {name} | {set} | failed: {e} | | | | | | | |");
            continue;
        }
        let (own, own_score) = s.own_best;
        let _ = writeln!(
            md,
            "| {name} | {set} | {:.1}% | {:.4} | {:+.4} | {:.4} | {:+.4} | {:.2} | ({}, {}, {}): {:.4} | {} |",
            100.0 * s.coverage,
            s.authors.rmse,
            s.authors.bias,
            s.fitted.rmse,
            s.fitted.bias,
            s.fitted.rmse / s.authors.rmse,
            own.intensity,
            own.contrast,
            thickness(own.thickness),
            own_score.rmse,
            s.ray_check_rmse
                .map_or_else(String::new, |e| format!("{e:.4}"))
        );
    }
    md
}
