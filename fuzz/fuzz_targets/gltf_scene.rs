//! glTF bytes to a scene: any input gives a scene or a `SceneError`, never a
//! panic, a hang or an out-of-bounds access (see `sao_fuzz::gltf_slice`).
#![no_main]

libfuzzer_sys::fuzz_target!(init: sao_fuzz::abort_on_our_panics(), |data: &[u8]| {
    sao_fuzz::gltf_slice(data)
});
