//! A .gltf and its .bin in a folder, external URIs resolved: never a read
//! outside the folder (see `sao_fuzz::gltf_dir`).
#![no_main]

libfuzzer_sys::fuzz_target!(init: sao_fuzz::abort_on_our_panics(), |data: &[u8]| {
    sao_fuzz::gltf_dir(data)
});
