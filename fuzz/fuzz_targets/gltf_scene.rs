//! glTF bytes to a scene: any input gives a scene or a `SceneError`, never a
//! panic, a hang or an out-of-bounds access.
#![no_main]

libfuzzer_sys::fuzz_target!(init: {
    // The loader turns the gltf crate's panics into `SceneError::ParserPanic`,
    // but libfuzzer-sys's hook would abort on them anyway. This hook lets
    // those through (caught) and aborts on a panic raised in this project's
    // own code, so the fuzzer still reports our bugs.
    std::panic::set_hook(Box::new(|info| {
        let ours = info.location().is_some_and(|l| l.file().contains("crates/sao"));
        if ours {
            eprintln!("panic in sao code: {info}");
            std::process::abort();
        }
    }));
}, |data: &[u8]| {
    let _ = sao_scene::load_gltf_slice(data, "fuzz.glb");
});
