//! Bad input: NaN positions, bad indices, missing normals and indices,
//! degenerate meshes and out-of-range settings give typed errors or a
//! documented fallback, never a panic.

use glam::Vec3;
use sao_vertex_ao::{Elements, Error, Method, Settings, cpu};

fn tri() -> (Vec<Vec3>, Vec<Vec3>) {
    (vec![Vec3::ZERO, Vec3::X, Vec3::Y], vec![Vec3::Z; 3])
}

#[test]
fn nan_position_is_rejected() {
    let (mut p, n) = tri();
    p[1].y = f32::NAN;
    let err = Elements::from_mesh("bad", &p, &n, &[0, 1, 2]).unwrap_err();
    assert!(
        matches!(err, Error::NonFinitePosition { vertex: 1, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("bad"));
    p[1].y = f32::INFINITY;
    assert!(Elements::from_mesh("bad", &p, &n, &[0, 1, 2]).is_err());
}

#[test]
fn bad_indices_are_rejected() {
    let (p, n) = tri();
    let err = Elements::from_mesh("m", &p, &n, &[0, 1, 3]).unwrap_err();
    assert!(
        matches!(
            err,
            Error::IndexOutOfRange {
                index: 3,
                vertices: 3,
                ..
            }
        ),
        "{err}"
    );
    let err = Elements::from_mesh("m", &p, &n, &[0, 1]).unwrap_err();
    assert!(matches!(err, Error::NotTriangles { count: 2, .. }), "{err}");
}

#[test]
fn missing_indices_read_as_a_triangle_soup() {
    let (p, n) = tri();
    let soup = Elements::from_mesh("m", &p, &n, &[]).unwrap();
    let indexed = Elements::from_mesh("m", &p, &n, &[0, 1, 2]).unwrap();
    assert_eq!(soup.areas(), indexed.areas());
    assert!((soup.areas()[0] - 0.5 / 3.0).abs() < 1e-7);
    let err = Elements::from_mesh("m", &p[..2], &n[..2], &[]).unwrap_err();
    assert!(matches!(err, Error::NotTriangles { count: 2, .. }), "{err}");
}

#[test]
fn missing_or_broken_normals_are_computed() {
    let (p, _) = tri();
    // Counter-clockwise in the xy plane: the face normal is +z.
    let none = Elements::from_mesh("m", &p, &[], &[0, 1, 2]).unwrap();
    assert!(none.normals().iter().all(|n| n.distance(Vec3::Z) < 1e-6));
    let broken = [Vec3::ZERO, Vec3::splat(f32::NAN), Vec3::new(0.0, 0.0, 2.0)];
    let fixed = Elements::from_mesh("m", &p, &broken, &[0, 1, 2]).unwrap();
    assert!(fixed.normals().iter().all(|n| n.distance(Vec3::Z) < 1e-6));
}

#[test]
fn degenerate_meshes_give_finite_results() {
    // All triangles collinear or repeated-index: no area, nothing occludes.
    let p = vec![Vec3::ZERO, Vec3::X, Vec3::X * 2.0, Vec3::X * 2.0];
    let e = Elements::from_mesh("line", &p, &[], &[0, 1, 2, 1, 1, 3, 2, 3, 0]).unwrap();
    assert!(e.areas().iter().all(|&a| a == 0.0));
    for method in [Method::Exact, Method::default()] {
        let ao = cpu::compute(
            &e,
            &Settings {
                method,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(ao.accessibility.iter().all(|&a| a == 1.0));
        assert!(
            ao.bent_normals
                .iter()
                .all(|b| b.is_finite() && (b.length() - 1.0).abs() < 1e-5)
        );
    }
    // An empty mesh is fine and empty.
    let empty = Elements::from_mesh("empty", &[], &[], &[]).unwrap();
    assert!(
        cpu::compute(&empty, &Settings::default())
            .unwrap()
            .is_empty()
    );
}

#[test]
fn coincident_vertices_do_not_shadow_each_other() {
    // A seam: two vertices at the same place with different normals.
    let e = Elements::from_parts(
        vec![Vec3::ZERO, Vec3::ZERO],
        vec![Vec3::Z, Vec3::X],
        vec![1.0, 1.0],
    )
    .unwrap();
    let ao = cpu::compute(
        &e,
        &Settings {
            method: Method::Exact,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(ao.accessibility, vec![1.0, 1.0]);
}

#[test]
fn bad_parts_are_rejected() {
    let ok = || (vec![Vec3::ZERO], vec![Vec3::Z], vec![1.0]);
    let (p, n, _) = ok();
    assert!(matches!(
        Elements::from_parts(p, n, vec![]),
        Err(Error::BadParts(_))
    ));
    let (p, _, a) = ok();
    assert!(matches!(
        Elements::from_parts(p, vec![Vec3::ZERO], a),
        Err(Error::BadParts(_))
    ));
    let (p, n, _) = ok();
    assert!(matches!(
        Elements::from_parts(p, n, vec![-1.0]),
        Err(Error::BadParts(_))
    ));
    let (_, n, a) = ok();
    assert!(matches!(
        Elements::from_parts(vec![Vec3::NAN], n, a),
        Err(Error::BadParts(_))
    ));
}

#[test]
fn out_of_range_settings_are_rejected() {
    let e = Elements::from_parts(vec![Vec3::ZERO], vec![Vec3::Z], vec![1.0]).unwrap();
    for s in [
        Settings {
            passes: 0,
            ..Default::default()
        },
        Settings {
            passes: Settings::MAX_PASSES + 1,
            ..Default::default()
        },
        Settings {
            method: Method::Hierarchical { descend: 0.5 },
            ..Default::default()
        },
        Settings {
            method: Method::Hierarchical { descend: f32::NAN },
            ..Default::default()
        },
        Settings {
            method: Method::Hierarchical {
                descend: f32::INFINITY,
            },
            ..Default::default()
        },
    ] {
        assert!(
            matches!(cpu::compute(&e, &s), Err(Error::InvalidSettings(_))),
            "{s:?}"
        );
    }
}
