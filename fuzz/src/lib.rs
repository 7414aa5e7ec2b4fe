//! The fuzz targets' bodies, one function each. `fuzz/fuzz_targets/*.rs`
//! call them under libFuzzer; the main test suite compiles this same file
//! (`tests/properties.rs` includes it by path) and runs each body on
//! proptest inputs, so a body that stops compiling or starts panicking
//! fails `cargo test`. Each body panics only on a bug of ours.

use sao::{DepthConvention, Estimator, LayerCombine, Resolution, SaoCamera, SaoSettings};
use std::path::{Path, PathBuf};

fn f32_at(d: &[u8], i: usize) -> f32 {
    let mut b = [0u8; 4];
    for (k, slot) in b.iter_mut().enumerate() {
        *slot = d.get(i * 4 + k).copied().unwrap_or(0);
    }
    f32::from_le_bytes(b)
}

/// Arbitrary settings and cameras: validation returns Ok or a typed error,
/// never panics, and a camera that validates gives a finite projection. The
/// struct literal names every field (no `..Default::default()`), so a new
/// setting breaks this file's build until it is fuzzed too.
pub fn settings(data: &[u8]) {
    let u = |i: usize| f32_at(data, i).to_bits();
    let s = SaoSettings {
        radius: f32_at(data, 0),
        samples: u(1),
        spiral_turns: (u(2) & 1 == 1).then_some(u(2) >> 1),
        intensity: f32_at(data, 3),
        bias: f32_at(data, 4),
        contrast: f32_at(data, 5),
        epsilon: f32_at(data, 6),
        log2_q: u(7),
        max_mip_level: u(8),
        mip_pyramid: u(9) & 1 == 1,
        estimator: [Estimator::Paper, Estimator::Reference, Estimator::Horizon]
            [(u(9) >> 1) as usize % 3],
        blur: u(9) & 8 == 8,
        blur_radius: u(10),
        blur_stride: u(11),
        edge_sharpness: f32_at(data, 12),
        resolution: [Resolution::Full, Resolution::Half, Resolution::Quarter]
            [(u(9) >> 4) as usize % 3],
        bent_normals: u(9) & 64 == 64,
        thickness: (u(19) & 1 == 1).then_some(f32_at(data, 20)),
        temporal: (u(21) & 1 == 1).then_some(u(21) >> 1),
        layer_separation: f32_at(data, 22),
        layer_combine: [LayerCombine::Sum, LayerCombine::Max][(u(21) >> 1) as usize % 2],
    };
    let _ = s.validate();
    let _ = s.quality();
    let depth = if u(13) & 1 == 1 {
        DepthConvention::ReversedZ
    } else {
        DepthConvention::Standard
    };
    let (a, n, f) = (
        f64::from(f32_at(data, 14)),
        f64::from(f32_at(data, 15)),
        f64::from(f32_at(data, 16)),
    );
    for cam in [
        SaoCamera::perspective(a, n, f, depth),
        SaoCamera::orthographic(a, n, f, depth),
    ] {
        if cam.validate().is_ok() {
            let m = cam.projection_matrix(1 + (u(17) % 16384), 1 + (u(18) % 16384));
            assert!(m.is_finite(), "{cam:?} gives a non-finite projection");
        }
    }
}

/// For the glTF targets under libFuzzer: the loader turns the gltf crate's
/// panics into `SceneError::ParserPanic`, but libfuzzer-sys's own hook would
/// abort on them anyway. This hook lets those through (caught) and aborts on
/// a panic raised in this project's code (the crates or these bodies), so the
/// fuzzer still reports our bugs.
pub fn abort_on_our_panics() {
    std::panic::set_hook(Box::new(|info| {
        let ours = info
            .location()
            .is_some_and(|l| l.file().contains("crates/sao") || l.file().contains("fuzz/src"));
        if ours {
            eprintln!("panic in sao code: {info}");
            std::process::abort();
        }
    }));
}

/// glTF bytes held in memory to a scene: a scene or a `SceneError`.
pub fn gltf_slice(data: &[u8]) {
    let _ = sao_scene::load_gltf_slice(data, "fuzz.glb");
}

/// The x coordinate of the triangle in the buffer kept *outside* the scene's
/// folder: a loaded scene holding it read a file it must not read.
pub const LEAK_X: f32 = 1234.5;

/// A triangle's positions (3 x vec3 f32, 36 bytes) at x = `x`.
pub fn triangle_bin(x: f32) -> Vec<u8> {
    [[x, 0.0, 0.0], [x, 1.0, 0.0], [x, 0.0, 1.0]]
        .iter()
        .flatten()
        .flat_map(|v| v.to_le_bytes())
        .collect()
}

/// A one-triangle .gltf whose only buffer (36 bytes) has `uri` (JSON-escaped here).
pub fn triangle_gltf(uri: &str) -> String {
    let uri: String = uri
        .chars()
        .flat_map(|c| match c {
            '"' => vec!['\\', '"'],
            '\\' => vec!['\\', '\\'],
            c if (c as u32) < 0x20 => format!("\\u{:04x}", c as u32).chars().collect(),
            c => vec![c],
        })
        .collect();
    format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[2000,1,1]}}],
"bufferViews":[{{"buffer":0,"byteLength":36}}],
"buffers":[{{"byteLength":36,"uri":"{uri}"}}]}}"#
    )
}

/// A folder tree for [`gltf_dir`], made once per process and thread:
/// `root/secret.bin` (the leak triangle, outside the scene's folder),
/// `root/scene/` (where the fuzzed scene.gltf and scene.bin go), with
/// `sub/inner.bin` (a legitimate triangle) and, on Unix, `link.bin` -> the
/// secret and `zero.bin` -> /dev/zero.
pub fn fuzz_root() -> PathBuf {
    let root = std::env::temp_dir().join(format!(
        "sao-fuzz-dir-{}-{:?}",
        std::process::id(),
        std::thread::current().id()
    ));
    let scene = root.join("scene");
    if !scene.join("sub/inner.bin").exists() {
        std::fs::create_dir_all(scene.join("sub")).expect("temp dir");
        std::fs::write(root.join("secret.bin"), triangle_bin(LEAK_X)).expect("temp file");
        std::fs::write(scene.join("sub/inner.bin"), triangle_bin(0.5)).expect("temp file");
        #[cfg(unix)]
        {
            let _ = std::os::unix::fs::symlink(root.join("secret.bin"), scene.join("link.bin"));
            let _ = std::os::unix::fs::symlink("/dev/zero", scene.join("zero.bin"));
        }
    }
    root
}

/// A .gltf and its .bin in a folder: `data` is a little-endian u16 length,
/// that many bytes of glTF JSON, then the .bin's bytes. Loading gives a
/// scene or a `SceneError`, never reads outside the scene's folder (the
/// secret triangle never appears in a loaded scene) and never hangs on a
/// device file.
pub fn gltf_dir(data: &[u8]) {
    let split = usize::from(u16::from_le_bytes([
        data.first().copied().unwrap_or(0),
        data.get(1).copied().unwrap_or(0),
    ]));
    let rest = data.get(2..).unwrap_or(&[]);
    let (json, bin) = rest.split_at(split.min(rest.len()));
    let root = fuzz_root();
    let folder = root.join("scene");
    std::fs::write(folder.join("scene.gltf"), json).expect("temp file");
    std::fs::write(folder.join("scene.bin"), bin).expect("temp file");
    check_confined(&folder.join("scene.gltf"), bin);
}

/// Loads `path` and panics if the loaded scene holds the secret triangle
/// (unless `own` bytes, the scene's legitimate buffer, contain it too).
pub fn check_confined(path: &Path, own: &[u8]) {
    if let Ok(scene) = sao_scene::load_gltf(path) {
        let leak = LEAK_X.to_le_bytes();
        let own_has_it = own.windows(4).any(|w| w == leak);
        let leaked = scene
            .objects
            .iter()
            .flat_map(|o| &o.positions)
            .any(|p| p.x == LEAK_X);
        assert!(
            own_has_it || !leaked,
            "{}: read the file outside its folder",
            path.display()
        );
    }
}
