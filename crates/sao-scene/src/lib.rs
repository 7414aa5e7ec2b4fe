//! Scenes for the `sao` crate's examples, tests, benches and viewer:
//! triangle meshes in world space with named objects ([`Scene`]), procedural
//! test scenes ([`procedural`]), glTF loading ([`load_gltf`]), and a wgpu
//! depth (+ optional view-space normal) prepass, the depth peel that renders
//! a second depth layer behind it ([`peel`]), and a shading composite
//! ([`gpu`]).

mod accessor;
pub mod clip;
pub mod effects;
mod fsopen;
mod glb;
mod gltf_load;
pub mod gpu;
mod mesh_load;
pub mod oit;
pub mod peel;
mod pipeline;
pub mod prepass;
pub mod procedural;
pub mod shade;

pub use effects::{Effects, EffectsError};
pub use gltf_load::{LoadLimits, load_gltf, load_gltf_slice, load_gltf_slice_with, load_gltf_with};
pub use mesh_load::{
    MAX_FOLDER_FILES, MeshFormat, load_mesh_file, load_mesh_folder, load_scene, load_scene_with,
};

use glam::{DMat4, DVec3, Vec3};
use std::path::PathBuf;

/// One named object: its triangles in world space.
#[derive(Clone, Debug, Default)]
pub struct Object {
    /// Name (the glTF node's name, or "node N" when it has none).
    pub name: String,
    /// Index of the parent object in [`Scene::objects`], if any (glTF node tree).
    pub parent: Option<usize>,
    /// World-space vertex positions.
    pub positions: Vec<Vec3>,
    /// World-space unit normals, one per position.
    pub normals: Vec<Vec3>,
    /// Triangle list indices into `positions`.
    pub indices: Vec<u32>,
    /// Per-vertex colour, linear RGBA in `[0, 1]`, one per position: the
    /// material's base colour factor times the vertex's `COLOR_0`. Empty
    /// when the whole object has one colour ([`Object::color`]).
    pub colors: Vec<[f32; 4]>,
    /// The object's colour, linear RGBA in `[0, 1]`: its material's base
    /// colour factor, or the mean of [`Object::colors`] when those vary.
    /// `None`: no material, drawn in the default grey [`DEFAULT_ALBEDO`].
    pub color: Option<[f32; 4]>,
}

/// The albedo (linear, all three channels) of an object without a colour.
pub const DEFAULT_ALBEDO: f32 = 0.8;

impl Object {
    /// The linear RGBA colour vertex `i` is drawn with: its entry in
    /// [`Object::colors`], else [`Object::color`], else [`DEFAULT_ALBEDO`]
    /// grey (opaque).
    pub fn vertex_color(&self, i: usize) -> [f32; 4] {
        self.colors.get(i).copied().or(self.color).unwrap_or([
            DEFAULT_ALBEDO,
            DEFAULT_ALBEDO,
            DEFAULT_ALBEDO,
            1.0,
        ])
    }
}

/// A name as people read it: FBX exporters' `FBXASC###` escapes (a decimal
/// byte value, e.g. `FBXASC032` for a space) decoded. An escape whose value
/// is not printable ASCII (32..=126), or a malformed one, stays as written.
///
/// ```
/// assert_eq!(sao_scene::readable_name("leftFBXASC032lung"), "left lung");
/// assert_eq!(sao_scene::readable_name("FBXASC999x"), "FBXASC999x");
/// ```
pub fn readable_name(name: &str) -> String {
    const TAG: &str = "FBXASC";
    let mut out = String::with_capacity(name.len());
    let mut rest = name;
    while let Some(at) = rest.find(TAG) {
        out.push_str(&rest[..at]);
        let after = &rest[at + TAG.len()..];
        let digits = after
            .get(..3)
            .filter(|d| d.bytes().all(|b| b.is_ascii_digit()));
        match digits
            .and_then(|d| d.parse::<u8>().ok())
            .filter(|b| (32..=126).contains(b))
        {
            Some(b) => {
                out.push(char::from(b));
                rest = &after[3..];
            }
            None => {
                out.push_str(TAG);
                rest = after;
            }
        }
    }
    out.push_str(rest);
    out
}

/// A static scene: objects plus the view a user should see first.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    /// Scene name (file stem or procedural name).
    pub name: String,
    /// Objects; an object may have no triangles (a grouping node).
    pub objects: Vec<Object>,
    /// Suggested view.
    pub view: View,
    /// Suggested AO radius in the scene's world units.
    pub ao_radius: f32,
    /// World-space (f64) point that object positions are relative to. The
    /// prepass renders relative to it in f64, so a scene far from the world
    /// origin keeps its precision: translate a scene by moving this and its view.
    pub origin: DVec3,
}

/// A camera placement (world space, right-handed, y up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// Eye position.
    pub eye: DVec3,
    /// Point looked at.
    pub target: DVec3,
    /// Vertical field of view in radians.
    pub fov_y: f64,
    /// Near plane distance.
    pub near: f64,
    /// Far plane distance (may be infinite).
    pub far: f64,
}

impl Default for View {
    fn default() -> Self {
        Self {
            eye: DVec3::new(0.0, 1.0, 5.0),
            target: DVec3::ZERO,
            fov_y: 1.0,
            near: 0.1,
            far: 100.0,
        }
    }
}

impl View {
    /// World to view matrix.
    pub fn view_matrix(&self) -> DMat4 {
        let dir = (self.target - self.eye).normalize_or(DVec3::NEG_Z);
        // Looking straight up or down: y cannot be the up vector.
        let up = if dir.cross(DVec3::Y).length_squared() < 1e-12 {
            DVec3::NEG_Z
        } else {
            DVec3::Y
        };
        glam::dcamera::rh::view::look_at_mat4(self.eye, self.target, up)
    }
}

/// What can go wrong loading a scene.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// The glTF file could not be read or parsed.
    #[error("cannot load glTF {path}: {source}")]
    Gltf {
        /// The file.
        path: PathBuf,
        /// Why.
        source: gltf::Error,
    },
    /// The gltf crate panicked while parsing or validating this file's JSON.
    /// A second line of defence only: the loader checks what the crate is
    /// known to index unchecked before calling it, and never hands the crate's
    /// accessor readers anything (it reads accessors itself); with
    /// `panic = "abort"` this is never reached, the process ends instead.
    #[error("cannot load glTF {path}: the parser failed on malformed data ({message})")]
    ParserPanic {
        /// The file.
        path: PathBuf,
        /// The parser's panic message.
        message: String,
    },
    /// The file parsed but holds no triangles.
    #[error("{path} has no triangle geometry")]
    NoGeometry {
        /// The file.
        path: PathBuf,
    },
    /// A mesh holds NaN or infinite positions (after its node's transform).
    #[error("{path}: mesh `{mesh}` is malformed: {reason}")]
    BadMesh {
        /// The file.
        path: PathBuf,
        /// The mesh or node name.
        mesh: String,
        /// What is wrong.
        reason: String,
    },
    /// The node tree is not a tree (a node is its own ancestor or has two parents).
    #[error("{path}: bad node hierarchy: {reason}")]
    BadHierarchy {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// An external buffer's URI may not be read: it leaves the scene's
    /// folder, is absolute, names a device or special file, uses a scheme
    /// other than `file:` / `data:`, or the file cannot be read.
    #[error("{path}: buffer URI `{uri}` refused: {reason}")]
    Uri {
        /// The scene file.
        path: PathBuf,
        /// The URI as written in the file (first 200 characters).
        uri: String,
        /// Why it was refused.
        reason: String,
    },
    /// The file declares more than a [`LoadLimits`] cap allows; nothing was
    /// allocated for it.
    #[error("{path}: {value} {what} exceed the limit of {limit} (raise LoadLimits to load it)")]
    TooLarge {
        /// The scene file.
        path: PathBuf,
        /// What was counted: "file bytes", "buffer bytes", "vertices",
        /// "indices", "vertices of one object" (over u32 indexing), or
        /// "mesh files" (in one folder, [`MAX_FOLDER_FILES`]).
        what: &'static str,
        /// How many the file declares (so far, when counting over meshes).
        value: u64,
        /// The cap.
        limit: u64,
    },
    /// A GLB file's container is malformed: its header or a chunk declares
    /// more bytes than the file holds, or the chunks are out of order.
    #[error("{path}: malformed GLB container: {reason}")]
    BadGlb {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A buffer holds fewer bytes than it declares (a short BIN chunk or
    /// `data:` URI).
    #[error("{path}: buffer {buffer} is malformed: {reason}")]
    BadBuffer {
        /// The file.
        path: PathBuf,
        /// The buffer's index.
        buffer: usize,
        /// What is wrong.
        reason: String,
    },
    /// An accessor a mesh uses cannot be read as what it is used for: wrong
    /// type or component type, a count, offset or stride that leaves its
    /// buffer view, a view that leaves its buffer, a buffer with no data, a
    /// bad sparse substitution, or a count that disagrees with the
    /// primitive's positions. Nothing is read from it.
    #[error("{path}: mesh `{mesh}`: accessor {accessor} ({role}) cannot be read: {reason}")]
    BadAccessor {
        /// The file.
        path: PathBuf,
        /// The mesh (or node) name.
        mesh: String,
        /// The accessor's index.
        accessor: usize,
        /// What the mesh uses it for: "POSITION", "NORMAL", "COLOR_0", "indices".
        role: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// An index names no vertex of its primitive.
    #[error(
        "{path}: mesh `{mesh}`: accessor {accessor} (indices) holds index {index}, but the primitive has {vertices} vertices"
    )]
    IndexOutOfRange {
        /// The file.
        path: PathBuf,
        /// The mesh (or node) name.
        mesh: String,
        /// The index accessor.
        accessor: usize,
        /// The first index out of range.
        index: u32,
        /// The primitive's vertex count.
        vertices: usize,
    },
    /// An accessor uses a component type that only a glTF extension allows
    /// (`KHR_mesh_quantization`), and the file does not declare it in
    /// `extensionsUsed`.
    #[error(
        "{path}: mesh `{mesh}`: accessor {accessor} ({role}) is {what}, allowed only under {extension}, which the file does not declare"
    )]
    UndeclaredExtension {
        /// The file.
        path: PathBuf,
        /// The mesh (or node) name.
        mesh: String,
        /// The accessor's index.
        accessor: usize,
        /// What the mesh uses it for.
        role: &'static str,
        /// The accessor's component type and normalisation, e.g. "i16 (normalized)".
        what: String,
        /// The extension that would allow it.
        extension: &'static str,
    },
    /// The file requires (`extensionsRequired`) a glTF extension that changes
    /// how geometry is stored and that this loader does not implement
    /// (Draco, meshopt, GPU instancing, or one it does not know).
    #[error("{path}: requires glTF extension `{extension}`, which this loader does not support")]
    UnsupportedExtension {
        /// The file.
        path: PathBuf,
        /// The extension's name as written (first 200 characters).
        extension: String,
    },
    /// A path [`load_scene`] has no loader for (not a folder, `.gltf`,
    /// `.glb`, `.stl`, `.obj` or `.ply`).
    #[error("{path}: not a scene this loader reads (a folder, .gltf, .glb, .stl, .obj or .ply)")]
    UnknownFormat {
        /// The path.
        path: PathBuf,
    },
    /// A file (or folder) could not be opened or read: missing, not a
    /// regular file, unreadable.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A file of a scene folder may not be read: it is a symbolic link, not
    /// a regular file, or changed while it was opened.
    #[error("{path} refused: {reason}")]
    Refused {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// An STL, OBJ or PLY file is malformed: its parser failed (or
    /// panicked), it lacks what a mesh needs, or an index names no vertex.
    #[error("cannot load {format} {path}: {reason}")]
    BadMeshFile {
        /// The file.
        path: PathBuf,
        /// "STL", "OBJ" or "PLY".
        format: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// No procedural scene has that name.
    #[error("unknown procedural scene `{0}` (known: {known})", known = procedural::NAMES.join(", "))]
    UnknownScene(String),
}

impl Scene {
    /// The same scene and view moved by `offset` world units.
    pub fn translated(&self, offset: DVec3) -> Self {
        let mut s = self.clone();
        s.origin += offset;
        s.view.eye += offset;
        s.view.target += offset;
        s
    }

    /// Axis-aligned bounds of every vertex relative to [`Scene::origin`], or None for an empty scene.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let mut it = self
            .objects
            .iter()
            .flat_map(|o| o.positions.iter().copied());
        let first = it.next()?;
        Some(it.fold((first, first), |(lo, hi), p| (lo.min(p), hi.max(p))))
    }

    /// Total triangle count.
    pub fn triangle_count(&self) -> usize {
        self.objects.iter().map(|o| o.indices.len() / 3).sum()
    }

    /// A view from the front-right, above, at the distance where the
    /// geometry just fills a 16:9 frame (vertical field of view 0.9 rad):
    /// every vertex (up to 200,000 of them, evenly strided) is projected and
    /// the camera moved in until the outermost one touches the frame's edge
    /// (5% margin), so the view is geometry rather than sky. What the viewer
    /// and the render example open a glTF scene with.
    pub fn framing_view(&self) -> View {
        self.view_fitting(1.0)
    }

    /// Like [`Scene::framing_view`], but aimed at the median vertex and as
    /// close as keeps `fraction` (0..=1) of the vertices inside the frame:
    /// at 0.5 a tall or sparse model (a standing body's organs, a garden)
    /// fills the frame instead of leaving it mostly sky. What the accuracy
    /// harness measures glTF scenes with.
    pub fn filling_view(&self, fraction: f64) -> View {
        self.view_fitting(fraction)
    }

    fn view_fitting(&self, fraction: f64) -> View {
        const FOV_Y: f64 = 0.9;
        const ASPECT: f64 = 16.0 / 9.0;
        const MARGIN: f64 = 1.05;
        let fraction = if fraction.is_finite() {
            fraction.clamp(0.0, 1.0)
        } else {
            1.0
        };
        let (lo, hi) = self
            .bounds()
            .unwrap_or((Vec3::splat(-1.0), Vec3::splat(1.0)));
        let (lo, hi) = (lo.as_dvec3(), hi.as_dvec3());
        let extent = (hi - lo).length().max(1e-6);
        let total: usize = self.objects.iter().map(|o| o.positions.len()).sum();
        let stride = total.div_ceil(200_000).max(1);
        let points: Vec<DVec3> = self
            .objects
            .iter()
            .flat_map(|o| o.positions.iter())
            .step_by(stride)
            .map(|p| p.as_dvec3())
            .collect();
        let centre = if fraction >= 1.0 || points.is_empty() {
            0.5 * (lo + hi)
        } else {
            let median = |f: fn(&DVec3) -> f64| {
                let mut v: Vec<f64> = points.iter().map(f).collect();
                v.sort_by(f64::total_cmp);
                v[v.len() / 2]
            };
            DVec3::new(median(|p| p.x), median(|p| p.y), median(|p| p.z))
        };
        let dir = DVec3::new(0.55, 0.45, 1.0).normalize();
        // Camera basis looking along -dir, y up.
        let right = DVec3::Y.cross(dir).normalize();
        let up = dir.cross(right);
        let ty = (0.5 * FOV_Y).tan() / MARGIN;
        let tx = ty * ASPECT;
        // A point at offset q from the centre, seen from centre + dir d, is
        // at depth d - q.dir and inside the frame when |q.right| and |q.up|
        // are within tx and ty of that depth.
        let mut needs: Vec<f64> = points
            .iter()
            .map(|p| {
                let q = *p - centre;
                q.dot(dir) + (q.dot(right).abs() / tx).max(q.dot(up).abs() / ty)
            })
            .filter(|d| d.is_finite())
            .collect();
        needs.sort_by(f64::total_cmp);
        let mut distance = match needs.len() {
            0 => extent * 1.1,
            n => needs[((fraction * n as f64).ceil() as usize).clamp(1, n) - 1],
        };
        if !distance.is_finite() || distance <= extent * 1e-3 {
            distance = extent * 1.1;
        }
        // The nearest vertex in front of the camera bounds the near plane.
        let closest = points
            .iter()
            .map(|p| distance - (*p - centre).dot(dir))
            .filter(|d| *d > 0.0)
            .fold(f64::INFINITY, f64::min);
        let closest = if closest.is_finite() {
            closest.max(extent * 1e-3)
        } else {
            extent * 1e-2
        };
        View {
            eye: self.origin + centre + dir * distance,
            target: self.origin + centre,
            fov_y: FOV_Y,
            near: (closest * 0.5).min(extent * 0.01),
            far: distance + extent * 2.0,
        }
    }
}

/// Area-weighted vertex normals for a triangle list (zero-area triangles add nothing;
/// vertices with no area get +y).
pub fn vertex_normals(positions: &[Vec3], indices: &[u32]) -> Vec<Vec3> {
    let mut n = vec![Vec3::ZERO; positions.len()];
    for t in indices.chunks_exact(3) {
        let [a, b, c] = [t[0], t[1], t[2]].map(|i| i as usize);
        let face = (positions[b] - positions[a]).cross(positions[c] - positions[a]);
        for i in [a, b, c] {
            n[i] += face;
        }
    }
    n.into_iter()
        .map(|v| v.try_normalize().unwrap_or(Vec3::Y))
        .collect()
}
