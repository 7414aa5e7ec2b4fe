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
use sao::{Estimator, LayerCombine, Quality, SaoSettings};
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
    /// Separations Δ (units of r) of the second depth layer at which the
    /// truth's occlusion is split by layer ([`sao_truth::LayeredVisibility`]):
    /// the ceilings of one- and two-layer estimators, per scene.
    pub layer_separations: Vec<f32>,
    /// The two-layer node's grid, fitted on its own over the same training
    /// scenes (`None`: one layer only).
    pub two_layer: Option<TwoLayerGrid>,
    /// Taps (radius steps, angle steps) of the converged estimator reported
    /// with each fit (no spiral noise, no blur, mip 0 at every tap).
    pub converged_steps: (u32, u32),
}

/// The two-layer grid: the reference estimator, infinitely thick, every
/// intensity with every contrast, combine rule and separation.
#[derive(Clone, Debug, Serialize)]
pub struct TwoLayerGrid {
    /// Combine rules tried.
    #[serde(serialize_with = "ser_debug")]
    pub combines: Vec<LayerCombine>,
    /// Separations Δ tried, units of r.
    pub separations: Vec<f32>,
    /// Intensities `σ` tried.
    pub intensities: Vec<f32>,
    /// Contrasts `k` tried.
    pub contrasts: Vec<f32>,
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
            layer_separations: vec![0.1, 0.25, 0.5],
            two_layer: Some(TwoLayerGrid {
                combines: vec![LayerCombine::Sum, LayerCombine::Max],
                separations: vec![0.1, 0.25, 0.5],
                intensities: (1..=20).map(|i| 0.05 * i as f32).collect(),
                contrasts: vec![0.5, 0.7, 0.85, 1.0, 1.25, 1.5],
            }),
            converged_steps: (16, 32),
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
            layer_separations: vec![0.25],
            two_layer: Some(TwoLayerGrid {
                combines: vec![LayerCombine::Sum],
                separations: vec![0.25],
                intensities: vec![0.25],
                contrasts: vec![1.25],
            }),
            converged_steps: (4, 8),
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
    /// With a second depth layer: its combine rule and separation.
    pub layers: Option<Layers>,
}

/// The second depth layer of a grid point.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Layers {
    /// How each tap combines its two terms.
    #[serde(serialize_with = "ser_debug")]
    pub combine: LayerCombine,
    /// Separation Δ, units of r.
    pub separation: f32,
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
            layers: None,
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
        let s = c.apply(SaoSettings {
            radius,
            ..SaoSettings::preset(Quality::Authors)
        });
        match self.layers {
            Some(l) => SaoSettings {
                layer_combine: l.combine,
                layer_separation: l.separation,
                ..s
            },
            None => s,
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

/// What a perfect estimator that sees only some depth layers reaches on one
/// scene: the truth restricted to the occluders those layers hold, scored
/// against the whole truth (geometry pixels).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Ceiling {
    /// Separation Δ of the second layer, in units of r.
    pub delta_r: f32,
    /// Occluders in the first depth layer only: the best any one-layer
    /// estimator (SAO on a depth buffer) can do.
    pub first_layer: Score,
    /// Occluders in the first two layers.
    pub two_layers: Score,
    /// Share of the truth's occlusion whose occluder lies in the first layer,
    /// the second, hidden deeper, and off screen (sums to 1).
    pub shares: [f64; 4],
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
    /// Per entry of [`CalibrationConfig::layer_separations`], the ceilings.
    pub ceilings: Vec<Ceiling>,
    /// With the two-layer fit ([`CalibrationReport::two_layer`]).
    pub two_layer: Option<Score>,
    /// The converged estimator (no noise, no blur) with the chosen one-layer
    /// fit, and with the two-layer fit.
    pub converged: Option<Score>,
    /// See [`Self::converged`].
    pub converged_two_layer: Option<Score>,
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
    /// The two-layer fit (lowest mean training RMSE over the two-layer grid).
    pub two_layer: Option<EstimatorFit>,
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
                        layers: None,
                    });
                }
            }
        }
    }
    if let Some(g) = &c.two_layer {
        for &combine in &g.combines {
            for &separation in &g.separations {
                for &contrast in &g.contrasts {
                    for &intensity in &g.intensities {
                        out.push(Constants {
                            estimator: Estimator::Reference,
                            intensity,
                            contrast,
                            thickness: None,
                            layers: Some(Layers {
                                combine,
                                separation,
                            }),
                        });
                    }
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
    ceilings: Vec<Ceiling>,
    /// The first layer's linear depth, and per separation tried the second's.
    z: Vec<f32>,
    z2: Vec<(f32, Vec<f32>)>,
    camera: sao::SaoCamera,
    radius: f32,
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
    let deltas: Vec<f32> = c.layer_separations.iter().map(|d| d * r).collect();
    let layered = tracer.layered_visibility_images(
        &scene.view,
        &run.camera,
        w,
        h,
        r,
        c.rays,
        Falloff::Reference,
        &deltas,
    );
    let truth = layered
        .first()
        .map_or_else(|| trace(c.rays), |l| l.truth.clone());
    let score_of = |v: &[f32]| {
        let e = errors(v, &truth, &geometry);
        Score {
            rmse: e.rmse,
            bias: e.bias,
        }
    };
    let ceilings: Vec<Ceiling> = layered
        .iter()
        .zip(&c.layer_separations)
        .map(|(l, &delta_r)| Ceiling {
            delta_r,
            first_layer: score_of(&l.first_layer_ceiling()),
            two_layers: score_of(&l.two_layer_ceiling()),
            shares: l.shares(&geometry),
        })
        .collect();
    for k in &ceilings {
        log(&format!(
            "{name}: Δ = {} r: one-layer ceiling RMSE {:.4} ({:+.4}), two layers {:.4} ({:+.4}); occlusion from first/second/hidden/off screen {:.0}/{:.0}/{:.0}/{:.0}%",
            k.delta_r,
            k.first_layer.rmse,
            k.first_layer.bias,
            k.two_layers.rmse,
            k.two_layers.bias,
            100.0 * k.shares[0],
            100.0 * k.shares[1],
            100.0 * k.shares[2],
            100.0 * k.shares[3]
        ));
    }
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
    let mut run2 = if points.iter().any(|k| k.layers.is_some()) {
        let mut r2 =
            SceneRun::of_scene(gpu, &scene, w, h, false, false).map_err(|e| e.to_string())?;
        r2.set_second_layer(gpu, true);
        Some(r2)
    } else {
        None
    };
    let mut z2 = Vec::new();
    let mut score = |k: &Constants| -> Result<Score, String> {
        let run = match (k.layers, run2.as_mut()) {
            (Some(_), Some(r2)) => r2,
            _ => &mut run,
        };
        run.render(gpu, &k.settings(r), false)
            .map_err(|e| e.to_string())?;
        if let (Some(l), Some(second)) = (k.layers, run.node.second_linear_depth())
            && !z2.iter().any(|(d, _)| *d == l.separation)
        {
            z2.push((l.separation, gpu.read_f32(second, 0, 1)));
        }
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
        ceilings,
        z,
        z2,
        camera: run.camera,
        radius: r,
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
        .filter_map(|g| best_of(&|k: &Constants| k.estimator == g.estimator && k.layers.is_none()))
        .collect();
    let best_two = best_of(&|k: &Constants| k.layers.is_some());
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
    let two_layer = best_two.map(|i| EstimatorFit {
        constants: points[i],
        train_rmse: mean_over(true, &|s: &Scored| s.grid[i].rmse),
        held_out_rmse: mean_over(false, &|s: &Scored| s.grid[i].rmse),
    });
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
                let (w, h) = c.size;
                let geometry = &s.geometry;
                let converged = |k: &Constants, second: Option<&[f32]>| {
                    let r = s.radius;
                    let v = crate::converged::converged_layers_parallel(
                        &s.camera,
                        &k.settings(r),
                        &s.z,
                        second,
                        w,
                        h,
                        c.converged_steps,
                    );
                    let e = errors(&v, &s.truth, geometry);
                    Score {
                        rmse: e.rmse,
                        bias: e.bias,
                    }
                };
                let converged_one = points.get(best).map(|k| converged(k, None));
                let converged_two = best_two.and_then(|i| {
                    let k = &points[i];
                    let l = k.layers?;
                    let z2 = s.z2.iter().find(|(d, _)| *d == l.separation)?;
                    Some(converged(k, Some(&z2.1)))
                });
                log(&format!(
                    "{name}: converged one layer {:?}, two layers {:?}",
                    converged_one.map(|e| e.rmse),
                    converged_two.map(|e| e.rmse)
                ));
                scenes.push(SceneFit {
                    name,
                    training,
                    coverage: s.coverage,
                    authors: s.authors,
                    fitted: best_per.iter().map(|&i| s.grid[i]).collect(),
                    own_best: (points[own], s.grid[own]),
                    ray_check_rmse: s.ray_check_rmse,
                    ceilings: s.ceilings.clone(),
                    two_layer: best_two.map(|i| s.grid[i]),
                    converged: converged_one,
                    converged_two_layer: converged_two,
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
                    ceilings: Vec::new(),
                    two_layer: None,
                    converged: None,
                    converged_two_layer: None,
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
        two_layer,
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
    md.push_str(&ceilings_markdown(r));
    md.push_str(&two_layer_markdown(r));
    if let Some(dir) = &r.config.images {
        let _ = writeln!(
            md,
            "\nImages per scene in `{}`: `<scene>_truth.png`, `<scene>_sao.png` (fitted constants), `<scene>_error_signed.png` (red: darker than the truth, blue: lighter, full at 0.25), `<scene>_error_abs.png` (|error| x 4).",
            dir.display()
        );
    }
    md
}

/// The ceilings table: per scene, the fitted constants' error beside what a
/// perfect one-layer and two-layer estimator reach on the same truth.
pub fn ceilings_markdown(r: &CalibrationReport) -> String {
    use std::fmt::Write as _;
    let mut md = String::new();
    let Some(chosen) = r.fits.iter().position(|e| e.constants == r.fitted) else {
        return md;
    };
    let _ = writeln!(
        md,
        "\n## What one depth layer can ever reach\n\nThe same truth with each ray's occlusion counted only when its first hit lies in the first depth layer at the hit's own pixel (within {} r of its view depth, or the layer's depth step to the next pixel where that is larger: the ceiling of any estimator that reads one depth buffer), or in the first two layers (the second: the nearest surface at least Δ behind the first in view depth, what a depth peel with separation Δ stores). Shares: of the truth's occlusion over geometry pixels, where the occluder lies: first layer / second / hidden deeper / off screen. RMSE (bias) against the full truth; the fitted column is the node with the fitted constants.\n",
        sao_truth::MATCH_RADII
    );
    let _ = writeln!(
        md,
        "| scene | set | fitted SAO | Δ (r) | one-layer ceiling | two-layer ceiling | occlusion shares (first / second / hidden / off screen) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for s in r.scenes.iter().filter(|s| s.error.is_none()) {
        let set = if s.training { "training" } else { "held out" };
        let fitted = s.fitted[chosen];
        for k in &s.ceilings {
            let _ = writeln!(
                md,
                "| {} | {set} | {:.4} ({:+.4}) | {} | {:.4} ({:+.4}) | {:.4} ({:+.4}) | {:.0}% / {:.0}% / {:.0}% / {:.0}% |",
                short(&s.name),
                fitted.rmse,
                fitted.bias,
                k.delta_r,
                k.first_layer.rmse,
                k.first_layer.bias,
                k.two_layers.rmse,
                k.two_layers.bias,
                100.0 * k.shares[0],
                100.0 * k.shares[1],
                100.0 * k.shares[2],
                100.0 * k.shares[3]
            );
        }
    }
    md
}

/// The two-layer table: the two-layer fit beside the one-layer fit, the
/// converged estimators and the ceilings at the fit's separation.
pub fn two_layer_markdown(r: &CalibrationReport) -> String {
    use std::fmt::Write as _;
    let mut md = String::new();
    let (Some(fit), Some(chosen)) = (
        &r.two_layer,
        r.fits.iter().position(|e| e.constants == r.fitted),
    ) else {
        return md;
    };
    let k = fit.constants;
    let Some(l) = k.layers else { return md };
    let _ = writeln!(
        md,
        "\n## Two depth layers\n\n**Two-layer fit**: over {:?} combine rules, separations Δ in {:?} r, σ in {:?} and k in {:?} (reference estimator, infinitely thick), the lowest mean training RMSE: {:?}, Δ = {} r, σ = {}, k = {}: training {:.4}, held out {:.4} (one layer: {:.4}, {:.4}). Converged: the same estimator with {}x{} stratified taps at mip 0, no noise, no blur. Ceilings at the fit's Δ.\n",
        r.config
            .two_layer
            .as_ref()
            .map(|g| g.combines.clone())
            .unwrap_or_default(),
        r.config
            .two_layer
            .as_ref()
            .map(|g| g.separations.clone())
            .unwrap_or_default(),
        r.config
            .two_layer
            .as_ref()
            .map(|g| g.intensities.clone())
            .unwrap_or_default(),
        r.config
            .two_layer
            .as_ref()
            .map(|g| g.contrasts.clone())
            .unwrap_or_default(),
        l.combine,
        l.separation,
        k.intensity,
        k.contrast,
        fit.train_rmse,
        fit.held_out_rmse,
        r.fits[chosen].train_rmse,
        r.fits[chosen].held_out_rmse,
        r.config.converged_steps.0,
        r.config.converged_steps.1,
    );
    let _ = writeln!(
        md,
        "| scene | set | one layer: RMSE (bias) | converged | two layers: RMSE (bias) | converged | ceiling, one layer | ceiling, two layers |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
    let f = |s: Option<Score>| {
        s.map_or_else(|| "-".into(), |s| format!("{:.4} ({:+.4})", s.rmse, s.bias))
    };
    for s in r.scenes.iter().filter(|s| s.error.is_none()) {
        let ceiling = s.ceilings.iter().find(|c| c.delta_r == l.separation);
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} |",
            short(&s.name),
            if s.training { "training" } else { "held out" },
            f(s.fitted.get(chosen).copied()),
            f(s.converged),
            f(s.two_layer),
            f(s.converged_two_layer),
            f(ceiling.map(|c| c.first_layer)),
            f(ceiling.map(|c| c.two_layers)),
        );
    }
    md
}
