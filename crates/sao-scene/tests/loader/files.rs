//! The glTF loader against files that are wrong in one way each:
//! the GLB BIN chunk, accessor validation, parser panics, files without
//! scenes, opening files once (links, FIFOs, the effects sidecar) and the
//! suggested AO radius. Each test names the class it covers in the
//! crate's README ("Robustness").

use crate::support::{F32, I8, I16, Model, U8, U16, embedded, glb, matches};
use sao_scene::{Effects, EffectsError, SceneError, load_gltf, load_gltf_slice};
use serde_json::{Value, json};
use std::path::PathBuf;

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sao-scene-files-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The triangle model as a GLB after `edit` changes its JSON.
fn edited(model: &Model, edit: impl FnOnce(&mut Value, &mut Vec<u8>)) -> Vec<u8> {
    let (mut j, mut bin, _) = model.build();
    edit(&mut j, &mut bin);
    glb(&j, &bin)
}

fn two_triangles() -> Model {
    let mut m = Model::triangle(0.0);
    m.meshes.push(m.meshes[0].clone());
    m.nodes.push(crate::support::Node {
        translation: [5.0, 0.0, 0.0],
        mesh: Some(1),
        children: vec![],
    });
    m.roots.push(1);
    m
}

// --- 1. The GLB BIN chunk ------------------------------------------------

#[test]
fn only_buffer_0_reads_the_bin_chunk() {
    let model = Model::triangle(0.0);
    // 300 buffers without a uri: buffer 0 is the BIN chunk, the others have
    // no data (and used to get a copy of the chunk each).
    let many = edited(&model, |j, _| {
        let len = j["buffers"][0]["byteLength"].clone();
        let extra: Vec<Value> = (1..300).map(|_| json!({"byteLength": len})).collect();
        j["buffers"].as_array_mut().unwrap().extend(extra);
    });
    let scene = load_gltf_slice(&many, "many.glb").expect("buffer 0 still loads");
    matches(&scene, &model).unwrap();
    // An accessor reading buffer 5 (no uri, not buffer 0): refused, named.
    let via_5 = edited(&model, |j, _| {
        let len = j["buffers"][0]["byteLength"].clone();
        let extra: Vec<Value> = (1..300).map(|_| json!({"byteLength": len})).collect();
        j["buffers"].as_array_mut().unwrap().extend(extra);
        j["bufferViews"][0]["buffer"] = json!(5);
    });
    match load_gltf_slice(&via_5, "via5.glb") {
        Err(
            e @ SceneError::BadAccessor {
                accessor: 0,
                role: "POSITION",
                ..
            },
        ) => assert!(e.to_string().contains("only buffer 0"), "{e}"),
        other => panic!("expected BadAccessor, got {other:?}"),
    }
}

#[test]
fn a_bin_chunk_shorter_than_buffer_0_is_refused() {
    let short = edited(&Model::triangle(0.0), |j, _| {
        j["buffers"][0]["byteLength"] = json!(4096);
    });
    assert!(
        matches!(
            load_gltf_slice(&short, "short.glb"),
            Err(SceneError::BadBuffer { buffer: 0, .. })
        ),
        "{:?}",
        load_gltf_slice(&short, "short.glb")
    );
}

#[test]
fn glb_chunk_lengths_are_checked() {
    let good = edited(&Model::triangle(0.0), |_, _| {});
    let mut cases = Vec::new();
    for (at, value) in [(8, 4u32), (8, u32::MAX), (12, u32::MAX), (12, 3)] {
        let mut b = good.clone();
        b[at..at + 4].copy_from_slice(&value.to_le_bytes());
        cases.push(b);
    }
    cases.push(good[..good.len() - 5].to_vec());
    for (i, bytes) in cases.iter().enumerate() {
        match load_gltf_slice(bytes, "chunks.glb") {
            Err(SceneError::BadGlb { .. } | SceneError::Gltf { .. }) => {}
            other => panic!("case {i}: expected BadGlb or Gltf, got {other:?}"),
        }
    }
}

// --- 2. Accessors ----------------------------------------------------------

fn expect_bad(bytes: &[u8], want_role: &str) -> String {
    match load_gltf_slice(bytes, "bad.glb") {
        Err(e @ SceneError::BadAccessor { role, .. }) if role == want_role => e.to_string(),
        other => panic!("expected BadAccessor ({want_role}), got {other:?}"),
    }
}

#[test]
fn position_accessors_of_the_wrong_type_are_refused() {
    let m = two_triangles();
    let scalar = edited(&m, |j, _| j["accessors"][0]["type"] = json!("SCALAR"));
    expect_bad(&scalar, "POSITION");
    let vec2 = edited(&m, |j, _| j["accessors"][0]["type"] = json!("VEC2"));
    expect_bad(&vec2, "POSITION");
    let u32s = edited(&m, |j, _| j["accessors"][0]["componentType"] = json!(5125));
    expect_bad(&u32s, "POSITION");
    // u8 without KHR_mesh_quantization: a typed error naming the extension.
    let u8s = edited(&m, |j, _| j["accessors"][0]["componentType"] = json!(U8));
    match load_gltf_slice(&u8s, "u8.glb") {
        Err(
            e @ SceneError::UndeclaredExtension {
                extension: "KHR_mesh_quantization",
                role: "POSITION",
                ..
            },
        ) => assert!(e.to_string().contains("KHR_mesh_quantization"), "{e}"),
        other => panic!("expected UndeclaredExtension, got {other:?}"),
    }
    let normal2 = {
        let mut m = m.clone();
        m.meshes[0].normals = Some(vec![[0.0, 0.0, 1.0]; 3]);
        edited(&m, |j, _| j["accessors"][1]["type"] = json!("VEC2"))
    };
    expect_bad(&normal2, "NORMAL");
}

/// A one-triangle GLB whose positions (and normals) are quantised.
fn quantized(ct: u32, normalized: bool, values: [[i32; 3]; 3], declare: bool) -> Vec<u8> {
    let size: usize = match ct {
        I8 | U8 => 1,
        _ => 2,
    };
    let mut bin = Vec::new();
    for v in values {
        for c in v {
            match size {
                1 => bin.push(c as u8),
                _ => bin.extend((c as u16).to_le_bytes()),
            }
        }
        // Vertex attributes are 4-byte aligned: pad each element.
        bin.resize(bin.len().next_multiple_of(4), 0);
    }
    let stride = (3 * size).next_multiple_of(4);
    let normal_at = bin.len();
    for n in [[0i8, 0, 127], [0, 127, 0], [-127, 0, 0]] {
        bin.extend(n.map(|c| c as u8));
        bin.push(0);
    }
    let mut j = json!({
        "asset": {"version": "2.0"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}}]}],
        "accessors": [
            {"bufferView": 0, "componentType": ct, "normalized": normalized, "count": 3,
             "type": "VEC3", "min": [-70000, -70000, -70000], "max": [70000, 70000, 70000]},
            {"bufferView": 1, "componentType": I8, "normalized": true, "count": 3, "type": "VEC3"}
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": normal_at, "byteStride": stride},
            {"buffer": 0, "byteOffset": normal_at, "byteLength": 12, "byteStride": 4}
        ],
        "buffers": [{"byteLength": bin.len()}]
    });
    if declare {
        j["extensionsUsed"] = json!(["KHR_mesh_quantization"]);
        j["extensionsRequired"] = json!(["KHR_mesh_quantization"]);
    }
    glb(&j, &bin)
}

#[test]
fn quantized_positions_and_normals_are_dequantized() {
    let v = [[32767, -32767, 16384], [0, 1, -32768], [100, 200, 300]];
    let scene = load_gltf_slice(&quantized(I16, true, v, true), "q.glb").expect("loads");
    let p = &scene.objects[0].positions;
    let want = |c: i32| (c as f32 / 32767.0).max(-1.0);
    for (got, v) in p.iter().zip(v) {
        for k in 0..3 {
            assert!((got[k] - want(v[k])).abs() < 1e-6, "{got} vs {v:?}");
        }
    }
    let n = &scene.objects[0].normals;
    assert!((n[0] - glam::Vec3::Z).length() < 1e-6, "{n:?}");
    assert!((n[2] + glam::Vec3::X).length() < 1e-6, "{n:?}");
    // Unsigned, not normalised: the integer values themselves.
    let v = [[1, 2, 3], [60000, 0, 7], [9, 65535, 11]];
    let scene = load_gltf_slice(&quantized(U16, false, v, true), "q.glb").expect("loads");
    for (got, v) in scene.objects[0].positions.iter().zip(v) {
        assert_eq!(got.to_array(), v.map(|c| c as f32));
    }
    // u8 normalised: c / 255.
    let v = [[255, 0, 51], [0, 255, 0], [0, 0, 255]];
    let scene = load_gltf_slice(&quantized(U8, true, v, true), "q.glb").expect("loads");
    assert!((scene.objects[0].positions[0].z - 0.2).abs() < 1e-6);
    // The same file without the extension declared.
    assert!(matches!(
        load_gltf_slice(&quantized(I16, true, v, false), "q.glb"),
        Err(SceneError::UndeclaredExtension {
            extension: "KHR_mesh_quantization",
            ..
        })
    ));
}

#[test]
fn unreadable_index_accessors_are_errors_not_a_non_indexed_fallback() {
    let m = two_triangles();
    // Float indices (gltf's reader: `unreachable!`).
    let float = edited(&m, |j, _| j["accessors"][1]["componentType"] = json!(F32));
    expect_bad(&float, "indices");
    let vec3 = edited(&m, |j, _| j["accessors"][1]["type"] = json!("VEC3"));
    expect_bad(&vec3, "indices");
    let signed = edited(&m, |j, _| j["accessors"][1]["componentType"] = json!(I16));
    expect_bad(&signed, "indices");
    // More indices than their view holds (read as a non-indexed mesh before).
    let overrun = edited(&m, |j, _| j["accessors"][1]["count"] = json!(6));
    let e = expect_bad(&overrun, "indices");
    assert!(e.contains("leave buffer view"), "{e}");
    let offset = edited(&m, |j, _| j["accessors"][1]["byteOffset"] = json!(2));
    expect_bad(&offset, "indices");
}

#[test]
fn position_counts_offsets_and_strides_are_checked_against_the_view() {
    let m = two_triangles();
    // Skipped silently before (one triangle of two loaded).
    let count = edited(&m, |j, _| j["accessors"][0]["count"] = json!(4));
    expect_bad(&count, "POSITION");
    let offset = edited(&m, |j, _| j["accessors"][0]["byteOffset"] = json!(4));
    expect_bad(&offset, "POSITION");
    let stride = edited(&m, |j, _| j["bufferViews"][0]["byteStride"] = json!(8));
    let e = expect_bad(&stride, "POSITION");
    assert!(e.contains("less than the element size"), "{e}");
    let wide = edited(&m, |j, _| j["bufferViews"][0]["byteStride"] = json!(16));
    expect_bad(&wide, "POSITION");
    let view = edited(&m, |j, _| {
        j["bufferViews"][0]["byteLength"] = json!(1 << 20)
    });
    let e = expect_bad(&view, "POSITION");
    assert!(e.contains("leaves buffer 0"), "{e}");
    // A stride with the data laid out for it loads what was written.
    let mut strided = m.clone();
    strided.meshes[0].stride = Some(20);
    let (j, bin, _) = strided.build();
    matches(&load_gltf_slice(&glb(&j, &bin), "s.glb").unwrap(), &strided).unwrap();
}

#[test]
fn normals_of_another_count_are_refused() {
    let mut m = two_triangles();
    m.meshes[0].normals = Some(vec![[0.0, 0.0, 1.0]; 3]);
    let fewer = edited(&m, |j, _| j["accessors"][1]["count"] = json!(2));
    let e = expect_bad(&fewer, "NORMAL");
    assert!(e.contains("2 normals for 3 positions"), "{e}");
}

#[test]
fn index_values_past_the_vertices_are_a_typed_error() {
    let mut m = two_triangles();
    m.meshes[1].indices = Some((vec![0, 1, 3], U16));
    let (j, bin, _) = m.build();
    match load_gltf_slice(&glb(&j, &bin), "range.glb") {
        Err(SceneError::IndexOutOfRange {
            index: 3,
            vertices: 3,
            accessor: 3,
            ..
        }) => {}
        other => panic!("expected IndexOutOfRange, got {other:?}"),
    }
}

#[test]
fn sparse_accessors_are_applied_and_checked() {
    let m = Model::triangle(0.0);
    let (mut j, mut bin, _) = m.build();
    let at = bin.len();
    // Sparse: vertex 2 becomes (7, 8, 9).
    bin.extend(2u16.to_le_bytes());
    bin.extend([0, 0]);
    for c in [7.0f32, 8.0, 9.0] {
        bin.extend(c.to_le_bytes());
    }
    j["buffers"][0]["byteLength"] = json!(bin.len());
    j["bufferViews"].as_array_mut().unwrap().extend([
        json!({"buffer": 0, "byteOffset": at, "byteLength": 2}),
        json!({"buffer": 0, "byteOffset": at + 4, "byteLength": 12}),
    ]);
    let views = j["bufferViews"].as_array().unwrap().len();
    j["accessors"][0]["sparse"] = json!({"count": 1,
        "indices": {"bufferView": views - 2, "componentType": U16},
        "values": {"bufferView": views - 1}});
    let scene = load_gltf_slice(&glb(&j, &bin), "sparse.glb").unwrap();
    assert_eq!(scene.objects[0].positions[2].to_array(), [7.0, 8.0, 9.0]);
    assert_eq!(scene.objects[0].positions[1].to_array(), [0.0, 1.0, 0.0]);
    // A sparse index past the count, and more substitutions than values.
    let mut bad = j.clone();
    bin[at..at + 2].copy_from_slice(&3u16.to_le_bytes());
    expect_bad(&glb(&bad, &bin), "POSITION");
    bin[at..at + 2].copy_from_slice(&2u16.to_le_bytes());
    bad["accessors"][0]["sparse"]["count"] = json!(2);
    expect_bad(&glb(&bad, &bin), "POSITION");
}

#[test]
fn triangle_strips_and_fans_become_lists() {
    let m = Model::triangle(0.0);
    for (mode, want) in [(5, vec![0, 1, 2, 1, 3, 2]), (6, vec![1, 2, 0, 2, 3, 0])] {
        let (mut j, mut bin, _) = m.build();
        // Four vertices, no indices.
        let at = bin.len();
        for c in [
            0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0,
        ] {
            bin.extend(c.to_le_bytes());
        }
        j["buffers"][0]["byteLength"] = json!(bin.len());
        j["bufferViews"][0] = json!({"buffer": 0, "byteOffset": at, "byteLength": 48});
        j["accessors"][0]["count"] = json!(4);
        j["meshes"][0]["primitives"][0] = json!({"attributes": {"POSITION": 0}, "mode": mode});
        let scene = load_gltf_slice(&glb(&j, &bin), "strip.glb").unwrap();
        assert_eq!(scene.objects[0].indices, want, "mode {mode}");
    }
}

// --- 3. Parser panics ------------------------------------------------------

#[test]
fn files_that_panicked_the_gltf_crate_are_typed_errors() {
    // Found by fuzz/ (gltf_scene): gltf-json's validation indexes accessors
    // with a POSITION index unchecked; gltf's index reader hits
    // `unreachable!` on a float index accessor. Both are checked first now.
    let validation = include_bytes!("../../../../tests/data/gltf_json_panic.glb");
    match load_gltf_slice(validation, "validation.glb") {
        Err(SceneError::Gltf { .. }) => {}
        other => panic!("expected a Gltf validation error, got {other:?}"),
    }
    let reader = include_bytes!("../../../../tests/data/gltf_reader_panic.glb");
    match load_gltf_slice(reader, "reader.glb") {
        Err(SceneError::ParserPanic { .. }) | Ok(_) => panic!("reader.glb must be a typed error"),
        Err(e) => eprintln!("reader.glb: {e}"),
    }
    // A GLB header declaring fewer bytes than a header (gltf's splitter
    // subtracts unchecked: a panic in debug builds).
    let mut tiny = edited(&Model::triangle(0.0), |_, _| {});
    tiny[8..12].copy_from_slice(&4u32.to_le_bytes());
    assert!(matches!(
        load_gltf_slice(&tiny, "tiny.glb"),
        Err(SceneError::BadGlb { .. })
    ));
}

#[test]
fn a_required_geometry_extension_is_refused_by_name() {
    for ext in [
        "KHR_draco_mesh_compression",
        "EXT_meshopt_compression",
        "EXT_mesh_gpu_instancing",
    ] {
        let bytes = edited(&Model::triangle(0.0), |j, _| {
            j["extensionsUsed"] = json!([ext]);
            j["extensionsRequired"] = json!([ext]);
        });
        match load_gltf_slice(&bytes, "ext.glb") {
            Err(SceneError::UnsupportedExtension { extension, .. }) => assert_eq!(extension, ext),
            other => panic!("{ext}: expected UnsupportedExtension, got {other:?}"),
        }
    }
    // A material extension changes no geometry: required or not, it loads.
    let bytes = edited(&Model::triangle(0.0), |j, _| {
        j["extensionsUsed"] = json!(["KHR_materials_unlit"]);
        j["extensionsRequired"] = json!(["KHR_materials_unlit"]);
    });
    load_gltf_slice(&bytes, "unlit.glb").unwrap();
}

// --- 4. Files without scenes -------------------------------------------------

#[test]
fn a_file_without_scenes_loads_its_parentless_nodes() {
    let mut m = two_triangles();
    // Node 0 is node 1's parent; node 2 (a third triangle) is another root.
    m.nodes[0].children = vec![1];
    m.nodes.push(crate::support::Node {
        translation: [0.0, 9.0, 0.0],
        mesh: Some(0),
        children: vec![],
    });
    m.roots = vec![0, 2];
    m.scenes = false;
    let (j, bin, _) = m.build();
    let scene = load_gltf_slice(&glb(&j, &bin), "noscene.glb").expect("loads");
    matches(&scene, &m).unwrap();
    let child = scene.objects.iter().position(|o| o.name == "n1").unwrap();
    assert_eq!(
        scene.objects[child]
            .parent
            .map(|p| scene.objects[p].name.as_str()),
        Some("n0")
    );
    // Also as .gltf with the buffer embedded.
    let scene = load_gltf_slice(&embedded(&j, &bin), "noscene.gltf").expect("loads");
    matches(&scene, &m).unwrap();
    // Every node a child of another: a cycle, refused.
    let mut cyc = m.clone();
    cyc.nodes[1].children = vec![0];
    cyc.nodes[2].children = vec![];
    cyc.nodes[0].children = vec![1, 2];
    let (j, bin, _) = cyc.build();
    assert!(matches!(
        load_gltf_slice(&glb(&j, &bin), "cycle.glb"),
        Err(SceneError::BadHierarchy { .. })
    ));
}

// --- 5. Opening files once -----------------------------------------------------

/// A .gltf at `dir/scene.gltf` whose buffer is `uri`, and the triangle's
/// bytes at `dir/sub/tri.bin`.
fn scene_with_uri(dir: &std::path::Path, uri: &str) -> PathBuf {
    let (mut j, bin, _) = Model::triangle(0.5).build();
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    std::fs::write(dir.join("sub/tri.bin"), &bin).unwrap();
    j["buffers"][0]["uri"] = json!(uri);
    let path = dir.join("scene.gltf");
    std::fs::write(&path, serde_json::to_vec(&j).unwrap()).unwrap();
    path
}

#[cfg(unix)]
fn mkfifo(path: &std::path::Path) {
    let ok = std::process::Command::new("mkfifo")
        .arg(path)
        .status()
        .unwrap();
    assert!(ok.success());
}

/// Runs `f` on another thread and fails if it takes over 20 s (a blocked open).
fn within_20s<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    rx.recv_timeout(std::time::Duration::from_secs(20))
        .expect("blocked for 20 s (a FIFO opened for reading?)")
}

#[cfg(unix)]
#[test]
fn links_beneath_the_scene_folder_are_not_followed() {
    let dir = temp_dir("links");
    let path = scene_with_uri(&dir, "sub/tri.bin");
    load_gltf(&path).expect("the plain file loads");
    // A link to a file inside the folder (followed before), a link to the
    // folder on the way, and a FIFO.
    std::os::unix::fs::symlink(dir.join("sub/tri.bin"), dir.join("link.bin")).unwrap();
    std::os::unix::fs::symlink(dir.join("sub"), dir.join("sublink")).unwrap();
    mkfifo(&dir.join("fifo.bin"));
    for (uri, says) in [
        ("link.bin", "symbolic link"),
        ("sublink/tri.bin", "symbolic link"),
        ("fifo.bin", "not a regular file"),
    ] {
        let path = scene_with_uri(&dir, uri);
        match within_20s(move || load_gltf(&path)) {
            Err(e @ SceneError::Uri { .. }) => assert!(e.to_string().contains(says), "{uri}: {e}"),
            other => panic!("{uri}: expected a Uri error, got {other:?}"),
        }
    }
    // The scene file itself as a FIFO: refused at once, not blocked on.
    mkfifo(&dir.join("fifo.gltf"));
    let fifo = dir.join("fifo.gltf");
    match within_20s(move || load_gltf(&fifo)) {
        Err(e @ SceneError::Gltf { .. }) => assert!(e.to_string().contains("regular file"), "{e}"),
        other => panic!("expected a Gltf error, got {other:?}"),
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[cfg(unix)]
#[test]
fn a_buffer_swapped_for_a_fifo_never_blocks_the_load() {
    // A thread swaps the buffer between a regular file and a FIFO as fast
    // as it can while the scene is loaded again and again: every load ends
    // (with the triangle or a typed error), none waits on the FIFO.
    let dir = temp_dir("swap");
    let path = scene_with_uri(&dir, "sub/tri.bin");
    let bin = std::fs::read(dir.join("sub/tri.bin")).unwrap();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let swapper = {
        let (dir, stop) = (dir.clone(), stop.clone());
        std::thread::spawn(move || {
            let mut n = 0u32;
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                let tmp = dir.join(format!("sub/tmp{n}"));
                if n.is_multiple_of(2) {
                    mkfifo(&tmp);
                } else {
                    std::fs::write(&tmp, &bin).unwrap();
                }
                std::fs::rename(&tmp, dir.join("sub/tri.bin")).unwrap();
                n += 1;
            }
        })
    };
    let result = within_20s(move || {
        let mut outcomes = (0, 0);
        for _ in 0..300 {
            match load_gltf(&path) {
                Ok(_) => outcomes.0 += 1,
                Err(SceneError::Uri { .. }) => outcomes.1 += 1,
                Err(e) => return Err(e.to_string()),
            }
        }
        Ok(outcomes)
    });
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    swapper.join().unwrap();
    let (loaded, refused) = result.unwrap();
    eprintln!("{loaded} loads, {refused} refusals");
    std::fs::remove_dir_all(&dir).ok();
}

#[cfg(unix)]
#[test]
fn the_effects_sidecar_is_opened_once_confined_and_capped() {
    let dir = temp_dir("sidecar");
    let scene_file = scene_with_uri(&dir, "sub/tri.bin");
    let scene = load_gltf(&scene_file).unwrap();
    let sidecar = Effects::sidecar_path(&scene_file);
    assert_eq!(sidecar.parent(), scene_file.parent());
    // A link as the sidecar (it was followed: a link to any file was read).
    std::fs::write(dir.join("secret.txt"), "[ao]\nradius = 0.25\n").unwrap();
    std::os::unix::fs::symlink(dir.join("secret.txt"), &sidecar).unwrap();
    match Effects::for_file(&scene_file, &scene) {
        Err(e @ EffectsError::Read { .. }) => {
            assert!(e.to_string().contains("symbolic link"), "{e}")
        }
        other => panic!("expected a Read error, got {other:?}"),
    }
    std::fs::remove_file(&sidecar).unwrap();
    // A FIFO: an error, at once (it was silently skipped before).
    mkfifo(&sidecar);
    let (f, s) = (scene_file.clone(), scene.clone());
    match within_20s(move || Effects::for_file(&f, &s)) {
        Err(EffectsError::Read { .. }) => {}
        other => panic!("expected a Read error, got {other:?}"),
    }
    std::fs::remove_file(&sidecar).unwrap();
    // Over the cap.
    std::fs::write(
        &sidecar,
        vec![b'#'; (sao_scene::effects::SIDECAR_MAX_BYTES + 1) as usize],
    )
    .unwrap();
    assert!(matches!(
        Effects::for_file(&scene_file, &scene),
        Err(EffectsError::TooLarge { .. })
    ));
    // A syntax error names the line and column, never the text there; a
    // long value is quoted only in part.
    std::fs::write(&sidecar, "[ao]\nradius = \"SECRET-LINE-CONTENT\" x\n").unwrap();
    let e = Effects::for_file(&scene_file, &scene).unwrap_err();
    assert!(matches!(e, EffectsError::Syntax { .. }), "{e:?}");
    assert!(!e.to_string().contains("SECRET"), "{e}");
    assert!(e.to_string().contains("line 2"), "{e}");
    let long = "y".repeat(5000);
    std::fs::write(&sidecar, format!("[ao]\nradius = \"{long}\"\n")).unwrap();
    let e = Effects::for_file(&scene_file, &scene).unwrap_err();
    assert!(e.to_string().len() < 400, "{e}");
    // A regular sidecar still wins.
    std::fs::write(&sidecar, "[ao]\nradius = 0.5\n").unwrap();
    assert_eq!(
        Effects::for_file(&scene_file, &scene)
            .unwrap()
            .ao
            .unwrap()
            .radius,
        0.5
    );
    std::fs::remove_dir_all(&dir).ok();
}

// --- 6. The suggested AO radius ------------------------------------------------

#[test]
fn the_suggested_radius_is_finite_and_in_the_nodes_range() {
    for x in [1e19f32, 3e38] {
        let mut m = Model::triangle(0.0);
        m.meshes[0].positions = vec![[-x, -x, -x], [x, x, x], [x, -x, x]];
        let (j, bin, _) = m.build();
        let scene = load_gltf_slice(&glb(&j, &bin), "huge.glb").expect("loads");
        assert!(
            scene.ao_radius.is_finite() && (1e-15..=1e15).contains(&scene.ao_radius),
            "{x}: radius {}",
            scene.ao_radius
        );
    }
    let mut m = Model::triangle(0.0);
    m.meshes[0].positions = vec![[0.0; 3], [10.0, 0.0, 0.0], [0.0, 0.0, 0.0]];
    let (j, bin, _) = m.build();
    let scene = load_gltf_slice(&glb(&j, &bin), "ten.glb").unwrap();
    assert!((scene.ao_radius - 0.4).abs() < 1e-6, "{}", scene.ao_radius);
}
