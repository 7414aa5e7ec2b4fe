//! glTF bytes to a scene: any input gives a scene or a `SceneError`, never a
//! panic, a hang or an out-of-bounds access.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = sao_scene::load_gltf_slice(data, "fuzz.glb");
});
