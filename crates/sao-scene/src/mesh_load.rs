//! STL (binary and ASCII, `stl_io`), OBJ (`tobj`) and PLY (`ply-rs`) files
//! to [`Scene`], one at a time or a whole folder of them (one object per
//! file, as segmentation tools export organs), under the same [`LoadLimits`]
//! and folder confinement as glTF. [`load_scene`] picks the loader by the
//! path: a folder, `.gltf` / `.glb`, `.stl`, `.obj`, `.ply`.

use crate::fsopen::{self, Links};
use crate::gltf_load::{catch_panic, check_cap, finish};
use crate::{LoadLimits, Object, Scene, SceneError, readable_name, vertex_normals};
use glam::Vec3;
use std::cell::RefCell;
use std::io::Cursor;
use std::path::{Component, Path};

/// Most mesh files one folder may hold ([`load_mesh_folder`]); more is
/// [`SceneError::TooLarge`] ("mesh files"), found before any is opened.
pub const MAX_FOLDER_FILES: u64 = 100_000;

/// The mesh formats [`load_mesh_file`] reads, by file extension
/// (ASCII case-insensitive).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    /// `.stl`, binary or ASCII.
    Stl,
    /// `.obj` (Wavefront), with its `.mtl` diffuse colours.
    Obj,
    /// `.ply` (Stanford), ASCII or binary, with vertex colours.
    Ply,
}

impl MeshFormat {
    /// The format of `path` by its extension, if it is one of the three.
    pub fn of(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "stl" => Some(Self::Stl),
            "obj" => Some(Self::Obj),
            "ply" => Some(Self::Ply),
            _ => None,
        }
    }

    /// "STL", "OBJ" or "PLY".
    pub fn name(self) -> &'static str {
        match self {
            Self::Stl => "STL",
            Self::Obj => "OBJ",
            Self::Ply => "PLY",
        }
    }
}

/// Loads any scene the viewer opens, with the default [`LoadLimits`]: a
/// folder ([`load_mesh_folder`]), a `.gltf` / `.glb` ([`crate::load_gltf`])
/// or an STL, OBJ or PLY file ([`load_mesh_file`]); another extension is
/// [`SceneError::UnknownFormat`].
pub fn load_scene(path: impl AsRef<Path>) -> Result<Scene, SceneError> {
    load_scene_with(path, &LoadLimits::default())
}

/// [`load_scene`] with explicit caps.
pub fn load_scene_with(path: impl AsRef<Path>, limits: &LoadLimits) -> Result<Scene, SceneError> {
    let path = path.as_ref();
    if path.is_dir() {
        return load_mesh_folder(path, limits);
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("gltf" | "glb") => crate::load_gltf_with(path, limits),
        _ if MeshFormat::of(path).is_some() => load_mesh_file(path, limits),
        _ => Err(SceneError::UnknownFormat {
            path: path.to_path_buf(),
        }),
    }
}

/// Loads one STL, OBJ or PLY file (by its extension): one object, or for an
/// OBJ of several groups one object per group under one named after the
/// file. The file is opened once (a link in `path` itself is followed: the
/// caller chose it), its size checked against `max_bytes` before it is read;
/// everything the parsers allocate grows with the bytes they read, never
/// with a count a header declares, and the vertices and indices are checked
/// against the caps. An OBJ's `mtllib` is read confined to the file's folder
/// like a glTF buffer (no link, no `..` out of it, a regular file); a
/// material library that cannot be read leaves the objects without colour.
/// Texture images are never opened. Positions must be finite, indices in
/// range; normals missing from the file are computed.
pub fn load_mesh_file(path: impl AsRef<Path>, limits: &LoadLimits) -> Result<Scene, SceneError> {
    let path = path.as_ref();
    let format = MeshFormat::of(path).ok_or_else(|| SceneError::UnknownFormat {
        path: path.to_path_buf(),
    })?;
    let io = |source| SceneError::Io {
        path: path.to_path_buf(),
        source,
    };
    let opened = fsopen::open_regular(path, Links::Follow).map_err(io)?;
    let len = opened.meta.len();
    check_cap(path, "file bytes", len, limits.max_bytes)?;
    let bytes = fsopen::read_at_most(opened, len).map_err(io)?;
    let folder = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let mut budget = Budget {
        bytes: len,
        vertices: 0,
        indices: 0,
        limits,
    };
    let parts = parse(path, format, &bytes, Some(folder), &mut budget)?;
    finish(path, "meshes", group(path, parts))
}

/// Loads every STL, OBJ and PLY file directly inside `dir` (not its
/// sub-folders; other files are ignored) as one scene, one object per file
/// named after the file (an OBJ of several groups: one object per group
/// under it), in file-name order. Each file is opened once beneath the
/// folder (no symbolic links, regular files only), and the caps count the
/// whole folder: its files' bytes, vertices and indices together. A folder
/// with no mesh file is [`SceneError::NoGeometry`].
pub fn load_mesh_folder(dir: impl AsRef<Path>, limits: &LoadLimits) -> Result<Scene, SceneError> {
    let dir = dir.as_ref();
    let io = |source| SceneError::Io {
        path: dir.to_path_buf(),
        source,
    };
    let root = dir.canonicalize().map_err(io)?;
    let mut names: Vec<String> = Vec::new();
    for entry in std::fs::read_dir(&root).map_err(io)? {
        let entry = entry.map_err(io)?;
        let Ok(name) = entry.file_name().into_string() else {
            continue; // not UTF-8: cannot be named in the scene
        };
        if MeshFormat::of(Path::new(&name)).is_some() {
            names.push(name);
            check_cap(dir, "mesh files", names.len() as u64, MAX_FOLDER_FILES)?;
        }
    }
    names.sort();
    let mut budget = Budget {
        bytes: 0,
        vertices: 0,
        indices: 0,
        limits,
    };
    let mut objects: Vec<Object> = Vec::new();
    for name in &names {
        let path = dir.join(name);
        let opened =
            fsopen::open_beneath(&root, &[name]).map_err(|reason| SceneError::Refused {
                path: path.clone(),
                reason,
            })?;
        let len = opened.meta.len();
        budget.bytes = budget.bytes.saturating_add(len);
        check_cap(dir, "file bytes", budget.bytes, limits.max_bytes)?;
        let bytes = fsopen::read_at_most(opened, len).map_err(|source| SceneError::Io {
            path: path.clone(),
            source,
        })?;
        let format = MeshFormat::of(&path).expect("filtered above");
        let parts = parse(&path, format, &bytes, Some(&root), &mut budget)?;
        let base = objects.len();
        for mut o in group(&path, parts) {
            o.parent = o.parent.map(|p| p + base);
            objects.push(o);
        }
    }
    finish(dir, "meshes", objects)
}

/// What a load may still allocate.
struct Budget<'a> {
    bytes: u64,
    vertices: u64,
    indices: u64,
    limits: &'a LoadLimits,
}

impl Budget<'_> {
    fn take(&mut self, path: &Path, vertices: usize, indices: usize) -> Result<(), SceneError> {
        self.vertices = self.vertices.saturating_add(vertices as u64);
        self.indices = self.indices.saturating_add(indices as u64);
        check_cap(path, "vertices", self.vertices, self.limits.max_vertices)?;
        check_cap(path, "indices", self.indices, self.limits.max_indices)?;
        check_cap(
            path,
            "vertices of one object",
            vertices as u64,
            u64::from(u32::MAX),
        )
    }
}

/// One mesh read from a file, before it becomes an object.
struct Part {
    name: String,
    positions: Vec<Vec3>,
    normals: Option<Vec<Vec3>>,
    indices: Vec<u32>,
    colors: Vec<[f32; 4]>,
    color: Option<[f32; 4]>,
}

/// The file's parts as objects: one part is the file's object (named after
/// it); several hang under one named after the file.
fn group(path: &Path, parts: Vec<Part>) -> Vec<Object> {
    let stem = path
        .file_stem()
        .map_or_else(|| "mesh".into(), |s| readable_name(&s.to_string_lossy()));
    let object = |p: Part, name: String, parent| {
        let normals = match p.normals {
            Some(n) if n.len() == p.positions.len() => n,
            _ => vertex_normals(&p.positions, &p.indices),
        };
        Object {
            name,
            parent,
            positions: p.positions,
            normals,
            indices: p.indices,
            colors: p.colors,
            color: p.color,
        }
    };
    if parts.len() == 1 {
        let p = parts.into_iter().next().expect("one part");
        return vec![object(p, stem, None)];
    }
    let mut out = vec![Object {
        name: stem,
        ..Default::default()
    }];
    for p in parts {
        let name = readable_name(&p.name);
        out.push(object(p, name, Some(0)));
    }
    out
}

fn parse(
    path: &Path,
    format: MeshFormat,
    bytes: &[u8],
    folder: Option<&Path>,
    budget: &mut Budget<'_>,
) -> Result<Vec<Part>, SceneError> {
    let bad = |reason: String| SceneError::BadMeshFile {
        path: path.to_path_buf(),
        format: format.name(),
        reason,
    };
    let parts = match format {
        MeshFormat::Stl => vec![stl(bytes).map_err(bad)?],
        MeshFormat::Obj => obj(bytes, folder, budget).map_err(bad)?,
        MeshFormat::Ply => vec![ply(bytes).map_err(bad)?],
    };
    for p in &parts {
        budget.take(path, p.positions.len(), p.indices.len())?;
        if p.positions.iter().any(|v| !v.is_finite()) {
            return Err(SceneError::BadMesh {
                path: path.to_path_buf(),
                mesh: p.name.clone(),
                reason: "non-finite vertex position".into(),
            });
        }
        if let Some(&i) = p.indices.iter().find(|&&i| i as usize >= p.positions.len()) {
            return Err(bad(format!(
                "`{}`: index {i}, but the mesh has {} vertices",
                p.name,
                p.positions.len()
            )));
        }
    }
    Ok(parts)
}

/// Runs a parser, turning a panic into a reason (a second line of defence:
/// what is read afterwards is checked by the loader).
fn guarded<T>(parse: impl FnOnce() -> T) -> Result<T, String> {
    catch_panic(parse).map_err(|message| format!("the parser failed on malformed data ({message})"))
}

fn stl(bytes: &[u8]) -> Result<Part, String> {
    let mesh = guarded(|| stl_io::read_stl(&mut Cursor::new(bytes)))?.map_err(|e| e.to_string())?;
    let positions = mesh
        .vertices
        .iter()
        .map(|v| Vec3::new(v[0], v[1], v[2]))
        .collect();
    let mut indices = Vec::with_capacity(mesh.faces.len() * 3);
    for f in &mesh.faces {
        for &i in &f.vertices {
            indices.push(u32::try_from(i).map_err(|_| format!("vertex index {i} exceeds u32"))?);
        }
    }
    Ok(Part {
        name: "mesh".into(),
        positions,
        normals: None,
        indices,
        colors: Vec::new(),
        color: None,
    })
}

fn triples(v: &[f32]) -> Vec<Vec3> {
    v.chunks_exact(3)
        .map(|c| Vec3::new(c[0], c[1], c[2]))
        .collect()
}

fn obj(bytes: &[u8], folder: Option<&Path>, budget: &mut Budget<'_>) -> Result<Vec<Part>, String> {
    let options = tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
    };
    // The material library, read confined; its bytes count against the cap.
    let mtl_bytes = RefCell::new(budget.bytes);
    let max_bytes = budget.limits.max_bytes;
    let load_mtl = |name: &Path| -> tobj::MTLLoadResult {
        let refuse = Err(tobj::LoadError::OpenFileFailed);
        let Some(folder) = folder else { return refuse };
        let Some(opened) = confined_relative(folder, name) else {
            return refuse;
        };
        let len = opened.meta.len();
        let total = mtl_bytes.borrow().saturating_add(len);
        if total > max_bytes {
            return refuse;
        }
        *mtl_bytes.borrow_mut() = total;
        let Ok(text) = fsopen::read_at_most(opened, len) else {
            return refuse;
        };
        tobj::load_mtl_buf(&mut Cursor::new(text))
    };
    let (models, materials) =
        guarded(|| tobj::load_obj_buf(&mut Cursor::new(bytes), &options, load_mtl))?
            .map_err(|e| format!("{e}"))?;
    budget.bytes = *mtl_bytes.borrow();
    let materials = materials.unwrap_or_default();
    Ok(models
        .into_iter()
        .map(|m| {
            let mesh = m.mesh;
            let positions = triples(&mesh.positions);
            let normals = (mesh.normals.len() == mesh.positions.len()).then(|| {
                triples(&mesh.normals)
                    .into_iter()
                    .map(|n| n.try_normalize().unwrap_or(Vec3::Y))
                    .collect()
            });
            let colors = if mesh.vertex_color.len() == mesh.positions.len() {
                triples(&mesh.vertex_color)
                    .into_iter()
                    .map(|c| {
                        let c = c.clamp(Vec3::ZERO, Vec3::ONE);
                        [c.x, c.y, c.z, 1.0]
                    })
                    .collect()
            } else {
                Vec::new()
            };
            let color = mesh
                .material_id
                .and_then(|i| materials.get(i))
                .and_then(|mat| mat.diffuse)
                .map(|d| {
                    let d = d.map(|v| {
                        if v.is_finite() {
                            v.clamp(0.0, 1.0)
                        } else {
                            1.0
                        }
                    });
                    [d[0], d[1], d[2], 1.0]
                });
            Part {
                name: m.name,
                positions,
                normals,
                indices: mesh.indices,
                colors,
                color,
            }
        })
        .collect())
}

/// Opens `name` (a plain relative path a file names) inside `folder`: no
/// absolute path, no `..` out of it, no link, a regular file.
fn confined_relative(folder: &Path, name: &Path) -> Option<fsopen::Opened> {
    let root = folder.canonicalize().ok()?;
    let mut parts: Vec<&str> = Vec::new();
    for c in name.components() {
        match c {
            Component::Normal(p) => parts.push(p.to_str()?),
            Component::CurDir => {}
            Component::ParentDir => {
                parts.pop()?;
            }
            Component::RootDir | Component::Prefix(_) => return None,
        }
    }
    fsopen::open_beneath(&root, &parts).ok()
}

fn ply(bytes: &[u8]) -> Result<Part, String> {
    use ply_rs::ply::{DefaultElement, Property};
    let parser = ply_rs::parser::Parser::<DefaultElement>::new();
    let ply = guarded(|| parser.read_ply(&mut Cursor::new(bytes)))?.map_err(|e| e.to_string())?;
    let scalar = |p: &Property| -> Option<f64> {
        Some(match *p {
            Property::Char(v) => f64::from(v),
            Property::UChar(v) => f64::from(v),
            Property::Short(v) => f64::from(v),
            Property::UShort(v) => f64::from(v),
            Property::Int(v) => f64::from(v),
            Property::UInt(v) => f64::from(v),
            Property::Float(v) => f64::from(v),
            Property::Double(v) => v,
            _ => return None,
        })
    };
    let list = |p: &Property| -> Option<Vec<i64>> {
        Some(match p {
            Property::ListChar(v) => v.iter().map(|&x| i64::from(x)).collect(),
            Property::ListUChar(v) => v.iter().map(|&x| i64::from(x)).collect(),
            Property::ListShort(v) => v.iter().map(|&x| i64::from(x)).collect(),
            Property::ListUShort(v) => v.iter().map(|&x| i64::from(x)).collect(),
            Property::ListInt(v) => v.iter().map(|&x| i64::from(x)).collect(),
            Property::ListUInt(v) => v.iter().map(|&x| i64::from(x)).collect(),
            _ => return None,
        })
    };
    let Some(vertices) = ply.payload.get("vertex") else {
        return Err("no `vertex` element".into());
    };
    let mut positions = Vec::with_capacity(vertices.len());
    let mut normals = Vec::new();
    let mut colors = Vec::new();
    for (k, v) in vertices.iter().enumerate() {
        let get = |name: &str| v.get(name).and_then(scalar);
        let (Some(x), Some(y), Some(z)) = (get("x"), get("y"), get("z")) else {
            return Err(format!("vertex {k} has no numeric x, y and z"));
        };
        positions.push(Vec3::new(x as f32, y as f32, z as f32));
        if let (Some(x), Some(y), Some(z)) = (get("nx"), get("ny"), get("nz")) {
            normals.push(
                Vec3::new(x as f32, y as f32, z as f32)
                    .try_normalize()
                    .unwrap_or(Vec3::Y),
            );
        }
        let channel = |names: [&str; 2]| {
            names.iter().find_map(|n| {
                let p = v.get(*n)?;
                let value = scalar(p)?;
                // Integer channels are 0..=255, float ones 0..=1.
                let unit = match p {
                    Property::Float(_) | Property::Double(_) => value,
                    _ => value / 255.0,
                };
                Some(if unit.is_finite() {
                    unit.clamp(0.0, 1.0) as f32
                } else {
                    0.0
                })
            })
        };
        if let (Some(r), Some(g), Some(b)) = (
            channel(["red", "r"]),
            channel(["green", "g"]),
            channel(["blue", "b"]),
        ) {
            colors.push([r, g, b, 1.0]);
        }
    }
    let mut indices = Vec::new();
    for (k, f) in ply.payload.get("face").into_iter().flatten().enumerate() {
        let Some(ids) = f
            .get("vertex_indices")
            .or_else(|| f.get("vertex_index"))
            .and_then(list)
        else {
            return Err(format!("face {k} has no vertex_indices list"));
        };
        let n = positions.len() as i64;
        if let Some(&bad) = ids.iter().find(|&&i| i < 0 || i >= n) {
            return Err(format!(
                "face {k}: index {bad}, but the mesh has {n} vertices"
            ));
        }
        // A polygon as a fan.
        for t in 1..ids.len().saturating_sub(1) {
            indices.extend([ids[0] as u32, ids[t] as u32, ids[t + 1] as u32]);
        }
    }
    let n = positions.len();
    Ok(Part {
        name: "mesh".into(),
        positions,
        normals: (normals.len() == n).then_some(normals),
        indices,
        colors: if colors.len() == n {
            colors
        } else {
            Vec::new()
        },
        color: None,
    })
}
