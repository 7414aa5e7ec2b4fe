//! The deinterleaved sampling pattern against the ray-traced truth: at the
//! defaults (blur on) and the same s, its error is the hashed pattern's
//! within 0.002 RMSE on every procedural sweep scene. The truth is the
//! traced obscurance of the real geometry with the estimator's falloff
//! (`Falloff::of`), sky masked out; both patterns are scored against the
//! same traced image, so its ray noise is common to both.
//! `cargo test --test suite deinterleaved -- --nocapture` prints the table.

use sao::{SamplingPattern, SaoDescriptor, SaoNode, SaoSettings};
use sao_bench::scenes::SceneRun;
use sao_truth::metrics::errors;
use sao_truth::{Falloff, RayTracer};

use crate::common::gpu;

const W: u32 = 160;
const H: u32 = 120;
const RAYS: u32 = 256;

#[test]
fn deinterleaved_sampling_is_as_accurate_as_hashed_against_the_truth() {
    let g = gpu();
    let mut rows = Vec::new();
    let mut failures = Vec::new();
    for name in [
        "courtyard",
        "box_on_plane",
        "sphere_on_plane",
        "inside_corner",
    ] {
        let scene = sao_scene::procedural::by_name(name).unwrap();
        let settings = SaoSettings {
            radius: scene.ao_radius,
            ..Default::default()
        };
        // The default descriptor samples with the hash; then the same
        // prepass through a deinterleaved node.
        let mut run = SceneRun::of_scene(g, &scene, W, H, false, false).expect("scene");
        assert_eq!(SaoDescriptor::default().sampling, SamplingPattern::Hashed);
        run.render(g, &settings, false).expect("render");
        let hashed = run.visibility(g);
        run.node = SaoNode::new(
            &g.device,
            &SaoDescriptor {
                sampling: SamplingPattern::Deinterleaved,
                ..Default::default()
            },
        )
        .expect("node");
        run.render(g, &settings, false).expect("render");
        let deinterleaved = run.visibility(g);
        let mask = run.geometry(g);
        let truth = RayTracer::new(&scene).visibility_image(
            &scene.view,
            &run.camera,
            W,
            H,
            settings.radius,
            RAYS,
            Falloff::of(settings.estimator),
        );
        let (eh, ed) = (
            errors(&hashed, &truth, &mask),
            errors(&deinterleaved, &truth, &mask),
        );
        rows.push(format!(
            "| {name} | {:.4} | {:+.4} | {:.4} | {:+.4} |",
            eh.rmse, eh.bias, ed.rmse, ed.bias
        ));
        assert!(
            eh.count > 0 && hashed != deinterleaved,
            "{name}: the patterns must differ"
        );
        if ed.rmse > eh.rmse + 0.002 {
            failures.push(format!(
                "{name}: deinterleaved RMSE {:.4} against hashed {:.4}",
                ed.rmse, eh.rmse
            ));
        }
    }
    println!(
        "{W}x{H}, defaults (s = 11, blur on), truth: {RAYS} rays, the estimator's falloff, sky masked\n| scene | hashed RMSE | hashed bias | deinterleaved RMSE | deinterleaved bias |\n|---|---|---|---|---|\n{}",
        rows.join("\n")
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
