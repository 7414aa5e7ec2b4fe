//! Arbitrary settings and cameras (see `sao_fuzz::settings`).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| sao_fuzz::settings(data));
