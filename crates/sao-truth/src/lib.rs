//! Ground truth for the `sao` crate and the metrics that compare against it.
//!
//! - [`RayTracer`]: object-space ambient obscurance of the real scene geometry
//!   at each pixel's visible point: cosine-weighted hemisphere rays bounded at
//!   the AO radius, weighted by the same distance falloff as the estimator
//!   compared with, stratified and seeded per pixel (deterministic), on all
//!   cores (rayon), over an obvhs BVH.
//! - [`LayeredVisibility`]: the same truth split by where each ray's
//!   occluder lies as the camera sees it (first depth layer, second layer,
//!   hidden deeper, off screen): what a one- or two-layer screen-space
//!   estimator can ever reach.
//! - [`metrics`]: RMSE, mean absolute error, 99th-percentile error, and the
//!   error within a few pixels of depth discontinuities (edge leak).

mod layers;
pub mod metrics;

pub use layers::{DepthLayers, LayerClass, LayeredVisibility, MATCH_RADII};

use glam::{DVec3, Vec3, Vec3A};
use obvhs::cwbvh::CwBvh;
use obvhs::ray::{Ray, RayHit};
use obvhs::triangle::Triangle;
use rayon::prelude::*;
use sao::{Estimator, Projection, SaoCamera};
use sao_scene::{Scene, View};

/// How a hit at distance t within the radius counts as occlusion.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Falloff {
    /// Every hit closer than r occludes fully (the paper's estimator has no falloff).
    Binary,
    /// A hit at t occludes by (1 - t^2 / r^2)^3, the reference estimator's falloff.
    Reference,
}

impl Falloff {
    /// The falloff matching an estimator.
    pub fn of(estimator: Estimator) -> Self {
        match estimator {
            Estimator::Paper => Self::Binary,
            Estimator::Reference | Estimator::Horizon => Self::Reference,
        }
    }

    fn weight(self, t: f32, r: f32) -> f32 {
        match self {
            Self::Binary => 1.0,
            Self::Reference => (1.0 - (t / r).powi(2)).max(0.0).powi(3),
        }
    }
}

/// The closest intersection of a ray ([`RayTracer::closest_hit`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Distance along the ray, in units of the direction's length.
    pub t: f32,
    /// Index of the triangle hit, counting every object's triangles in scene
    /// order (object 0's index triples first, then object 1's, ...).
    pub triangle: u32,
    /// Unit face normal (winding order, not turned towards the ray).
    pub normal: Vec3,
}

/// A BVH over a scene's triangles (positions relative to the scene origin).
pub struct RayTracer {
    tris: Vec<Triangle>,
    bvh: CwBvh,
    origin: DVec3,
}

impl RayTracer {
    /// Builds the BVH of every object of `scene`.
    pub fn new(scene: &Scene) -> Self {
        let mut tris = Vec::new();
        for o in &scene.objects {
            for t in o.indices.chunks_exact(3) {
                let v = |i: u32| Vec3A::from(o.positions[i as usize]);
                tris.push(Triangle {
                    v0: v(t[0]),
                    v1: v(t[1]),
                    v2: v(t[2]),
                });
            }
        }
        let bvh = obvhs::cwbvh::builder::build_cwbvh_from_tris(
            &tris,
            obvhs::BvhBuildParams::medium_build(),
            &mut std::time::Duration::default(),
        );
        Self {
            tris,
            bvh,
            origin: scene.origin,
        }
    }

    /// Closest hit along a ray (scene-local coordinates): (t, unit face normal).
    pub fn hit(&self, origin: Vec3, dir: Vec3, tmax: f32) -> Option<(f32, Vec3)> {
        self.closest_hit(origin, dir, tmax).map(|h| (h.t, h.normal))
    }

    /// Closest hit along a ray from `origin` (scene-local coordinates) in
    /// direction `dir` within `[0, tmax]`, both faces, or `None`. `t` is in
    /// units of `dir`'s length.
    pub fn closest_hit(&self, origin: Vec3, dir: Vec3, tmax: f32) -> Option<Hit> {
        if self.tris.is_empty() {
            return None;
        }
        let ray = Ray::new(Vec3A::from(origin), Vec3A::from(dir), 0.0, tmax);
        let mut hit = RayHit::none();
        let tris = &self.tris;
        let idx = &self.bvh.primitive_indices;
        if self
            .bvh
            .ray_traverse(ray, &mut hit, |r, id| tris[idx[id] as usize].intersect(r))
        {
            let triangle = idx[hit.primitive_id as usize];
            let n = Vec3::from(tris[triangle as usize].compute_normal());
            Some(Hit {
                t: hit.t,
                triangle,
                normal: n,
            })
        } else {
            None
        }
    }

    /// Distance along the ray to one triangle (`triangle` as in
    /// [`Hit::triangle`]) within `[0, tmax]`, both faces, or `None` (also
    /// for an index out of range). Tells a tie (two coincident triangles hit
    /// at the same distance) from a wrong closest hit.
    pub fn triangle_hit(&self, triangle: u32, origin: Vec3, dir: Vec3, tmax: f32) -> Option<f32> {
        let tri = self.tris.get(triangle as usize)?;
        let t = tri.intersect(&Ray::new(Vec3A::from(origin), Vec3A::from(dir), 0.0, tmax));
        (t.is_finite() && (0.0..=tmax).contains(&t)).then_some(t)
    }

    /// Number of triangles traced (every object's, in scene order).
    pub fn triangle_count(&self) -> usize {
        self.tris.len()
    }

    /// Obscurance-based visibility at a surface point with normal `n`:
    /// 1 - mean falloff over `rays` cosine-weighted directions (a stratified
    /// sqrt(rays)^2 grid jittered by `seed`), each traced up to `radius`.
    pub fn visibility_at(
        &self,
        p: Vec3,
        n: Vec3,
        radius: f32,
        rays: u32,
        falloff: Falloff,
        seed: u64,
    ) -> f32 {
        let mut occlusion = 0.0f64;
        let count = self.hemisphere(p, n, radius, rays, falloff, seed, |_, w| {
            occlusion += f64::from(w);
        });
        (1.0 - occlusion / f64::from(count)) as f32
    }

    /// Traces the hemisphere rays of [`Self::visibility_at`] and calls `hit`
    /// with each first hit (scene-local point, falloff weight); returns the
    /// number of rays (the mean's denominator).
    #[allow(clippy::too_many_arguments)]
    fn hemisphere(
        &self,
        p: Vec3,
        n: Vec3,
        radius: f32,
        rays: u32,
        falloff: Falloff,
        seed: u64,
        mut hit: impl FnMut(Vec3, f32),
    ) -> u32 {
        let side = (rays as f32).sqrt().ceil().max(1.0) as u32;
        let (t, b) = n.any_orthonormal_pair();
        let mut rng = Rng(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1);
        let lift = n * (1e-4 * radius.max(1e-30)).max(p.abs().max_element() * 4e-7);
        for i in 0..side {
            for j in 0..side {
                // Uniform point on the unit disk (concentric map), lifted to the
                // hemisphere: cosine-weighted directions.
                let u = (i as f32 + rng.next()) / side as f32;
                let v = (j as f32 + rng.next()) / side as f32;
                let (dx, dy) = concentric(u, v);
                let dz = (1.0 - dx * dx - dy * dy).max(0.0).sqrt();
                let dir = (t * dx + b * dy + n * dz).normalize_or(n);
                if let Some((hit_t, _)) = self.hit(p + lift, dir, radius) {
                    hit(p + lift + dir * hit_t, falloff.weight(hit_t, radius));
                }
            }
        }
        side * side
    }

    /// The primary ray through the centre of pixel (x, y) of a `width` x
    /// `height` image (y down): origin and unit direction, scene-local.
    #[allow(clippy::too_many_arguments)]
    fn primary_ray(
        &self,
        view_to_world: &glam::DMat4,
        eye_local: Vec3,
        camera: &SaoCamera,
        width: u32,
        height: u32,
        x: u32,
        y: u32,
    ) -> (Vec3, Vec3) {
        let aspect = f64::from(width) / f64::from(height);
        let ndc_x = 2.0 * (f64::from(x) + 0.5) / f64::from(width) - 1.0;
        let ndc_y = 1.0 - 2.0 * (f64::from(y) + 0.5) / f64::from(height);
        match camera.projection {
            Projection::Perspective { fov_y } => {
                let t = (0.5 * fov_y).tan();
                let d = view_to_world.transform_vector3(DVec3::new(
                    ndc_x * t * aspect,
                    ndc_y * t,
                    -1.0,
                ));
                (eye_local, d.normalize().as_vec3())
            }
            Projection::Orthographic { height: oh } => {
                let offset = DVec3::new(ndc_x * 0.5 * oh * aspect, ndc_y * 0.5 * oh, 0.0);
                let o = view_to_world.transform_point3(offset) - self.origin;
                (
                    o.as_vec3(),
                    view_to_world
                        .transform_vector3(DVec3::NEG_Z)
                        .normalize()
                        .as_vec3(),
                )
            }
        }
    }

    /// The visible point of every pixel: `Some((point, unit normal facing
    /// the ray, camera-space z))` or `None` for sky (nothing between the near
    /// and far planes). Row-major, y down; the same pixel centres as the
    /// rasterised prepass.
    pub fn primary_hits(
        &self,
        view: &View,
        camera: &SaoCamera,
        width: u32,
        height: u32,
    ) -> Vec<Option<(Vec3, Vec3, f64)>> {
        self.primary(view, camera, width, height)
            .into_iter()
            .map(|h| h.map(|h| (h.point, h.normal, h.z)))
            .collect()
    }

    /// [`Self::primary_hits`] with each pixel's ray kept.
    fn primary(
        &self,
        view: &View,
        camera: &SaoCamera,
        width: u32,
        height: u32,
    ) -> Vec<Option<Primary>> {
        let world_to_view = view.view_matrix();
        let view_to_world = world_to_view.inverse();
        let eye_local = (view.eye - self.origin).as_vec3();
        let axis = view_to_world
            .transform_vector3(DVec3::NEG_Z)
            .normalize()
            .as_vec3();
        let near_t = camera.near as f32;
        let far_t = if camera.far.is_finite() {
            camera.far as f32
        } else {
            f32::MAX
        };
        (0..width * height)
            .into_par_iter()
            .map(|i| {
                let (x, y) = (i % width, i / width);
                let (origin, dir) =
                    self.primary_ray(&view_to_world, eye_local, camera, width, height, x, y);
                // The near and far planes bound view depth, not ray length.
                let cos = dir.dot(axis).max(1e-6);
                match self.hit(origin, dir, far_t / cos) {
                    Some((t, n)) if t * cos >= near_t => {
                        let n = if n.dot(dir) > 0.0 { -n } else { n };
                        let z = -f64::from(t) * f64::from(cos);
                        Some(Primary {
                            origin,
                            dir,
                            cos,
                            far_t,
                            point: origin + dir * t,
                            normal: n,
                            z,
                        })
                    }
                    _ => None,
                }
            })
            .collect()
    }

    /// The ray-traced visibility image of `view` through `camera` (sky = 1),
    /// row-major, y down; every pixel traced on all cores.
    #[allow(clippy::too_many_arguments)]
    pub fn visibility_image(
        &self,
        view: &View,
        camera: &SaoCamera,
        width: u32,
        height: u32,
        radius: f32,
        rays: u32,
        falloff: Falloff,
    ) -> Vec<f32> {
        let hits = self.primary_hits(view, camera, width, height);
        hits.par_iter()
            .enumerate()
            .map(|(i, hit)| match hit {
                Some((p, n, _)) => self.visibility_at(*p, *n, radius, rays, falloff, i as u64),
                None => 1.0,
            })
            .collect()
    }
}

/// A pixel's primary ray and its visible point (scene-local).
struct Primary {
    origin: Vec3,
    dir: Vec3,
    /// Cosine between the ray and the view axis (view depth = t * cos).
    cos: f32,
    /// The far plane's view depth (`f32::MAX` when infinite).
    far_t: f32,
    point: Vec3,
    /// Unit normal facing the ray.
    normal: Vec3,
    /// Camera-space z (negative).
    z: f64,
}

/// Shirley-Chiu concentric map of the unit square onto the unit disk.
fn concentric(u: f32, v: f32) -> (f32, f32) {
    let (a, b) = (2.0 * u - 1.0, 2.0 * v - 1.0);
    if a == 0.0 && b == 0.0 {
        return (0.0, 0.0);
    }
    let quarter = std::f32::consts::FRAC_PI_4;
    if a.abs() > b.abs() {
        let phi = quarter * (b / a);
        (a * phi.cos(), a * phi.sin())
    } else {
        let phi = 2.0 * quarter - quarter * (a / b);
        (b * phi.cos(), b * phi.sin())
    }
}

/// xorshift64*: a small deterministic generator for the per-pixel jitter.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 40) as f32) / (1u64 << 24) as f32
    }
}
