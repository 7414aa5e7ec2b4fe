//! Bad settings and cameras give typed errors (no GPU needed).

use sao::{DepthConvention, SaoCamera, SaoSettings, SettingsError};

fn setting_error(s: SaoSettings) -> &'static str {
    match s.validate() {
        Err(SettingsError::InvalidSetting { name, .. }) => name,
        other => panic!("expected InvalidSetting, got {other:?}"),
    }
}

#[test]
fn defaults_are_valid_and_medium() {
    let s = SaoSettings::default();
    s.validate().expect("defaults valid");
    assert_eq!(s.quality(), sao::Quality::Medium);
    assert_eq!(s.turns(), 3, "table entry for s = 11");
    for q in [
        sao::Quality::Low,
        sao::Quality::High,
        sao::Quality::Ultra,
        sao::Quality::Authors,
    ] {
        let p = SaoSettings {
            radius: 2.5,
            ..SaoSettings::preset(q)
        };
        p.validate().expect("preset valid");
        assert_eq!(p.quality(), q);
    }
    assert_eq!(
        SaoSettings {
            samples: 12,
            ..Default::default()
        }
        .quality(),
        sao::Quality::Custom
    );
}

#[test]
fn the_authors_preset_keeps_their_constants() {
    let a = SaoSettings::preset(sao::Quality::Authors);
    assert_eq!((a.intensity, a.contrast, a.thickness), (1.0, 1.0, None));
    assert_eq!(a.estimator, sao::Estimator::Reference);
    assert_eq!((a.samples, a.blur_radius, a.blur_stride), (11, 2, 1));
    let d = SaoSettings::default();
    assert_eq!(
        (d.intensity, d.contrast, d.thickness, d.estimator),
        (
            sao::CALIBRATED.intensity,
            sao::CALIBRATED.contrast,
            sao::CALIBRATED.thickness,
            sao::CALIBRATED.estimator
        ),
        "the defaults carry the calibrated constants"
    );
}

#[test]
fn bad_settings_name_the_field() {
    let d = SaoSettings::default();
    for (s, name) in [
        (SaoSettings { radius: 0.0, ..d }, "radius"),
        (SaoSettings { radius: -1.0, ..d }, "radius"),
        (
            SaoSettings {
                radius: f32::NAN,
                ..d
            },
            "radius",
        ),
        (
            SaoSettings {
                radius: f32::INFINITY,
                ..d
            },
            "radius",
        ),
        (
            SaoSettings {
                thickness: Some(0.0),
                ..d
            },
            "thickness",
        ),
        (
            SaoSettings {
                thickness: Some(f32::NAN),
                ..d
            },
            "thickness",
        ),
        (
            SaoSettings {
                thickness: Some(f32::INFINITY),
                ..d
            },
            "thickness",
        ),
        (SaoSettings { samples: 0, ..d }, "samples"),
        (SaoSettings { samples: 100, ..d }, "samples"),
        (
            SaoSettings {
                spiral_turns: Some(0),
                ..d
            },
            "spiral_turns",
        ),
        (
            SaoSettings {
                intensity: f32::NAN,
                ..d
            },
            "intensity",
        ),
        (
            SaoSettings {
                intensity: -0.5,
                ..d
            },
            "intensity",
        ),
        (SaoSettings { bias: 1.0, ..d }, "bias"),
        (SaoSettings { bias: -0.1, ..d }, "bias"),
        (SaoSettings { contrast: 0.0, ..d }, "contrast"),
        (SaoSettings { epsilon: 0.0, ..d }, "epsilon"),
        (SaoSettings { log2_q: 2, ..d }, "log2_q"),
        (SaoSettings { log2_q: 6, ..d }, "log2_q"),
        (
            SaoSettings {
                max_mip_level: 13,
                ..d
            },
            "max_mip_level",
        ),
        (
            SaoSettings {
                blur_radius: 0,
                ..d
            },
            "blur_radius",
        ),
        (
            SaoSettings {
                blur_radius: 16,
                ..d
            },
            "blur_radius",
        ),
        (
            SaoSettings {
                blur_stride: 0,
                ..d
            },
            "blur_stride",
        ),
        (
            SaoSettings {
                edge_sharpness: f32::NAN,
                ..d
            },
            "edge_sharpness",
        ),
    ] {
        assert_eq!(setting_error(s), name);
    }
}

#[test]
fn bad_cameras_are_rejected() {
    let ok = SaoCamera::perspective(1.0, 0.1, 100.0, DepthConvention::Standard);
    ok.validate().expect("valid");
    SaoCamera {
        far: f64::INFINITY,
        ..ok
    }
    .validate()
    .expect("infinite far is valid");
    for bad in [
        SaoCamera { near: 0.0, ..ok },
        SaoCamera { near: -1.0, ..ok },
        SaoCamera {
            near: f64::NAN,
            ..ok
        },
        SaoCamera { far: 0.1, ..ok },
        SaoCamera { far: 0.05, ..ok },
        SaoCamera {
            far: f64::NAN,
            ..ok
        },
        SaoCamera::perspective(0.0, 0.1, 100.0, DepthConvention::Standard),
        SaoCamera::perspective(f64::INFINITY, 0.1, 100.0, DepthConvention::Standard),
        SaoCamera::perspective(4.0, 0.1, 100.0, DepthConvention::Standard),
        SaoCamera::orthographic(0.0, 0.1, 100.0, DepthConvention::Standard),
        SaoCamera::orthographic(f64::NAN, 0.1, 100.0, DepthConvention::Standard),
        SaoCamera::orthographic(10.0, 0.1, f64::INFINITY, DepthConvention::Standard),
    ] {
        assert!(
            matches!(bad.validate(), Err(SettingsError::InvalidCamera { .. })),
            "{bad:?} accepted"
        );
    }
}

#[test]
fn spiral_table_matches_the_reference_entries() {
    // Spot checks against the table in SAO.md section 5.
    for (s, tau) in [
        (0, 1),
        (3, 2),
        (11, 3),
        (16, 7),
        (31, 12),
        (64, 19),
        (94, 39),
        (99, 29),
        (100, 5779),
    ] {
        assert_eq!(sao::spiral_turns_for(s), tau, "s = {s}");
    }
}

/// The harness's scene run (what the render example builds) refuses a bad
/// size with the node's typed error before it creates any texture (a
/// texture of side 0 or beyond the device's limit is a wgpu validation
/// error, which the test device turns into a panic).
#[test]
fn a_scene_run_of_a_bad_size_is_the_nodes_typed_error() {
    let g = crate::common::gpu();
    let scene = sao_scene::procedural::box_on_plane();
    let max = g.device.limits().max_texture_dimension_2d;
    for (w, h) in [(0, 64), (64, 0), (max + 1, 64), (64, u32::MAX)] {
        match sao_bench::scenes::SceneRun::of_scene(g, &scene, w, h, false, false) {
            Err(sao_bench::scenes::RunError::Sao(sao::SaoError::InvalidSize {
                width,
                height,
                max: m,
            })) => assert_eq!((width, height, m), (w, h, max)),
            Err(e) => panic!("{w}x{h}: another error: {e}"),
            Ok(_) => panic!("{w}x{h}: accepted"),
        }
    }
}
