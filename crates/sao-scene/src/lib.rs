//! Scenes for the `sao` crate's examples, tests, benches and viewer:
//! triangle meshes in world space with named objects ([`Scene`]), procedural
//! test scenes ([`procedural`]), glTF loading ([`load_gltf`]), and a wgpu
//! depth (+ optional view-space normal) prepass, the depth peel that renders
//! a second depth layer behind it ([`peel`]), and a shading composite
//! ([`gpu`]).

pub mod effects;
mod gltf_load;
pub mod gpu;
pub mod peel;
pub mod prepass;
pub mod procedural;
pub mod shade;

pub use effects::{Effects, EffectsError};
pub use gltf_load::{LoadLimits, load_gltf, load_gltf_slice, load_gltf_slice_with, load_gltf_with};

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
    /// The gltf crate panicked on this file (it does on some malformed files);
    /// caught and reported instead of taking the program down.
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
    /// A mesh holds NaN or infinite positions, or indices out of range.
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
        /// What was counted: "file bytes", "buffer bytes", "vertices" or "indices".
        what: &'static str,
        /// How many the file declares (so far, when counting over meshes).
        value: u64,
        /// The cap.
        limit: u64,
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
