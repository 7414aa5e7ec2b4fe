//! glTF documents built by construction for the loader's tests: meshes and
//! a node tree in, JSON and a binary buffer out, packed as a GLB or as a
//! .gltf with the buffer embedded (`data:` URI). What was written is kept,
//! so a loaded scene can be compared with it.
#![allow(dead_code)]

use serde_json::{Value, json};

/// Component types, as glTF numbers them.
pub const I8: u32 = 5120;
pub const U8: u32 = 5121;
pub const I16: u32 = 5122;
pub const U16: u32 = 5123;
pub const U32: u32 = 5125;
pub const F32: u32 = 5126;

/// One mesh of one triangle-list primitive.
#[derive(Clone, Debug)]
pub struct Prim {
    /// Float positions.
    pub positions: Vec<[f32; 3]>,
    /// Indices and their component type (U8, U16 or U32), if indexed.
    pub indices: Option<(Vec<u32>, u32)>,
    /// Float normals, if any (one per position).
    pub normals: Option<Vec<[f32; 3]>>,
    /// byteStride of the positions' view (None: tightly packed; padding
    /// bytes are 0xAB).
    pub stride: Option<usize>,
}

/// One node.
#[derive(Clone, Debug)]
pub struct Node {
    /// Its translation.
    pub translation: [f32; 3],
    /// The mesh it instances.
    pub mesh: Option<usize>,
    /// Its children (node indices).
    pub children: Vec<usize>,
}

/// A whole document.
#[derive(Clone, Debug)]
pub struct Model {
    pub meshes: Vec<Prim>,
    pub nodes: Vec<Node>,
    /// The scene's root nodes (written as `scenes[0]` when `scenes` is set).
    pub roots: Vec<usize>,
    /// Write `scene` / `scenes` (else a document without scenes).
    pub scenes: bool,
}

/// Where each mesh's accessors ended up: (positions, normals, indices).
pub type Layout = Vec<(usize, Option<usize>, Option<usize>)>;

fn pad4(bin: &mut Vec<u8>) {
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
}

impl Model {
    /// One triangle at x = `x`.
    pub fn triangle(x: f32) -> Self {
        Model {
            meshes: vec![Prim {
                positions: vec![[x, 0.0, 0.0], [x, 1.0, 0.0], [x, 0.0, 1.0]],
                indices: Some((vec![0, 1, 2], U16)),
                normals: None,
                stride: None,
            }],
            nodes: vec![Node {
                translation: [0.0; 3],
                mesh: Some(0),
                children: vec![],
            }],
            roots: vec![0],
            scenes: true,
        }
    }

    /// The JSON (buffer 0 with no `uri`) and buffer 0's bytes, and where
    /// each mesh's accessors are.
    pub fn build(&self) -> (Value, Vec<u8>, Layout) {
        let mut bin = Vec::new();
        let mut views = Vec::new();
        let mut accessors = Vec::new();
        let mut meshes = Vec::new();
        let mut layout = Vec::new();
        for p in &self.meshes {
            // Positions.
            pad4(&mut bin);
            let start = bin.len();
            let stride = p.stride.unwrap_or(12);
            for v in &p.positions {
                for c in v {
                    bin.extend(c.to_le_bytes());
                }
                bin.extend(std::iter::repeat_n(0xAB, stride - 12));
            }
            let mut view =
                json!({"buffer": 0, "byteOffset": start, "byteLength": bin.len() - start});
            if p.stride.is_some() {
                view["byteStride"] = json!(stride);
            }
            views.push(view);
            let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
            for v in &p.positions {
                for k in 0..3 {
                    lo[k] = lo[k].min(v[k]);
                    hi[k] = hi[k].max(v[k]);
                }
            }
            if p.positions.is_empty() {
                (lo, hi) = ([0.0; 3], [0.0; 3]);
            }
            let pos = accessors.len();
            accessors.push(json!({"bufferView": views.len() - 1, "componentType": F32,
                "count": p.positions.len(), "type": "VEC3", "min": lo, "max": hi}));
            let mut attributes = json!({"POSITION": pos});
            let mut normal = None;
            if let Some(n) = &p.normals {
                pad4(&mut bin);
                let start = bin.len();
                for v in n {
                    for c in v {
                        bin.extend(c.to_le_bytes());
                    }
                }
                views.push(
                    json!({"buffer": 0, "byteOffset": start, "byteLength": bin.len() - start}),
                );
                normal = Some(accessors.len());
                accessors.push(json!({"bufferView": views.len() - 1, "componentType": F32,
                    "count": n.len(), "type": "VEC3"}));
                attributes["NORMAL"] = json!(normal);
            }
            let mut prim = json!({"attributes": attributes});
            let mut index = None;
            if let Some((idx, ct)) = &p.indices {
                pad4(&mut bin);
                let start = bin.len();
                for &i in idx {
                    match *ct {
                        U8 => bin.push(i as u8),
                        U16 => bin.extend((i as u16).to_le_bytes()),
                        _ => bin.extend(i.to_le_bytes()),
                    }
                }
                views.push(
                    json!({"buffer": 0, "byteOffset": start, "byteLength": bin.len() - start}),
                );
                index = Some(accessors.len());
                accessors.push(json!({"bufferView": views.len() - 1, "componentType": ct,
                    "count": idx.len(), "type": "SCALAR"}));
                prim["indices"] = json!(index);
            }
            meshes.push(json!({"primitives": [prim]}));
            layout.push((pos, normal, index));
        }
        pad4(&mut bin);
        let nodes: Vec<Value> = self
            .nodes
            .iter()
            .enumerate()
            .map(|(i, n)| {
                let mut v = json!({"name": format!("n{i}"), "translation": n.translation});
                if let Some(m) = n.mesh {
                    v["mesh"] = json!(m);
                }
                if !n.children.is_empty() {
                    v["children"] = json!(n.children);
                }
                v
            })
            .collect();
        let mut doc = json!({
            "asset": {"version": "2.0"},
            "nodes": nodes,
            "meshes": meshes,
            "accessors": accessors,
            "bufferViews": views,
            "buffers": [{"byteLength": bin.len()}],
        });
        if self.scenes {
            doc["scene"] = json!(0);
            doc["scenes"] = json!([{"nodes": self.roots}]);
        }
        (doc, bin, layout)
    }

    /// Each node's expected world positions and indices (node order), from
    /// what was written: translations summed down the tree from the roots.
    pub fn expected(&self) -> Vec<(String, Vec<[f32; 3]>, Vec<u32>)> {
        let mut out = Vec::new();
        let mut stack: Vec<(usize, [f32; 3])> =
            self.roots.iter().rev().map(|&r| (r, [0.0; 3])).collect();
        while let Some((i, t)) = stack.pop() {
            let n = &self.nodes[i];
            let w = [
                t[0] + n.translation[0],
                t[1] + n.translation[1],
                t[2] + n.translation[2],
            ];
            let (pos, idx) = match n.mesh {
                Some(m) => {
                    let p = &self.meshes[m];
                    let pos = p
                        .positions
                        .iter()
                        .map(|v| [v[0] + w[0], v[1] + w[1], v[2] + w[2]])
                        .collect();
                    let idx = match &p.indices {
                        Some((i, _)) => i[..i.len() / 3 * 3].to_vec(),
                        None => (0..p.positions.len() as u32 / 3 * 3).collect(),
                    };
                    (pos, idx)
                }
                None => (vec![], vec![]),
            };
            out.push((format!("n{i}"), pos, idx));
            for &c in n.children.iter().rev() {
                stack.push((c, w));
            }
        }
        out
    }
}

/// A GLB file: `json` and `bin` as its two chunks.
pub fn glb(json: &Value, bin: &[u8]) -> Vec<u8> {
    let mut j = serde_json::to_vec(json).unwrap();
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let mut b = bin.to_vec();
    pad4(&mut b);
    let total = 12 + 8 + j.len() + if b.is_empty() { 0 } else { 8 + b.len() };
    let mut out = Vec::with_capacity(total);
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((j.len() as u32).to_le_bytes());
    out.extend(0x4E4F_534Au32.to_le_bytes());
    out.extend(j);
    if !b.is_empty() {
        out.extend((b.len() as u32).to_le_bytes());
        out.extend(0x004E_4942u32.to_le_bytes());
        out.extend(b);
    }
    out
}

/// A .gltf with buffer 0 embedded as a base64 `data:` URI.
pub fn embedded(json: &Value, bin: &[u8]) -> Vec<u8> {
    let mut doc = json.clone();
    doc["buffers"][0]["uri"] = json!(format!(
        "data:application/octet-stream;base64,{}",
        base64::encode(bin)
    ));
    serde_json::to_vec(&doc).unwrap()
}

/// Compares a loaded scene with [`Model::expected`]: every node's object
/// (by name) holds exactly the written positions (within f32 rounding of
/// the translation) and indices.
pub fn matches(scene: &sao_scene::Scene, model: &Model) -> Result<(), String> {
    let expected = model.expected();
    if scene.objects.len() != expected.len() {
        return Err(format!(
            "{} objects, {} nodes expected",
            scene.objects.len(),
            expected.len()
        ));
    }
    for (name, pos, idx) in &expected {
        let o = scene
            .objects
            .iter()
            .find(|o| &o.name == name)
            .ok_or_else(|| format!("no object {name}"))?;
        if o.indices != *idx {
            return Err(format!("{name}: indices {:?}, wrote {idx:?}", o.indices));
        }
        if o.positions.len() != pos.len() || o.normals.len() != pos.len() {
            return Err(format!(
                "{name}: {} positions, wrote {}",
                o.positions.len(),
                pos.len()
            ));
        }
        for (a, b) in o.positions.iter().zip(pos) {
            let b = glam::Vec3::from(*b);
            if (*a - b).length() > 1e-3 * (1.0 + b.length()) {
                return Err(format!("{name}: position {a}, wrote {b}"));
            }
        }
    }
    Ok(())
}
