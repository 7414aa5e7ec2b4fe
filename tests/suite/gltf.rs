//! glTF loading: real files from ../shared/scenes keep node names and
//! hierarchy and render through the node; bad files give errors naming them.

use crate::common;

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
            &include_bytes!("../data/gltf_json_panic.glb")[..],
        ),
        (
            "reader.glb",
            &include_bytes!("../data/gltf_reader_panic.glb")[..],
        ),
    ] {
        // The loader checks both before the crate sees them: typed errors,
        // not caught panics.
        match sao_scene::load_gltf_slice(bytes, name) {
            Err(SceneError::ParserPanic { .. }) | Ok(_) => {
                panic!("{name}: expected a typed error")
            }
            Err(e) => assert!(e.to_string().contains(name), "{e}"),
        }
    }
}

use crate::fuzz_bodies;

/// Writes `scene/scene.gltf` with a buffer URI under the fuzz root and loads it.
fn load_with_uri(uri: &str) -> Result<sao_scene::Scene, SceneError> {
    let root = fuzz_bodies::fuzz_root();
    let path = root.join("scene").join(format!("named-{}.gltf", uri.len()));
    std::fs::write(&path, fuzz_bodies::triangle_gltf(uri)).unwrap();
    let r = load_gltf(&path);
    std::fs::remove_file(&path).ok();
    r
}

fn refused(uri: &str) -> String {
    match load_with_uri(uri) {
        Err(e @ SceneError::Uri { .. }) => e.to_string(),
        other => panic!("URI `{uri}` must be refused, got {other:?}"),
    }
}

#[test]
fn buffer_uris_stay_inside_the_scene_folder() {
    let root = fuzz_bodies::fuzz_root();
    let secret = root.join("secret.bin");
    let secret_s = secret.display().to_string();
    // Escapes, absolute paths, file: outside, encodings, links, devices.
    for uri in [
        "../secret.bin".to_string(),
        "sub/../../secret.bin".into(),
        "%2e%2e/secret.bin".into(),
        "..%2Fsecret.bin".into(),
        "..\\secret.bin".into(),
        secret_s.clone(),
        format!("file://{secret_s}"),
        "file:///dev/zero".into(),
        "/dev/zero".into(),
        "link.bin".into(),
        "zero.bin".into(),
        "sub".into(),
        "http://example.com/scene.bin".into(),
        "inner%00.bin".into(),
    ] {
        let e = refused(&uri);
        assert!(e.contains("refused"), "{e}");
    }
    assert!(refused("../secret.bin").contains("leaves the scene's folder"));
    assert!(refused("link.bin").contains("outside the scene's folder"));
    // Inside the folder: relative (with a harmless `..`), percent-encoded,
    // and a file: URI that names a file inside it.
    let inner = root.join("scene/sub/inner.bin").canonicalize().unwrap();
    for uri in [
        "sub/inner.bin".to_string(),
        "sub/./x/../inner.bin".into(),
        "sub/%69nner.bin".into(),
        format!("file://{}", inner.display()),
    ] {
        let scene = load_with_uri(&uri).unwrap_or_else(|e| panic!("`{uri}`: {e}"));
        assert_eq!(scene.objects[0].positions[0].x, 0.5, "{uri}");
    }
}

#[test]
fn a_scene_in_memory_cannot_name_files() {
    let json = fuzz_bodies::triangle_gltf("../secret.bin");
    match sao_scene::load_gltf_slice(json.as_bytes(), "memory.gltf") {
        Err(e @ SceneError::Uri { .. }) => assert!(e.to_string().contains("memory"), "{e}"),
        other => panic!("expected a Uri error, got {other:?}"),
    }
    // A data: URI is decoded in memory.
    let b64 = "AAAAAAAAAAAAAAAAAAAAAAAAgD8AAAAAAAAAAAAAAAAAAIA/";
    let json = fuzz_bodies::triangle_gltf(&format!("data:application/octet-stream;base64,{b64}"));
    let scene = sao_scene::load_gltf_slice(json.as_bytes(), "data.gltf").expect("data: URI");
    assert_eq!(scene.triangle_count(), 1);
}

#[test]
fn images_are_never_decoded_or_opened() {
    // A scene whose textures are KTX2, WebP and a missing PNG: the loader
    // reads geometry only, so it loads.
    let json = fuzz_bodies::triangle_gltf("sub/inner.bin").replacen(
        r#""asset":{"version":"2.0"},"#,
        r#""asset":{"version":"2.0"},
        "extensionsUsed":["KHR_texture_basisu","EXT_texture_webp"],
        "images":[{"uri":"missing.png"},{"uri":"t.ktx2","mimeType":"image/ktx2"},{"uri":"t.webp","mimeType":"image/webp"},{"uri":"../secret.bin"}],
        "textures":[{"source":0},{"source":1},{"source":2},{"source":3}],
        "materials":[{"pbrMetallicRoughness":{"baseColorTexture":{"index":1}}}],"#,
        1,
    );
    let path = fuzz_bodies::fuzz_root().join("scene/textured.gltf");
    std::fs::write(&path, json).unwrap();
    let scene = load_gltf(&path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(scene.triangle_count(), 1);
}

#[test]
fn caps_are_checked_before_allocating() {
    use sao_scene::{LoadLimits, load_gltf_slice_with};
    // A buffer declaring 1 TiB: refused from the declaration alone.
    let json = fuzz_bodies::triangle_gltf("sub/inner.bin").replace(
        r#""buffers":[{"byteLength":36"#,
        r#""buffers":[{"byteLength":1099511627776"#,
    );
    let path = fuzz_bodies::fuzz_root().join("scene/huge.gltf");
    std::fs::write(&path, &json).unwrap();
    match load_gltf(&path) {
        Err(SceneError::TooLarge {
            what: "buffer bytes",
            value,
            ..
        }) => {
            assert!(value > 1 << 40)
        }
        other => panic!("expected TooLarge, got {other:?}"),
    }
    // One mesh used by 1000 nodes: the vertex cap counts every instance.
    let nodes: Vec<String> = (0..1000).map(|_| r#"{"mesh":0}"#.to_string()).collect();
    let roots: Vec<String> = (0..1000).map(|i| i.to_string()).collect();
    let b64 = "AAAAAAAAAAAAAAAAAAAAAAAAgD8AAAAAAAAAAAAAAAAAAIA/";
    let json = fuzz_bodies::triangle_gltf(&format!("data:;base64,{b64}"))
        .replace(
            r#""nodes":[0]"#,
            &format!(r#""nodes":[{}]"#, roots.join(",")),
        )
        .replace(
            r#""nodes":[{"mesh":0}]"#,
            &format!(r#""nodes":[{}]"#, nodes.join(",")),
        );
    let limits = LoadLimits {
        max_vertices: 2999,
        ..Default::default()
    };
    match load_gltf_slice_with(json.as_bytes(), "instanced.gltf", &limits) {
        Err(
            e @ SceneError::TooLarge {
                what: "vertices", ..
            },
        ) => {
            assert!(e.to_string().contains("2999"), "{e}")
        }
        other => panic!("expected TooLarge vertices, got {other:?}"),
    }
    let scene = load_gltf_slice_with(
        json.as_bytes(),
        "instanced.gltf",
        &LoadLimits {
            max_vertices: 3000,
            ..Default::default()
        },
    )
    .expect("exactly at the cap");
    assert_eq!(scene.triangle_count(), 1000);
    // The file itself counts against the byte cap.
    let small = LoadLimits {
        max_bytes: 100,
        ..Default::default()
    };
    assert!(matches!(
        load_gltf_slice_with(json.as_bytes(), "instanced.gltf", &small),
        Err(SceneError::TooLarge {
            what: "file bytes",
            ..
        })
    ));
    // A device file as the scene itself.
    match load_gltf("/dev/zero") {
        Err(e @ SceneError::Gltf { .. }) => assert!(e.to_string().contains("regular file"), "{e}"),
        other => panic!("expected an error, got {other:?}"),
    }
}

#[test]
fn every_shared_scene_loads_within_the_default_caps() {
    let limits = sao_scene::LoadLimits::default();
    for rel in [
        "classic/cornell_box.glb",
        "classic/dragon_res3.glb",
        "medical/hra_vh_male_organs.glb",
        "real/japanese-bridge-garden_plain.glb",
        "real/sponza_curtains_notex.gltf",
    ] {
        let scene = load_gltf(scenes().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"));
        let vertices: u64 = scene.objects.iter().map(|o| o.positions.len() as u64).sum();
        let indices: u64 = scene.objects.iter().map(|o| o.indices.len() as u64).sum();
        eprintln!("{rel}: {vertices} vertices, {indices} indices");
        // "With room to spare": at least 8x under each cap.
        assert!(
            vertices * 8 <= limits.max_vertices && indices * 8 <= limits.max_indices,
            "{rel}"
        );
    }
}

/// The fuzz targets' committed seeds (`fuzz/seeds/`, written by
/// `fuzz/seeds/generate.py` without this crate): every valid seed loads
/// with the triangles it was written with, the two files that panic gltf
/// 1.4.1's own readers are typed errors, and every seed goes through its
/// fuzz body without a panic.
#[test]
fn the_fuzz_corpus_seeds_load_as_written() {
    let corpus = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fuzz/seeds");
    let mut seen = 0;
    for entry in std::fs::read_dir(corpus.join("gltf_scene")).expect("fuzz/seeds/gltf_scene") {
        let path = entry.expect("entry").path();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let bytes = std::fs::read(&path).expect("seed");
        fuzz_bodies::gltf_slice(&bytes);
        let result = sao_scene::load_gltf_slice(&bytes, &name);
        if name.starts_with("gltf_") {
            assert!(
                matches!(&result, Err(e) if !matches!(e, SceneError::ParserPanic { .. })),
                "{name}: {:?}",
                result.as_ref().map(|s| s.triangle_count())
            );
        } else {
            let scene = result.unwrap_or_else(|e| panic!("{name}: {e}"));
            let want = if name.starts_with("triangle") || name.starts_with("strided") {
                1
            } else if name.starts_with("forest") {
                4 // one triangle on each of the 4 nodes
            } else {
                2
            };
            assert_eq!(scene.triangle_count(), want, "{name}");
        }
        seen += 1;
    }
    assert_eq!(seen, 18, "gltf_scene seeds");
    for entry in std::fs::read_dir(corpus.join("gltf_dir")).expect("fuzz/seeds/gltf_dir") {
        fuzz_bodies::gltf_dir(&std::fs::read(entry.expect("entry").path()).expect("seed"));
    }
    for entry in std::fs::read_dir(corpus.join("settings")).expect("fuzz/seeds/settings") {
        fuzz_bodies::settings(&std::fs::read(entry.expect("entry").path()).expect("seed"));
    }
}
