//! Every WGSL file parses and validates with naga. Needs no GPU.

use std::path::Path;

fn validate(name: &str, source: &str) {
    let module = naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{name}: {e:?}"));
}

#[test]
fn every_sao_shader_validates() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let common = std::fs::read_to_string(dir.join("common.wgsl")).expect("common.wgsl");
    validate("common.wgsl", &common);
    let mut passes = 0;
    for entry in std::fs::read_dir(&dir).expect("shaders/") {
        let path = entry.expect("entry").path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if name == "common.wgsl" || path.extension().is_none_or(|e| e != "wgsl") {
            continue;
        }
        let src = std::fs::read_to_string(&path).expect("read");
        match name.as_str() {
            // The temporal step has no bindings of its own; it is validated
            // fused into the sampling pass (below).
            "temporal_step.wgsl" => continue,
            _ => validate(&name, &format!("{common}\n{src}")),
        }
        passes += 1;
    }
    // The generated variants: multisampled inputs and the second layer.
    for ms in [false, true] {
        validate(
            "linear_depth (ms)",
            &format!("{common}\n{}", sao::sao_core::shaders::linear_depth(ms)),
        );
        validate(
            "sample_ao",
            &format!("{common}\n{}", sao::sao_core::shaders::sample_ao(ms)),
        );
        let two = sao::sao_core::shaders::sample_ao_two_layers(ms);
        assert!(
            two.contains("@binding(5)")
                && !sao::sao_core::shaders::sample_ao(ms).contains("@binding(5)")
        );
        validate("sample_ao (two layers)", &format!("{common}\n{two}"));
        // Temporal accumulation fused into sampling, one and two layers.
        for source in [sao::sao_core::shaders::sample_ao(ms), two] {
            let fused = sao::sao_core::shaders::sample_ao_temporal(&source);
            assert!(
                fused.contains("@binding(8)") && !source.contains("@binding(6)"),
                "history and motion at 6-8 only in the fused source"
            );
            validate("sample_ao (temporal)", &format!("{common}\n{fused}"));
        }
    }
    assert_eq!(
        passes, 6,
        "one WGSL file per pass: linear depth, mip pyramid, sampling, blur, upsample, output"
    );
}

#[test]
fn scene_shaders_validate() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/sao-scene/src");
    let read = |name: &str| std::fs::read_to_string(dir.join(name)).expect("read");
    validate("prepass.wgsl", &read("prepass.wgsl"));
    validate("shading.wgsl", &read("shading.wgsl"));
    // The composites are compiled with the shading formula prepended.
    validate(
        "shade.wgsl",
        &format!("{}\n{}", read("shading.wgsl"), read("shade.wgsl")),
    );
    let display = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/viewer/src/display.wgsl");
    validate(
        "display.wgsl",
        &format!(
            "{}\n{}",
            read("shading.wgsl"),
            std::fs::read_to_string(display).expect("read")
        ),
    );
    // One copy of the formula: no composite carries its own.
    for name in ["shade.wgsl", "../../viewer/src/display.wgsl"] {
        assert!(
            !read(name).contains("fn shade_lit") && !read(name).contains("0.75, 0.7, 0.6"),
            "{name} copies the shading formula"
        );
    }
}

#[test]
fn shaders_never_test_for_nan_or_inf() {
    // WGSL lets compilers assume no inf/NaN exists, so such tests are optimized away:
    // the passes must keep both out instead.
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    for entry in std::fs::read_dir(&dir).expect("shaders/") {
        let path = entry.expect("entry").path();
        let src = std::fs::read_to_string(&path).expect("read");
        for banned in ["isNan", "isInf", "x != x"] {
            assert!(!src.contains(banned), "{} uses {banned}", path.display());
        }
    }
}
