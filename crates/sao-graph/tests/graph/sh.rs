//! Spherical harmonics and the visibility cone, against quadrature done here
//! (not by the code under test).

use glam::{DVec3, Vec3};
use sao_graph::environment;
use sao_graph::sh::Sh9;
use sao_scene::effects::Environment;
use std::f64::consts::PI;

/// Unit directions spread over the sphere (Fibonacci lattice).
fn directions(n: u32) -> Vec<DVec3> {
    let golden = PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let y = 1.0 - 2.0 * (f64::from(i) + 0.5) / f64::from(n);
            let r = (1.0 - y * y).sqrt();
            let phi = golden * f64::from(i);
            DVec3::new(r * phi.cos(), y, r * phi.sin())
        })
        .collect()
}

/// `int over the cone of half-angle alpha around n of L(w) (n . w) dw`, by
/// the midpoint rule in the cone's own polar coordinates.
fn cone_quadrature(l: impl Fn(DVec3) -> DVec3, n: DVec3, alpha: f64) -> DVec3 {
    let (t, b) = n.any_orthonormal_pair();
    let (rings, segments) = (400, 400);
    let mut sum = DVec3::ZERO;
    for i in 0..rings {
        let theta = alpha * (f64::from(i) + 0.5) / f64::from(rings);
        let d_theta = alpha / f64::from(rings);
        for j in 0..segments {
            let phi = 2.0 * PI * (f64::from(j) + 0.5) / f64::from(segments);
            let w = n * theta.cos() + (t * phi.cos() + b * phi.sin()) * theta.sin();
            let d_omega = theta.sin() * d_theta * 2.0 * PI / f64::from(segments);
            sum += l(w) * theta.cos() * d_omega;
        }
    }
    sum
}

/// An environment with no content above band 2, so its SH projection is exact.
fn band_limited(d: DVec3) -> DVec3 {
    DVec3::new(1.0, 0.8, 0.6)
        + DVec3::new(0.5, 0.3, -0.2) * d.y
        + DVec3::new(0.2, -0.1, 0.1) * d.x
        + DVec3::new(0.3, 0.2, 0.1) * (d.x * d.z)
        + DVec3::new(-0.1, 0.2, 0.25) * (3.0 * d.y * d.y - 1.0)
}

fn close(a: Vec3, b: DVec3, rel: f64, what: &str) {
    let b = b.as_vec3();
    let scale = b.abs().max_element().max(1e-3);
    assert!(
        (a - b).abs().max_element() <= rel as f32 * scale,
        "{what}: got {a}, expected {b}"
    );
}

#[test]
fn a_constant_environment_projects_and_evaluates_to_the_constant() {
    let c = DVec3::new(0.3, 0.5, 0.7);
    let sh = Sh9::project(|_| c, 64);
    for d in directions(50) {
        close(sh.radiance(d.as_vec3()), c, 1e-4, "radiance");
        // Irradiance of a constant L over the hemisphere: pi L.
        close(
            sh.cone_irradiance(d.as_vec3(), 1.0),
            c * PI,
            1e-4,
            "irradiance",
        );
    }
}

#[test]
fn full_cone_at_a_1_is_the_cosine_convolved_irradiance() {
    let sh = Sh9::project(band_limited, 128);
    for d in directions(24) {
        let expected = cone_quadrature(band_limited, d, PI / 2.0);
        close(
            sh.cone_irradiance(d.as_vec3(), 1.0),
            expected,
            2e-3,
            "A = 1",
        );
    }
}

#[test]
fn partial_cones_match_quadrature_over_the_cone() {
    // sin^2(alpha) = A: the cone narrows as visibility falls.
    let sh = Sh9::project(band_limited, 128);
    for a in [0.75f64, 0.5, 0.2, 0.05] {
        let alpha = a.sqrt().asin();
        for d in directions(12) {
            let expected = cone_quadrature(band_limited, d, alpha);
            close(
                sh.cone_irradiance(d.as_vec3(), a as f32),
                expected,
                2e-3,
                &format!("A = {a}"),
            );
        }
    }
}

#[test]
fn cone_lighting_falls_monotonically_with_visibility() {
    for env in Environment::ALL {
        let sh = environment::sh(env);
        for d in directions(200) {
            let d = d.as_vec3();
            let mut last = sh.cone_irradiance(d, 1.0);
            assert!(last.min_element() > 0.0, "{env:?} at {d}: {last}");
            for step in (0..50).rev() {
                let a = step as f32 / 50.0;
                let e = sh.cone_irradiance(d, a);
                assert!(
                    e.cmple(last + Vec3::splat(1e-6)).all(),
                    "{env:?} at {d}: A = {a} gives {e}, more than {last} at A = {}",
                    a + 0.02
                );
                last = e;
            }
            assert!(
                last.abs().max_element() < 1e-6,
                "A = 0 lets no light in: {last}"
            );
        }
    }
}

#[test]
fn named_environments_are_bright_where_they_say() {
    // Irradiance against the environment's own quadrature: order 2 keeps the
    // low frequencies, so the SH irradiance is within 10% for these skies.
    for env in Environment::ALL {
        let sh = environment::sh(env);
        for d in [DVec3::Y, DVec3::NEG_Y, DVec3::X, DVec3::Z] {
            let expected = cone_quadrature(|w| environment::radiance(env, w), d, PI / 2.0);
            close(
                sh.cone_irradiance(d.as_vec3(), 1.0),
                expected,
                0.1,
                &format!("{env:?} {d}"),
            );
        }
        let up = sh.cone_irradiance(Vec3::Y, 1.0);
        let down = sh.cone_irradiance(Vec3::NEG_Y, 1.0);
        assert!(
            up.element_sum() > down.element_sum(),
            "{env:?}: lit from above"
        );
    }
}

#[test]
fn bad_visibility_never_gives_nan() {
    let sh = environment::sh(Environment::Sky);
    for a in [f32::NAN, -1.0, 2.0, f32::INFINITY] {
        assert!(sh.cone_irradiance(Vec3::Y, a).is_finite(), "A = {a}");
    }
    assert!(sh.cone_irradiance(Vec3::ZERO, 1.0).is_finite(), "zero axis");
}
