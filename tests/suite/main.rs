//! The root package's integration tests, one module per area, in one test
//! binary: they share one headless device (`common::gpu`) and its
//! fixtures, and the workspace links one binary instead of one per file.
//! `cargo test --test suite temporal::` runs one area. The generated hard-case
//! matrix (`tests/hard_cases.rs`) keeps its own binary: it has its own
//! harness (libtest-mimic), which names cases at run time.

mod bent_normals;
mod budget;
mod calibration;
#[path = "../common/mod.rs"]
mod common;
mod deinterleaved;
/// The fuzz targets' bodies and helpers (`fuzz/src/lib.rs`: triangle files,
/// the folder with a secret outside it), compiled and run here too.
#[path = "../../fuzz/src/lib.rs"]
#[allow(dead_code)]
mod fuzz_bodies;
mod gltf;
mod gpu_vs_cpu;
mod inputs;
mod invariants;
mod ladder;
mod layout;
mod properties;
mod ray_query;
mod resolution;
mod robustness;
mod shaders;
mod sweep;
mod temporal;
mod timings;
mod truth;
mod two_layers;
mod validation;
