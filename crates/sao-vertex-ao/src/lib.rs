//! Object-space ambient occlusion from per-vertex disks (Bunnell, *GPU Gems 2*
//! ch. 14), with bent normals: the classical method the SAO report opens with.
//!
//! Every vertex carries a disk ([`Elements`]: position, normal, and one third of
//! the adjacent triangles' areas). A receiver's accessibility is
//! `1 - Σ_e shadow(receiver, e)` over every other disk `e`; its bent normal is
//! `normalize(n - Σ_e shadow · v_e)` with `v_e` the unit vector towards `e`. For
//! static meshes it is computed once and costs nothing per frame: draw
//! [`VertexAo`] as vertex attributes ([`VertexAo::interleaved`],
//! [`VERTEX_ATTRIBUTES`]).
//!
//! # The shadow term: which form is the default, and why
//! Two forms are published ([`ShadowForm`]); `r` is the receiver-emitter
//! distance, `A` the emitter's area, `θ_E` / `θ_R` the angles at the emitter and
//! the receiver:
//! - [`ShadowForm::Printed`], the chapter's equation:
//!   `r cos θ_E max(1, 4 cos θ_R) / sqrt(A/π + r²)`.
//! - [`ShadowForm::SolidAngle`], the chapter's code:
//!   `(1 - r / sqrt(r² + A/π)) cos θ_E min(1, 4 cos θ_R)`, the solid angle of a
//!   disk of area `A` seen on its axis from distance `r`, over 2π.
//!
//! **The default is [`ShadowForm::SolidAngle`]**: it is bounded (each term lies
//! in `[0, 1]`), it falls off as `A / (2π r²)` far away, so a finely tessellated
//! emitter sums to its true solid angle (tested on two facing quads), and it
//! tends to `cos θ_E` (a full hemisphere) as `r → 0`. The printed equation,
//! taken literally, does the opposite: it vanishes as `r → 0` (a touching disk
//! casts no shadow), tends to `cos θ_E max(1, 4 cos θ_R)` (up to 4) as
//! `r → ∞` (a far disk shadows as much as a near one), so the sum grows with
//! the number of vertices and is not bounded; it is kept for comparison.
//! Both forms are zero when the emitter lies behind the receiver's tangent
//! plane or faces away from it (`cos θ ≤ 0`).
//!
//! # Passes
//! Pass 1 over-darkens (shadow cast by occluded emitters is counted twice);
//! pass `k ≥ 2` weights each emitter by its accessibility from pass `k - 1`
//! and over-brightens; [`Combine::MeanOfLastTwo`] (the default, with 2 passes)
//! averages the last two, which is close to the truth.
//!
//! # Cost
//! [`Method::Exact`] is the O(n²) sum, kept for tests and small meshes;
//! [`Method::Hierarchical`] walks a [`Tree`] of disks (parents: summed area,
//! area-weighted position and normal) and descends only when the receiver is
//! close, O(n log n). Both run on the CPU ([`cpu`], rayon, the reference) and on
//! wgpu ([`gpu::GpuVertexAo`]), which share the traversal and the pass logic.
//!
//! # Input
//! [`Elements::from_scene`] takes a [`sao_scene::Scene`]: all objects occlude
//! each other, results come back per object in vertex order. Missing or
//! invalid normals are recomputed, index-less meshes are read as triangle
//! soups, degenerate and duplicate triangles add no area; NaN positions and
//! bad indices are [`Error`]s, never panics.

pub mod cpu;
mod elements;
pub mod gpu;
mod passes;
mod shadow;
mod tree;

pub use elements::Elements;
pub use passes::{Combine, Gathered, Method, Settings};
pub use shadow::ShadowForm;
pub use tree::{Node, PARENT, Tree};

use glam::Vec3;

/// What can go wrong building elements or computing occlusion.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A vertex position is NaN or infinite.
    #[error("object `{object}`: vertex {vertex} has a non-finite position")]
    NonFinitePosition {
        /// The object's name.
        object: String,
        /// The vertex index in the object.
        vertex: usize,
    },
    /// A triangle index points past the vertex array.
    #[error("object `{object}`: index {index} out of range (the mesh has {vertices} vertices)")]
    IndexOutOfRange {
        /// The object's name.
        object: String,
        /// The offending index value.
        index: u32,
        /// How many vertices the object has.
        vertices: usize,
    },
    /// The index count is not a multiple of 3, or a mesh has no indices and a
    /// vertex count that is not a multiple of 3 (not a triangle soup).
    #[error("object `{object}`: {count} {what} is not a whole number of triangles")]
    NotTriangles {
        /// The object's name.
        object: String,
        /// "indices" or "vertices (no indices)".
        what: &'static str,
        /// The count.
        count: usize,
    },
    /// [`Elements::from_parts`] got arrays of different lengths, a negative or
    /// non-finite area, or a non-finite normal.
    #[error("bad element arrays: {0}")]
    BadParts(String),
    /// A [`Settings`] field is out of its documented range.
    #[error("invalid settings: {0}")]
    InvalidSettings(String),
    /// More elements than the GPU path can address or bind.
    #[error("too large for the GPU: {0}")]
    TooLarge(String),
    /// The GPU readback failed (device lost or mapping error).
    #[error("GPU readback failed: {0}")]
    Gpu(String),
}

/// Per-vertex result: both arrays have one entry per vertex, in the order of
/// the mesh (or object) the elements were built from.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VertexAo {
    /// Accessibility in `[0, 1]`: 1 = nothing occludes the vertex, 0 = fully
    /// occluded. Multiply ambient light by it.
    pub accessibility: Vec<f32>,
    /// Unit bent normals in the same (scene-local) frame as the input normals:
    /// the direction of least occlusion, for looking up environment light in a
    /// cone around it. Equal to the vertex normal where nothing occludes.
    pub bent_normals: Vec<Vec3>,
}

/// Vertex attributes of [`VertexAo::interleaved`]: location 0 is
/// `vec4<f32>(bent normal xyz, accessibility)`; bind with
/// [`VertexAo::vertex_layout`]. The location is a suggestion: copy and renumber
/// it to fit a pipeline.
pub const VERTEX_ATTRIBUTES: [wgpu::VertexAttribute; 1] = wgpu::vertex_attr_array![0 => Float32x4];

impl VertexAo {
    /// Number of vertices.
    pub fn len(&self) -> usize {
        self.accessibility.len()
    }

    /// True when there are no vertices.
    pub fn is_empty(&self) -> bool {
        self.accessibility.is_empty()
    }

    /// One `[bent.x, bent.y, bent.z, accessibility]` per vertex, ready for a
    /// vertex buffer (`bytemuck::cast_slice`), laid out as [`VERTEX_ATTRIBUTES`].
    pub fn interleaved(&self) -> Vec<[f32; 4]> {
        self.bent_normals
            .iter()
            .zip(&self.accessibility)
            .map(|(b, &a)| [b.x, b.y, b.z, a])
            .collect()
    }

    /// The vertex buffer layout of [`VertexAo::interleaved`] (per vertex, 16 bytes).
    pub fn vertex_layout() -> wgpu::VertexBufferLayout<'static> {
        wgpu::VertexBufferLayout {
            array_stride: 16,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &VERTEX_ATTRIBUTES,
        }
    }

    /// Splits a result over [`Elements::from_scene`]'s elements into one result
    /// per scene object (same order as `Scene::objects`; objects without
    /// vertices get empty results).
    pub fn per_object(&self, elements: &Elements) -> Vec<VertexAo> {
        elements
            .object_ranges()
            .iter()
            .map(|r| VertexAo {
                accessibility: self.accessibility[r.clone()].to_vec(),
                bent_normals: self.bent_normals[r.clone()].to_vec(),
            })
            .collect()
    }
}

/// Vertex AO of every object of a scene on the CPU: builds the elements (all
/// objects occlude each other) and returns one [`VertexAo`] per
/// `scene.objects` entry, in vertex order.
pub fn scene_ao_cpu(scene: &sao_scene::Scene, settings: &Settings) -> Result<Vec<VertexAo>, Error> {
    let elements = Elements::from_scene(scene)?;
    Ok(cpu::compute(&elements, settings)?.per_object(&elements))
}
