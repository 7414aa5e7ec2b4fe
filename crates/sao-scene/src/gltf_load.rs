//! glTF 2.0 to [`Scene`]: every node becomes an object (its name and parent
//! kept for per-node toggles), meshes flattened to world space.

use crate::{Object, Scene, SceneError, vertex_normals};
use glam::{Mat3, Mat4, Vec3};
use std::path::Path;

/// Loads a .gltf or .glb file. Errors name the file and the reason.
pub fn load_gltf(path: impl AsRef<Path>) -> Result<Scene, SceneError> {
    let path = path.as_ref();
    guard(path, || {
        let (doc, buffers, _images) = gltf::import(path).map_err(|source| SceneError::Gltf {
            path: path.to_path_buf(),
            source,
        })?;
        build(path, &doc, &buffers)
    })?
}

/// Loads a .glb (or self-contained .gltf) held in memory; `name` stands in for
/// the file name in errors.
pub fn load_gltf_slice(bytes: &[u8], name: &str) -> Result<Scene, SceneError> {
    let path = Path::new(name);
    guard(path, || {
        let (doc, buffers, _images) =
            gltf::import_slice(bytes).map_err(|source| SceneError::Gltf {
                path: path.to_path_buf(),
                source,
            })?;
        build(path, &doc, &buffers)
    })?
}

/// Runs a load, turning a panic into an error: the gltf crate (1.4.1) panics
/// on some malformed files, both while validating (an index out of bounds in
/// gltf-json) and while reading accessors (`unreachable!` in its mesh reader);
/// both were found by the `gltf_scene` fuzz target.
fn guard<T>(path: &Path, parse: impl FnOnce() -> T) -> Result<T, SceneError> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(parse)).map_err(|panic| {
        let message = panic
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        SceneError::ParserPanic {
            path: path.to_path_buf(),
            message,
        }
    })
}

fn build(
    path: &Path,
    doc: &gltf::Document,
    buffers: &[gltf::buffer::Data],
) -> Result<Scene, SceneError> {
    let mut objects = Vec::new();
    let roots: Vec<gltf::Node> = match doc.default_scene().or_else(|| doc.scenes().next()) {
        Some(s) => s.nodes().collect(),
        None => doc.nodes().collect(),
    };
    let mut stack: Vec<(gltf::Node, Mat4, Option<usize>)> = roots
        .into_iter()
        .rev()
        .map(|n| (n, Mat4::IDENTITY, None))
        .collect();
    let mut seen = vec![false; doc.nodes().len()];
    while let Some((node, parent_tf, parent)) = stack.pop() {
        // A node reached twice means a cycle or a shared child: reject it rather
        // than loop or duplicate geometry.
        match seen.get_mut(node.index()) {
            Some(s) if !*s => *s = true,
            _ => {
                return Err(SceneError::BadHierarchy {
                    path: path.to_path_buf(),
                    reason: format!(
                        "node {} is reached twice (a cycle or a shared child)",
                        node.index()
                    ),
                });
            }
        }
        let world = parent_tf * Mat4::from_cols_array_2d(&node.transform().matrix());
        let name = node
            .name()
            .map_or_else(|| format!("node {}", node.index()), str::to_string);
        let mut obj = Object {
            name,
            parent,
            ..Default::default()
        };
        if let Some(mesh) = node.mesh() {
            append_mesh(path, &mesh, world, buffers, &mut obj)?;
        }
        let me = objects.len();
        objects.push(obj);
        for child in node.children().collect::<Vec<_>>().into_iter().rev() {
            stack.push((child, world, Some(me)));
        }
    }
    let mut scene = Scene {
        name: path
            .file_stem()
            .map_or_else(|| "gltf".into(), |s| s.to_string_lossy().into_owned()),
        objects,
        ..Default::default()
    };
    if scene.triangle_count() == 0 {
        return Err(SceneError::NoGeometry {
            path: path.to_path_buf(),
        });
    }
    scene.view = scene.framing_view();
    let (lo, hi) = scene.bounds().unwrap_or_default();
    scene.ao_radius = ((hi - lo).length() * 0.04).max(1e-6);
    Ok(scene)
}

fn append_mesh(
    path: &Path,
    mesh: &gltf::Mesh,
    world: Mat4,
    buffers: &[gltf::buffer::Data],
    obj: &mut Object,
) -> Result<(), SceneError> {
    let normal_tf = Mat3::from_mat4(world).inverse().transpose();
    let bad = |reason: String| SceneError::BadMesh {
        path: path.to_path_buf(),
        mesh: mesh.name().unwrap_or(&obj.name).to_string(),
        reason,
    };
    for prim in mesh.primitives() {
        if prim.mode() != gltf::mesh::Mode::Triangles {
            continue;
        }
        let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
        let Some(positions) = reader.read_positions() else {
            continue;
        };
        let positions: Vec<Vec3> = positions
            .map(|p| world.transform_point3(Vec3::from(p)))
            .collect();
        if positions.iter().any(|p| !p.is_finite()) {
            return Err(bad("non-finite vertex position".into()));
        }
        let indices: Vec<u32> = match reader.read_indices() {
            Some(i) => i.into_u32().collect(),
            None => (0..positions.len() as u32).collect(),
        };
        if let Some(&i) = indices.iter().find(|&&i| i as usize >= positions.len()) {
            return Err(bad(format!(
                "index {i} out of range ({} vertices)",
                positions.len()
            )));
        }
        let indices = &indices[..indices.len() / 3 * 3];
        let normals: Vec<Vec3> = match reader.read_normals() {
            Some(n) if n.len() == positions.len() => n
                .map(|v| {
                    (normal_tf * Vec3::from(v))
                        .try_normalize()
                        .unwrap_or(Vec3::Y)
                })
                .collect(),
            _ => vertex_normals(&positions, indices),
        };
        let base = obj.positions.len() as u32;
        obj.positions.extend(positions);
        obj.normals.extend(normals);
        obj.indices.extend(indices.iter().map(|i| i + base));
    }
    Ok(())
}
