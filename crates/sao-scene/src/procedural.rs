//! The project's own scenes, generated in code: a Sponza-like courtyard (the
//! default) and simple test scenes whose obscurance is easy to reason about.

use crate::{Object, Scene, SceneError, View};
use glam::{DVec3, Quat, Vec3};

/// Names accepted by [`by_name`].
pub const NAMES: [&str; 8] = [
    "courtyard",
    "plane",
    "box_on_plane",
    "sphere_on_plane",
    "inside_corner",
    "crease",
    "thin_wall",
    "fence",
];

/// A procedural scene by name.
pub fn by_name(name: &str) -> Result<Scene, SceneError> {
    Ok(match name {
        "courtyard" => courtyard(),
        "plane" => plane(),
        "box_on_plane" => box_on_plane(),
        "sphere_on_plane" => sphere_on_plane(),
        "inside_corner" => inside_corner(),
        "crease" => crease(),
        "thin_wall" => thin_wall(),
        "fence" => fence(),
        "slab_over_sphere" => slab_over_sphere(),
        "nested_shells" => nested_shells(),
        "box_behind_wall" => box_behind_wall(),
        other => return Err(SceneError::UnknownScene(other.to_string())),
    })
}

/// Accumulates flat-shaded triangles into one object.
#[derive(Default)]
struct Builder {
    obj: Object,
}

impl Builder {
    fn vertex(&mut self, p: Vec3, n: Vec3) -> u32 {
        self.obj.positions.push(p);
        self.obj.normals.push(n);
        (self.obj.positions.len() - 1) as u32
    }

    /// A quad a, b, c, d counter-clockwise seen from its front.
    fn quad(&mut self, a: Vec3, b: Vec3, c: Vec3, d: Vec3) {
        let n = (b - a).cross(d - a).normalize_or(Vec3::Y);
        let i = [a, b, c, d].map(|p| self.vertex(p, n));
        self.obj
            .indices
            .extend_from_slice(&[i[0], i[1], i[2], i[0], i[2], i[3]]);
    }

    /// An oriented box: centre, half extents, rotation.
    fn cuboid(&mut self, centre: Vec3, half: Vec3, rot: Quat) {
        let p = |x: f32, y: f32, z: f32| centre + rot * (half * Vec3::new(x, y, z));
        let faces = [
            [
                p(1., -1., -1.),
                p(1., 1., -1.),
                p(1., 1., 1.),
                p(1., -1., 1.),
            ],
            [
                p(-1., -1., 1.),
                p(-1., 1., 1.),
                p(-1., 1., -1.),
                p(-1., -1., -1.),
            ],
            [
                p(-1., 1., -1.),
                p(-1., 1., 1.),
                p(1., 1., 1.),
                p(1., 1., -1.),
            ],
            [
                p(-1., -1., 1.),
                p(-1., -1., -1.),
                p(1., -1., -1.),
                p(1., -1., 1.),
            ],
            [
                p(-1., -1., 1.),
                p(1., -1., 1.),
                p(1., 1., 1.),
                p(-1., 1., 1.),
            ],
            [
                p(1., -1., -1.),
                p(-1., -1., -1.),
                p(-1., 1., -1.),
                p(1., 1., -1.),
            ],
        ];
        for [a, b, c, d] in faces {
            self.quad(a, b, c, d);
        }
    }

    fn aabb(&mut self, lo: Vec3, hi: Vec3) {
        self.cuboid(0.5 * (lo + hi), 0.5 * (hi - lo), Quat::IDENTITY);
    }

    /// A vertical cylinder with smooth sides and flat caps.
    fn cylinder(&mut self, base: Vec3, radius: f32, height: f32, segments: u32) {
        let ring = |k: u32| {
            let a = std::f32::consts::TAU * k as f32 / segments as f32;
            Vec3::new(a.cos(), 0.0, -a.sin())
        };
        for k in 0..segments {
            let (d0, d1) = (ring(k), ring(k + 1));
            let i0 = self.vertex(base + d0 * radius, d0);
            let i1 = self.vertex(base + d1 * radius, d1);
            let i2 = self.vertex(base + d1 * radius + Vec3::Y * height, d1);
            let i3 = self.vertex(base + d0 * radius + Vec3::Y * height, d0);
            self.obj
                .indices
                .extend_from_slice(&[i0, i1, i2, i0, i2, i3]);
            let top = base + Vec3::Y * height;
            let c = self.vertex(top, Vec3::Y);
            let a = self.vertex(top + d0 * radius, Vec3::Y);
            let b = self.vertex(top + d1 * radius, Vec3::Y);
            self.obj.indices.extend_from_slice(&[c, a, b]);
        }
    }

    /// A UV sphere with smooth normals.
    fn sphere(&mut self, centre: Vec3, radius: f32, rings: u32, segments: u32) {
        self.sphere_zone(centre, radius, 0.0, std::f32::consts::PI, rings, segments);
    }

    /// The part of a UV sphere with polar angle theta in [theta0, theta1]
    /// (0 at +y): an open shell (a bowl when theta0 > 0) with outward normals.
    fn sphere_zone(
        &mut self,
        centre: Vec3,
        radius: f32,
        theta0: f32,
        theta1: f32,
        rings: u32,
        segments: u32,
    ) {
        let start = self.obj.positions.len() as u32;
        for r in 0..=rings {
            let theta = theta0 + (theta1 - theta0) * r as f32 / rings as f32;
            for s in 0..=segments {
                let phi = std::f32::consts::TAU * s as f32 / segments as f32;
                let n = Vec3::new(
                    theta.sin() * phi.cos(),
                    theta.cos(),
                    -theta.sin() * phi.sin(),
                );
                self.vertex(centre + n * radius, n);
            }
        }
        let row = segments + 1;
        for r in 0..rings {
            for s in 0..segments {
                let a = start + r * row + s;
                let b = a + row;
                self.obj
                    .indices
                    .extend_from_slice(&[a, b, b + 1, a, b + 1, a + 1]);
            }
        }
    }

    /// A semicircular arch from springing point `from` to `to` (same height),
    /// built from `pieces` box voussoirs `thickness` deep radially.
    fn arch(&mut self, from: Vec3, to: Vec3, thickness: f32, depth: f32, pieces: u32) {
        let centre = 0.5 * (from + to);
        let span = to - from;
        let radius = 0.5 * span.length();
        let axis = span.normalize();
        let side = axis.cross(Vec3::Y);
        for k in 0..pieces {
            let a0 = std::f32::consts::PI * k as f32 / pieces as f32;
            let a1 = std::f32::consts::PI * (k + 1) as f32 / pieces as f32;
            let mid = 0.5 * (a0 + a1);
            let dir = axis * mid.cos() + Vec3::Y * mid.sin();
            let len = 2.0 * (radius + 0.5 * thickness) * (0.5 * (a1 - a0)).sin();
            let t = dir.cross(side).normalize();
            let rot = Quat::from_mat3(&glam::Mat3::from_cols(t, dir, side));
            self.cuboid(
                centre + dir * (radius + 0.5 * thickness),
                Vec3::new(0.5 * len, 0.5 * thickness, 0.5 * depth),
                rot,
            );
        }
    }

    fn finish(self, name: &str) -> Object {
        Object {
            name: name.to_string(),
            ..self.obj
        }
    }
}

fn ground(half: f32) -> Object {
    let mut b = Builder::default();
    let h = half;
    b.quad(
        Vec3::new(-h, 0.0, h),
        Vec3::new(h, 0.0, h),
        Vec3::new(h, 0.0, -h),
        Vec3::new(-h, 0.0, -h),
    );
    b.finish("ground")
}

fn scene(name: &str, objects: Vec<Object>, view: View, ao_radius: f32) -> Scene {
    Scene {
        name: name.to_string(),
        objects,
        view,
        ao_radius,
        origin: DVec3::ZERO,
    }
}

/// Axis-aligned boxes `(min, max)`, on a ground plane of half side
/// `ground` when given: building blocks for edge-case tests.
pub fn boxes(name: &str, ground_half: Option<f32>, boxes: &[(Vec3, Vec3)], view: View) -> Scene {
    let mut objects: Vec<Object> = ground_half.into_iter().map(ground).collect();
    for (i, &(lo, hi)) in boxes.iter().enumerate() {
        let mut b = Builder::default();
        b.aabb(lo, hi);
        objects.push(b.finish(&format!("box {i}")));
    }
    scene(name, objects, view, 0.5)
}

/// A square plane of side 2000 at y = 0.
pub fn plane() -> Scene {
    let view = View {
        eye: DVec3::new(0.0, 2.0, 6.0),
        target: DVec3::ZERO,
        fov_y: 1.0,
        near: 0.05,
        far: 5000.0,
    };
    scene("plane", vec![ground(1000.0)], view, 1.0)
}

/// A 1 m cube resting on the plane at the origin.
pub fn box_on_plane() -> Scene {
    let mut b = Builder::default();
    b.aabb(Vec3::new(-0.5, 0.0, -0.5), Vec3::new(0.5, 1.0, 0.5));
    let view = View {
        eye: DVec3::new(2.2, 2.4, 3.4),
        target: DVec3::new(0.0, 0.3, 0.0),
        fov_y: 1.0,
        near: 0.05,
        far: 200.0,
    };
    scene(
        "box_on_plane",
        vec![ground(100.0), b.finish("box")],
        view,
        0.5,
    )
}

/// A sphere of radius 1 touching the plane at the origin.
pub fn sphere_on_plane() -> Scene {
    let mut b = Builder::default();
    b.sphere(Vec3::new(0.0, 1.0, 0.0), 1.0, 48, 96);
    let view = View {
        eye: DVec3::new(2.5, 2.2, 4.0),
        target: DVec3::new(0.0, 0.6, 0.0),
        fov_y: 1.0,
        near: 0.05,
        far: 200.0,
    };
    scene(
        "sphere_on_plane",
        vec![ground(100.0), b.finish("sphere")],
        view,
        0.5,
    )
}

/// A floor and two walls meeting at the origin (the planes x = 0 and z = 0).
pub fn inside_corner() -> Scene {
    let mut walls = Builder::default();
    let s = 50.0;
    walls.quad(
        Vec3::new(0.0, 0.0, s),
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(0.0, s, 0.0),
        Vec3::new(0.0, s, s),
    );
    walls.quad(
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(s, 0.0, 0.0),
        Vec3::new(s, s, 0.0),
        Vec3::new(0.0, s, 0.0),
    );
    let mut floor = Builder::default();
    floor.quad(
        Vec3::new(0.0, 0.0, s),
        Vec3::new(s, 0.0, s),
        Vec3::new(s, 0.0, 0.0),
        Vec3::new(0.0, 0.0, 0.0),
    );
    let view = View {
        eye: DVec3::new(3.0, 2.5, 3.0),
        target: DVec3::new(0.0, 0.4, 0.0),
        fov_y: 1.0,
        near: 0.05,
        far: 200.0,
    };
    scene(
        "inside_corner",
        vec![floor.finish("floor"), walls.finish("walls")],
        view,
        0.5,
    )
}

/// A long wall (2 m high, 0.4 m deep) standing on the plane: the crease
/// between wall and floor seen along its length. AO radius 0.5.
pub fn crease() -> Scene {
    let mut b = Builder::default();
    b.aabb(Vec3::new(-20.0, 0.0, -0.4), Vec3::new(20.0, 2.0, 0.0));
    let view = View {
        eye: DVec3::new(1.5, 1.6, 3.0),
        target: DVec3::new(-0.5, 0.2, 0.0),
        fov_y: 1.0,
        near: 0.05,
        far: 200.0,
    };
    scene("crease", vec![ground(100.0), b.finish("wall")], view, 0.5)
}

/// A thin panel (2 cm thick, 1 m high, 3 m wide) standing 5 cm above the
/// plane, seen from in front and above: the floor behind it is open to the
/// sky over the panel, but a depth buffer takes the panel for a solid block.
/// AO radius 0.5.
pub fn thin_wall() -> Scene {
    let mut b = Builder::default();
    b.aabb(Vec3::new(-1.5, 0.05, -0.01), Vec3::new(1.5, 1.05, 0.01));
    let view = View {
        eye: DVec3::new(0.6, 1.9, 2.6),
        target: DVec3::new(0.0, 0.3, -0.8),
        fov_y: 1.0,
        near: 0.05,
        far: 200.0,
    };
    scene(
        "thin_wall",
        vec![ground(100.0), b.finish("panel")],
        view,
        0.5,
    )
}

/// A slab (2 x 0.3 x 2 m) floating 0.15 m over the top of a sphere of
/// radius 0.6 resting on the plane, seen from in front and above: the
/// sphere's top and the ground around it are shaded by the slab's
/// underside, which the depth buffer hides behind the slab's top face.
/// A second depth layer holds it. AO radius 0.5.
pub fn slab_over_sphere() -> Scene {
    let mut sphere = Builder::default();
    sphere.sphere(Vec3::new(0.0, 0.6, 0.0), 0.6, 32, 64);
    let mut slab = Builder::default();
    slab.aabb(Vec3::new(-1.0, 1.35, -1.0), Vec3::new(1.0, 1.65, 1.0));
    let view = View {
        eye: DVec3::new(1.2, 2.4, 3.4),
        target: DVec3::new(0.0, 0.8, 0.0),
        fov_y: 1.0,
        near: 0.05,
        far: 200.0,
    };
    scene(
        "slab_over_sphere",
        vec![ground(100.0), sphere.finish("sphere"), slab.finish("slab")],
        view,
        0.5,
    )
}

/// Nested shells: a sphere (radius 0.8) inside a larger open shell (a bowl
/// of radius 1.2 cut open above 60 degrees from the top), on the plane,
/// seen from above into the bowl: the bowl's inner wall beyond the sphere
/// is shaded by the sphere's far side, which the depth buffer hides behind
/// the sphere's near side, as an organ's capsule hides what lies inside it.
/// AO radius 0.5.
pub fn nested_shells() -> Scene {
    let mut inner = Builder::default();
    inner.sphere(Vec3::new(0.0, 1.0, 0.0), 0.8, 32, 64);
    let mut shell = Builder::default();
    shell.sphere_zone(
        Vec3::new(0.0, 1.2, 0.0),
        1.2,
        std::f32::consts::FRAC_PI_3,
        std::f32::consts::PI,
        32,
        64,
    );
    let view = View {
        eye: DVec3::new(0.8, 4.0, 2.4),
        target: DVec3::new(0.0, 0.6, 0.0),
        fov_y: 1.0,
        near: 0.05,
        far: 200.0,
    };
    scene(
        "nested_shells",
        vec![
            ground(100.0),
            shell.finish("shell"),
            inner.finish("inner sphere"),
        ],
        view,
        0.5,
    )
}

/// A box (1 x 1.2 x 1 m) standing 0.2 m behind a thin wall (2 cm thick,
/// 0.8 m high, 3 m wide), seen from in front and above: the box's upper part
/// shows over the wall, its lower front face and the ground between them
/// are hidden behind the wall. The wall's back lies within 2 cm of its
/// front, so one layer already holds what shades the visible surfaces: the
/// control case, where a second layer must not make things worse. AO
/// radius 0.5.
pub fn box_behind_wall() -> Scene {
    let mut wall = Builder::default();
    wall.aabb(Vec3::new(-1.5, 0.0, 0.2), Vec3::new(1.5, 0.8, 0.22));
    let mut b = Builder::default();
    b.aabb(Vec3::new(-0.5, 0.0, -1.0), Vec3::new(0.5, 1.2, 0.0));
    let view = View {
        eye: DVec3::new(0.7, 1.8, 3.0),
        target: DVec3::new(0.0, 0.5, -0.3),
        fov_y: 1.0,
        near: 0.05,
        far: 200.0,
    };
    scene(
        "box_behind_wall",
        vec![ground(100.0), wall.finish("wall"), b.finish("box")],
        view,
        0.5,
    )
}

/// A fence of thin posts (4 cm square, 1.2 m high, 0.25 m apart) on the
/// plane, seen from in front and above. AO radius 0.5.
pub fn fence() -> Scene {
    let mut b = Builder::default();
    for i in -8..=8 {
        let x = 0.25 * i as f32;
        b.aabb(
            Vec3::new(x - 0.02, 0.0, -0.02),
            Vec3::new(x + 0.02, 1.2, 0.02),
        );
    }
    let view = View {
        eye: DVec3::new(0.5, 1.7, 2.6),
        target: DVec3::new(0.0, 0.3, -0.6),
        fov_y: 1.0,
        near: 0.05,
        far: 200.0,
    };
    scene("fence", vec![ground(100.0), b.finish("posts")], view, 0.5)
}

/// The default scene: a Sponza-like courtyard, metres, y up. A 24 x 14 m
/// floor, two colonnades of arches with an upper gallery and parapet, end
/// walls, and crates on the floor.
pub fn courtyard() -> Scene {
    let mut floor = Builder::default();
    floor.aabb(Vec3::new(-12.0, -0.2, -7.0), Vec3::new(12.0, 0.0, 7.0));
    let mut columns = Builder::default();
    let mut arches = Builder::default();
    let mut gallery = Builder::default();
    let col_h = 4.0;
    let xs: Vec<f32> = (0..7).map(|i| -9.0 + 3.0 * i as f32).collect();
    for z in [-4.0f32, 4.0] {
        for &x in &xs {
            columns.aabb(
                Vec3::new(x - 0.45, 0.0, z - 0.45),
                Vec3::new(x + 0.45, 0.3, z + 0.45),
            );
            columns.cylinder(Vec3::new(x, 0.3, z), 0.3, col_h - 0.6, 24);
            columns.aabb(
                Vec3::new(x - 0.4, col_h - 0.3, z - 0.4),
                Vec3::new(x + 0.4, col_h, z + 0.4),
            );
        }
        for pair in xs.windows(2) {
            arches.arch(
                Vec3::new(pair[0] + 0.4, col_h, z),
                Vec3::new(pair[1] - 0.4, col_h, z),
                0.35,
                0.8,
                12,
            );
        }
        // Wall above the arches, gallery floor behind it, parapet and upper columns.
        let (z0, z1) = if z < 0.0 {
            (z - 3.0, z - 0.4)
        } else {
            (z + 0.4, z + 3.0)
        };
        gallery.aabb(
            Vec3::new(-10.5, col_h + 1.4, z - 0.4),
            Vec3::new(10.5, col_h + 1.9, z + 0.4),
        );
        gallery.aabb(
            Vec3::new(-10.5, col_h + 1.4, z0),
            Vec3::new(10.5, col_h + 1.7, z1),
        );
        gallery.aabb(
            Vec3::new(-10.5, col_h + 1.9, z - 0.15),
            Vec3::new(10.5, col_h + 2.8, z + 0.15),
        );
        for &x in &xs {
            gallery.cylinder(Vec3::new(x, col_h + 1.9, z), 0.2, 2.6, 16);
        }
        gallery.aabb(
            Vec3::new(-10.5, col_h + 4.5, z - 0.6),
            Vec3::new(10.5, col_h + 4.9, z + 0.6),
        );
        // Back wall of the aisle behind the colonnade.
        let zw = if z < 0.0 { z - 3.0 } else { z + 3.0 };
        gallery.aabb(
            Vec3::new(-11.0, 0.0, zw - 0.3),
            Vec3::new(11.0, col_h + 5.0, zw + 0.3),
        );
    }
    let mut walls = Builder::default();
    for x in [-11.5f32, 11.5] {
        walls.aabb(Vec3::new(x - 0.5, 0.0, -7.0), Vec3::new(x + 0.5, 9.0, 7.0));
    }
    let mut crates = Builder::default();
    crates.aabb(Vec3::new(-2.0, 0.0, -1.0), Vec3::new(-0.8, 1.2, 0.2));
    crates.aabb(Vec3::new(-0.7, 0.0, -0.6), Vec3::new(0.1, 0.8, 0.2));
    crates.cuboid(
        Vec3::new(-1.4, 1.6, -0.4),
        Vec3::splat(0.4),
        Quat::from_rotation_y(0.5),
    );
    crates.cuboid(
        Vec3::new(3.0, 0.5, 1.5),
        Vec3::splat(0.5),
        Quat::from_rotation_y(0.3),
    );
    crates.sphere(Vec3::new(5.0, 0.7, -1.0), 0.7, 24, 48);
    let view = View {
        eye: DVec3::new(-8.5, 2.2, 2.5),
        target: DVec3::new(4.0, 2.0, -2.5),
        fov_y: 1.05,
        near: 0.1,
        far: 200.0,
    };
    let objects = vec![
        floor.finish("floor"),
        columns.finish("columns"),
        arches.finish("arches"),
        gallery.finish("gallery"),
        walls.finish("end walls"),
        crates.finish("crates"),
    ];
    scene("courtyard", objects, view, 1.0)
}
