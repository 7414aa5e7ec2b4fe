//! glTF 2.0 to [`Scene`]: every node becomes an object (its name and parent
//! kept for per-node toggles), meshes flattened to world space.

use crate::accessor::{self, Buffers, Problem, QUANTIZATION, Vec3Use};
use crate::fsopen::{self, Links};
use crate::{Object, Scene, SceneError, glb, vertex_normals};
use glam::{Mat3, Mat4, Vec3};
use gltf::mesh::Mode;
use std::borrow::Cow;
use std::path::Path;

/// The AO radius range the `sao` node accepts (`SaoSettings::validate`:
/// 1e-15..=1e15 world units); a scene's suggested radius is clamped into it.
const AO_RADIUS_RANGE: (f64, f64) = (1e-15, 1e15);

/// Caps on what one file may make the loader allocate, checked before
/// anything is allocated (a file's declared sizes are read first). The
/// defaults admit every scene in `shared/scenes` (the largest, the medical
/// body, is a 22 MB file) with a wide margin; raise them for bigger scenes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LoadLimits {
    /// Bytes of the file itself plus every byte allocated for its buffers:
    /// a `data:` URI's decoded bytes (its bound is checked before decoding)
    /// and an external file's declared `byteLength` (checked before it is
    /// opened). The GLB BIN chunk is borrowed from the file's bytes, not
    /// copied, and adds nothing. Default 1 GiB.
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
/// The file is opened once (non-blocking, so a FIFO cannot stall the load),
/// and its type (a regular file) and size are taken from the open handle.
/// A link in the path given here is followed: the caller chose it.
///
/// External buffer URIs are resolved confined to the folder holding `path`:
/// a relative reference (percent-decoded) whose lexically normalised path
/// stays inside the folder, or a `file:` URI naming a path inside it. No
/// symbolic link is followed beneath the folder (neither the file nor a
/// folder on its way may be one), the file is opened once and must be a
/// regular file (no device, pipe or folder). Absolute paths, `..` escapes,
/// other schemes and anything else are [`SceneError::Uri`]; `data:` URIs
/// (base64) are decoded in memory.
///
/// Accessors are checked before they are read (see [`SceneError::BadAccessor`]),
/// quantised positions and normals (`KHR_mesh_quantization`) are
/// dequantised, triangle strips and fans become triangle lists, and points
/// and lines (no surface to occlude) are left out. A file without `scenes`
/// loads its parentless nodes.
pub fn load_gltf_with(path: impl AsRef<Path>, limits: &LoadLimits) -> Result<Scene, SceneError> {
    let path = path.as_ref();
    let io = |source: std::io::Error| SceneError::Gltf {
        path: path.to_path_buf(),
        source: gltf::Error::Io(source),
    };
    let opened = fsopen::open_regular(path, Links::Follow).map_err(io)?;
    let len = opened.meta.len();
    check_cap(path, "file bytes", len, limits.max_bytes)?;
    let bytes = fsopen::read_at_most(opened, len).map_err(io)?;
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
    let (json, bin) = if glb::is_glb(bytes) {
        let split = glb::split(bytes).map_err(|reason| SceneError::BadGlb {
            path: path.to_path_buf(),
            reason,
        })?;
        (split.json, split.bin)
    } else {
        (bytes, None)
    };
    let doc = parse(path, json)?;
    let quantization = doc.extensions_used().any(|e| e == QUANTIZATION);
    let buffers = read_buffers(path, &doc, bin, folder, limits, bytes.len() as u64)?;
    build(path, &doc, &buffers, limits, quantization)
}

/// Extensions a file may require that change nothing about its geometry
/// (materials, textures, lights, metadata): the loader reads geometry only.
fn ignorable(extension: &str) -> bool {
    const PREFIXES: [&str; 4] = ["KHR_materials_", "KHR_texture_", "EXT_texture_", "KHR_xmp"];
    const NAMES: [&str; 5] = [
        "KHR_lights_punctual",
        "MSFT_texture_dds",
        "KHR_technique_webgl",
        "KHR_techniques_webgl",
        "EXT_lights_image_based",
    ];
    PREFIXES.iter().any(|p| extension.starts_with(p)) || NAMES.contains(&extension)
}

/// The JSON to a validated document. The gltf crate's deserialiser and
/// validator run under a panic guard as a second line only: what its
/// validation is known to index unchecked (each primitive's `POSITION`
/// accessor) is checked here first.
fn parse(path: &Path, json: &[u8]) -> Result<gltf::Document, SceneError> {
    let gltf_error = |source| SceneError::Gltf {
        path: path.to_path_buf(),
        source,
    };
    let mut root: gltf::json::Root = guard(path, || gltf::json::deserialize::from_slice(json))?
        .map_err(|e| gltf_error(gltf::Error::Deserialize(e)))?;
    // Required extensions: ours to judge (gltf-json knows none that store
    // geometry, and would refuse KHR_mesh_quantization).
    for extension in &root.extensions_required {
        if extension != QUANTIZATION && !ignorable(extension) {
            return Err(SceneError::UnsupportedExtension {
                path: path.to_path_buf(),
                extension: extension.chars().take(200).collect(),
            });
        }
    }
    root.extensions_required.clear();
    let accessors = root.accessors.len();
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            let position = gltf::json::validation::Checked::Valid(gltf::Semantic::Positions);
            if prim
                .attributes
                .get(&position)
                .is_some_and(|a| a.value() >= accessors)
            {
                let at = gltf::json::Path::new()
                    .field("meshes")
                    .index(m)
                    .field("primitives")
                    .index(p)
                    .field("attributes")
                    .key("POSITION");
                return Err(gltf_error(gltf::Error::Validation(vec![(
                    at,
                    gltf::json::validation::Error::IndexOutOfBounds,
                )])));
            }
        }
    }
    guard(path, || gltf::Document::from_json(root))?.map_err(gltf_error)
}

pub(crate) fn check_cap(
    path: &Path,
    what: &'static str,
    value: u64,
    limit: u64,
) -> Result<(), SceneError> {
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

/// Every buffer's bytes, in document order (`None` for a buffer with no
/// data: an accessor reading one is refused, naming it). Buffer 0 without a
/// `uri` borrows the GLB BIN chunk; a later buffer without one has no data
/// (the specification gives the BIN chunk to the first buffer only). Each
/// allocation is counted against the byte cap before it is made.
fn read_buffers<'a>(
    path: &Path,
    doc: &gltf::Document,
    bin: Option<&'a [u8]>,
    folder: Option<&Path>,
    limits: &LoadLimits,
    file_bytes: u64,
) -> Result<Vec<Option<Cow<'a, [u8]>>>, SceneError> {
    let mut total = file_bytes;
    let mut out = Vec::new();
    for buffer in doc.buffers() {
        let length = buffer.length() as u64;
        let short = |have: usize| SceneError::BadBuffer {
            path: path.to_path_buf(),
            buffer: buffer.index(),
            reason: format!("{have} bytes where {length} are declared"),
        };
        let uri_error = |uri: &str, reason: String| SceneError::Uri {
            path: path.to_path_buf(),
            uri: uri.chars().take(200).collect(),
            reason,
        };
        let data = match buffer.source() {
            gltf::buffer::Source::Bin if buffer.index() != 0 => None,
            gltf::buffer::Source::Bin => match bin {
                None => None,
                Some(b) => {
                    let n = usize::try_from(length)
                        .ok()
                        .filter(|&n| n <= b.len())
                        .ok_or_else(|| short(b.len()))?;
                    Some(Cow::Borrowed(&b[..n]))
                }
            },
            gltf::buffer::Source::Uri(uri) => {
                if let Some(rest) = strip_scheme(uri, "data") {
                    let (_, payload) = rest.split_once(";base64,").ok_or_else(|| {
                        uri_error(uri, "only base64 data: URIs are supported".into())
                    })?;
                    // Decoded size is at most 3/4 of the text: check it first.
                    let bound = payload.len() as u64 / 4 * 3 + 3;
                    check_cap(
                        path,
                        "buffer bytes",
                        total.saturating_add(bound),
                        limits.max_bytes,
                    )?;
                    let data = base64::decode(payload.trim_end())
                        .map_err(|e| uri_error(uri, format!("bad base64: {e}")))?;
                    if (data.len() as u64) < length {
                        return Err(short(data.len()));
                    }
                    total += data.len() as u64;
                    Some(Cow::Owned(data))
                } else {
                    let folder = folder.ok_or_else(|| {
                        uri_error(
                            uri,
                            "a scene loaded from memory cannot reference files".into(),
                        )
                    })?;
                    total = total.saturating_add(length);
                    check_cap(path, "buffer bytes", total, limits.max_bytes)?;
                    let opened = confined(folder, uri).map_err(|reason| uri_error(uri, reason))?;
                    if opened.meta.len() < length {
                        return Err(uri_error(
                            uri,
                            format!(
                                "the file has {} bytes, the buffer declares {length}",
                                opened.meta.len()
                            ),
                        ));
                    }
                    let data = fsopen::read_at_most(opened, length)
                        .map_err(|e| uri_error(uri, e.to_string()))?;
                    if (data.len() as u64) < length {
                        return Err(short(data.len()));
                    }
                    Some(Cow::Owned(data))
                }
            }
        };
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

/// Opens an external buffer's file inside `folder`, or says why it may not
/// be read. See [`load_gltf_with`] for the rules.
fn confined(folder: &Path, uri: &str) -> Result<fsopen::Opened, String> {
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
        // Lexically inside the (resolved) folder: no link is resolved here.
        let inside = abs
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
    fsopen::open_beneath(&root, &parts)
}

/// Percent-decoding of a URI path; NUL bytes and invalid UTF-8 are refused.
fn percent_decode(s: &str) -> Result<String, String> {
    let decoded = urlencoding::decode(s).map_err(|e| format!("bad percent-encoding: {e}"))?;
    if decoded.contains('\0') {
        return Err("contains a NUL byte".into());
    }
    Ok(decoded.into_owned())
}

/// Runs one call into the gltf crate's parser, turning a panic into an
/// error. A second line only (see [`parse`]); it wraps nothing of ours.
fn guard<T>(path: &Path, parse: impl FnOnce() -> T) -> Result<T, SceneError> {
    catch_panic(parse).map_err(|message| SceneError::ParserPanic {
        path: path.to_path_buf(),
        message,
    })
}

/// Runs `parse`, turning a panic into its message ("unknown panic" when
/// it carries no text).
pub(crate) fn catch_panic<T>(parse: impl FnOnce() -> T) -> Result<T, String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(parse)).map_err(|panic| {
        panic
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into())
    })
}

fn build(
    path: &Path,
    doc: &gltf::Document,
    buffers: &Buffers,
    limits: &LoadLimits,
    quantization: bool,
) -> Result<Scene, SceneError> {
    let mut objects = Vec::new();
    let mut totals = (0u64, 0u64);
    let roots: Vec<gltf::Node> = match doc.default_scene().or_else(|| doc.scenes().next()) {
        Some(s) => s.nodes().collect(),
        None => {
            // No scenes: every node that is nobody's child is a root.
            let mut is_child = vec![false; doc.nodes().len()];
            for node in doc.nodes() {
                for child in node.children() {
                    if let Some(c) = is_child.get_mut(child.index()) {
                        *c = true;
                    }
                }
            }
            if !is_child.is_empty() && is_child.iter().all(|c| *c) {
                return Err(SceneError::BadHierarchy {
                    path: path.to_path_buf(),
                    reason: "every node is another node's child (a cycle), so none is a root"
                        .into(),
                });
            }
            doc.nodes().filter(|n| !is_child[n.index()]).collect()
        }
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
            .map_or_else(|| format!("node {}", node.index()), crate::readable_name);
        let mut obj = Object {
            name,
            parent,
            ..Default::default()
        };
        if let Some(mesh) = node.mesh() {
            let ctx = MeshCtx {
                path,
                buffers,
                limits,
                quantization,
            };
            ctx.append(&mesh, world, &mut totals, &mut obj)?;
        }
        let me = objects.len();
        objects.push(obj);
        for child in node.children().collect::<Vec<_>>().into_iter().rev() {
            stack.push((child, world, Some(me)));
        }
    }
    finish(path, "gltf", objects)
}

/// The scene of `objects`, named after `path`'s stem (`fallback` without
/// one), with its framing view and suggested AO radius; no triangles is
/// [`SceneError::NoGeometry`].
pub(crate) fn finish(
    path: &Path,
    fallback: &str,
    objects: Vec<Object>,
) -> Result<Scene, SceneError> {
    let mut scene = Scene {
        name: path
            .file_stem()
            .map_or_else(|| fallback.into(), |s| s.to_string_lossy().into_owned()),
        objects,
        ..Default::default()
    };
    if scene.triangle_count() == 0 {
        return Err(SceneError::NoGeometry {
            path: path.to_path_buf(),
        });
    }
    scene.view = scene.framing_view();
    scene.ao_radius = suggested_radius(&scene);
    Ok(scene)
}

/// 4% of the bounding box's diagonal, computed in f64 (an f32 diagonal
/// overflows for boxes beyond about 1e19) and clamped into the range the
/// AO node accepts.
fn suggested_radius(scene: &Scene) -> f32 {
    let (lo, hi) = scene.bounds().unwrap_or_default();
    let diagonal = (hi.as_dvec3() - lo.as_dvec3()).length();
    let (min, max) = AO_RADIUS_RANGE;
    let r = diagonal * 0.04;
    (if r.is_finite() {
        r.clamp(min, max)
    } else {
        max
    }) as f32
}

struct MeshCtx<'p, 'b, 'd> {
    path: &'p Path,
    buffers: &'b Buffers<'d>,
    limits: &'p LoadLimits,
    quantization: bool,
}

impl MeshCtx<'_, '_, '_> {
    fn append(
        &self,
        mesh: &gltf::Mesh,
        world: Mat4,
        totals: &mut (u64, u64),
        obj: &mut Object,
    ) -> Result<(), SceneError> {
        let path = self.path;
        let limits = self.limits;
        let mesh_name = mesh.name().unwrap_or(&obj.name).to_string();
        let accessor_error =
            |acc: &gltf::Accessor, role: &'static str, problem: Problem| match problem {
                Problem::Bad(reason) => SceneError::BadAccessor {
                    path: path.to_path_buf(),
                    mesh: mesh_name.clone(),
                    accessor: acc.index(),
                    role,
                    reason,
                },
                Problem::Undeclared(what) => SceneError::UndeclaredExtension {
                    path: path.to_path_buf(),
                    mesh: mesh_name.clone(),
                    accessor: acc.index(),
                    role,
                    what,
                    extension: QUANTIZATION,
                },
            };
        // A per-vertex attribute holds one `what` per position.
        let check_count = |acc: &gltf::Accessor, role, what: &str, positions: usize| {
            if acc.count() == positions {
                return Ok(());
            }
            Err(accessor_error(
                acc,
                role,
                Problem::Bad(format!("{} {what} for {positions} positions", acc.count())),
            ))
        };
        let normal_tf = Mat3::from_mat4(world).inverse().transpose();
        let mut first = obj.positions.is_empty() && obj.colors.is_empty();
        for prim in mesh.primitives() {
            let mode = prim.mode();
            // Points and lines have no surface to occlude or be occluded.
            if !matches!(
                mode,
                Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
            ) {
                continue;
            }
            // gltf-json's validation refuses a primitive without POSITION.
            let Some(position_accessor) = prim.get(&gltf::Semantic::Positions) else {
                continue;
            };
            // Counts come from the accessors: checked before anything is read.
            let vertices = position_accessor.count() as u64;
            let listed = prim.indices().map_or(vertices, |a| a.count() as u64);
            let triangles = match mode {
                Mode::Triangles => listed / 3,
                _ => listed.saturating_sub(2),
            };
            totals.0 = totals.0.saturating_add(vertices);
            totals.1 = totals.1.saturating_add(triangles * 3);
            check_cap(path, "vertices", totals.0, limits.max_vertices)?;
            check_cap(path, "indices", totals.1, limits.max_indices)?;
            check_cap(
                path,
                "vertices of one object",
                obj.positions.len() as u64 + vertices,
                u64::from(u32::MAX),
            )?;
            let positions = accessor::vec3(
                &position_accessor,
                self.buffers,
                Vec3Use::Position,
                self.quantization,
            )
            .map_err(|p| accessor_error(&position_accessor, "POSITION", p))?;
            let positions: Vec<Vec3> = positions
                .into_iter()
                .map(|p| world.transform_point3(Vec3::from(p)))
                .collect();
            if positions.iter().any(|p| !p.is_finite()) {
                return Err(SceneError::BadMesh {
                    path: path.to_path_buf(),
                    mesh: mesh_name.clone(),
                    reason: "non-finite vertex position".into(),
                });
            }
            let listed: Vec<u32> = match prim.indices() {
                Some(acc) => {
                    let indices = accessor::indices(&acc, self.buffers)
                        .map_err(|p| accessor_error(&acc, "indices", p))?;
                    if let Some(&i) = indices.iter().find(|&&i| i as usize >= positions.len()) {
                        return Err(SceneError::IndexOutOfRange {
                            path: path.to_path_buf(),
                            mesh: mesh_name.clone(),
                            accessor: acc.index(),
                            index: i,
                            vertices: positions.len(),
                        });
                    }
                    indices
                }
                None => (0..positions.len() as u32).collect(),
            };
            let indices = triangle_list(mode, listed);
            let normals: Vec<Vec3> = match prim.get(&gltf::Semantic::Normals) {
                Some(acc) => {
                    check_count(&acc, "NORMAL", "normals", positions.len())?;
                    accessor::vec3(&acc, self.buffers, Vec3Use::Normal, self.quantization)
                        .map_err(|p| accessor_error(&acc, "NORMAL", p))?
                        .into_iter()
                        .map(|v| {
                            (normal_tf * Vec3::from(v))
                                .try_normalize()
                                .unwrap_or(Vec3::Y)
                        })
                        .collect()
                }
                None => vertex_normals(&positions, &indices),
            };
            let factor = prim
                .material()
                .index()
                .map(|_| prim.material().pbr_metallic_roughness().base_color_factor())
                .map(|c| {
                    c.map(|v| {
                        if v.is_finite() {
                            v.clamp(0.0, 1.0)
                        } else {
                            1.0
                        }
                    })
                });
            let vertex_colors = match prim.get(&gltf::Semantic::Colors(0)) {
                Some(acc) => {
                    check_count(&acc, "COLOR_0", "colours", positions.len())?;
                    Some(
                        accessor::colors(&acc, self.buffers)
                            .map_err(|p| accessor_error(&acc, "COLOR_0", p))?,
                    )
                }
                None => None,
            };
            add_colors(obj, positions.len(), factor, vertex_colors, first);
            first = false;
            let base = obj.positions.len() as u32;
            obj.positions.extend(positions);
            obj.normals.extend(normals);
            obj.indices.extend(indices.iter().map(|i| i + base));
        }
        if !obj.colors.is_empty() {
            let n = obj.colors.len() as f64;
            let sum = obj.colors.iter().fold([0.0f64; 4], |mut s, c| {
                for (a, b) in s.iter_mut().zip(c) {
                    *a += f64::from(*b);
                }
                s
            });
            obj.color = Some(sum.map(|v| (v / n) as f32));
        }
        Ok(())
    }
}

/// Records the colours of a primitive of `added` vertices about to be
/// appended to `obj`: its material's base colour `factor` (`None`: no
/// material) times its `COLOR_0` values, if any. An object stays one colour
/// ([`Object::color`], no per-vertex array) while every primitive so far
/// has the same factor and uniform vertex colours; otherwise every vertex
/// gets its colour in [`Object::colors`]. `first`: no primitive before it.
fn add_colors(
    obj: &mut Object,
    added: usize,
    factor: Option<[f32; 4]>,
    vertex: Option<Vec<[f32; 4]>>,
    first: bool,
) {
    // Uniform vertex colours fold into the factor.
    let (factor, vertex) = match vertex {
        Some(v) if v.windows(2).all(|w| w[0] == w[1]) => {
            let c = v.first().copied().unwrap_or([1.0; 4]);
            let f = factor.unwrap_or([1.0; 4]);
            (Some(std::array::from_fn(|k| f[k] * c[k])), None)
        }
        other => (factor, other),
    };
    if vertex.is_none() && obj.colors.is_empty() && (first || obj.color == factor) {
        obj.color = factor;
        return;
    }
    if obj.colors.is_empty() {
        let before = obj.positions.len();
        let fill = obj.vertex_color(0);
        obj.colors = vec![fill; before];
    }
    match vertex {
        Some(v) => {
            let f = factor.unwrap_or([1.0; 4]);
            obj.colors
                .extend(v.iter().map(|c| std::array::from_fn(|k| f[k] * c[k])));
        }
        None => {
            let probe = Object {
                color: factor,
                ..Default::default()
            };
            let c = probe.vertex_color(0);
            obj.colors.extend(std::iter::repeat_n(c, added));
        }
    }
}

/// A primitive's index list (already range-checked) as a triangle list:
/// a list loses a trailing partial triangle; a strip's triangle i is
/// (i, i+1+i%2, i+2-i%2) and a fan's (i+1, i+2, 0), as the specification
/// defines them.
fn triangle_list(mode: Mode, listed: Vec<u32>) -> Vec<u32> {
    match mode {
        Mode::TriangleStrip => (0..listed.len().saturating_sub(2))
            .flat_map(|i| [listed[i], listed[i + 1 + i % 2], listed[i + 2 - i % 2]])
            .collect(),
        Mode::TriangleFan => (0..listed.len().saturating_sub(2))
            .flat_map(|i| [listed[i + 1], listed[i + 2], listed[0]])
            .collect(),
        _ => {
            let mut l = listed;
            l.truncate(l.len() / 3 * 3);
            l
        }
    }
}
