//! The truth split by where each ray's occluder lies as the camera sees it:
//! what any screen-space estimator that reads one or two depth layers can
//! ever reach.
//!
//! Each hemisphere ray of the truth ([`RayTracer::visibility_at`]) that hits
//! is classified by its first hit H, projected into the image: H is in the
//! **first** layer when its view depth is within a tolerance of the first
//! surface the camera sees at H's pixel (or nearer), in the **second** layer
//! when within the tolerance of the second layer there (the nearest surface
//! at least Δ behind the first, in view depth: what a depth-peel pass with
//! separation Δ stores); the tolerance is [`MATCH_RADII`] r or the layer's
//! depth step to the next pixel, whichever is larger,
//! **hidden** when it is on screen but in neither (a third or deeper
//! surface, or one inside the Δ gap), and **off screen** when it projects
//! outside the image or outside the near and far planes. The same rays, seeds
//! and falloff as the truth: the classes' occlusion sums to it.

use crate::{Falloff, RayTracer};
use glam::{DVec3, Vec3};
use rayon::prelude::*;
use sao::{Projection, SaoCamera};
use sao_scene::View;

/// How close (in units of the radius r, view depth) a hit must lie to a
/// layer's surface at its pixel to count as held by that layer, at least:
/// where the surface's depth changes by more than this from one pixel to the
/// next, the tolerance is that step (a hit on the surface itself can differ
/// from the depth at the pixel's centre by its slope over part of a pixel).
/// The step is taken on the side with the smaller change, per axis, so a
/// silhouette does not widen it. Independent of Δ, so the one-layer ceiling
/// does not depend on Δ.
pub const MATCH_RADII: f32 = 0.1;

/// Where a ray's first hit lies, as the camera sees it (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LayerClass {
    /// In the first depth layer at its pixel (what a depth buffer holds).
    First = 0,
    /// In the second layer at its pixel (nearest surface at least Δ behind).
    Second = 1,
    /// On screen, in neither layer (deeper surfaces, or within the Δ gap).
    Hidden = 2,
    /// Outside the image or outside the near and far planes.
    OffScreen = 3,
}

impl LayerClass {
    /// Every class, in index order.
    pub const ALL: [Self; 4] = [Self::First, Self::Second, Self::Hidden, Self::OffScreen];

    /// A short lowercase name (`first`, `second`, `hidden`, `off_screen`).
    pub fn name(self) -> &'static str {
        match self {
            Self::First => "first",
            Self::Second => "second",
            Self::Hidden => "hidden",
            Self::OffScreen => "off_screen",
        }
    }
}

/// The first two depth layers of every pixel, ray traced.
#[derive(Clone, Debug)]
pub struct DepthLayers {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// The separation Δ in world units of view depth: the second layer is
    /// the nearest surface at least Δ behind the first.
    pub delta: f32,
    /// Per pixel (row-major, y down), the first layer's view depth (a
    /// positive distance along the view axis); `None` for sky.
    pub first: Vec<Option<f64>>,
    /// Per pixel, the second layer's view depth; `None` where nothing lies Δ
    /// or more behind the first (within the far plane), and for sky.
    pub second: Vec<Option<f64>>,
    /// Per pixel, each layer's depth step to its neighbours (the smaller
    /// side's, per axis, the larger of the two axes; 0 without neighbours).
    steps: [Vec<f64>; 2],
}

/// Per pixel of a layer, its depth step to the next pixel: per axis the
/// smaller of the two sides' changes (a silhouette has one smooth side),
/// then the larger axis.
fn depth_steps(layer: &[Option<f64>], width: u32, height: u32) -> Vec<f64> {
    let (w, h) = (width as i64, height as i64);
    let at = |x: i64, y: i64| -> Option<f64> {
        (x >= 0 && y >= 0 && x < w && y < h)
            .then(|| layer[(y * w + x) as usize])
            .flatten()
    };
    (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| {
            let Some(d) = at(x, y) else { return 0.0 };
            let axis = |a: Option<f64>, b: Option<f64>| {
                let da = a.map_or(f64::INFINITY, |v| (v - d).abs());
                let db = b.map_or(f64::INFINITY, |v| (v - d).abs());
                let m = da.min(db);
                if m.is_finite() { m } else { 0.0 }
            };
            axis(at(x - 1, y), at(x + 1, y)).max(axis(at(x, y - 1), at(x, y + 1)))
        })
        .collect()
}

impl DepthLayers {
    /// The class of a point at view depth `depth` that projects to pixel
    /// `i`, matched within `tol` (world units) or the layer's depth step there.
    fn classify(&self, i: usize, depth: f64, tol: f64) -> LayerClass {
        match (self.first[i], self.second[i]) {
            (Some(d1), _) if depth <= d1 + tol.max(self.steps[0][i]) => LayerClass::First,
            (Some(_), Some(d2)) if (depth - d2).abs() <= tol.max(self.steps[1][i]) => {
                LayerClass::Second
            }
            _ => LayerClass::Hidden,
        }
    }
}

/// The truth of an image with each pixel's occlusion split by [`LayerClass`].
#[derive(Clone, Debug)]
pub struct LayeredVisibility {
    /// The depth layers the rays were classified against.
    pub layers: DepthLayers,
    /// Per pixel, the truth: exactly [`RayTracer::visibility_image`] with the
    /// same arguments (sky = 1).
    pub truth: Vec<f32>,
    /// Per pixel, the occlusion (mean falloff weight over the pixel's rays)
    /// of the rays whose first hit is in each class, indexed by
    /// `LayerClass as usize`; the four sum to `1 - truth` up to rounding.
    pub occlusion: Vec<[f32; 4]>,
}

impl LayeredVisibility {
    /// The truth counting only the occluders in `classes` (sky = 1): the
    /// visibility a perfect estimator that sees only those classes gives.
    pub fn restricted(&self, classes: &[LayerClass]) -> Vec<f32> {
        self.occlusion
            .iter()
            .map(|o| 1.0 - classes.iter().map(|&c| o[c as usize]).sum::<f32>())
            .collect()
    }

    /// What any one-layer estimator can reach: the truth restricted to
    /// occluders in the first depth layer.
    pub fn first_layer_ceiling(&self) -> Vec<f32> {
        self.restricted(&[LayerClass::First])
    }

    /// What any two-layer estimator (separation Δ) can reach: the truth
    /// restricted to occluders in the first two layers.
    pub fn two_layer_ceiling(&self) -> Vec<f32> {
        self.restricted(&[LayerClass::First, LayerClass::Second])
    }

    /// Each class's share of the total occlusion over the pixels where `mask`
    /// is true (same length as the image), indexed by `LayerClass as usize`;
    /// all NaN when those pixels hold no occlusion.
    pub fn shares(&self, mask: &[bool]) -> [f64; 4] {
        let mut sum = [0.0f64; 4];
        for (o, _) in self.occlusion.iter().zip(mask).filter(|(_, m)| **m) {
            for (s, v) in sum.iter_mut().zip(o) {
                *s += f64::from(*v);
            }
        }
        let total: f64 = sum.iter().sum();
        if total > 0.0 {
            sum.map(|s| s / total)
        } else {
            [f64::NAN; 4]
        }
    }
}

/// Maps a scene-local point to (pixel index, view depth), or `None` when it
/// lies outside the image or outside the near and far planes.
struct Projector {
    world_to_view: glam::DMat4,
    origin: DVec3,
    projection: Projection,
    near: f64,
    far: f64,
    width: u32,
    height: u32,
}

impl Projector {
    fn project(&self, p: Vec3) -> Option<(usize, f64)> {
        let v = self
            .world_to_view
            .transform_point3(p.as_dvec3() + self.origin);
        let depth = -v.z;
        if !(depth >= self.near && depth <= self.far) {
            return None;
        }
        let aspect = f64::from(self.width) / f64::from(self.height);
        let (half_w, half_h) = match self.projection {
            Projection::Perspective { fov_y } => {
                let t = (0.5 * fov_y).tan() * depth;
                (t * aspect, t)
            }
            Projection::Orthographic { height } => (0.5 * height * aspect, 0.5 * height),
        };
        let ndc_x = v.x / half_w;
        let ndc_y = v.y / half_h;
        let x = (0.5 * (ndc_x + 1.0) * f64::from(self.width)).floor();
        let y = (0.5 * (1.0 - ndc_y) * f64::from(self.height)).floor();
        if !(x >= 0.0 && y >= 0.0 && x < f64::from(self.width) && y < f64::from(self.height)) {
            return None;
        }
        Some((y as usize * self.width as usize + x as usize, depth))
    }
}

impl RayTracer {
    /// The first two depth layers of a `width` x `height` image: per pixel,
    /// the visible surface and the nearest surface at least `delta` (world
    /// units, > 0) behind it in view depth, along the same primary ray.
    pub fn depth_layers(
        &self,
        view: &View,
        camera: &SaoCamera,
        width: u32,
        height: u32,
        delta: f32,
    ) -> DepthLayers {
        let primary = self.primary(view, camera, width, height);
        self.layers_of(&primary, width, height, delta)
    }

    /// [`Self::depth_layers`] from already traced primary rays.
    fn layers_of(
        &self,
        primary: &[Option<crate::Primary>],
        width: u32,
        height: u32,
        delta: f32,
    ) -> DepthLayers {
        let delta = if delta.is_finite() {
            delta.max(0.0)
        } else {
            0.0
        };
        let (first, second): (Vec<Option<f64>>, Vec<Option<f64>>) = primary
            .par_iter()
            .map(|p| match p {
                None => (None, None),
                Some(p) => {
                    let d1 = -p.z;
                    let cos = f64::from(p.cos);
                    let start = ((d1 + f64::from(delta)) / cos) as f32;
                    let end = p.far_t / p.cos;
                    let d2 = (start < end)
                        .then(|| self.hit(p.origin + p.dir * start, p.dir, end - start))
                        .flatten()
                        .map(|(t, _)| (f64::from(start) + f64::from(t)) * cos);
                    (Some(d1), d2)
                }
            })
            .unzip();
        let steps = [
            depth_steps(&first, width, height),
            depth_steps(&second, width, height),
        ];
        DepthLayers {
            width,
            height,
            delta,
            first,
            second,
            steps,
        }
    }

    /// The truth of [`Self::visibility_image`] (same rays, seeds and
    /// falloff; identical values) with each pixel's occlusion split by where
    /// each ray's first hit lies (see [`LayerClass`]), against the depth
    /// layers of separation `delta` (world units of view depth).
    #[allow(clippy::too_many_arguments)]
    pub fn layered_visibility_image(
        &self,
        view: &View,
        camera: &SaoCamera,
        width: u32,
        height: u32,
        radius: f32,
        rays: u32,
        falloff: Falloff,
        delta: f32,
    ) -> LayeredVisibility {
        self.layered_visibility_images(view, camera, width, height, radius, rays, falloff, &[delta])
            .pop()
            .expect("one separation in, one image out")
    }

    /// [`Self::layered_visibility_image`] for several separations at once:
    /// the rays are traced once and each hit classified against each
    /// separation's layers. One image per entry of `deltas`, in order.
    #[allow(clippy::too_many_arguments)]
    pub fn layered_visibility_images(
        &self,
        view: &View,
        camera: &SaoCamera,
        width: u32,
        height: u32,
        radius: f32,
        rays: u32,
        falloff: Falloff,
        deltas: &[f32],
    ) -> Vec<LayeredVisibility> {
        // The primary rays once, for every separation's layers and the truth.
        let primary = self.primary(view, camera, width, height);
        let layers: Vec<DepthLayers> = deltas
            .iter()
            .map(|&d| self.layers_of(&primary, width, height, d))
            .collect();
        let projector = Projector {
            world_to_view: view.view_matrix(),
            origin: self.origin,
            projection: camera.projection,
            near: camera.near,
            far: camera.far,
            width,
            height,
        };
        let k = layers.len();
        let tol = f64::from(MATCH_RADII * radius);
        let per_pixel: Vec<(f32, Vec<[f32; 4]>)> = primary
            .par_iter()
            .enumerate()
            .map(|(i, hit)| match hit {
                None => (1.0, vec![[0.0; 4]; k]),
                Some(crate::Primary {
                    point: p,
                    normal: n,
                    ..
                }) => {
                    let mut total = 0.0f64;
                    let mut split = vec![[0.0f64; 4]; k];
                    let count = self.hemisphere(*p, *n, radius, rays, falloff, i as u64, |h, w| {
                        total += f64::from(w);
                        let projected = projector.project(h);
                        for (l, s) in layers.iter().zip(&mut split) {
                            let class = match projected {
                                None => LayerClass::OffScreen,
                                Some((j, depth)) => l.classify(j, depth, tol),
                            };
                            s[class as usize] += f64::from(w);
                        }
                    });
                    let n = f64::from(count);
                    let split = split
                        .into_iter()
                        .map(|s| s.map(|v| (v / n) as f32))
                        .collect();
                    ((1.0 - total / n) as f32, split)
                }
            })
            .collect();
        let truth: Vec<f32> = per_pixel.iter().map(|p| p.0).collect();
        layers
            .into_iter()
            .enumerate()
            .map(|(l, layers)| LayeredVisibility {
                layers,
                truth: truth.clone(),
                occlusion: per_pixel.iter().map(|p| p.1[l]).collect(),
            })
            .collect()
    }
}
