//! Per-vertex disk elements: position, unit normal and area (one third of the
//! adjacent triangles' areas by Heron's formula), built from meshes or scenes
//! with the input checks (NaN, indices, missing normals, degenerate and
//! duplicate triangles).

use crate::Error;
use glam::Vec3;
use std::collections::HashSet;
use std::ops::Range;

/// The disks of one or more meshes, one per vertex, in vertex order.
#[derive(Clone, Debug, Default)]
pub struct Elements {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    areas: Vec<f32>,
    ranges: Vec<Range<usize>>,
}

/// Area of a triangle with side lengths a, b, c by Heron's formula, in Kahan's
/// stable arrangement (sides sorted, each factor clamped at 0), so slivers and
/// collinear triangles give 0 rather than NaN.
pub(crate) fn heron(a: f32, b: f32, c: f32) -> f32 {
    let mut s = [a, b, c];
    s.sort_by(|x, y| y.total_cmp(x));
    let [a, b, c] = s;
    let f = (a + (b + c)).max(0.0)
        * (c - (a - b)).max(0.0)
        * (c + (a - b)).max(0.0)
        * (a + (b - c)).max(0.0);
    0.25 * f.sqrt()
}

impl Elements {
    /// Disks of one mesh. `normals` may be empty or of the wrong length (then
    /// area-weighted face normals are computed); individual non-finite or zero
    /// normals are replaced by computed ones. `indices` may be empty: the
    /// positions are then read as a triangle soup (glTF's non-indexed meshes).
    /// Degenerate triangles (repeated index, zero area) add no area; a triangle
    /// listed twice (either winding) counts once. `name` appears in errors.
    pub fn from_mesh(
        name: &str,
        positions: &[Vec3],
        normals: &[Vec3],
        indices: &[u32],
    ) -> Result<Self, Error> {
        let mut e = Self::default();
        e.push(name, positions, normals, indices)?;
        Ok(e)
    }

    /// Disks of every object of a scene, objects concatenated in order
    /// ([`Elements::object_ranges`]); positions relative to the scene origin.
    pub fn from_scene(scene: &sao_scene::Scene) -> Result<Self, Error> {
        let mut e = Self::default();
        for o in &scene.objects {
            e.push(&o.name, &o.positions, &o.normals, &o.indices)?;
        }
        Ok(e)
    }

    /// Elements given directly (one object). Errors when the lengths differ,
    /// a position or normal is not finite, a normal is zero, or an area is
    /// negative or not finite. Normals are normalized.
    pub fn from_parts(
        positions: Vec<Vec3>,
        normals: Vec<Vec3>,
        areas: Vec<f32>,
    ) -> Result<Self, Error> {
        if positions.len() != normals.len() || positions.len() != areas.len() {
            return Err(Error::BadParts(format!(
                "{} positions, {} normals, {} areas",
                positions.len(),
                normals.len(),
                areas.len()
            )));
        }
        if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
            return Err(Error::BadParts(format!("position {i} is not finite")));
        }
        if let Some(i) = areas.iter().position(|a| !a.is_finite() || *a < 0.0) {
            return Err(Error::BadParts(format!(
                "area {i} is negative or not finite"
            )));
        }
        let normals = normals
            .iter()
            .enumerate()
            .map(|(i, n)| {
                n.try_normalize()
                    .ok_or_else(|| Error::BadParts(format!("normal {i} is zero or not finite")))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let n = positions.len();
        Ok(Self {
            positions,
            normals,
            areas,
            ranges: std::iter::once(0..n).collect(),
        })
    }

    fn push(
        &mut self,
        name: &str,
        positions: &[Vec3],
        normals: &[Vec3],
        indices: &[u32],
    ) -> Result<(), Error> {
        if let Some(vertex) = positions.iter().position(|p| !p.is_finite()) {
            return Err(Error::NonFinitePosition {
                object: name.into(),
                vertex,
            });
        }
        let soup: Vec<u32>;
        let indices = if indices.is_empty() && !positions.is_empty() {
            if !positions.len().is_multiple_of(3) {
                return Err(Error::NotTriangles {
                    object: name.into(),
                    what: "vertices (no indices)",
                    count: positions.len(),
                });
            }
            soup = (0..positions.len() as u32).collect();
            &soup[..]
        } else {
            indices
        };
        if !indices.len().is_multiple_of(3) {
            return Err(Error::NotTriangles {
                object: name.into(),
                what: "indices",
                count: indices.len(),
            });
        }
        if let Some(&index) = indices.iter().find(|&&i| i as usize >= positions.len()) {
            return Err(Error::IndexOutOfRange {
                object: name.into(),
                index,
                vertices: positions.len(),
            });
        }
        let mut areas = vec![0.0f32; positions.len()];
        let mut seen = HashSet::with_capacity(indices.len() / 3);
        for t in indices.chunks_exact(3) {
            let mut key = [t[0], t[1], t[2]];
            key.sort_unstable();
            if key[0] == key[1] || key[1] == key[2] || !seen.insert(key) {
                continue;
            }
            let [a, b, c] = [t[0], t[1], t[2]].map(|i| positions[i as usize]);
            let third = heron(a.distance(b), b.distance(c), c.distance(a)) / 3.0;
            if third.is_finite() {
                for i in t {
                    areas[*i as usize] += third;
                }
            }
        }
        let computed = (normals.len() != positions.len()
            || normals.iter().any(|n| n.try_normalize().is_none()))
        .then(|| sao_scene::vertex_normals(positions, indices));
        let start = self.positions.len();
        self.positions.extend_from_slice(positions);
        self.normals.extend((0..positions.len()).map(|i| {
            normals
                .get(i)
                .and_then(|n| n.try_normalize())
                .or_else(|| computed.as_ref().map(|c| c[i]))
                .unwrap_or(Vec3::Y)
        }));
        self.areas.extend(areas);
        self.ranges.push(start..self.positions.len());
        Ok(())
    }

    /// Number of elements (vertices).
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// True when there are no elements.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Disk centres (the vertex positions).
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }

    /// Unit disk normals.
    pub fn normals(&self) -> &[Vec3] {
        &self.normals
    }

    /// Disk areas in squared scene units (0 for vertices no triangle uses).
    pub fn areas(&self) -> &[f32] {
        &self.areas
    }

    /// The element range of each input object, in order.
    pub fn object_ranges(&self) -> &[Range<usize>] {
        &self.ranges
    }

    /// Bytes held by the element arrays (positions, normals, areas).
    pub fn bytes(&self) -> usize {
        self.len() * (2 * size_of::<Vec3>() + size_of::<f32>())
    }
}
