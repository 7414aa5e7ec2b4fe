//! Property tests that reach the accessor readers: glTF documents valid by
//! construction (meshes with or without indices of each index type, with or
//! without normals, strided or packed, a random node forest, with or
//! without `scenes`, as a GLB or a .gltf with an embedded buffer) must load
//! exactly what was written; then one field at a time is mutated (counts,
//! strides, offsets, component types, types, index values, buffer lengths,
//! URIs, GLB chunk lengths, the hierarchy), and the load must give the typed
//! error that mutation calls for, or (for a mutation that leaves a readable
//! file) a scene that matches what the mutated file says. Never a panic.

use crate::support::{F32, I8, I16, Model, Node, Prim, U8, U16, U32, embedded, glb, matches};
use proptest::prelude::*;
use sao_scene::{Scene, SceneError, load_gltf_slice};
use serde_json::{Value, json};

fn prim() -> impl Strategy<Value = Prim> {
    (3usize..10).prop_flat_map(|n| {
        (
            prop::collection::vec(prop::array::uniform3(-16i32..16), n),
            prop::option::of((prop::collection::vec(0..n as u32, 3..16), 0usize..3)),
            any::<bool>(),
            prop::sample::select(vec![None, Some(16usize), Some(24)]),
        )
            .prop_map(|(p, idx, normals, stride)| Prim {
                positions: p.iter().map(|v| v.map(|c| c as f32 * 0.5)).collect(),
                indices: idx.map(|(i, t)| (i, [U8, U16, U32][t])),
                normals: normals.then(|| vec![[0.0, 0.0, 1.0]; p.len()]),
                stride,
            })
    })
}

fn model() -> impl Strategy<Value = Model> {
    (
        prop::collection::vec(prim(), 1..3),
        1usize..5,
        any::<bool>(),
    )
        .prop_flat_map(|(meshes, nodes, scenes)| {
            let m = meshes.len();
            (
                Just(meshes),
                prop::collection::vec(
                    (
                        prop::option::of(0..m),
                        prop::array::uniform3(-4i32..4),
                        any::<prop::sample::Index>(),
                        any::<bool>(),
                    ),
                    nodes,
                ),
                Just(scenes),
            )
                .prop_map(|(meshes, specs, scenes)| {
                    let mut nodes: Vec<Node> = specs
                        .iter()
                        .map(|(mesh, t, _, _)| Node {
                            translation: t.map(|c| c as f32),
                            mesh: *mesh,
                            children: vec![],
                        })
                        .collect();
                    // Node i > 0 may hang under an earlier node: a forest.
                    let mut roots = vec![0];
                    for (i, (_, _, parent, has)) in specs.iter().enumerate().skip(1) {
                        if *has {
                            nodes[parent.index(i)].children.push(i);
                        } else {
                            roots.push(i);
                        }
                    }
                    // Every mesh must be reachable with triangles for the
                    // document to have geometry: give node 0 mesh 0.
                    nodes[0].mesh = Some(0);
                    Model {
                        meshes,
                        nodes,
                        roots,
                        scenes,
                    }
                })
        })
}

fn pack(j: &Value, bin: &[u8], as_glb: bool) -> Vec<u8> {
    if as_glb {
        glb(j, bin)
    } else {
        embedded(j, bin)
    }
}

fn load(bytes: &[u8]) -> Result<Scene, SceneError> {
    load_gltf_slice(bytes, "prop.glb")
}

fn has_triangles(m: &Model) -> bool {
    m.expected().iter().any(|(_, _, idx)| !idx.is_empty())
}

/// Every loaded scene: indices in range, finite positions, one normal each.
fn sane(s: &Scene) -> Result<(), String> {
    for o in &s.objects {
        if o.normals.len() != o.positions.len()
            || o.indices.iter().any(|&i| i as usize >= o.positions.len())
            || o.positions.iter().any(|p| !p.is_finite())
        {
            return Err(format!("{} is inconsistent", o.name));
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 256,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20_260_428),
        ..ProptestConfig::default()
    })]

    #[test]
    fn valid_documents_load_exactly_what_was_written(m in model(), as_glb in any::<bool>()) {
        let (j, bin, _) = m.build();
        let got = load(&pack(&j, &bin, as_glb));
        if has_triangles(&m) {
            let scene = got.map_err(|e| TestCaseError::fail(e.to_string()))?;
            matches(&scene, &m).map_err(TestCaseError::fail)?;
        } else {
            prop_assert!(matches!(got, Err(SceneError::NoGeometry { .. })), "{got:?}");
        }
    }

    #[test]
    fn one_mutation_gives_its_typed_error_or_what_the_file_says(
        m in model(),
        as_glb in any::<bool>(),
        which in 0u8..16,
        mesh in any::<prop::sample::Index>(),
        k in 1usize..9,
    ) {
        prop_assume!(has_triangles(&m));
        let (mut j, mut bin, layout) = m.build();
        let mi = mesh.index(m.meshes.len());
        let (pos, normal, index) = layout[mi];
        // Is mesh `mi` read at all (some reachable node uses it)?
        let reached = {
            let mut seen = vec![false; m.nodes.len()];
            let mut stack = m.roots.clone();
            while let Some(n) = stack.pop() {
                seen[n] = true;
                stack.extend(&m.nodes[n].children);
            }
            (0..m.nodes.len()).any(|n| seen[n] && m.nodes[n].mesh == Some(mi))
        };
        let view_of = |j: &Value, a: usize| j["accessors"][a]["bufferView"].as_u64().unwrap() as usize;
        type Check = fn(&Result<Scene, SceneError>) -> bool;
        let bad_accessor: Check = |r| matches!(r, Err(SceneError::BadAccessor { .. }));
        let typed: Check = |r| matches!(r, Err(e) if !matches!(e, SceneError::ParserPanic { .. }));
        // What the mutation must give (when the mesh is read); `None`: it
        // may load, and then must match `expect` (the model as mutated).
        let mut expect = m.clone();
        let mut must: Option<(&str, Check)> = None;
        let mut glb_edit: Option<(usize, i64)> = None;
        match which {
            0 => { // count past the view
                let a = [Some(pos), index].into_iter().flatten().nth(k % 2).unwrap_or(pos);
                j["accessors"][a]["count"] = json!(j["accessors"][a]["count"].as_u64().unwrap() + k as u64);
                must = Some(("BadAccessor", bad_accessor));
            }
            1 => { // offset past the view
                // Past the padding of a strided view too.
                let pad = m.meshes[mi].stride.map_or(0, |s| s - 12);
                j["accessors"][pos]["byteOffset"] = json!(pad + 4 * k);
                must = Some(("BadAccessor", bad_accessor));
            }
            2 => { // stride below the element size
                let v = view_of(&j, pos);
                j["bufferViews"][v]["byteStride"] = json!(4 * (k % 2 + 1));
                must = Some(("BadAccessor", bad_accessor));
            }
            3 => { // POSITION component type
                let ct = [I8, U8, I16, U16, U32][k % 5];
                j["accessors"][pos]["componentType"] = json!(ct);
                must = Some(("UndeclaredExtension or BadAccessor", |r| matches!(r,
                    Err(SceneError::UndeclaredExtension { extension: "KHR_mesh_quantization", .. }
                        | SceneError::BadAccessor { .. }))));
            }
            4 => { // POSITION type
                j["accessors"][pos]["type"] = json!(["SCALAR", "VEC2", "VEC4", "MAT4"][k % 4]);
                must = Some(("BadAccessor", bad_accessor));
            }
            5 => { // index component type: not an index type
                let Some(i) = index else { return Ok(()) };
                j["accessors"][i]["componentType"] = json!([F32, I8, I16][k % 3]);
                must = Some(("BadAccessor", bad_accessor));
            }
            6 => { // index component type: another unsigned type
                let Some(i) = index else { return Ok(()) };
                let old = j["accessors"][i]["componentType"].as_u64().unwrap() as u32;
                let new = [U8, U16, U32].into_iter().filter(|&c| c != old).nth(k % 2).unwrap();
                j["accessors"][i]["componentType"] = json!(new);
                let size = |c| match c { U8 => 1, U16 => 2, _ => 4 };
                let count = m.meshes[mi].indices.as_ref().unwrap().0.len();
                if size(new) > size(old) {
                    must = Some(("BadAccessor", bad_accessor));
                } else {
                    // What the file now says: the same bytes, narrower.
                    let v = view_of(&j, i);
                    let off = j["bufferViews"][v]["byteOffset"].as_u64().unwrap() as usize;
                    let read: Vec<u32> = (0..count).map(|n| match new {
                        U8 => u32::from(bin[off + n]),
                        _ => u32::from(u16::from_le_bytes([bin[off + 2 * n], bin[off + 2 * n + 1]])),
                    }).collect();
                    let vc = m.meshes[mi].positions.len() as u32;
                    if read.iter().any(|&x| x >= vc) {
                        must = Some(("IndexOutOfRange", |r| matches!(r, Err(SceneError::IndexOutOfRange { .. }))));
                    }
                    expect.meshes[mi].indices = Some((read, new));
                }
            }
            7 => { // an index value past the vertices
                let Some(i) = index else { return Ok(()) };
                let v = view_of(&j, i);
                let off = j["bufferViews"][v]["byteOffset"].as_u64().unwrap() as usize;
                let vc = m.meshes[mi].positions.len() as u32;
                let (idx, ct) = m.meshes[mi].indices.clone().unwrap();
                let at = k % idx.len();
                match ct {
                    U8 => bin[off + at] = vc as u8,
                    U16 => bin[off + 2 * at..off + 2 * at + 2].copy_from_slice(&(vc as u16).to_le_bytes()),
                    _ => bin[off + 4 * at..off + 4 * at + 4].copy_from_slice(&vc.to_le_bytes()),
                }
                // Even in a trailing partial triangle: every index is checked.
                must = Some(("IndexOutOfRange", |r| matches!(r, Err(SceneError::IndexOutOfRange { .. }))));
            }
            8 => { // NORMAL type or count
                let Some(n) = normal else { return Ok(()) };
                if k % 2 == 0 {
                    j["accessors"][n]["type"] = json!("VEC2");
                } else {
                    j["accessors"][n]["count"] = json!(m.meshes[mi].positions.len() - 1);
                }
                must = Some(("BadAccessor", bad_accessor));
            }
            9 => { // buffer 0 longer than its data
                j["buffers"][0]["byteLength"] = json!(bin.len() + 4 * k);
                must = Some(("BadBuffer", |r| matches!(r, Err(SceneError::BadBuffer { buffer: 0, .. }))));
            }
            10 => { // buffer 0 shorter than the mesh's positions view end
                let v = view_of(&j, pos);
                let off = j["bufferViews"][v]["byteOffset"].as_u64().unwrap() as usize;
                j["buffers"][0]["byteLength"] = json!(off + k.min(3));
                must = Some(("BadAccessor", bad_accessor));
            }
            11 => { // a URI: an external file from memory, or broken base64
                if as_glb {
                    j["buffers"][0]["uri"] = json!("scene.bin");
                    must = Some(("Uri", |r| matches!(r, Err(SceneError::Uri { .. }))));
                } else {
                    // Patched after packing: a character base64 does not have.
                    glb_edit = Some((usize::MAX, 0));
                    must = Some(("Uri", |r| matches!(r, Err(SceneError::Uri { .. }))));
                }
            }
            12 => { // GLB chunk lengths
                if !as_glb { return Ok(()) }
                glb_edit = Some(([8, 12, 8, 12][k % 4], [-1i64, 4, 4096, -4][k % 4]));
                must = Some(("a typed error", typed));
            }
            13 => { // a child index past the nodes
                j["nodes"][0]["children"] = json!([m.nodes.len() + k]);
                must = Some(("Gltf", |r| matches!(r, Err(SceneError::Gltf { .. }))));
            }
            14 => { // a shared child or a cycle: node 0 under some node
                let parent = k % m.nodes.len();
                let mut children = m.nodes[parent].children.clone();
                children.push(0);
                j["nodes"][parent]["children"] = json!(children);
                let bad_hierarchy: Check = |r| matches!(r, Err(SceneError::BadHierarchy { .. }));
                if m.scenes {
                    // Node 0 is a scene root and now also `parent`'s child.
                    must = Some(("BadHierarchy", bad_hierarchy));
                } else {
                    // No scenes: the parentless nodes are the roots now; a
                    // node reached twice from them is a BadHierarchy, and a
                    // cycle no root reaches is not loaded.
                    expect.nodes[parent].children.push(0);
                    let n = m.nodes.len();
                    let mut child = vec![false; n];
                    for node in &expect.nodes {
                        for &c in &node.children {
                            child[c] = true;
                        }
                    }
                    expect.roots = (0..n).filter(|&i| !child[i]).collect();
                    let mut seen = vec![false; n];
                    let mut twice = expect.roots.is_empty();
                    let mut stack = expect.roots.clone();
                    while let Some(i) = stack.pop() {
                        if std::mem::replace(&mut seen[i], true) {
                            twice = true;
                            break;
                        }
                        stack.extend(&expect.nodes[i].children);
                    }
                    if twice {
                        must = Some(("BadHierarchy", bad_hierarchy));
                    }
                }
            }
            _ => { // drop `scenes`: the parentless nodes are the roots
                j.as_object_mut().unwrap().remove("scenes");
                j.as_object_mut().unwrap().remove("scene");
                expect.scenes = false;
            }
        }
        let mut bytes = pack(&j, &bin, as_glb);
        if let Some((at, delta)) = glb_edit {
            if at == usize::MAX {
                let s = String::from_utf8(bytes).unwrap();
                bytes = s.replacen(";base64,", ";base64,!", 1).into_bytes();
            } else {
                let old = u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
                let new = (i64::from(old) + delta).max(0) as u32;
                bytes[at..at + 4].copy_from_slice(&new.to_le_bytes());
            }
        }
        let got = load(&bytes);
        if let Err(SceneError::ParserPanic { .. }) = &got {
            return Err(TestCaseError::fail(format!("mutation {which}: a parser panic: {got:?}")));
        }
        if let Ok(s) = &got {
            sane(s).map_err(TestCaseError::fail)?;
        }
        match must {
            // Mutations of one mesh's data only bite when that mesh is read.
            Some(_) if !reached && matches!(which, 0..=8 | 10) => {
                if let Ok(s) = &got { matches(s, &expect).map_err(TestCaseError::fail)?; }
            }
            Some((what, check)) => prop_assert!(check(&got), "mutation {which}: expected {what}, got {got:?}"),
            None => match &got {
                Ok(s) => matches(s, &expect).map_err(|e| TestCaseError::fail(format!("mutation {which}: {e}")))?,
                Err(SceneError::NoGeometry { .. }) if !has_triangles(&expect) => {}
                Err(e) => return Err(TestCaseError::fail(format!("mutation {which}: must load, got {e}"))),
            },
        }
    }
}
