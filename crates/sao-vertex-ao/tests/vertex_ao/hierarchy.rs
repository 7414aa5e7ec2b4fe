//! The hierarchy against the exact sum on the shared scenes (pass 1, the
//! solid angle form): the dragon on every vertex, the medical body (~1M
//! triangles, 572k vertices) on 200 evenly spaced receivers, and two passes on
//! the dragon (RMSE < 0.03). Stated pass-1 tolerances (accessibility units), from the measured
//! errors plus a margin: at the paper's descent factor 4 (the default) RMSE
//! < 0.045 and mean bias < 0.035; at 16, RMSE < 0.02, bias < 0.015 and the
//! worst receiver < 0.12.

use crate::common;

use sao_vertex_ao::{Combine, Elements, Gathered, Method, Settings, Tree, cpu};

fn load(rel: &str) -> Elements {
    let path = common::scenes_dir().join(rel);
    let scene = sao_scene::load_gltf(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    Elements::from_scene(&scene).unwrap()
}

fn pass1(method: Method) -> Settings {
    Settings {
        passes: 1,
        combine: Combine::Last,
        method,
        ..Default::default()
    }
}

/// (rmse, max abs, mean signed) of the hierarchy minus the exact sum.
fn errors(e: &Elements, exact: &[Gathered], receivers: &[u32], descend: f32) -> (f32, f32, f32) {
    let acc = |s: f32| (1.0 - s).clamp(0.0, 1.0);
    let method = Method::Hierarchical { descend };
    let hier = cpu::gather(e, &Tree::build(e), &pass1(method), None, receivers);
    let d: Vec<f32> = hier
        .iter()
        .zip(exact)
        .map(|(h, x)| acc(h.shadow) - acc(x.shadow))
        .collect();
    let n = d.len() as f32;
    let rmse = (d.iter().map(|x| x * x).sum::<f32>() / n).sqrt();
    let max = d.iter().map(|x| x.abs()).fold(0.0, f32::max);
    (rmse, max, d.iter().sum::<f32>() / n)
}

/// Both descent factors against the exact sum on `receivers`.
fn check(what: &str, e: &Elements, receivers: &[u32]) {
    let exact = cpu::gather(e, &Tree::flat(e), &pass1(Method::Exact), None, receivers);
    let (rmse, max, bias) = errors(e, &exact, receivers, 4.0);
    eprintln!("{what}, descend 4: rmse {rmse:.4} max {max:.4} bias {bias:+.4}");
    assert!(
        rmse < 0.045 && bias.abs() < 0.035,
        "{what}, descend 4: rmse {rmse} bias {bias}"
    );
    let (rmse, max, bias) = errors(e, &exact, receivers, 16.0);
    eprintln!("{what}, descend 16: rmse {rmse:.4} max {max:.4} bias {bias:+.4}");
    assert!(
        rmse < 0.02 && bias.abs() < 0.015 && max < 0.12,
        "{what}, descend 16: rmse {rmse} max {max} bias {bias}"
    );
}

fn spaced(n: usize, k: usize) -> Vec<u32> {
    (0..k).map(|i| (i * n / k) as u32).collect()
}

#[test]
fn dragon_hierarchy_matches_exact() {
    let e = load("classic/dragon_res4.glb");
    check("dragon_res4", &e, &spaced(e.len(), e.len()));
    // Two passes, the default combination.
    let two = |method| {
        cpu::compute(
            &e,
            &Settings {
                method,
                ..Default::default()
            },
        )
        .unwrap()
    };
    let (x, h) = (two(Method::Exact), two(Method::default()));
    let d: Vec<f32> = h
        .accessibility
        .iter()
        .zip(&x.accessibility)
        .map(|(a, b)| a - b)
        .collect();
    let rmse = (d.iter().map(|x| x * x).sum::<f32>() / d.len() as f32).sqrt();
    eprintln!("dragon_res4, 2 passes: rmse {rmse:.4}");
    assert!(rmse < 0.03, "2 passes: rmse {rmse}");
}

#[test]
fn medical_body_hierarchy_matches_exact() {
    let e = load("medical/hra_vh_male_organs.glb");
    assert!(e.len() > 500_000);
    check("medical body", &e, &spaced(e.len(), 200));
}
