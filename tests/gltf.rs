//! glTF loading: real files from ../shared/scenes keep node names and
//! hierarchy and render through the node; bad files give errors naming them.

mod common;

use sao::{DepthConvention, SaoSettings};
use sao_scene::{SceneError, load_gltf};
use std::path::PathBuf;

/// The shared scenes folder: $SAO_SCENES, else ../shared/scenes beside the
/// checkout. Fails (never skips) when neither exists.
fn scenes() -> PathBuf {
    let dir = std::env::var_os("SAO_SCENES")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/scenes"));
    assert!(
        dir.join("SOURCES.md").exists(),
        "shared scenes not found at {} (set SAO_SCENES)",
        dir.display()
    );
    dir
}

#[test]
fn the_cornell_box_loads_and_renders() {
    let scene = load_gltf(scenes().join("classic/cornell_box.glb")).expect("load");
    assert_eq!(scene.triangle_count(), 32, "SOURCES.md lists 32 triangles");
    assert!(scene.objects.iter().all(|o| !o.name.is_empty()));
    let view = scene.view;
    let s = SaoSettings {
        radius: scene.ao_radius,
        ..Default::default()
    };
    let f = common::run(
        &scene,
        view,
        common::camera(&view, DepthConvention::ReversedZ),
        &s,
        96,
        96,
    );
    let covered = f.ao.iter().filter(|a| a[1] < 1.0).count();
    assert!(covered > 96 * 96 / 4, "the box covers {covered} px");
    assert!(
        f.ao.iter()
            .all(|a| a[0].is_finite() && (0.0..=1.0).contains(&a[0]))
    );
    // The framing view sees the box from outside (a convex shape: the
    // ray-traced truth is 1 everywhere at its radius); the picture must be
    // close to that truth. (An earlier version asserted a dark corner here,
    // which was the authors' constants darkening edges the truth leaves open.)
    let truth = sao_truth::RayTracer::new(&scene).visibility_image(
        &view,
        &common::camera(&view, DepthConvention::ReversedZ),
        96,
        96,
        scene.ao_radius,
        256,
        sao_truth::Falloff::Reference,
    );
    let geometry: Vec<bool> = f.ao.iter().map(|a| a[1] < 1.0).collect();
    let vis: Vec<f32> = f.ao.iter().map(|a| a[0]).collect();
    let darkest = |img: &[f32]| {
        img.iter()
            .zip(&geometry)
            .filter(|(_, g)| **g)
            .map(|(v, _)| *v)
            .fold(1.0, f32::min)
    };
    let e = sao_truth::metrics::errors(&vis, &truth, &geometry);
    println!(
        "darkest geometry pixel: {} (truth {}); RMSE vs truth {:.4}, bias {:+.4}",
        darkest(&vis),
        darkest(&truth),
        e.rmse,
        e.bias
    );
    assert!(e.rmse < 0.02, "RMSE vs truth {}", e.rmse);
    assert!(e.bias.abs() < 0.01, "bias vs truth {}", e.bias);
}

#[test]
fn the_medical_body_keeps_one_named_node_per_organ() {
    let scene = load_gltf(scenes().join("medical/hra_vh_male_organs.glb")).expect("load");
    assert_eq!(scene.triangle_count(), 1_021_248, "SOURCES.md's count");
    let organs: Vec<&str> = scene
        .objects
        .iter()
        .filter(|o| o.parent.is_none())
        .map(|o| o.name.as_str())
        .collect();
    // The file's JSON lists 340 nodes, 23 of them roots (one per organ or organ
    // system; SOURCES.md rounds this to "24 organs").
    assert_eq!(scene.objects.len(), 340);
    assert_eq!(organs.len(), 23, "{organs:?}");
    assert!(organs.iter().all(|n| n.starts_with("VH_M_")), "{organs:?}");
    assert!(
        organs.contains(&"VH_M_heart") && organs.contains(&"VH_M_colon"),
        "{organs:?}"
    );
    // Children point at earlier objects (parents come first).
    assert!(
        scene
            .objects
            .iter()
            .enumerate()
            .all(|(i, o)| o.parent.is_none_or(|p| p < i))
    );
}

#[test]
fn bad_files_name_the_file_and_the_reason() {
    let missing = PathBuf::from("/nonexistent/scene.glb");
    match load_gltf(&missing) {
        Err(e @ SceneError::Gltf { .. }) => {
            assert!(e.to_string().contains("/nonexistent/scene.glb"), "{e}")
        }
        other => panic!("expected Gltf error, got {other:?}"),
    }
    let junk = std::env::temp_dir().join(format!("sao-junk-{}.glb", std::process::id()));
    std::fs::write(&junk, b"this is not a glTF file").unwrap();
    let err = load_gltf(&junk).expect_err("junk must not load");
    assert!(
        err.to_string().contains(&junk.display().to_string()),
        "{err}"
    );
    std::fs::remove_file(&junk).ok();
    let err = sao_scene::procedural::by_name("atrium").expect_err("unknown name");
    assert!(
        err.to_string().contains("atrium") && err.to_string().contains("courtyard"),
        "{err}"
    );
}

#[test]
fn a_node_cycle_is_rejected_not_followed() {
    // Node 0's child is node 1, whose child is node 0. The gltf crate accepts
    // this; before the loader tracked visited nodes it looped forever.
    let json = br#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],
        "nodes":[{"children":[1]},{"children":[0]}]}"#;
    match sao_scene::load_gltf_slice(json, "cycle.gltf") {
        Err(e @ SceneError::BadHierarchy { .. }) => {
            assert!(e.to_string().contains("cycle.gltf"), "{e}")
        }
        other => panic!("a cyclic node tree must be rejected, got {other:?}"),
    }
}

#[test]
fn a_file_that_panics_the_gltf_parser_gives_an_error() {
    // Found by `fuzz/` (gltf_scene): gltf-json 1.4.1 indexes out of bounds
    // while validating the first, gltf 1.4.1's accessor reader hits
    // `unreachable!` on the second. The loader must report both, not panic.
    for (name, bytes) in [
        (
            "validation.glb",
            &include_bytes!("data/gltf_json_panic.glb")[..],
        ),
        (
            "reader.glb",
            &include_bytes!("data/gltf_reader_panic.glb")[..],
        ),
    ] {
        match sao_scene::load_gltf_slice(bytes, name) {
            Err(e @ SceneError::ParserPanic { .. }) => assert!(e.to_string().contains(name), "{e}"),
            other => panic!("{name}: expected ParserPanic, got {other:?}"),
        }
    }
}
