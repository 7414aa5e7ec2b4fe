//! Scene-declared effects: TOML sidecars, glTF extras, code, overrides, and
//! the typed errors for bad declarations.

use sao_scene::effects::{
    AoEffect, Effects, EffectsError, EffectsOverride, Environment, EnvironmentEffect,
};
use std::path::PathBuf;

const GOOD: &str = r#"
[ao]
radius = 0.5
bent_normals = true

[environment]
name = "studio"
intensity = 2.0
"#;

fn expected_good() -> Effects {
    Effects {
        ao: Some(AoEffect {
            radius: 0.5,
            bent_normals: true,
        }),
        environment: Some(EnvironmentEffect {
            environment: Environment::Studio,
            intensity: 2.0,
        }),
    }
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sao-graph-effects-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn good_toml_parses() {
    assert_eq!(
        Effects::from_toml_str(GOOD, "good.toml").unwrap(),
        expected_good()
    );
    // Defaults: no bent normals, intensity 1; an empty file is no effect.
    let e = Effects::from_toml_str("[ao]\nradius = 2\n[environment]\nname = \"sky\"", "x").unwrap();
    assert_eq!(
        e.ao,
        Some(AoEffect {
            radius: 2.0,
            bent_normals: false
        })
    );
    assert_eq!(e.environment.unwrap().intensity, 1.0);
    assert_eq!(
        Effects::from_toml_str("", "empty").unwrap(),
        Effects::none()
    );
    assert_eq!(
        Effects::from_toml_str("none = true", "none").unwrap(),
        Effects::none()
    );
}

#[test]
fn unknown_effect_is_named_with_the_file() {
    let err = Effects::from_toml_str("[fog]\ndensity = 1", "scene.effects.toml").unwrap_err();
    assert!(
        matches!(&err, EffectsError::UnknownEffect { effect, .. } if effect == "fog"),
        "{err:?}"
    );
    let msg = err.to_string();
    assert!(
        msg.contains("fog") && msg.contains("scene.effects.toml"),
        "{msg}"
    );
}

#[test]
fn bad_values_name_effect_field_and_file() {
    let cases = [
        ("[ao]\nradius = -1", "ao", "radius"),
        ("[ao]\nradius = nan", "ao", "radius"),
        ("[ao]\nradius = inf", "ao", "radius"),
        ("[ao]\nradius = \"big\"", "ao", "radius"),
        ("[ao]\nbent_normals = true", "ao", "radius"), // radius is required
        ("[ao]\nradius = 1\nbent_normals = 1", "ao", "bent_normals"),
        (
            "[environment]\nname = \"sky\"\nintensity = -2",
            "environment",
            "intensity",
        ),
        ("[environment]\nintensity = 1", "environment", "name"),
        ("ao = 3", "ao", ""),
        ("none = true\n[ao]\nradius = 1", "none", ""),
    ];
    for (text, effect, field) in cases {
        let err = Effects::from_toml_str(text, "bad.toml").unwrap_err();
        match &err {
            EffectsError::BadValue {
                effect: e,
                field: f,
                origin,
                ..
            } => {
                assert_eq!((*e, *f), (effect, field), "{text}: {err}");
                assert_eq!(origin, "bad.toml");
            }
            other => panic!("{text}: expected BadValue, got {other:?}"),
        }
        assert!(err.to_string().contains("bad.toml"), "{err}");
    }
}

#[test]
fn unknown_field_environment_and_syntax_errors() {
    let err = Effects::from_toml_str("[ao]\nradius = 1\nradus = 2", "f.toml").unwrap_err();
    assert!(
        matches!(&err, EffectsError::UnknownField { effect: "ao", field, .. } if field == "radus"),
        "{err:?}"
    );
    let err = Effects::from_toml_str("[environment]\nname = \"moon\"", "f.toml").unwrap_err();
    assert!(
        matches!(&err, EffectsError::UnknownEnvironment { name, .. } if name == "moon"),
        "{err:?}"
    );
    assert!(err.to_string().contains("moon"));
    let err = Effects::from_toml_str("[ao\nradius = 1", "f.toml").unwrap_err();
    assert!(matches!(err, EffectsError::Syntax { .. }), "{err:?}");
}

fn gltf_with(asset_extras: &str, scene_extras: &str) -> String {
    format!(
        r#"{{"asset": {{"version": "2.0", "extras": {asset_extras}}},
            "scene": 0, "scenes": [{{"nodes": [], "extras": {scene_extras}}}]}}"#
    )
}

#[test]
fn gltf_extras_are_read_scene_first() {
    let asset = r#"{"sao_effects": {"ao": {"radius": 3.0}}}"#;
    let scene = r#"{"sao_effects": {"ao": {"radius": 0.5, "bent_normals": true},
                                    "environment": {"name": "studio", "intensity": 2.0}}}"#;
    let both = gltf_with(asset, scene);
    assert_eq!(
        Effects::from_gltf_slice(both.as_bytes(), "a.gltf").unwrap(),
        Some(expected_good())
    );
    let asset_only = gltf_with(asset, r#"{"author": "someone"}"#);
    let e = Effects::from_gltf_slice(asset_only.as_bytes(), "a.gltf")
        .unwrap()
        .unwrap();
    assert_eq!(e.ao.unwrap().radius, 3.0);
    assert!(e.environment.is_none());
    // Extras without our key: no declaration (the caller's default applies).
    let none = gltf_with("null", r#"{"author": "someone"}"#);
    assert_eq!(
        Effects::from_gltf_slice(none.as_bytes(), "a.gltf").unwrap(),
        None
    );
    // A bad declaration in extras is an error naming the file.
    let bad = gltf_with(r#"{"sao_effects": {"ao": {"radius": -1}}}"#, "null");
    let err = Effects::from_gltf_slice(bad.as_bytes(), "bad.gltf").unwrap_err();
    assert!(
        matches!(
            err,
            EffectsError::BadValue {
                field: "radius",
                ..
            }
        ),
        "{err:?}"
    );
    assert!(err.to_string().contains("bad.gltf"));
    // Garbage is a syntax error, not a panic.
    let err = Effects::from_gltf_slice(b"glTF\x02\0\0\0garbage", "junk.glb").unwrap_err();
    assert!(matches!(err, EffectsError::Syntax { .. }), "{err:?}");
}

#[test]
fn sidecar_wins_over_extras_and_default_applies_without_either() {
    let dir = temp_dir("sidecar");
    let scene_file = dir.join("room.gltf");
    std::fs::write(
        &scene_file,
        gltf_with(r#"{"sao_effects": {"ao": {"radius": 3.0}}}"#, "null"),
    )
    .unwrap();
    let scene = sao_scene::Scene {
        ao_radius: 0.7,
        ..Default::default()
    };
    assert_eq!(
        Effects::for_file(&scene_file, &scene)
            .unwrap()
            .ao
            .unwrap()
            .radius,
        3.0
    );
    let sidecar = Effects::sidecar_path(&scene_file);
    assert_eq!(sidecar, dir.join("room.effects.toml"));
    std::fs::write(&sidecar, GOOD).unwrap();
    assert_eq!(
        Effects::for_file(&scene_file, &scene).unwrap(),
        expected_good()
    );
    std::fs::write(&sidecar, "[ao]\nradius = -4").unwrap();
    let err = Effects::for_file(&scene_file, &scene).unwrap_err();
    assert!(err.to_string().contains("room.effects.toml"), "{err}");

    let plain = dir.join("plain.gltf");
    std::fs::write(&plain, gltf_with("null", "null")).unwrap();
    assert_eq!(
        Effects::for_file(&plain, &scene).unwrap(),
        Effects::default_for(&scene)
    );
    let err = Effects::for_file(&dir.join("missing.gltf"), &scene).unwrap_err();
    assert!(matches!(err, EffectsError::Read { .. }), "{err:?}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn procedural_scenes_declare_theirs_in_code() {
    for name in sao_scene::procedural::NAMES {
        let scene = sao_scene::procedural::by_name(name).unwrap();
        let e = Effects::for_procedural(name, &scene);
        assert_eq!(e.ao.unwrap().radius, scene.ao_radius, "{name}");
        assert!(e.environment.is_some(), "{name}");
        e.validate("code").unwrap();
    }
}

#[test]
fn overrides_parse_apply_and_reject_bad_input() {
    let o = EffectsOverride::parse("ao=on, radius=0.25,bent=off,env=sky", "--effects").unwrap();
    let e = expected_good().with(&o, 1.0);
    assert_eq!(
        e.ao,
        Some(AoEffect {
            radius: 0.25,
            bent_normals: false
        })
    );
    assert_eq!(e.environment.unwrap().environment, Environment::Sky);
    assert_eq!(e.environment.unwrap().intensity, 2.0, "intensity kept");

    let off = EffectsOverride::parse("ao=off,env=off", "--effects").unwrap();
    assert_eq!(expected_good().with(&off, 1.0), Effects::none());
    let none_then_ao = EffectsOverride::parse("none,ao=on", "--effects").unwrap();
    assert_eq!(
        expected_good().with(&none_then_ao, 1.5),
        Effects {
            ao: Some(AoEffect {
                radius: 1.5,
                bent_normals: false
            }),
            environment: None
        }
    );

    for (text, want_field) in [
        ("radius=-1", "radius"),
        ("radius=nan", "radius"),
        ("ao=maybe", ""),
    ] {
        let err = EffectsOverride::parse(text, "--effects").unwrap_err();
        assert!(
            matches!(err, EffectsError::BadValue { field, .. } if field == want_field),
            "{text}: {err:?}"
        );
        assert!(err.to_string().contains("--effects"));
    }
    assert!(matches!(
        EffectsOverride::parse("env=mars", "--effects").unwrap_err(),
        EffectsError::UnknownEnvironment { .. }
    ));
    assert!(matches!(
        EffectsOverride::parse("fog=on", "--effects").unwrap_err(),
        EffectsError::UnknownEffect { .. }
    ));
    let bad = Effects {
        ao: Some(AoEffect {
            radius: f32::NAN,
            bent_normals: false,
        }),
        environment: None,
    };
    assert!(matches!(
        bad.validate("code").unwrap_err(),
        EffectsError::BadValue {
            field: "radius",
            ..
        }
    ));
}
