//! glTF bytes to a scene: any input gives a scene or a `SceneError`, never a
//! panic, a hang or an out-of-bounds access.
#![no_main]

libfuzzer_sys::fuzz_target!(init: {
    // libfuzzer-sys's panic hook aborts even on panics the loader catches (it
    // catches the gltf crate's own, see `SceneError::ParserPanic`). A silent
    // hook keeps those caught; a panic escaping the target still aborts.
    std::panic::set_hook(Box::new(|_| {}));
}, |data: &[u8]| {
    let _ = sao_scene::load_gltf_slice(data, "fuzz.glb");
});
