//! Colours: each primitive's material base colour factor times its
//! `COLOR_0` into `Object::color` / `Object::colors`, bad colour accessors
//! as typed errors, readable node names, and the medical body's own colours.

use crate::support::{Model, U8, glb};
use sao_scene::{SceneError, load_gltf, load_gltf_slice};
use serde_json::json;
use std::path::PathBuf;

/// Two one-triangle nodes: n0 red material with per-vertex u8 colours, n1
/// blue material without; n1's name carries an FBX escape.
fn coloured() -> (serde_json::Value, Vec<u8>) {
    let mut m = Model::triangle(0.0);
    m.meshes.push(m.meshes[0].clone());
    m.nodes.push(crate::support::Node {
        translation: [5.0, 0.0, 0.0],
        mesh: Some(1),
        children: vec![],
    });
    m.roots.push(1);
    let (mut j, mut bin, _) = m.build();
    let start = bin.len();
    // Vertex colours (normalized u8 RGBA): white, half grey, black-ish green.
    bin.extend([255, 255, 255, 255, 128, 128, 128, 255, 0, 255, 0, 255]);
    let views = j["bufferViews"].as_array_mut().unwrap();
    views.push(json!({"buffer": 0, "byteOffset": start, "byteLength": 12}));
    let view = views.len() - 1;
    j["buffers"][0]["byteLength"] = json!(bin.len());
    let accessors = j["accessors"].as_array_mut().unwrap();
    accessors.push(
        json!({"bufferView": view, "componentType": U8, "normalized": true,
        "count": 3, "type": "VEC4"}),
    );
    let color = accessors.len() - 1;
    j["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"] = json!(color);
    j["meshes"][0]["primitives"][0]["material"] = json!(0);
    j["meshes"][1]["primitives"][0]["material"] = json!(1);
    j["materials"] = json!([
        {"pbrMetallicRoughness": {"baseColorFactor": [1.0, 0.0, 0.0, 1.0]}},
        {"pbrMetallicRoughness": {"baseColorFactor": [0.0, 0.0, 1.0, 0.5]}},
    ]);
    j["nodes"][1]["name"] = json!("leftFBXASC032lung");
    (j, bin)
}

fn close(a: [f32; 4], b: [f32; 4]) -> bool {
    a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-3)
}

#[test]
fn base_colour_factors_and_vertex_colours_reach_the_objects() {
    let (j, bin) = coloured();
    let scene = load_gltf_slice(&glb(&j, &bin), "colours.glb").expect("loads");
    let n0 = &scene.objects[0];
    assert_eq!(n0.colors.len(), 3, "per-vertex colours kept");
    let half = 128.0 / 255.0;
    assert!(close(n0.colors[0], [1.0, 0.0, 0.0, 1.0]), "{:?}", n0.colors);
    assert!(
        close(n0.colors[1], [half, 0.0, 0.0, 1.0]),
        "{:?}",
        n0.colors
    );
    // Green times the red factor: black.
    assert!(close(n0.colors[2], [0.0, 0.0, 0.0, 1.0]), "{:?}", n0.colors);
    // The swatch colour is their mean.
    let mean = (1.0 + half) / 3.0;
    assert!(
        close(n0.color.unwrap(), [mean, 0.0, 0.0, 1.0]),
        "{:?}",
        n0.color
    );
    let n1 = &scene.objects[1];
    assert!(n1.colors.is_empty(), "a one-colour object keeps no array");
    assert!(close(n1.color.unwrap(), [0.0, 0.0, 1.0, 0.5]));
    assert!(close(n1.vertex_color(2), [0.0, 0.0, 1.0, 0.5]));
    assert_eq!(n1.name, "left lung", "FBXASC032 decoded");
    // Without materials: no colour (the default grey).
    let (mut j, bin) = coloured();
    j.as_object_mut().unwrap().remove("materials");
    for m in 0..2 {
        j["meshes"][m]["primitives"][0]
            .as_object_mut()
            .unwrap()
            .remove("material");
    }
    let scene = load_gltf_slice(&glb(&j, &bin), "plain.glb").expect("loads");
    assert_eq!(scene.objects[1].color, None);
    assert!(close(
        scene.objects[1].vertex_color(0),
        [0.8, 0.8, 0.8, 1.0]
    ));
    // COLOR_0 alone multiplies white.
    assert!(close(scene.objects[0].colors[2], [0.0, 1.0, 0.0, 1.0]));
}

#[test]
fn bad_colour_accessors_are_typed_errors() {
    let expect = |edit: &dyn Fn(&mut serde_json::Value)| {
        let (mut j, bin) = coloured();
        edit(&mut j);
        match load_gltf_slice(&glb(&j, &bin), "bad.glb") {
            Err(
                e @ SceneError::BadAccessor {
                    role: "COLOR_0", ..
                },
            ) => e.to_string(),
            other => panic!("expected BadAccessor (COLOR_0), got {other:?}"),
        }
    };
    let last = |j: &serde_json::Value| j["accessors"].as_array().unwrap().len() - 1;
    expect(&|j| {
        let a = last(j);
        j["accessors"][a]["type"] = json!("SCALAR");
    });
    // u8 colours must be normalized.
    expect(&|j| {
        let a = last(j);
        j["accessors"][a]["normalized"] = json!(false);
    });
    // A count that disagrees with the positions.
    expect(&|j| {
        let a = last(j);
        j["accessors"][a]["count"] = json!(2);
    });
    // Past the view's end.
    let e = expect(&|j| {
        let a = last(j);
        j["accessors"][a]["byteOffset"] = json!(4);
    });
    assert!(e.contains("leave"), "{e}");
}

fn scenes_dir() -> PathBuf {
    std::env::var_os("SAO_SCENES").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/scenes"),
        PathBuf::from,
    )
}

#[test]
fn the_medical_body_loads_with_its_own_colours() {
    let path = scenes_dir().join("medical/hra_vh_male_organs.glb");
    assert!(
        path.is_file(),
        "{} missing (set SAO_SCENES)",
        path.display()
    );
    let scene = load_gltf(&path).expect("loads");
    let mut distinct: Vec<[u32; 3]> = Vec::new();
    for o in scene.objects.iter().filter(|o| !o.indices.is_empty()) {
        let c = o.color.expect("every organ has a material");
        let key = [c[0], c[1], c[2]].map(|v| (v * 1000.0).round() as u32);
        if !distinct.contains(&key) {
            distinct.push(key);
        }
    }
    eprintln!("{} distinct organ colours", distinct.len());
    assert!(
        distinct.len() >= 10,
        "only {} distinct organ colours",
        distinct.len()
    );
    // Not all grey: some organ has a clearly coloured (non-grey) material.
    assert!(
        distinct
            .iter()
            .any(|c| c.iter().max().unwrap() - c.iter().min().unwrap() > 150),
        "{distinct:?}"
    );
}
