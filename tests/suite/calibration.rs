//! The truth the calibration relies on, and the calibration itself:
//! - the tracer's primary hits land where the rasterised prepass put depth,
//!   pixel for pixel (same pixel centres, same depth);
//! - the truth's ray count is converged (N against 4N rays);
//! - the calibrated defaults are closer to the truth than the authors'
//!   constants (so losing the calibration fails a test).

use crate::common;

use common::gpu;
use sao::{Quality, SaoSettings};
use sao_bench::scenes::SceneRun;
use sao_truth::metrics::errors;
use sao_truth::{Falloff, RayTracer};

/// Renders `name` at `w` x `h` with `settings` (the scene's radius), and
/// returns (visibility, linear depth, the run).
fn render(name: &str, w: u32, h: u32, settings: SaoSettings) -> (Vec<f32>, Vec<f32>, SceneRun) {
    let g = gpu();
    let scene = sao_scene::procedural::by_name(name).expect("procedural scene");
    let mut run = SceneRun::of_scene(g, &scene, w, h, false, false).expect("scene run");
    let settings = SaoSettings {
        radius: scene.ao_radius,
        ..settings
    };
    run.render(g, &settings, false).expect("render");
    let vis = run.visibility(g);
    let z = g.read_f32(run.node.linear_depth(), 0, 1);
    (vis, z, run)
}

#[test]
fn the_tracers_primary_hits_agree_with_the_rasterised_depth() {
    for name in ["box_on_plane", "courtyard", "fence"] {
        let (w, h) = (160, 90);
        let (_, z, run) = render(name, w, h, SaoSettings::default());
        let scene = sao_scene::procedural::by_name(name).unwrap();
        let hits = RayTracer::new(&scene).primary_hits(&scene.view, &run.camera, w, h);
        let (mut both, mut coverage_differs, mut off) = (0usize, 0usize, 0usize);
        let mut diffs = Vec::new();
        for (zr, hit) in z.iter().zip(&hits) {
            let raster_sky = sao_cpu::is_sky(f64::from(*zr));
            match (raster_sky, hit) {
                (false, Some((_, _, zt))) => {
                    both += 1;
                    let d = (f64::from(*zr) - zt).abs() / zt.abs();
                    diffs.push(d);
                    // Depth32Float reversed-Z rounds z by ~1e-7 relative;
                    // 1e-4 leaves room for the tracer's f32 ray arithmetic.
                    off += usize::from(d > 1e-4);
                }
                (true, None) => {}
                _ => coverage_differs += 1,
            }
        }
        diffs.sort_by(f64::total_cmp);
        let median = diffs.get(diffs.len() / 2).copied().unwrap_or(f64::NAN);
        eprintln!(
            "{name}: median relative z difference {median:e}; {off} of {both} pixels over 1e-4, {coverage_differs} covered by one only"
        );
        assert!(
            median < 1e-5,
            "{name}: median relative z difference {median:e}"
        );
        // A pixel centre on a silhouette may see either surface (the raster's
        // tie rule against the tracer's f32 intersection): at most 0.5%.
        assert!(
            (off + coverage_differs) * 200 <= z.len(),
            "{name}: {off} pixels with different depth, {coverage_differs} covered by only one of raster and tracer, of {}",
            z.len()
        );
        assert!(both * 4 > z.len(), "{name}: only {both} pixels covered");
    }
}

/// RMSE between the truth at 256 and at 1024 rays a pixel, over geometry.
/// The sweep and the calibration use 256: measured here 0.0154
/// (box_on_plane) and 0.0231 (courtyard) at 96x54.
#[test]
fn the_truth_is_converged_at_256_rays() {
    for (name, bound) in [("box_on_plane", 0.025), ("courtyard", 0.035)] {
        let (w, h) = (96, 54);
        let (_, z, run) = render(name, w, h, SaoSettings::default());
        let scene = sao_scene::procedural::by_name(name).unwrap();
        let rt = RayTracer::new(&scene);
        let r = scene.ao_radius;
        let trace =
            |rays| rt.visibility_image(&scene.view, &run.camera, w, h, r, rays, Falloff::Reference);
        let geometry = sao_cpu::geometry_mask(&z);
        let (coarse, fine) = (trace(256), trace(1024));
        let e = errors(&coarse, &fine, &geometry);
        eprintln!("{name}: 256 vs 1024 rays: RMSE {:.4}", e.rmse);
        assert!(e.rmse < bound, "{name}: 256 vs 1024 rays: RMSE {}", e.rmse);
        // And far coarser truth is measurably worse, so the check can fail.
        let e16 = errors(&trace(16), &fine, &geometry);
        assert!(e16.rmse > 2.0 * e.rmse, "{name}: 16 rays {}", e16.rmse);
    }
}

/// The calibrated defaults against the authors' constants on two small
/// scenes: RMSE against the truth must drop to at most `ratio` of theirs
/// (measured at 160x90: box_on_plane 0.0110 against 0.0338, inside_corner
/// 0.0282 against 0.1330).
#[test]
fn the_calibrated_defaults_beat_the_authors_constants() {
    for (name, ratio) in [("box_on_plane", 0.5), ("inside_corner", 0.4)] {
        let (w, h) = (160, 90);
        let (calibrated, z, run) = render(name, w, h, SaoSettings::default());
        let (authors, _, _) = render(name, w, h, SaoSettings::preset(Quality::Authors));
        let scene = sao_scene::procedural::by_name(name).unwrap();
        let truth = RayTracer::new(&scene).visibility_image(
            &scene.view,
            &run.camera,
            w,
            h,
            scene.ao_radius,
            256,
            Falloff::Reference,
        );
        let geometry = sao_cpu::geometry_mask(&z);
        let c = errors(&calibrated, &truth, &geometry);
        let a = errors(&authors, &truth, &geometry);
        eprintln!(
            "{name}: calibrated RMSE {:.4} bias {:+.4}, authors RMSE {:.4} bias {:+.4}",
            c.rmse, c.bias, a.rmse, a.bias
        );
        assert!(
            c.rmse <= ratio * a.rmse,
            "{name}: calibrated {:.4} vs authors {:.4} (ratio bound {ratio})",
            c.rmse,
            a.rmse
        );
    }
}

/// The calibration command runs end to end on its tiny configuration and
/// fits each estimator, the reference one no worse than the authors' on training.
#[test]
fn the_calibration_runs_and_improves_on_its_training_set() {
    let config = sao_bench::calibrate::CalibrationConfig::tiny();
    let report = sao_bench::calibrate::run(gpu(), config, |_| {});
    assert!(report.scenes.iter().all(|s| s.error.is_none()));
    assert!(report.fitted_train_rmse.is_finite());
    // The reference estimator's grid holds the authors' point, so its fit
    // can only match or beat them on the training scenes.
    let reference = report
        .fits
        .iter()
        .find(|f| f.constants.estimator == sao::Estimator::Reference)
        .expect("the reference estimator is fitted");
    assert!(reference.train_rmse <= report.authors_train_rmse + 1e-12);
    assert_eq!(report.fits.len(), 2, "one fit per estimator");
    let md = sao_bench::calibrate::markdown(&report);
    assert!(md.contains("held out") && md.contains("training"));
    assert!(report.scenes.iter().any(|s| s.ray_check_rmse.is_some()));
}
