//! glTF 2.0 to [`Scene`]: every node becomes an object (its name and parent
//! kept for per-node toggles), meshes flattened to world space.

use crate::{Object, Scene, SceneError, vertex_normals};
use glam::{Mat3, Mat4, Vec3};
use std::path::Path;

/// Caps on what one file may make the loader allocate, checked before
/// anything is allocated (a file's declared sizes are read first). The
/// defaults admit every scene in `shared/scenes` (the largest, the medical
/// body, is a 22 MB file) with a wide margin; raise them for bigger scenes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LoadLimits {
    /// Bytes of the file itself plus every buffer it declares (embedded,
    /// `data:` or external). Default 1 GiB.
    pub max_bytes: u64,
    /// Vertices after flattening the node tree (a mesh used by n nodes counts
    /// n times). Default 16 Mi (16,777,216): 384 MiB of positions and normals.
    pub max_vertices: u64,
    /// Triangle indices after flattening. Default 64 Mi (67,108,864): 256 MiB.
    pub max_indices: u64,
}

impl Default for LoadLimits {
    fn default() -> Self {
        Self {
            max_bytes: 1 << 30,
            max_vertices: 1 << 24,
            max_indices: 1 << 26,
        }
    }
}

/// Loads a .gltf or .glb file with the default [`LoadLimits`]. Errors name the
/// file and the reason. Only geometry is read: images are never opened or
/// decoded, and external buffers must lie inside the file's own folder.
pub fn load_gltf(path: impl AsRef<Path>) -> Result<Scene, SceneError> {
    load_gltf_with(path, &LoadLimits::default())
}

/// [`load_gltf`] with explicit caps.
///
/// External buffer URIs are resolved confined to the folder holding `path`:
/// a relative reference (percent-decoded) whose normalised path stays inside
/// the folder, or a `file:` URI inside it; after symbolic links are resolved
/// the file must still be inside the folder and be a regular file (no device,
/// pipe or directory). Absolute paths, `..` escapes, other schemes and
/// anything else are [`SceneError::Uri`]; `data:` URIs (base64) are decoded
/// in memory.
pub fn load_gltf_with(path: impl AsRef<Path>, limits: &LoadLimits) -> Result<Scene, SceneError> {
    let path = path.as_ref();
    let io = |source: std::io::Error| SceneError::Gltf {
        path: path.to_path_buf(),
        source: gltf::Error::Io(source),
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    if !meta.is_file() {
        return Err(io(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file",
        )));
    }
    check_cap(path, "file bytes", meta.len(), limits.max_bytes)?;
    let bytes = read_at_most(path, meta.len(), limits.max_bytes).map_err(io)?;
    let folder = path.parent().map_or_else(
        || Path::new("."),
        |p| {
            if p.as_os_str().is_empty() {
                Path::new(".")
            } else {
                p
            }
        },
    );
    load(path, &bytes, Some(folder), limits)
}

/// Loads a .glb (or self-contained .gltf) held in memory with the default
/// [`LoadLimits`]; `name` stands in for the file name in errors. A buffer
/// that names an external file is [`SceneError::Uri`]: there is no folder
/// to resolve it in.
pub fn load_gltf_slice(bytes: &[u8], name: &str) -> Result<Scene, SceneError> {
    load_gltf_slice_with(bytes, name, &LoadLimits::default())
}

/// [`load_gltf_slice`] with explicit caps.
pub fn load_gltf_slice_with(
    bytes: &[u8],
    name: &str,
    limits: &LoadLimits,
) -> Result<Scene, SceneError> {
    let path = Path::new(name);
    check_cap(path, "file bytes", bytes.len() as u64, limits.max_bytes)?;
    load(path, bytes, None, limits)
}

fn load(
    path: &Path,
    bytes: &[u8],
    folder: Option<&Path>,
    limits: &LoadLimits,
) -> Result<Scene, SceneError> {
    guard(path, || {
        let gltf = gltf::Gltf::from_slice(bytes).map_err(|source| SceneError::Gltf {
            path: path.to_path_buf(),
            source,
        })?;
        let buffers = read_buffers(path, &gltf, folder, limits, bytes.len() as u64)?;
        build(path, &gltf.document, &buffers, limits)
    })?
}

fn check_cap(path: &Path, what: &'static str, value: u64, limit: u64) -> Result<(), SceneError> {
    if value > limit {
        return Err(SceneError::TooLarge {
            path: path.to_path_buf(),
            what,
            value,
            limit,
        });
    }
    Ok(())
}

/// Reads at most `len` bytes (and never more than `cap`): a file that grows
/// while it is read cannot make us allocate more than its checked size.
fn read_at_most(path: &Path, len: u64, cap: u64) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let n = len.min(cap);
    let mut out = Vec::with_capacity(usize::try_from(n).unwrap_or(0));
    std::fs::File::open(path)?.take(n).read_to_end(&mut out)?;
    Ok(out)
}

/// Every buffer's bytes, in document order, each checked against its
/// declared length and the byte cap before it is read or decoded.
fn read_buffers(
    path: &Path,
    gltf: &gltf::Gltf,
    folder: Option<&Path>,
    limits: &LoadLimits,
    file_bytes: u64,
) -> Result<Vec<Vec<u8>>, SceneError> {
    let mut total = file_bytes;
    let mut out = Vec::new();
    for buffer in gltf.buffers() {
        let length = buffer.length() as u64;
        total = total.saturating_add(length);
        check_cap(path, "buffer bytes", total, limits.max_bytes)?;
        let uri_error = |uri: &str, reason: String| SceneError::Uri {
            path: path.to_path_buf(),
            uri: uri.chars().take(200).collect(),
            reason,
        };
        let data = match buffer.source() {
            gltf::buffer::Source::Bin => gltf
                .blob
                .as_deref()
                .ok_or_else(|| uri_error("(GLB binary chunk)", "the file has no BIN chunk".into()))?
                .to_vec(),
            gltf::buffer::Source::Uri(uri) => {
                if let Some(rest) = strip_scheme(uri, "data") {
                    let (_, payload) = rest.split_once(";base64,").ok_or_else(|| {
                        uri_error(uri, "only base64 data: URIs are supported".into())
                    })?;
                    // Decoded size is at most 3/4 of the text: check it first.
                    let decoded = payload.len() as u64 / 4 * 3 + 3;
                    check_cap(
                        path,
                        "buffer bytes",
                        total - length + decoded,
                        limits.max_bytes,
                    )?;
                    base64::decode(payload.trim_end())
                        .map_err(|e| uri_error(uri, format!("bad base64: {e}")))?
                } else {
                    let folder = folder.ok_or_else(|| {
                        uri_error(
                            uri,
                            "a scene loaded from memory cannot reference files".into(),
                        )
                    })?;
                    let file = confined(folder, uri).map_err(|reason| uri_error(uri, reason))?;
                    let meta =
                        std::fs::metadata(&file).map_err(|e| uri_error(uri, e.to_string()))?;
                    if meta.len() < length {
                        return Err(uri_error(
                            uri,
                            format!(
                                "the file has {} bytes, the buffer declares {length}",
                                meta.len()
                            ),
                        ));
                    }
                    read_at_most(&file, length, length)
                        .map_err(|e| uri_error(uri, e.to_string()))?
                }
            }
        };
        if (data.len() as u64) < length {
            return Err(SceneError::BadMesh {
                path: path.to_path_buf(),
                mesh: format!("buffer {}", buffer.index()),
                reason: format!("{} bytes where {length} are declared", data.len()),
            });
        }
        out.push(data);
    }
    Ok(out)
}

/// `uri` without its `scheme:` prefix (ASCII case-insensitive), if it has it.
fn strip_scheme<'a>(uri: &'a str, scheme: &str) -> Option<&'a str> {
    let head = uri.get(..scheme.len() + 1)?;
    (head[..scheme.len()].eq_ignore_ascii_case(scheme) && head.ends_with(':'))
        .then(|| &uri[scheme.len() + 1..])
}

/// Resolves an external buffer URI inside `folder`, or says why it may not be
/// read. See [`load_gltf_with`] for the rules.
fn confined(folder: &Path, uri: &str) -> Result<std::path::PathBuf, String> {
    let root = folder
        .canonicalize()
        .map_err(|e| format!("cannot resolve the scene's folder: {e}"))?;
    let relative: String = if let Some(rest) = strip_scheme(uri, "file") {
        // file:///abs/path or file:/abs/path; the host part must be empty.
        let rest = rest.strip_prefix("//").unwrap_or(rest);
        let decoded = percent_decode(rest)?;
        let abs = Path::new(&decoded);
        if !abs.is_absolute() {
            return Err("a file: URI must hold an absolute path with no host".into());
        }
        let canonical = abs.canonicalize().map_err(|e| e.to_string())?;
        let inside = canonical
            .strip_prefix(&root)
            .map_err(|_| "a file: URI outside the scene's folder".to_string())?;
        inside.to_string_lossy().into_owned()
    } else {
        let scheme_end = uri.find(':');
        let first_slash = uri.find(['/', '\\']);
        if scheme_end.is_some_and(|c| first_slash.is_none_or(|s| c < s)) {
            return Err("only relative paths, file: and data: URIs are supported".into());
        }
        let without_suffix = uri.split(['?', '#']).next().unwrap_or("");
        percent_decode(without_suffix)?
    };
    if relative.starts_with(['/', '\\']) {
        return Err("an absolute path (external buffers must be inside the scene's folder)".into());
    }
    // Lexical normalisation: `..` may not climb above the folder.
    let mut parts: Vec<&str> = Vec::new();
    for part in relative.split(['/', '\\']) {
        match part {
            "" | "." => {}
            ".." => {
                if parts.pop().is_none() {
                    return Err("`..` leaves the scene's folder".into());
                }
            }
            p => parts.push(p),
        }
    }
    if parts.is_empty() {
        return Err("names no file".into());
    }
    let joined = parts.iter().fold(root.clone(), |acc, p| acc.join(p));
    // Symbolic links resolved: still inside, and a regular file.
    let canonical = joined.canonicalize().map_err(|e| e.to_string())?;
    if !canonical.starts_with(&root) {
        return Err("resolves (through a link) outside the scene's folder".into());
    }
    let meta = std::fs::metadata(&canonical).map_err(|e| e.to_string())?;
    if !meta.is_file() {
        return Err("not a regular file (a device, pipe or folder)".into());
    }
    Ok(canonical)
}

/// Percent-decoding of a URI path; NUL bytes and invalid UTF-8 are refused.
fn percent_decode(s: &str) -> Result<String, String> {
    let decoded = urlencoding::decode(s).map_err(|e| format!("bad percent-encoding: {e}"))?;
    if decoded.contains('\0') {
        return Err("contains a NUL byte".into());
    }
    Ok(decoded.into_owned())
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
    buffers: &[Vec<u8>],
    limits: &LoadLimits,
) -> Result<Scene, SceneError> {
    let mut objects = Vec::new();
    let mut totals = (0u64, 0u64);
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
            append_mesh(path, &mesh, world, buffers, limits, &mut totals, &mut obj)?;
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
    buffers: &[Vec<u8>],
    limits: &LoadLimits,
    totals: &mut (u64, u64),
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
        let Some(position_accessor) = prim.get(&gltf::Semantic::Positions) else {
            continue;
        };
        // Counts come from the accessors: checked before anything is read.
        let vertices = position_accessor.count() as u64;
        let indices = prim.indices().map_or(vertices, |a| a.count() as u64);
        totals.0 = totals.0.saturating_add(vertices);
        totals.1 = totals.1.saturating_add(indices);
        check_cap(path, "vertices", totals.0, limits.max_vertices)?;
        check_cap(path, "indices", totals.1, limits.max_indices)?;
        let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d[..]));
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
