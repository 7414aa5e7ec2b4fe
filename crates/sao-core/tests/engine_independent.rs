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

/// Parses and validates `source` with naga (the module a host compiles).
fn validated(source: &str) -> naga::Module {
    let module = naga::front::wgsl::parse_str(source).unwrap_or_else(|e| {
        panic!("{}", e.emit_to_string(source));
    });
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{e:?}"));
    module
}

/// The value of the module-scope constant `name`, if a scalar literal.
fn constant(module: &naga::Module, name: &str) -> Option<naga::Literal> {
    let (_, c) = module
        .constants
        .iter()
        .find(|(_, c)| c.name.as_deref() == Some(name))?;
    match module.global_expressions[c.init] {
        naga::Expression::Literal(l) => Some(l),
        _ => None,
    }
}

#[test]
fn specialize_turns_every_override_into_the_asked_constant() {
    use naga::Literal::*;
    use sao_core::shaders::*;
    // Every override of every pass, given and left at its default.
    let blur = specialize(
        &with_common(BILATERAL_BLUR),
        &[("AXIS", 1.0), ("BLUR_RADIUS", 5.0)],
    )
    .expect("blur overrides");
    assert!(!blur.contains("override "), "an override is left");
    let m = validated(&blur);
    assert!(m.overrides.is_empty());
    assert_eq!(constant(&m, "AXIS"), Some(U32(1)));
    assert_eq!(constant(&m, "BLUR_RADIUS"), Some(I32(5)));
    assert_eq!(constant(&m, "BENT_NORMALS"), Some(Bool(false)));

    let ao = specialize(
        &with_common(&sample_ao(true)),
        &[
            ("USE_NORMAL_BUFFER", 1.0),
            ("ESTIMATOR", 0.0),
            ("HORIZON", 0.0),
        ],
    )
    .expect("sampling overrides");
    let m = validated(&ao);
    assert!(m.overrides.is_empty());
    assert_eq!(constant(&m, "USE_NORMAL_BUFFER"), Some(Bool(true)));
    assert_eq!(constant(&m, "ESTIMATOR"), Some(U32(0)));
    assert_eq!(constant(&m, "BENT_NORMALS"), Some(Bool(false)));
    assert!(ao.contains("texture_multisampled_2d<f32>"));

    let fused = sample_ao_temporal(&sample_ao(false));
    for source in [&with_common(&fused), &with_common(UPSAMPLE)] {
        let m = validated(&specialize(source, &[]).expect("defaults"));
        assert!(m.overrides.is_empty());
    }
    let depth = validated(&with_common(&linear_depth(true)));
    assert!(
        depth.types.iter().any(|(_, t)| matches!(
            t.inner,
            naga::TypeInner::Image {
                class: naga::ImageClass::Depth { multi: true },
                ..
            }
        )),
        "the multisampled linear-depth source declares no multisampled image"
    );
    // What cannot be specialised is refused, not ignored.
    let err = |src: &str, v: &[(&str, f64)]| specialize(src, v).unwrap_err();
    assert!(err(BILATERAL_BLUR, &[("AXES", 1.0)]).contains("AXES"));
    assert!(err(BILATERAL_BLUR, &[("AXIS", f64::NAN)]).contains("AXIS"));
    assert!(err(BILATERAL_BLUR, &[("AXIS", -1.0)]).contains("AXIS"));
    assert!(err(BILATERAL_BLUR, &[("BLUR_RADIUS", 2.5)]).contains("BLUR_RADIUS"));
    assert!(err(BILATERAL_BLUR, &[("AXIS", 1.0), ("AXIS", 0.0)]).contains("AXIS"));
    assert!(err("override K: f32;\n", &[]).contains("K"));
    assert!(err("@id(3) override K: f32 = 1.0;\n", &[]).contains("@id"));
    assert_eq!(
        specialize("override K: f32;\n", &[("K", 0.5)]).unwrap(),
        "const K: f32 = 0.5f;\n"
    );
}
