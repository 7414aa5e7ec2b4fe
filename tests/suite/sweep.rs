//! A short run of the accuracy-versus-time harness (the same code as
//! `cargo bench --bench sweep`): every group at a tiny size, one bad scene and
//! one out-of-range setting that must be recorded as failures while the rest
//! of the run goes on, and the files it writes; then the vertex AO group on
//! the same tiny preset (every sum measured on both devices) and with a 0 s
//! limit (every sum extrapolated, none run).

use crate::common;

use sao_bench::config::SweepConfig;
use sao_bench::config::{Device, Sum, VertexAoConfig};
use sao_bench::report;
use sao_bench::results::Report;
use sao_bench::results::VertexAoResult;
use sao_bench::sweep::Sweep;
use sao_bench::vertex_ao;
use serde_json::Value;

/// Every number under `v`, with its path; NaN and inf become JSON null, so a
/// null is reported too.
fn numbers(v: &Value, path: &str, out: &mut Vec<(String, Option<f64>)>) {
    match v {
        Value::Number(n) => out.push((path.into(), n.as_f64())),
        Value::Null => out.push((path.into(), None)),
        Value::Array(a) => a
            .iter()
            .enumerate()
            .for_each(|(i, x)| numbers(x, &format!("{path}[{i}]"), out)),
        Value::Object(o) => o
            .iter()
            .for_each(|(k, x)| numbers(x, &format!("{path}.{k}"), out)),
        _ => {}
    }
}

#[test]
fn a_tiny_sweep_is_complete_finite_and_keeps_going_past_bad_cases() {
    let gpu = common::gpu();
    let mut config = SweepConfig::tiny();
    config.scenes.push("no/such/scene.glb".into());
    config.samples.push(0); // out of range: recorded, not fatal
    config.vertex_ao.scenes.push("no/such/scene.glb".into());
    let sweep = Sweep::new(gpu, config.clone());
    let cases = sweep.cases();
    let mut seen = 0;
    let mut report = sweep.run(cases.clone(), |_| seen += 1);
    assert_eq!(seen, cases.len());
    report.vertex_ao = vertex_ao::run(gpu, &config.vertex_ao, |_| {});
    check_vertex_ao(&report.vertex_ao);
    assert_eq!(report.cases.len(), cases.len());

    // Every group ran on the good scene.
    for group in [
        "frontier",
        "blur",
        "precision",
        "radius",
        "resolution",
        "reduced",
        "bent",
        "authors",
        "thickness",
        "frontier_large",
        "horizon",
        "coverage",
    ] {
        assert!(
            report
                .cases
                .iter()
                .any(|c| c.case.group == group && c.error.is_none()),
            "no successful {group} case"
        );
    }
    // The bad scene and the bad sample count failed with a message naming them.
    let bad_scene: Vec<_> = report
        .cases
        .iter()
        .filter(|c| c.case.scene.contains("no/such"))
        .collect();
    assert!(!bad_scene.is_empty());
    for c in &bad_scene {
        let e = c.error.as_deref().expect("a missing file must fail");
        assert!(e.contains("no/such/scene.glb"), "{e}");
    }
    let info = report
        .scenes
        .iter()
        .find(|s| s.name.contains("no/such"))
        .unwrap();
    assert!(info.error.is_some());
    let bad_samples: Vec<_> = report
        .cases
        .iter()
        .filter(|c| c.case.samples == 0 && !c.case.scene.contains("no/such"))
        .collect();
    assert!(!bad_samples.is_empty());
    for c in &bad_samples {
        let e = c.error.as_deref().expect("0 samples must fail");
        assert!(e.contains("sample"), "{e}");
    }

    // Every successful case has its figures, all finite and in range.
    let good: Vec<_> = report.cases.iter().filter(|c| c.error.is_none()).collect();
    assert!(good.len() >= 10);
    for c in &good {
        let t = c.timing.as_ref().expect("timed");
        assert!(t.total_ms > 0.0 && t.floor_ms > 0.0 && t.x_floor > 0.0);
        assert!(!t.passes.is_empty() && t.passes.iter().all(|p| p.ms > 0.0));
        assert_eq!(c.accuracy.is_some(), c.case.accuracy, "{:?}", c.case);
        if let Some(a) = &c.accuracy {
            for (name, v, hi) in [
                ("rmse", a.rmse, 1.0),
                ("mae", a.mae, 1.0),
                ("p99", a.p99, 1.0),
                ("flip", a.flip, 1.0),
                ("edge_rmse", a.edge_rmse, 1.0),
                ("noise_rmse", a.noise_rmse, 1.0),
                ("bias", a.bias, 1.0),
                ("ssim", a.ssim, 1.0),
            ] {
                assert!(v.is_finite() && (-1.0..=hi).contains(&v), "{name} = {v}");
            }
            assert!(a.pixels > 0 && a.rmse <= a.p99.max(a.rmse) && a.mae <= a.rmse + 1e-12);
        }
        assert!(c.radius > 0.0 && c.radius.is_finite());
        assert!((0.0..=1.0).contains(&c.coverage), "coverage {}", c.coverage);
        assert_eq!(c.rmse_vs_full.is_some(), c.case.group == "reduced");
        if let Some(e) = c.rmse_vs_full {
            assert!(
                e.is_finite() && (0.0..=1.0).contains(&e),
                "rmse_vs_full {e}"
            );
        }
    }
    // A smaller ground leaves more sky.
    let mut coverage: Vec<_> = good.iter().filter(|c| c.case.group == "coverage").collect();
    let half = |c: &&&sao_bench::results::CaseResult| -> f32 {
        c.case.scene.rsplit(' ').next().unwrap().parse().unwrap()
    };
    coverage.sort_by(|a, b| half(b).total_cmp(&half(a)));
    assert!(coverage[0].coverage > coverage[coverage.len() - 1].coverage);
    // The radius group asked for disks in pixels: the world radius follows them.
    let mut radius: Vec<_> = good.iter().filter(|c| c.case.group == "radius").collect();
    radius.sort_by(|a, b| {
        a.case
            .radius_px
            .unwrap()
            .total_cmp(&b.case.radius_px.unwrap())
    });
    let (lo, hi) = (radius[0], radius[radius.len() - 1]);
    let ratio = hi.radius / lo.radius;
    let want = hi.case.radius_px.unwrap() / lo.case.radius_px.unwrap();
    assert!((ratio / want - 1.0).abs() < 1e-4, "{ratio} vs {want}");

    // The JSON holds all of it, and every number in a successful case is finite.
    let json: Value = serde_json::to_value(&report).unwrap();
    assert_eq!(json["cases"].as_array().unwrap().len(), cases.len());
    assert!(json["adapter"].as_str().unwrap().len() > 3);
    for (i, c) in json["cases"].as_array().unwrap().iter().enumerate() {
        if !c["error"].is_null() {
            continue;
        }
        let mut all = Vec::new();
        numbers(c, &format!("cases[{i}]"), &mut all);
        for (path, v) in all {
            // Optional settings (radius: None, radius_px: None, thickness:
            // None = infinite) are null by design. So are `error` (none) and
            // `accuracy` (checked above) when absent.
            if path.ends_with(".case.radius")
                || path.ends_with(".case.radius_px")
                || path.ends_with(".case.thickness")
                || path.ends_with(".rmse_vs_full")
                || path.ends_with(".error")
                || path.ends_with(".accuracy")
            {
                continue;
            }
            assert!(
                v.is_some_and(f64::is_finite),
                "{path} is not a finite number"
            );
        }
    }

    // Files: JSON, Markdown with the checks, and every plot.
    let dir = std::env::temp_dir().join(format!("sao-sweep-test-{}", std::process::id()));
    let files = report::write_all(&report, &dir).expect("writes");
    let names: Vec<String> = files
        .iter()
        .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    for want in [
        "sweep.json",
        "sweep.md",
        "frontier_box_on_plane.png",
        "radius.png",
        "resolution.png",
        "passes.png",
    ] {
        assert!(
            names.iter().any(|n| n == want),
            "{want} not written (got {names:?}); plots need a font: apt-get install -y fonts-dejavu-core"
        );
    }
    let md = std::fs::read_to_string(dir.join("sweep.md")).unwrap();
    assert!(
        md.contains("## Checks")
            && md.contains("## Bent normals")
            && md.contains("## Sky costs nothing")
            && md.contains("half res")
            && md.contains("failed:")
            && md.contains("llvmpipe") == gpu.describe().contains("llvmpipe")
            && md.contains("## Vertex AO: time to compute")
            && md.contains("| exact | GPU | ")
    );
    let back: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("sweep.json")).unwrap()).unwrap();
    // (Floats may print differently on the way back; the structure may not.)
    assert_eq!(back["cases"].as_array().map(Vec::len), Some(cases.len()));
    // serde_json's default float parsing may miss the last bit: numbers
    // within 1e-12 relative, the rest exactly.
    fn same(a: &Value, b: &Value) -> bool {
        match (a, b) {
            (Value::Number(x), Value::Number(y)) => {
                let (x, y) = (
                    x.as_f64().unwrap_or(f64::NAN),
                    y.as_f64().unwrap_or(f64::NAN),
                );
                x == y || (x - y).abs() <= 1e-12 * x.abs().max(y.abs())
            }
            (Value::Array(x), Value::Array(y)) => {
                x.len() == y.len() && x.iter().zip(y).all(|(a, b)| same(a, b))
            }
            (Value::Object(x), Value::Object(y)) => {
                x.len() == y.len() && x.iter().all(|(k, v)| y.get(k).is_some_and(|w| same(v, w)))
            }
            _ => a == b,
        }
    }
    assert!(
        same(&back["scenes"], &json["scenes"]),
        "{} against {}",
        back["scenes"],
        json["scenes"]
    );
    let flags = |v: &Value| -> Vec<Value> {
        let m = v["vertex_ao"][0]["measurements"].as_array().cloned();
        m.unwrap_or_default()
            .iter()
            .map(|m| m["extrapolated"].clone())
            .collect()
    };
    assert_eq!(flags(&back).len(), 4);
    assert_eq!(flags(&back), flags(&json));
    let trace: Value = serde_json::from_str(&report::chrome_trace(&report)).unwrap();
    assert!(trace.as_array().unwrap().len() >= good.len());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every number under `v` is finite; only fields named in `absent` may be null.
fn all_finite(v: &Value, what: &str, absent: &[&str]) {
    let mut all = Vec::new();
    numbers(v, what, &mut all);
    assert!(!all.is_empty());
    for (path, v) in all {
        let field = path.rsplit('.').next().unwrap_or_default();
        assert!(
            absent.contains(&field) || v.is_some_and(f64::is_finite),
            "{path} is not a finite number"
        );
    }
}

/// The tiny preset's vertex AO: box_on_plane built, checked and measured
/// (not extrapolated) by both sums on both devices; the bad path recorded.
fn check_vertex_ao(results: &[VertexAoResult]) {
    assert_eq!(results.len(), 2);
    let bad = &results[1];
    let e = bad.error.as_deref().expect("a missing file must fail");
    assert!(
        e.contains("no/such/scene.glb") && bad.measurements.is_empty(),
        "{e}"
    );
    let r = &results[0];
    assert_eq!(
        (r.scene.as_str(), r.error.as_deref()),
        ("box_on_plane", None)
    );
    let (elements, tree, flat) = (
        r.elements.as_ref().unwrap(),
        r.tree.as_ref().unwrap(),
        r.flat.as_ref().unwrap(),
    );
    let scene = sao_scene::procedural::by_name("box_on_plane").unwrap();
    let want = sao_vertex_ao::Elements::from_scene(&scene).unwrap();
    assert_eq!((elements.count, elements.bytes), (want.len(), want.bytes()));
    assert!(r.triangles > 0 && flat.count > 0 && tree.count > flat.count);
    assert_eq!(tree.bytes, 48 * tree.count);
    let check = r.check.as_ref().unwrap();
    assert_eq!(check.receivers, want.len().min(200));
    assert!(check.rmse <= check.max && check.max <= 1.0, "{check:?}");
    assert_eq!(r.measurements.len(), 4);
    let mut mean = Vec::new();
    for m in &r.measurements {
        let what = format!("{} {}", m.sum, m.device);
        assert!(!m.extrapolated && m.error.is_none(), "{what}: {m:?}");
        let t = m.time.as_ref().unwrap();
        assert!(
            t.runs >= 1 && t.min_ms > 0.0 && t.min_ms <= t.median_ms && t.median_ms <= t.max_ms
        );
        assert!(m.estimate_s.unwrap() > 0.0 && !m.estimate_how.as_ref().unwrap().is_empty());
        let walked = if m.sum == Sum::Exact { flat } else { tree };
        assert_eq!(m.host_bytes, elements.bytes + walked.bytes, "{what}");
        let device = match m.device {
            Device::Cpu => 0,
            Device::Gpu => vertex_ao::gpu_buffer_bytes(elements.count, walked.count),
        };
        assert_eq!(m.device_bytes, device, "{what}");
        let a = m.mean_accessibility.unwrap();
        assert!(a > 0.0 && a < 1.0, "{what}: mean accessibility {a}");
        mean.push((m.sum, m.device, a));
    }
    // The GPU computed the same sums as the CPU.
    for (sum, device, a) in &mean {
        if *device == Device::Gpu {
            let cpu = mean
                .iter()
                .find(|m| m.0 == *sum && m.1 == Device::Cpu)
                .unwrap();
            assert!((a - cpu.2).abs() < 1e-3, "{sum}: GPU {a} vs CPU {}", cpu.2);
        }
    }
    all_finite(
        &serde_json::to_value(r).unwrap(),
        "vertex_ao[0]",
        &["error"],
    );
}

#[test]
fn vertex_ao_over_its_limit_is_extrapolated_not_run() {
    let gpu = common::gpu();
    let config = VertexAoConfig {
        limit_s: 0.0,
        ..SweepConfig::tiny().vertex_ao
    };
    let mut lines = Vec::new();
    let results = vertex_ao::run(gpu, &config, |l| lines.push(l));
    let r = &results[0];
    assert!(r.error.is_none() && r.elements.is_some() && r.tree.is_some() && r.check.is_some());
    assert_eq!(r.measurements.len(), 4);
    for m in &r.measurements {
        assert!(
            m.extrapolated && m.time.is_none() && m.error.is_none(),
            "{m:?}"
        );
        assert!(m.mean_accessibility.is_none());
        let how = m.estimate_how.as_deref().unwrap();
        let clue = match m.device {
            Device::Cpu => "cpu::gather",
            Device::Gpu => "GPU/CPU ratio",
        };
        assert!(how.contains(clue), "{how}");
        assert!(m.estimate_s.is_some_and(|e| e > 0.0 && e.is_finite()));
    }
    assert!(lines.iter().filter(|l| l.contains("extrapolated")).count() == 4);
    let absent = ["error", "time", "mean_accessibility"];
    all_finite(&serde_json::to_value(r).unwrap(), "vertex_ao[0]", &absent);

    // The Markdown says so, with how each figure was obtained.
    let mut report: Report = Sweep::new(gpu, SweepConfig::tiny()).run(Vec::new(), |_| {});
    report.config.vertex_ao = config;
    report.vertex_ao = results;
    let dir = std::env::temp_dir().join(format!("sao-vertex-test-{}", std::process::id()));
    report::write_all(&report, &dir).expect("writes");
    let md = std::fs::read_to_string(dir.join("sweep.md")).unwrap();
    assert_eq!(md.matches(" s extrapolated (").count(), 4, "{md}");
    // With no SAO case there is no SAO section (and nothing reads NaN).
    assert!(!md.contains("## Scenes") && !md.contains("NaN"), "{md}");
    let _ = std::fs::remove_dir_all(&dir);

    // A limit that is not a number is an error for every scene, not a panic.
    let bad = VertexAoConfig {
        limit_s: f64::NAN,
        ..SweepConfig::tiny().vertex_ao
    };
    let results = vertex_ao::run(gpu, &bad, |_| {});
    assert!(
        results
            .iter()
            .all(|r| r.error.as_deref().is_some_and(|e| e.contains("limit_s")))
    );
}
