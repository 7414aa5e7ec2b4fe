//! sao-core is what a host on another GPU API version (Bevy on wgpu 29, for
//! one) shares with the wgpu node: it must not depend on wgpu or naga, and
//! its WGSL must be complete.

use std::path::Path;

#[test]
fn it_depends_on_no_gpu_api() {
    let manifest =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("Cargo.toml"))
            .expect("Cargo.toml");
    let deps = manifest
        .split("[dependencies]")
        .nth(1)
        .expect("a [dependencies] table")
        .split("\n[")
        .next()
        .unwrap_or("");
    let names: Vec<&str> = deps
        .lines()
        .filter_map(|l| l.split(['=', '.']).next())
        .map(str::trim)
        .filter(|n| !n.is_empty() && !n.starts_with('#'))
        .collect();
    assert!(!names.is_empty(), "no dependencies parsed from {deps:?}");
    for banned in ["wgpu", "naga", "wgpu-core", "wgpu-types", "bevy"] {
        assert!(
            !names.contains(&banned),
            "sao-core depends on {banned}: {names:?}"
        );
    }
}

#[test]
fn every_pass_source_is_shipped_and_names_its_entry_point() {
    use sao_core::shaders::*;
    for (name, source) in [
        ("linear_depth", LINEAR_DEPTH),
        ("mip_pyramid", MIP_PYRAMID),
        ("sample_ao", SAMPLE_AO),
        ("temporal", TEMPORAL),
        ("bilateral_blur", BILATERAL_BLUR),
        ("upsample", UPSAMPLE),
    ] {
        assert!(
            source.contains("fn main("),
            "{name} has no main entry point"
        );
        let full = with_common(source);
        assert!(
            full.starts_with(COMMON) && full.contains("struct Params"),
            "{name}"
        );
    }
    assert!(OUTPUT.contains("fn vs(") && OUTPUT.contains("fn fs("));
}
