//! A short run of the accuracy-versus-time harness (the same code as
//! `cargo bench --bench sweep`): every group at a tiny size, one bad scene and
//! one out-of-range setting that must be recorded as failures while the rest
//! of the run goes on, and the files it writes.

mod common;

use sao_suite::report;
use sao_suite::sweep::{Sweep, SweepConfig};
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
    let sweep = Sweep::new(gpu, config.clone());
    let cases = sweep.cases();
    let mut seen = 0;
    let report = sweep.run(cases.clone(), |_| seen += 1);
    assert_eq!(seen, cases.len());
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
                ("rmse_vs_traced", a.rmse_vs_traced, 1.0),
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
    let half = |c: &&&sao_suite::sweep::CaseResult| -> f32 {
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
            // Optional settings (radius: None, radius_px: None) are null by design.
            // So are `error` (none) and `accuracy` (checked above) when absent.
            if path.ends_with(".case.radius")
                || path.ends_with(".case.radius_px")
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
    );
    let back: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("sweep.json")).unwrap()).unwrap();
    // (Floats may print differently on the way back; the structure may not.)
    assert_eq!(back["cases"].as_array().map(Vec::len), Some(cases.len()));
    assert_eq!(back["scenes"], json["scenes"]);
    let trace: Value = serde_json::from_str(&report::chrome_trace(&report)).unwrap();
    assert!(trace.as_array().unwrap().len() >= good.len());
    let _ = std::fs::remove_dir_all(&dir);
}
