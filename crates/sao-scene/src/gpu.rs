//! wgpu side of a scene: upload ([`GpuScene`], optionally with per-vertex
//! ambient occlusion) and the formats the passes built on it share. The
//! depth + normal prepass is in [`crate::prepass`], the shading composite in
//! [`crate::shade`].

use crate::Scene;
use wgpu::util::DeviceExt;

/// View-space normals written by the prepass: xyz = unit normal, w = 1 on
/// geometry, 0 on sky.
pub const NORMAL_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// Per-pixel accessibility written by a prepass built with
/// [`crate::prepass::Prepass::with_vertex_ao`]: the per-vertex value interpolated over each
/// triangle, in `[0, 1]`; 1 (nothing occludes) on sky and on scenes without
/// vertex AO.
pub const VERTEX_AO_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R16Float;

/// Albedo written by a prepass built with
/// [`crate::prepass::Prepass::with_surface`]: each vertex's colour
/// ([`crate::Object::vertex_color`]) interpolated, gamma-encoded (`c^(1/2.2)`)
/// in rgb, alpha as given; transparent black on sky.
pub const ALBEDO_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// Object index written by a prepass built with
/// [`crate::prepass::Prepass::with_surface`]: the index in `Scene::objects`
/// plus one, 0 on sky.
pub const OBJECT_ID_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;

/// Bytes of one per-vertex colour (gamma-encoded RGBA8, [`ALBEDO_FORMAT`]'s encoding).
pub(crate) const COLOR_STRIDE: u64 = 4;

/// Bytes of one per-vertex AO attribute (`[bent normal xyz, accessibility]`, f32).
pub(crate) const VERTEX_AO_STRIDE: u64 = 16;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Vertex {
    p: [f32; 3],
    n: [f32; 3],
}

/// A scene too big for the device: [`GpuScene::new`] checks before allocating.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[non_exhaustive]
pub enum GpuSceneError {
    /// A buffer the scene needs exceeds the device's `max_buffer_size`
    /// (request a larger limit when creating the device, or load less).
    #[error(
        "the scene's {buffer} buffer needs {bytes} bytes, the device allows {limit} (max_buffer_size)"
    )]
    TooLarge {
        /// "vertex" or "index".
        buffer: &'static str,
        /// Bytes it needs.
        bytes: u64,
        /// The device's `max_buffer_size`.
        limit: u64,
    },
    /// More than 2^32 - 1 vertices or indices: not addressable by u32 indices.
    #[error("the scene has {count} {what}; at most 4,294,967,295 are addressable")]
    TooMany {
        /// "vertices" or "indices".
        what: &'static str,
        /// How many.
        count: u64,
    },
}

/// What can go wrong attaching per-vertex AO to a [`GpuScene`] or drawing it.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum VertexAoError {
    /// One attribute array per scene object is expected.
    #[error("vertex AO for {got} objects, the scene has {expected}")]
    ObjectCount {
        /// Objects in the scene.
        expected: usize,
        /// Arrays given.
        got: usize,
    },
    /// An object's array does not have one entry per vertex.
    #[error("vertex AO of object {object}: {got} entries for {expected} vertices")]
    VertexCount {
        /// Index in `Scene::objects`.
        object: usize,
        /// The object's vertex count on the GPU.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// A value is NaN or infinite, or an accessibility lies outside `[0, 1]`.
    #[error(
        "vertex AO of object {object}, vertex {vertex}: not finite or accessibility outside [0, 1]"
    )]
    BadValue {
        /// Index in `Scene::objects`.
        object: usize,
        /// Vertex index in the object.
        vertex: usize,
    },
    /// [`crate::prepass::Prepass::encode_with_vertex_ao`] on a prepass built without vertex AO.
    #[error("this prepass was built without vertex AO (use Prepass::with_vertex_ao)")]
    NotEnabled,
    /// The accessibility target has the wrong format or size.
    #[error("vertex AO target: {0}")]
    Target(String),
}

/// A scene's triangles on the GPU: one vertex and one index buffer, one index
/// range per object so objects can be shown or hidden per draw; optionally a
/// second per-vertex buffer of ambient occlusion ([`GpuScene::set_vertex_ao`]).
pub struct GpuScene {
    /// The scene's f64 origin; vertices are relative to it.
    pub origin: glam::DVec3,
    pub(crate) vertices: wgpu::Buffer,
    pub(crate) indices: wgpu::Buffer,
    /// Gamma-encoded RGBA8 colour per vertex (what the surface prepass reads).
    pub(crate) colors: wgpu::Buffer,
    /// The object index of each vertex (u32; what the surface prepass
    /// writes as the object id), so objects drawn one after another share a draw.
    pub(crate) object_ids: wgpu::Buffer,
    /// Index range of each object, in `Scene::objects` order.
    pub ranges: Vec<std::ops::Range<u32>>,
    /// Vertices of each object in the vertex buffer.
    vertex_counts: Vec<usize>,
    /// Vertices in the vertex buffer (with the dummy one of an empty scene).
    buffer_vertices: usize,
    /// `[bent normal xyz, accessibility]` per vertex, when attached.
    pub(crate) vertex_ao: Option<wgpu::Buffer>,
}

impl GpuScene {
    /// Uploads every object of `scene` (no vertex AO). A scene whose vertex
    /// or index buffer would exceed the device's `max_buffer_size` is a
    /// [`GpuSceneError`], found before anything is allocated.
    pub fn new(device: &wgpu::Device, scene: &Scene) -> Result<Self, GpuSceneError> {
        let vertex_total: u64 = scene.objects.iter().map(|o| o.positions.len() as u64).sum();
        let index_total: u64 = scene.objects.iter().map(|o| o.indices.len() as u64).sum();
        for (what, count) in [("vertices", vertex_total), ("indices", index_total)] {
            if count > u64::from(u32::MAX) {
                return Err(GpuSceneError::TooMany { what, count });
            }
        }
        let limit = device.limits().max_buffer_size;
        let needs = [
            (
                "vertex",
                vertex_total.max(1) * std::mem::size_of::<Vertex>() as u64,
            ),
            ("index", index_total.max(3) * 4),
        ];
        for (buffer, bytes) in needs {
            if bytes > limit {
                return Err(GpuSceneError::TooLarge {
                    buffer,
                    bytes,
                    limit,
                });
            }
        }
        let mut vertices = Vec::with_capacity(vertex_total as usize);
        let mut colors: Vec<[u8; 4]> = Vec::with_capacity(vertex_total as usize);
        let mut object_ids: Vec<u32> = Vec::with_capacity(vertex_total as usize);
        let mut indices = Vec::new();
        let mut ranges = Vec::new();
        let mut vertex_counts = Vec::new();
        for o in &scene.objects {
            let base = vertices.len() as u32;
            let start = indices.len() as u32;
            vertices.extend(o.positions.iter().zip(&o.normals).map(|(p, n)| Vertex {
                p: p.to_array(),
                n: n.to_array(),
            }));
            let added = vertices.len() - base as usize;
            colors.extend((0..added).map(|i| encode_color(o.vertex_color(i))));
            object_ids.extend(std::iter::repeat_n(ranges.len() as u32, added));
            vertex_counts.push(added);
            indices.extend(o.indices.iter().map(|i| i + base));
            ranges.push(start..indices.len() as u32);
        }
        // wgpu rejects empty buffers in draws; keep one dummy element.
        if vertices.is_empty() {
            vertices.push(Vertex {
                p: [0.0; 3],
                n: [0.0, 1.0, 0.0],
            });
        }
        if indices.is_empty() {
            indices.extend([0, 0, 0]);
        }
        // The dummy vertex of an empty scene.
        colors.resize(vertices.len(), encode_color([0.8, 0.8, 0.8, 1.0]));
        object_ids.resize(vertices.len(), 0);
        let init = |label, contents, usage| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage,
            })
        };
        Ok(Self {
            origin: scene.origin,
            vertices: init(
                "scene vertices",
                bytemuck::cast_slice(&vertices),
                wgpu::BufferUsages::VERTEX,
            ),
            indices: init(
                "scene indices",
                bytemuck::cast_slice(&indices),
                wgpu::BufferUsages::INDEX,
            ),
            colors: init(
                "scene colours",
                bytemuck::cast_slice(&colors),
                wgpu::BufferUsages::VERTEX,
            ),
            object_ids: init(
                "scene object ids",
                bytemuck::cast_slice(&object_ids),
                wgpu::BufferUsages::VERTEX,
            ),
            ranges,
            vertex_counts,
            buffer_vertices: vertices.len(),
            vertex_ao: None,
        })
    }

    /// Attaches per-vertex ambient occlusion: one array per scene object (in
    /// `Scene::objects` order), one `[bent normal x, y, z, accessibility]`
    /// per vertex of that object (the layout of `sao_vertex_ao`'s
    /// `VertexAo::interleaved`). Replaces what was attached before. Wrong
    /// counts, non-finite values or an accessibility outside `[0, 1]` are
    /// [`VertexAoError`]s and leave the scene as it was.
    pub fn set_vertex_ao(
        &mut self,
        device: &wgpu::Device,
        per_object: &[Vec<[f32; 4]>],
    ) -> Result<(), VertexAoError> {
        if per_object.len() != self.vertex_counts.len() {
            return Err(VertexAoError::ObjectCount {
                expected: self.vertex_counts.len(),
                got: per_object.len(),
            });
        }
        let mut data = Vec::with_capacity(self.buffer_vertices);
        for (object, (ao, &expected)) in per_object.iter().zip(&self.vertex_counts).enumerate() {
            if ao.len() != expected {
                return Err(VertexAoError::VertexCount {
                    object,
                    expected,
                    got: ao.len(),
                });
            }
            let bad =
                |v: &[f32; 4]| v.iter().any(|c| !c.is_finite()) || !(0.0..=1.0).contains(&v[3]);
            if let Some(vertex) = ao.iter().position(bad) {
                return Err(VertexAoError::BadValue { object, vertex });
            }
            data.extend_from_slice(ao);
        }
        // The dummy vertex of an empty scene: open, normal up.
        data.resize(self.buffer_vertices, [0.0, 1.0, 0.0, 1.0]);
        self.vertex_ao = Some(
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("scene vertex AO"),
                contents: bytemuck::cast_slice(&data),
                usage: wgpu::BufferUsages::VERTEX,
            }),
        );
        Ok(())
    }

    /// The index ranges to draw for the objects whose `visible` flag is set
    /// (all where `visible` is shorter): consecutive drawn objects merged
    /// into one range, empty ones skipped, so a scene of many small objects
    /// costs few draws.
    pub fn visible_runs(&self, visible: &[bool]) -> Vec<std::ops::Range<u32>> {
        let mut runs: Vec<std::ops::Range<u32>> = Vec::new();
        for (i, range) in self.ranges.iter().enumerate() {
            if range.is_empty() || !visible.get(i).copied().unwrap_or(true) {
                continue;
            }
            match runs.last_mut() {
                Some(last) if last.end == range.start => last.end = range.end,
                _ => runs.push(range.clone()),
            }
        }
        runs
    }

    /// Number of objects (index ranges), as in `Scene::objects`.
    pub fn object_count(&self) -> usize {
        self.ranges.len()
    }

    /// Drops the per-vertex AO buffer.
    pub fn clear_vertex_ao(&mut self) {
        self.vertex_ao = None;
    }

    /// Whether per-vertex AO is attached.
    pub fn has_vertex_ao(&self) -> bool {
        self.vertex_ao.is_some()
    }

    /// Vertices of each object as uploaded (what [`GpuScene::set_vertex_ao`]
    /// expects per object).
    pub fn vertex_counts(&self) -> &[usize] {
        &self.vertex_counts
    }
}

/// Linear RGBA in `[0, 1]` to [`ALBEDO_FORMAT`]'s encoding (rgb `c^(1/2.2)`,
/// alpha linear), rounded; a NaN channel becomes 0.
fn encode_color(c: [f32; 4]) -> [u8; 4] {
    // `as u8` saturates, and maps NaN to 0.
    let q = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
    [
        q(c[0].max(0.0).powf(1.0 / 2.2)),
        q(c[1].max(0.0).powf(1.0 / 2.2)),
        q(c[2].max(0.0).powf(1.0 / 2.2)),
        q(c[3]),
    ]
}
