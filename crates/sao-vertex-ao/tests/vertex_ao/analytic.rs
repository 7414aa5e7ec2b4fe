//! Closed-form cases: receivers facing away, two facing quads against the
//! quad's solid angle, the inside and outside of a closed sphere, two disks
//! through several passes, bent normals, Heron areas.

use crate::common;

use common::{Mesh, quad, sphere};
use glam::Vec3;
use sao_vertex_ao::{Combine, Elements, Method, Settings, ShadowForm, cpu};
use std::f32::consts::PI;

fn elements(m: &Mesh) -> Elements {
    Elements::from_mesh("test", &m.positions, &m.normals, &m.indices).unwrap()
}

fn single(form: ShadowForm, method: Method) -> Settings {
    Settings {
        form,
        passes: 1,
        combine: Combine::Last,
        method,
    }
}

const METHODS: [Method; 2] = [Method::Exact, Method::Hierarchical { descend: 4.0 }];
const FORMS: [ShadowForm; 2] = [ShadowForm::Printed, ShadowForm::SolidAngle];

#[test]
fn facing_away_is_unoccluded() {
    // A faces -z, away from B above it; B faces -z too, towards A's back:
    // neither sees the other's front, so every vertex has accessibility 1.
    let a = quad(Vec3::ZERO, Vec3::Y, Vec3::X, 1.0, 8);
    let b = quad(Vec3::Z, Vec3::Y, Vec3::X, 1.0, 8);
    let e = elements(&a.add(b));
    for form in FORMS {
        for method in METHODS {
            let ao = cpu::compute(
                &e,
                &Settings {
                    form,
                    method,
                    ..Default::default()
                },
            )
            .unwrap();
            assert!(
                ao.accessibility.iter().all(|&a| a == 1.0),
                "{form:?} {method:?}"
            );
            for (b, n) in ao.bent_normals.iter().zip(e.normals()) {
                assert!(b.distance(*n) < 1e-6);
            }
        }
    }
}

#[test]
fn flat_plane_is_unoccluded() {
    let e = elements(&quad(Vec3::ZERO, Vec3::X, Vec3::Y, 2.0, 20));
    let ao = cpu::compute(&e, &Settings::default()).unwrap();
    assert!(ao.accessibility.iter().all(|&a| a == 1.0));
}

/// Solid angle of an `s` x `s` square seen on its axis from distance `h`.
fn square_solid_angle(s: f32, h: f32) -> f32 {
    4.0 * (s * s / (s * s + 4.0 * h * h)).asin()
}

fn facing_quads(s: f32, h: f32, cells: u32) -> (Elements, usize) {
    let a = quad(Vec3::ZERO, Vec3::X, Vec3::Y, s, cells);
    let b = quad(Vec3::Z * h, Vec3::Y, Vec3::X, s, cells);
    let centre = (cells / 2 * (cells + 1) + cells / 2) as usize;
    (elements(&a.add(b)), centre)
}

#[test]
fn facing_quads_match_the_solid_angle() {
    // A fine emitter's solid-angle terms sum to ∫ cos θ_E dA / (2π r²), the
    // square's solid angle over 2π (every cos θ_R > 1/4 here, so min(1, 4 cos θ_R) = 1).
    for (s, h) in [(1.0, 1.0), (1.0, 0.5), (0.6, 1.5)] {
        let (e, centre) = facing_quads(s, h, 64);
        let expected = 1.0 - square_solid_angle(s, h) / (2.0 * PI);
        for (method, tol) in [
            (Method::Exact, 1e-3),
            (Method::Hierarchical { descend: 4.0 }, 1e-2),
        ] {
            let ao = cpu::compute(&e, &single(ShadowForm::SolidAngle, method)).unwrap();
            let got = ao.accessibility[centre];
            assert!(
                (got - expected).abs() < tol,
                "s {s} h {h} {method:?}: {got} vs {expected}"
            );
            // Symmetric emitter straight above: the bent normal stays +z.
            assert!(ao.bent_normals[centre].distance(Vec3::Z) < 1e-3);
        }
    }
}

#[test]
fn printed_form_grows_with_tessellation() {
    // Far from the disk (A/π << r²) a printed term tends to cos θ_E max(1, 4 cos θ_R),
    // independent of the area: the sum grows with the vertex count, here
    // (33/17)² ≈ 3.77 times from 16 to 32 cells, where the solid angle form stays put.
    let shadow = |form, cells| {
        let (e, centre) = facing_quads(1.0, 1.0, cells);
        let tree = sao_vertex_ao::Tree::flat(&e);
        cpu::gather(
            &e,
            &tree,
            &single(form, Method::Exact),
            None,
            &[centre as u32],
        )[0]
        .shadow
    };
    let ratio = shadow(ShadowForm::Printed, 32) / shadow(ShadowForm::Printed, 16);
    let expected = (33.0f32 / 17.0).powi(2);
    assert!(
        (ratio / expected - 1.0).abs() < 0.05,
        "printed ratio {ratio} vs {expected}"
    );
    let solid = shadow(ShadowForm::SolidAngle, 32) / shadow(ShadowForm::SolidAngle, 16);
    assert!((solid - 1.0).abs() < 0.01, "solid angle ratio {solid}");
}

#[test]
fn closed_sphere_dark_inside_open_outside() {
    let outside = sphere(Vec3::ZERO, 1.0, 40, 80);
    let mut inside = sphere(Vec3::ZERO, 1.0, 40, 80);
    inside.normals.iter_mut().for_each(|n| *n = -*n);
    // Inside, every emitter faces the receiver with cos θ_E = cos θ_R = c and
    // dA cos θ_E / r² = dω: the shadow is ∫ min(1, 4c) dω / 2π over the
    // hemisphere = (1 - 1/4) + 4 · ∫₀^¼ c dc = 3/4 + 1/8, accessibility 1/8.
    let expected_inside = 1.0 / 8.0;
    let (eo, ei) = (elements(&outside), elements(&inside));
    let n = eo.len();
    let probes = [n / 2 + 7, n / 3, n / 5 + 11, 3 * n / 4];
    // The hierarchy under-shadows (a large disk's solid angle saturates): a
    // looser bound for it.
    for (method, tol) in [
        (Method::Exact, 0.02),
        (Method::Hierarchical { descend: 4.0 }, 0.06),
    ] {
        let s = single(ShadowForm::SolidAngle, method);
        let out = cpu::compute(&eo, &s).unwrap();
        // Outside, every other vertex is below the tangent plane.
        assert!(out.accessibility.iter().all(|&a| a == 1.0), "{method:?}");
        let ins = cpu::compute(&ei, &s).unwrap();
        for &k in &probes {
            let a = ins.accessibility[k];
            assert!(
                (a - expected_inside).abs() < tol,
                "{method:?} vertex {k}: {a}"
            );
        }
        // Default settings (mean of passes 1 and 2): still darker inside.
        let def = cpu::compute(
            &ei,
            &Settings {
                method,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(probes.iter().all(|&k| def.accessibility[k] < 0.75));
    }
}

#[test]
fn two_disks_through_the_passes() {
    // Two disks of area A facing each other on their common axis at distance h:
    // each casts s = 1 - h / sqrt(h² + A/π) on the other (cos θ = 1).
    let (h, area) = (1.0f32, 0.5f32);
    let e = Elements::from_parts(
        vec![Vec3::ZERO, Vec3::Z * h],
        vec![Vec3::Z, -Vec3::Z],
        vec![area, area],
    )
    .unwrap();
    let s = 1.0 - h / (h * h + area / PI).sqrt();
    let a1 = 1.0 - s;
    let a2 = 1.0 - a1 * s;
    let a3 = 1.0 - a2 * s;
    let run = |passes, combine| {
        let st = Settings {
            passes,
            combine,
            method: Method::Exact,
            ..Default::default()
        };
        cpu::compute(&e, &st).unwrap().accessibility[0]
    };
    let close = |a: f32, b: f32| (a - b).abs() < 1e-6;
    assert!(close(run(1, Combine::Last), a1));
    assert!(close(run(2, Combine::Last), a2));
    assert!(close(run(3, Combine::Last), a3));
    assert!(close(run(1, Combine::MeanOfLastTwo), a1));
    assert!(close(run(2, Combine::MeanOfLastTwo), 0.5 * (a1 + a2)));
    assert!(close(run(3, Combine::MeanOfLastTwo), 0.5 * (a2 + a3)));
    // The printed form: h cos θ_E max(1, 4) / sqrt(A/π + h²) = 4 h / sqrt(..) > 1, clamped to 0.
    let printed = Settings {
        form: ShadowForm::Printed,
        ..single(ShadowForm::Printed, Method::Exact)
    };
    assert_eq!(cpu::compute(&e, &printed).unwrap().accessibility[0], 0.0);
}

#[test]
fn bent_normal_turns_away_from_an_off_axis_disk() {
    // Receiver at 0 facing +z; a disk at (1, 0, 1) facing it: r = √2,
    // v = (1, 0, 1)/√2, cos θ_E = 1, 4 cos θ_R = 2√2 > 1, so
    // s = 1 - r / sqrt(r² + A/π) and the bent normal is normalize(z - s v).
    let area = 0.8f32;
    let v = Vec3::new(1.0, 0.0, 1.0).normalize();
    let e = Elements::from_parts(
        vec![Vec3::ZERO, Vec3::new(1.0, 0.0, 1.0)],
        vec![Vec3::Z, -v],
        vec![1.0, area],
    )
    .unwrap();
    let r = 2.0f32.sqrt();
    let s = 1.0 - r / (r * r + area / PI).sqrt();
    let expected = (Vec3::Z - s * v).normalize();
    let ao = cpu::compute(&e, &single(ShadowForm::SolidAngle, Method::Exact)).unwrap();
    assert!((ao.accessibility[0] - (1.0 - s)).abs() < 1e-6);
    assert!(
        ao.bent_normals[0].distance(expected) < 1e-6,
        "{:?} vs {expected:?}",
        ao.bent_normals[0]
    );
    assert!(ao.bent_normals[0].x < 0.0);
}

#[test]
fn heron_areas_ignore_degenerate_and_duplicate_triangles() {
    // A 3-4-5 right triangle has area 6: each vertex gets 2.
    let p = vec![Vec3::ZERO, Vec3::X * 3.0, Vec3::Y * 4.0, Vec3::X * 1.5];
    let n = vec![Vec3::Z; 4];
    let clean = Elements::from_mesh("t", &p, &n, &[0, 1, 2]).unwrap();
    assert_eq!(clean.areas()[..3], [2.0, 2.0, 2.0]);
    // The same triangle again, reversed, a repeated index, and a collinear sliver.
    let messy = Elements::from_mesh("t", &p, &n, &[0, 1, 2, 2, 1, 0, 0, 0, 1, 0, 3, 1]).unwrap();
    for (a, b) in messy.areas().iter().zip(clean.areas()) {
        assert!((a - b).abs() < 1e-6, "{:?}", messy.areas());
    }
}
