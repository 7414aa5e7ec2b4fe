//! Clipping planes shared by the prepass, the depth peel and the
//! transparency pass: up to [`MAX_CLIP_PLANES`] world-space half-spaces,
//! every fragment outside any of them discarded, so what SAO reads (depth,
//! second layer) and what is shaded follow the cut alike. For a CPU
//! consumer (the ray-traced truth: `sao_truth::Tracer::new` takes a
//! [`Scene`]), [`ClipPlanes::clip_scene`] cuts the triangles themselves.

use crate::{Object, Scene};
use glam::{DMat4, DVec3, DVec4, Vec3};

/// How many planes the passes test.
pub const MAX_CLIP_PLANES: usize = 3;

/// A bad clipping plane.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ClipError {
    /// More than [`MAX_CLIP_PLANES`] planes.
    #[error("{0} clipping planes, at most {MAX_CLIP_PLANES}")]
    TooMany(usize),
    /// A plane's normal is zero or a coefficient is not finite.
    #[error("clipping plane {0} has a zero normal or a non-finite coefficient")]
    Degenerate(usize),
}

/// Up to three planes, each `(n, d)` in world space (f64): the points `x`
/// with `n . x + d >= 0` are kept. Empty (the default): nothing is clipped.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ClipPlanes {
    planes: Vec<DVec4>,
}

impl ClipPlanes {
    /// The planes `(n.x, n.y, n.z, d)`, world space; the normal need not be
    /// unit length (it is normalised here).
    pub fn new(planes: &[DVec4]) -> Result<Self, ClipError> {
        if planes.len() > MAX_CLIP_PLANES {
            return Err(ClipError::TooMany(planes.len()));
        }
        let planes = planes
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let n = p.truncate();
                let len = n.length();
                if !(p.is_finite() && len > 0.0 && len.is_finite()) {
                    return Err(ClipError::Degenerate(i));
                }
                Ok(*p / len)
            })
            .collect::<Result<_, _>>()?;
        Ok(Self { planes })
    }

    /// The planes (normalised).
    pub fn planes(&self) -> &[DVec4] {
        &self.planes
    }

    /// Whether world point `x` is kept.
    pub fn keeps(&self, x: DVec3) -> bool {
        self.planes.iter().all(|p| p.truncate().dot(x) + p.w >= 0.0)
    }

    /// `scene` with every triangle cut by the planes (exactly, in f64 world
    /// space): triangles wholly kept stay as they are, wholly clipped ones
    /// go, and a triangle a plane crosses becomes the fan of its kept part,
    /// with normals and colours interpolated along the cut edges. Objects,
    /// names, parents and the view stay. No planes: an unchanged copy.
    pub fn clip_scene(&self, scene: &Scene) -> Scene {
        let mut out = scene.clone();
        if self.planes.is_empty() {
            return out;
        }
        for o in &mut out.objects {
            *o = self.clip_object(o, scene.origin);
        }
        out
    }

    fn clip_object(&self, o: &Object, origin: DVec3) -> Object {
        let world = |p: Vec3| origin + p.as_dvec3();
        let side = |p: DVec3, plane: &DVec4| plane.truncate().dot(p) + plane.w;
        let mut kept = Object {
            indices: Vec::new(),
            ..o.clone()
        };
        let per_vertex_colors = o.colors.len() == o.positions.len();
        for t in o.indices.chunks_exact(3) {
            let ids = [t[0], t[1], t[2]].map(|i| i as usize);
            if ids.iter().any(|&i| i >= o.positions.len()) {
                continue;
            }
            let inside = |i: usize| self.keeps(world(o.positions[i]));
            if ids.iter().all(|&i| inside(i)) {
                kept.indices.extend_from_slice(t);
                continue;
            }
            // Sutherland-Hodgman on (world position, normal, colour).
            let mut poly: Vec<(DVec3, Vec3, [f32; 4])> = ids
                .iter()
                .map(|&i| {
                    let c = if per_vertex_colors {
                        o.colors[i]
                    } else {
                        [0.0; 4]
                    };
                    let n = o.normals.get(i).copied().unwrap_or(Vec3::Y);
                    (world(o.positions[i]), n, c)
                })
                .collect();
            for plane in &self.planes {
                let mut next = Vec::with_capacity(poly.len() + 1);
                for k in 0..poly.len() {
                    let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
                    let (da, db) = (side(a.0, plane), side(b.0, plane));
                    if da >= 0.0 {
                        next.push(a);
                    }
                    if (da >= 0.0) != (db >= 0.0) {
                        let t = da / (da - db);
                        let tf = t as f32;
                        let c = std::array::from_fn(|j| a.2[j] + (b.2[j] - a.2[j]) * tf);
                        let n = (a.1 + (b.1 - a.1) * tf).try_normalize().unwrap_or(a.1);
                        next.push((a.0 + (b.0 - a.0) * t, n, c));
                    }
                }
                poly = next;
                if poly.len() < 3 {
                    break;
                }
            }
            if poly.len() < 3 {
                continue;
            }
            let base = kept.positions.len() as u32;
            for (p, n, c) in &poly {
                kept.positions.push((*p - origin).as_vec3());
                kept.normals.push(*n);
                if per_vertex_colors {
                    kept.colors.push(*c);
                }
            }
            for k in 1..poly.len() as u32 - 1 {
                kept.indices.extend([base, base + k, base + k + 1]);
            }
        }
        kept
    }

    /// The uniform block the shaders read: three view-space planes (for
    /// points relative to `origin`, seen through `view_matrix`) then the
    /// count in the last vec4's x; unused planes keep everything.
    pub(crate) fn uniform(&self, origin: DVec3, view_matrix: DMat4) -> [f32; 16] {
        let mut out = [0.0f32; 16];
        // Relative to the origin: n.(origin + x) + d = n.x + (d + n.origin);
        // then into view space with the inverse transpose of the model-view.
        let model_view = view_matrix * DMat4::from_translation(origin);
        let to_view = model_view.inverse().transpose();
        for (k, p) in self.planes.iter().enumerate() {
            let relative = DVec4::new(p.x, p.y, p.z, p.w + p.truncate().dot(origin));
            let v = to_view * relative;
            let len = v.truncate().length().max(1e-300);
            out[4 * k..4 * k + 4].copy_from_slice(&(v / len).as_vec4().to_array());
        }
        out[12] = self.planes.len() as f32;
        out
    }
}
