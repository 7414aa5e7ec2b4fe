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

use crate::config::ser_debug;
use crate::images::write_grey_png;
use crate::results::{short, stem};
use crate::scenes::{SceneRun, load};
use sao::{Estimator, Quality, SaoSettings};
use sao_testkit::Gpu;
use sao_truth::metrics::errors;
use sao_truth::{Falloff, RayTracer};
use serde::Serialize;

/// One estimator's grid (every intensity with every contrast and every
/// thickness of [`CalibrationConfig::thicknesses`]).
#[derive(Clone, Debug, Serialize)]
pub struct Grid {
    /// Estimator.
    #[serde(serialize_with = "ser_debug")]
    pub estimator: Estimator,
    /// Intensities `σ` tried.
    pub intensities: Vec<f32>,
    /// Contrasts `k` tried.
    pub contrasts: Vec<f32>,
}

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
    /// Per estimator, the intensities and contrasts tried.
    pub grids: Vec<Grid>,
    /// Thicknesses tried (units of r; `None`: infinite).
    pub thicknesses: Vec<Option<f32>>,
    /// Where to write each scene's images (truth, fitted, signed and
    /// absolute error against the truth); none when `None`.
    pub images: Option<std::path::PathBuf>,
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
            grids: vec![
                Grid {
                    estimator: Estimator::Reference,
                    intensities: (1..=20).map(|i| 0.05 * i as f32).collect(),
                    contrasts: vec![0.5, 0.7, 0.85, 1.0, 1.25, 1.5],
                },
                // The horizon form is too light at σ = 1 (a first run on the
                // reference's grid ended on its upper edge): its own range.
                Grid {
                    estimator: Estimator::Horizon,
                    intensities: vec![1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0],
                    contrasts: vec![1.0, 1.25, 1.5, 1.75, 2.0, 2.5],
                },
            ],
            thicknesses: vec![None, Some(0.5), Some(0.3), Some(0.2), Some(0.1)],
            images: None,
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
            grids: vec![
                Grid {
                    estimator: Estimator::Reference,
                    intensities: vec![0.5, 1.0],
                    contrasts: vec![1.0],
                },
                Grid {
                    estimator: Estimator::Horizon,
                    intensities: vec![1.0],
                    contrasts: vec![1.0],
                },
            ],
            thicknesses: vec![None, Some(0.25)],
            images: None,
        }
    }
}

/// One point of the grid.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Constants {
    /// Estimator.
    #[serde(serialize_with = "ser_debug")]
    pub estimator: Estimator,
    /// Intensity `σ`.
    pub intensity: f32,
    /// Contrast `k`.
    pub contrast: f32,
    /// Thickness (units of r; `None`: infinite).
    pub thickness: Option<f32>,
}

impl Constants {
    /// The same constants as the node's [`sao::Calibration`] (this type is
    /// its serialisable mirror).
    const fn of(c: sao::Calibration) -> Self {
        Self {
            estimator: c.estimator,
            intensity: c.intensity,
            contrast: c.contrast,
            thickness: c.thickness,
        }
    }

    /// The default taps and blur (the authors' preset, s = 11) with these
    /// constants, at radius `radius`.
    fn settings(&self, radius: f32) -> SaoSettings {
        let c = sao::Calibration {
            estimator: self.estimator,
            intensity: self.intensity,
            contrast: self.contrast,
            thickness: self.thickness,
        };
        c.apply(SaoSettings {
            radius,
            ..SaoSettings::preset(Quality::Authors)
        })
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
    /// The authors' constants (reference estimator, σ = 1, k = 1, infinitely thick).
    pub authors: Score,
    /// With each estimator's fitted constants, in [`CalibrationReport::fits`] order.
    pub fitted: Vec<Score>,
    /// The best grid point for this scene alone (what one global fit gives up).
    pub own_best: (Constants, Score),
    /// RMSE between the truth at N and at 4N rays, when checked.
    pub ray_check_rmse: Option<f64>,
    /// Why the scene could not be used.
    pub error: Option<String>,
}

/// One estimator's fit.
#[derive(Clone, Debug, Serialize)]
pub struct EstimatorFit {
    /// The grid point with the lowest mean training RMSE for this estimator.
    pub constants: Constants,
    /// Its mean training RMSE.
    pub train_rmse: f64,
    /// Its mean held-out RMSE.
    pub held_out_rmse: f64,
}

/// The whole calibration.
#[derive(Clone, Debug, Serialize)]
pub struct CalibrationReport {
    /// Adapter.
    pub adapter: String,
    /// What was asked.
    pub config: CalibrationConfig,
    /// The chosen fit: each estimator's constants minimise its mean training
    /// RMSE; of those, the estimator with the lowest mean held-out RMSE.
    pub fitted: Constants,
    /// Its mean training RMSE.
    pub fitted_train_rmse: f64,
    /// The authors' mean training RMSE.
    pub authors_train_rmse: f64,
    /// The best fit of each estimator.
    pub fits: Vec<EstimatorFit>,
    /// Per scene.
    pub scenes: Vec<SceneFit>,
    /// Seconds the run took.
    pub seconds: f64,
}

/// Every grid point, in a fixed order.
fn grid(c: &CalibrationConfig) -> Vec<Constants> {
    let mut out = Vec::new();
    for g in &c.grids {
        let estimator = g.estimator;
        for &thickness in &c.thicknesses {
            for &contrast in &g.contrasts {
                for &intensity in &g.intensities {
                    out.push(Constants {
                        estimator,
                        intensity,
                        contrast,
                        thickness,
                    });
                }
            }
        }
    }
    out
}

/// Scores of every grid point on one scene, plus the authors' score and the
/// ray check.
struct Scored {
    truth: Vec<f32>,
    geometry: Vec<bool>,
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
    let scene = load(name)?;
    let (w, h) = c.size;
    let mut run = SceneRun::of_scene(gpu, &scene, w, h, false, false).map_err(|e| e.to_string())?;
    let r = scene.ao_radius;
    run.render(gpu, &AUTHORS_POINT.settings(r), false)
        .map_err(|e| e.to_string())?;
    let z = gpu.read_f32(run.node.linear_depth(), 0, 1);
    let geometry = sao_cpu::geometry_mask(&z);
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
        truth,
        geometry,
        coverage,
        grid,
        authors,
        ray_check_rmse,
    })
}

const AUTHORS_POINT: Constants = Constants::of(sao::AUTHORS);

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
    let mean_over = |training: bool, f: &dyn Fn(&Scored) -> f64| -> f64 {
        let v: Vec<f64> = scored
            .iter()
            .filter(|(_, t, _)| *t == training)
            .filter_map(|(_, _, s)| s.as_ref().ok())
            .map(f)
            .collect();
        // NaN when no scene of the set was scored (not a fake 0).
        v.iter().sum::<f64>() / v.len() as f64
    };
    let best_of = |pick: &dyn Fn(&Constants) -> bool| -> Option<usize> {
        (0..points.len())
            .filter(|&i| pick(&points[i]))
            .map(|i| (i, mean_over(true, &|s: &Scored| s.grid[i].rmse)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    };
    let best_per: Vec<usize> = c
        .grids
        .iter()
        .filter_map(|g| best_of(&|k: &Constants| k.estimator == g.estimator))
        .collect();
    // Within an estimator the constants are fitted on the training scenes;
    // between estimator forms (a choice of model, not of constants) the one
    // with the lower held-out mean wins (training when nothing is held out).
    let held_out_mean = |i: usize| {
        let m = mean_over(false, &|s: &Scored| s.grid[i].rmse);
        if !m.is_finite() {
            mean_over(true, &|s: &Scored| s.grid[i].rmse)
        } else {
            m
        }
    };
    let best = best_per
        .iter()
        .copied()
        .min_by(|&a, &b| held_out_mean(a).total_cmp(&held_out_mean(b)))
        .unwrap_or(0);
    let fits: Vec<EstimatorFit> = best_per
        .iter()
        .map(|&i| EstimatorFit {
            constants: points[i],
            train_rmse: mean_over(true, &|s: &Scored| s.grid[i].rmse),
            held_out_rmse: mean_over(false, &|s: &Scored| s.grid[i].rmse),
        })
        .collect();
    let authors_train_rmse = mean_over(true, &|s: &Scored| s.authors.rmse);
    let fitted_train_rmse = mean_over(true, &|s: &Scored| s.grid[best].rmse);
    let mut scenes = Vec::new();
    for (name, training, s) in scored {
        match s {
            Ok(s) => {
                let own = (0..points.len())
                    .min_by(|&a, &b| s.grid[a].rmse.total_cmp(&s.grid[b].rmse))
                    .unwrap_or(0);
                if let Some(dir) = &c.images
                    && let Err(e) = write_images(gpu, &c, dir, &name, &s, &points[best])
                {
                    log(&format!("{name}: images not written: {e}"));
                }
                scenes.push(SceneFit {
                    name,
                    training,
                    coverage: s.coverage,
                    authors: s.authors,
                    fitted: best_per.iter().map(|&i| s.grid[i]).collect(),
                    own_best: (points[own], s.grid[own]),
                    ray_check_rmse: s.ray_check_rmse,
                    error: None,
                });
            }
            Err(e) => {
                let nan = Score {
                    rmse: f64::NAN,
                    bias: f64::NAN,
                };
                scenes.push(SceneFit {
                    name,
                    training,
                    coverage: f64::NAN,
                    authors: nan,
                    fitted: vec![nan; best_per.len()],
                    own_best: (AUTHORS_POINT, nan),
                    ray_check_rmse: None,
                    error: Some(e),
                });
            }
        }
    }
    CalibrationReport {
        adapter: gpu.describe(),
        fitted: points.get(best).copied().unwrap_or(AUTHORS_POINT),
        fitted_train_rmse,
        authors_train_rmse,
        fits,
        config: c,
        scenes,
        seconds: started.elapsed().as_secs_f64(),
    }
}

/// Writes `<scene>_truth.png`, `<scene>_sao.png` (the fitted constants),
/// `<scene>_error_signed.png` (red: SAO darker than the truth, blue:
/// lighter; full colour at an error of 0.25) and `<scene>_error_abs.png`
/// (|error| x 4, grey). Sky is black in the error images.
fn write_images(
    gpu: &Gpu,
    c: &CalibrationConfig,
    dir: &std::path::Path,
    name: &str,
    s: &Scored,
    k: &Constants,
) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| e.to_string())?;
    let scene = load(name)?;
    let (w, h) = c.size;
    let mut run = SceneRun::of_scene(gpu, &scene, w, h, false, false).map_err(|e| e.to_string())?;
    run.render(gpu, &k.settings(scene.ao_radius), false)
        .map_err(|e| e.to_string())?;
    let vis = run.visibility(gpu);
    let stem = stem(name);
    let err = |e: image::ImageError| e.to_string();
    write_grey_png(&dir.join(format!("{stem}_truth.png")), w, h, &s.truth).map_err(err)?;
    write_grey_png(&dir.join(format!("{stem}_sao.png")), w, h, &vis).map_err(err)?;
    let diff: Vec<f32> = vis
        .iter()
        .zip(&s.truth)
        .zip(&s.geometry)
        .map(|((a, t), &g)| if g { a - t } else { 0.0 })
        .collect();
    let abs: Vec<f32> = diff.iter().map(|d| 4.0 * d.abs()).collect();
    write_grey_png(&dir.join(format!("{stem}_error_abs.png")), w, h, &abs).map_err(err)?;
    let rgb: Vec<u8> = diff
        .iter()
        .flat_map(|&d| {
            let v = ((d.abs() * 4.0).min(1.0) * 255.0).round() as u8;
            if d < 0.0 { [v, 0, 0] } else { [0, 0, v] }
        })
        .collect();
    image::RgbImage::from_raw(w, h, rgb)
        .ok_or("size")?
        .save(dir.join(format!("{stem}_error_signed.png")))
        .map_err(err)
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
        "{}x{}, s = 11 with blur (R = 2, stride 1), full resolution; truth: {} cosine-weighted rays a pixel bounded at r, reference falloff (1 - t^2/r^2)^3; geometry pixels only. {} grid points, thickness t in {:?}; {:.0} s.\n",
        c.size.0,
        c.size.1,
        c.rays,
        grid(c).len(),
        c.thicknesses
            .iter()
            .map(|t| thickness(*t))
            .collect::<Vec<_>>(),
        r.seconds
    );
    for g in &c.grids {
        let _ = writeln!(
            md,
            "- {:?}: σ in {:?}, k in {:?}",
            g.estimator, g.intensities, g.contrasts
        );
    }
    let _ = writeln!(md);
    let f = r.fitted;
    let _ = writeln!(
        md,
        "**Fitted**: each estimator's constants minimise its mean RMSE over the training scenes; between the estimators, the one with the lower mean RMSE on the held-out scenes is chosen: {:?} estimator, intensity σ = {}, contrast k = {}, thickness t = {} r. Mean training RMSE {:.4} (the authors' constants: {:.4}).\n",
        f.estimator,
        f.intensity,
        f.contrast,
        thickness(f.thickness),
        r.fitted_train_rmse,
        r.authors_train_rmse
    );
    let _ = writeln!(
        md,
        "| estimator | best σ | k | t | mean RMSE, training | mean RMSE, held out |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    for e in &r.fits {
        let k = e.constants;
        let _ = writeln!(
            md,
            "| {:?} | {} | {} | {} | {:.4} | {:.4} |",
            k.estimator,
            k.intensity,
            k.contrast,
            thickness(k.thickness),
            e.train_rmse,
            e.held_out_rmse
        );
    }
    let heads: Vec<String> = r
        .fits
        .iter()
        .map(|e| format!("{:?} fitted: RMSE | bias", e.constants.estimator))
        .collect();
    let _ = writeln!(
        md,
        "\n| scene | set | covered | authors: RMSE | bias | {} | best for this scene alone (estimator, σ, k, t): RMSE | N vs 4N rays: RMSE |",
        heads.join(" | ")
    );
    let _ = writeln!(
        md,
        "|---|---|---|---|---|{}---|---|",
        "---|---|".repeat(r.fits.len())
    );
    for s in &r.scenes {
        let name = short(&s.name);
        let set = if s.training { "training" } else { "held out" };
        if let Some(e) = &s.error {
            let _ = writeln!(md, "| {name} | {set} | failed: {e} |");
            continue;
        }
        let (own, own_score) = s.own_best;
        let fitted: Vec<String> = s
            .fitted
            .iter()
            .map(|f| format!("{:.4} | {:+.4}", f.rmse, f.bias))
            .collect();
        let _ = writeln!(
            md,
            "| {name} | {set} | {:.1}% | {:.4} | {:+.4} | {} | ({:?}, {}, {}, {}): {:.4} | {} |",
            100.0 * s.coverage,
            s.authors.rmse,
            s.authors.bias,
            fitted.join(" | "),
            own.estimator,
            own.intensity,
            own.contrast,
            thickness(own.thickness),
            own_score.rmse,
            s.ray_check_rmse
                .map_or_else(String::new, |e| format!("{e:.4}"))
        );
    }
    if let Some(dir) = &r.config.images {
        let _ = writeln!(
            md,
            "\nImages per scene in `{}`: `<scene>_truth.png`, `<scene>_sao.png` (fitted constants), `<scene>_error_signed.png` (red: darker than the truth, blue: lighter, full at 0.25), `<scene>_error_abs.png` (|error| x 4).",
            dir.display()
        );
    }
    md
}
