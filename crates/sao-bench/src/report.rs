//! Turns a sweep [`Report`] into what people read: `sweep.json` (every
//! figure, the settings and the adapter), `sweep.md` (tables, the checks the
//! issue asks for, a preset per time budget read off the frontier) and PNG
//! plots (see [`crate::plots`]).

use crate::config::Sum;
use crate::results::{
    Build, CaseResult, Report, bias, frontier, is_default, label, on_frontier, rmse, short, time,
};
use crate::stats::Stats;
use std::fmt::Write as _;
use std::path::Path;

/// Writes `sweep.json`, `sweep.md` and the plots into `dir` (created).
/// Returns the files written.
pub fn write_all(report: &Report, dir: &Path) -> Result<Vec<std::path::PathBuf>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut files = Vec::new();
    let json = serde_json::to_string_pretty(report).map_err(|e| e.to_string())?;
    let path = dir.join("sweep.json");
    std::fs::write(&path, json).map_err(|e| format!("{}: {e}", path.display()))?;
    files.push(path);
    let plots = crate::plots::write_plots(report, dir);
    let path = dir.join("sweep.md");
    std::fs::write(&path, markdown(report, &plots))
        .map_err(|e| format!("{}: {e}", path.display()))?;
    files.push(path);
    files.extend(plots.iter().filter_map(|p| p.as_ref().ok().cloned()));
    Ok(files)
}

fn ok<'a>(report: &'a Report, group: &str) -> impl Iterator<Item = &'a CaseResult> + 'a {
    let group = group.to_string();
    report
        .cases
        .iter()
        .filter(move |c| c.case.group == group && c.error.is_none())
}

fn markdown(report: &Report, plots: &[Result<std::path::PathBuf, String>]) -> String {
    let mut md = String::new();
    let c = &report.config;
    let _ = writeln!(md, "# SAO sweep\n");
    let _ = writeln!(md, "adapter: {}  ", report.adapter);
    let _ = writeln!(md, "host CPU: {}  ", report.cpu);
    if report.cases.is_empty() {
        // A run of the vertex AO group alone: no SAO case, no SAO section.
        vertex_ao(&mut md, report);
        return md;
    }
    let _ = writeln!(md, "per-pass times: {}  ", report.pass_source);
    let t = &report.timestamp_check;
    let _ = writeln!(
        md,
        "timestamp check (first case): whole node {:.2} ms wall, timestamps sum {:.2} ms, empty submission {:.2} ms: {}  ",
        t.wall_ms,
        t.timestamp_ms,
        t.empty_submission_ms,
        if t.agree {
            "agree within 20%"
        } else {
            "disagree"
        }
    );
    let _ = writeln!(
        md,
        "{} timed runs after {} warm-up per case, medians. Accuracy is against the truth: ray-traced obscurance of the real geometry, {} cosine-weighted rays a pixel bounded at r with the reference falloff (1 - t^2/r^2)^3, geometry pixels only (sky masked out of every metric); bias = mean(SAO - truth), negative = too dark. \"Noise\" = RMSE against the same estimator converged ({}x{} stratified taps from mip 0, no blur), which is not the truth. x floor = whole node / R32Float copy pass, same size, interleaved in the same run.\n",
        c.runs, c.warmup, c.rays, c.reference_steps.0, c.reference_steps.1
    );
    let _ = writeln!(md, "## Scenes\n");
    let _ = writeln!(
        md,
        "| scene | triangles | radius | median depth | covered | converged estimator vs truth: RMSE | its bias | one-layer ceiling: RMSE (bias) | two-layer ceiling (Δ: the default separation) | occlusion from first / second / hidden / off screen |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|");
    for s in &report.scenes {
        match &s.error {
            Some(e) => {
                let _ = writeln!(md, "| {} | failed: {e} | | | | | | | | |", s.name);
            }
            None => {
                let _ = writeln!(
                    md,
                    "| {} | {} | {} | {:.2} | {:.1}% | {:.4} | {:+.4} | {:.4} ({:+.4}) | {:.4} ({:+.4}) | {:.0}% / {:.0}% / {:.0}% / {:.0}% |",
                    short(&s.name),
                    s.triangles,
                    s.radius,
                    s.median_depth,
                    100.0 * s.coverage,
                    s.reference_gap_rmse,
                    s.reference_gap_bias,
                    s.one_layer_ceiling[0],
                    s.one_layer_ceiling[1],
                    s.two_layer_ceiling[0],
                    s.two_layer_ceiling[1],
                    100.0 * s.occlusion_shares[0],
                    100.0 * s.occlusion_shares[1],
                    100.0 * s.occlusion_shares[2],
                    100.0 * s.occlusion_shares[3]
                );
            }
        }
    }
    checks(&mut md, report);
    effects(&mut md, report);
    presets(&mut md, report);
    vertex_ao(&mut md, report);
    let _ = writeln!(md, "\n## Every case\n");
    let _ = writeln!(
        md,
        "| group | scene | size | settings | depth | normals | r | ms | x floor | RMSE | bias | p99 | SSIM | FLIP | edge RMSE | noise | per pass ms |"
    );
    let _ = writeln!(
        md,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for r in &report.cases {
        let k = &r.case;
        let depth = format!(
            "{:?}{}",
            k.depth_format,
            if k.infinite_far { ", far inf" } else { "" }
        );
        let normals = format!("{:?}", k.normals);
        let head = format!(
            "| {} | {} | {}x{} | {} | {depth} | {normals} | {:.3} |",
            k.group,
            short(&k.scene),
            k.width,
            k.height,
            label(r),
            r.radius
        );
        if let Some(e) = &r.error {
            let _ = writeln!(md, "{head} failed: {e} | | | | | | | | | |");
            continue;
        }
        let tm = r.timing.as_ref().expect("ok case has timing");
        let acc = r.accuracy.as_ref().map_or_else(
            || "| | | | | | |".to_string(),
            |a| {
                format!(
                    "{:.4} | {:+.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} |",
                    a.rmse, a.bias, a.p99, a.ssim, a.flip, a.edge_rmse, a.noise_rmse
                )
            },
        );
        let passes: Vec<String> = tm.passes.iter().map(|p| format!("{:.2}", p.ms)).collect();
        let _ = writeln!(
            md,
            "{head} {:.2} | {:.2} | {acc} {} |",
            tm.total_ms,
            tm.x_floor,
            passes.join(" + ")
        );
    }
    let _ = writeln!(md, "\n## Plots\n");
    for p in plots {
        match p {
            Ok(path) => {
                let name = path
                    .file_name()
                    .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
                let _ = writeln!(md, "![{name}]({name})");
            }
            Err(e) => {
                let _ = writeln!(md, "- plot not written: {e}");
            }
        }
    }
    md
}

/// (group, scene) of every frontier: each scene at the accuracy size, and the
/// large scenes at the large size.
fn frontier_groups(report: &Report) -> impl Iterator<Item = (&'static str, &String)> {
    let c = &report.config;
    let small = c.scenes.iter().map(|s| ("frontier", s));
    small.chain(c.large_scenes.iter().map(|s| ("frontier_large", s)))
}

/// The figures the issue asks the sweep to show, each with its value.
fn checks(md: &mut String, report: &Report) {
    let _ = writeln!(md, "\n## Checks\n");
    let radius: Vec<&CaseResult> = ok(report, "radius").collect();
    for pyramid in [true, false] {
        let pts: Vec<(f32, f64)> = radius
            .iter()
            .filter(|c| c.case.pyramid == pyramid)
            .filter_map(|c| Some((c.case.radius_px?, time(c))))
            .collect();
        if let (Some(lo), Some(hi)) = (
            pts.iter().min_by(|a, b| a.0.total_cmp(&b.0)),
            pts.iter().max_by(|a, b| a.0.total_cmp(&b.0)),
        ) && lo.0 < hi.0
        {
            let _ = writeln!(
                md,
                "- {}: time at a {} px disk / time at a {} px disk = {:.2} ({:.2} / {:.2} ms){}",
                if pyramid {
                    "with the pyramid"
                } else {
                    "naive (all taps from mip 0)"
                },
                hi.0,
                lo.0,
                hi.1 / lo.1,
                hi.1,
                lo.1,
                if pyramid { " (target <= 1.2)" } else { "" }
            );
        }
    }
    let (w, h) = report.config.timing_size;
    if let Some(c) = ok(report, "resolution").find(|c| (c.case.width, c.case.height) == (w, h)) {
        let t = c.timing.as_ref().expect("timed");
        let _ = writeln!(
            md,
            "- whole pipeline at {w}x{h}, s = 11: {:.2} ms = {:.2}x the copy floor ({:.2} ms) (target <= 8x on lavapipe)",
            t.total_ms, t.x_floor, t.floor_ms
        );
    }
    for c in ok(report, "reduced") {
        let t = c.timing.as_ref().expect("timed");
        // The targets are set for half resolution only.
        let (x_target, rmse_target) = if c.case.resolution == sao::Resolution::Half {
            (" (target <= 4x on lavapipe)", " (target <= 0.03)")
        } else {
            ("", "")
        };
        let _ = writeln!(
            md,
            "- {} at {}x{}, s = 11: {:.2} ms = {:.2}x the copy floor{x_target}; RMSE against full resolution more than 3 px from depth edges {:.4}{rmse_target}",
            label(c),
            c.case.width,
            c.case.height,
            t.total_ms,
            t.x_floor,
            c.rmse_vs_full.unwrap_or(f64::NAN)
        );
    }
    for (group, scene) in frontier_groups(report) {
        let cases: Vec<&CaseResult> = report
            .cases
            .iter()
            .filter(|c| &c.case.scene == scene && c.error.is_none())
            .collect();
        let Some(d) = cases
            .iter()
            .find(|c| c.case.group == group && is_default(c))
        else {
            continue;
        };
        let authors = cases
            .iter()
            .find(|c| c.case.group == "authors" && group == "frontier");
        // Dominated: another setting at least 10% faster and closer to the
        // truth by more than the truth's own noise (256 against 1024 rays
        // differ by 0.002 to 0.004 RMSE; 0.001 here).
        let dominated = cases
            .iter()
            .filter(|c| on_frontier(group, c))
            .find(|c| time(c) < 0.9 * time(d) && rmse(c) < rmse(d) - 0.001);
        let _ = writeln!(
            md,
            "- defaults on {} at {}x{}: RMSE {:.4} against the truth, bias {:+.4} (target |bias| <= 0.02){}; {}",
            short(scene),
            d.case.width,
            d.case.height,
            rmse(d),
            bias(d),
            authors.map_or_else(String::new, |a| format!(
                "; the authors' constants {:.4}, bias {:+.4} ({:.2}x)",
                rmse(a),
                bias(a),
                rmse(d) / rmse(a)
            )),
            match dominated {
                None => "on the truth frontier (no setting is both 10% faster and 0.001 closer)"
                    .to_string(),
                Some(c) => format!(
                    "NOT on the truth frontier ({} is at least 10% faster and 0.001 closer: {:.2} ms, {:.4})",
                    label(c),
                    time(c),
                    rmse(c)
                ),
            }
        );
        let mut no_blur: Vec<&&CaseResult> = cases
            .iter()
            .filter(|c| {
                c.case.group == group && !c.case.blur && c.case.resolution == sao::Resolution::Full
            })
            .collect();
        no_blur.sort_by_key(|c| c.case.samples);
        let worst = no_blur
            .windows(2)
            .map(|w| (rmse(w[1]) - rmse(w[0]), w[1].case.samples))
            .max_by(|a, b| a.0.total_cmp(&b.0));
        if let Some((rise, s)) = worst {
            let _ = writeln!(
                md,
                "  - without blur, RMSE against the truth over s = {}: {} (largest rise {:+.4} at s = {s}; target <= 0.003)",
                no_blur
                    .iter()
                    .map(|c| c.case.samples.to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
                no_blur
                    .iter()
                    .map(|c| format!("{:.4}", rmse(c)))
                    .collect::<Vec<_>>()
                    .join(", "),
                rise
            );
        }
    }
}

/// What each optional effect costs, per pass, and that sky costs nothing.
fn effects(md: &mut String, report: &Report) {
    let bent: Vec<&CaseResult> = ok(report, "bent").collect();
    if !bent.is_empty() {
        let _ = writeln!(md, "\n## Bent normals: cost per pass\n");
        let _ = writeln!(md, "| settings | size | whole node ms | per pass ms |");
        let _ = writeln!(md, "|---|---|---|---|");
        for c in &bent {
            let t = c.timing.as_ref().expect("timed");
            let passes: Vec<String> = t
                .passes
                .iter()
                .map(|p| format!("{} {:.2}", p.pass.trim_start_matches("sao "), p.ms))
                .collect();
            let _ = writeln!(
                md,
                "| {} | {}x{} | {:.2} | {} |",
                label(c),
                c.case.width,
                c.case.height,
                t.total_ms,
                passes.join(", ")
            );
        }
        for res in [sao::Resolution::Full, sao::Resolution::Half] {
            let pick = |on: bool| {
                bent.iter()
                    .find(|c| c.case.resolution == res && c.case.bent_normals == on)
            };
            if let (Some(off), Some(on)) = (pick(false), pick(true)) {
                let _ = writeln!(
                    md,
                    "\n{res:?} resolution: bent normals cost {:.1}% over plain AO (whole node {:.2} -> {:.2} ms).",
                    100.0 * (time(on) / time(off) - 1.0),
                    time(off),
                    time(on)
                );
            }
        }
    }
    let mut coverage: Vec<&CaseResult> = ok(report, "coverage").collect();
    if !coverage.is_empty() {
        coverage.sort_by(|a, b| b.coverage.total_cmp(&a.coverage));
        let _ = writeln!(md, "\n## Sky costs nothing: time against covered pixels\n");
        let _ = writeln!(
            md,
            "| view | covered | whole node ms | sampling ms | blurs ms |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|");
        let pass = |c: &CaseResult, names: &[&str]| -> f64 {
            c.timing.as_ref().map_or(0.0, |t| {
                t.passes
                    .iter()
                    .filter(|p| names.contains(&p.pass))
                    .map(|p| p.ms)
                    .sum()
            })
        };
        let blurs = ["sao blur horizontal", "sao blur vertical"];
        for c in &coverage {
            let _ = writeln!(
                md,
                "| {} | {:.1}% | {:.2} | {:.2} | {:.2} |",
                short(&c.case.scene),
                100.0 * c.coverage,
                time(c),
                pass(c, &["sao sampling"]),
                pass(c, &blurs)
            );
        }
        let (most, least) = (coverage[0], coverage[coverage.len() - 1]);
        if most.coverage > least.coverage {
            let _ = writeln!(
                md,
                "\nFrom {:.1}% to {:.1}% covered, sampling time goes {:.2} -> {:.2} ms ({:.2}x) and the blurs {:.2} -> {:.2} ms.",
                100.0 * most.coverage,
                100.0 * least.coverage,
                pass(most, &["sao sampling"]),
                pass(least, &["sao sampling"]),
                pass(least, &["sao sampling"]) / pass(most, &["sao sampling"]).max(1e-9),
                pass(most, &blurs),
                pass(least, &blurs)
            );
        }
    }
}

/// Each frontier setting (by label) on every scene that measured it: per
/// scene (x floor, RMSE against the truth).
pub fn settings_table(report: &Report) -> Vec<(String, Vec<(f64, f64)>)> {
    let scenes: Vec<&String> = report.config.scenes.iter().collect();
    let mut out: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for c in report
        .cases
        .iter()
        .filter(|c| c.error.is_none() && on_frontier("frontier", c))
    {
        let Some(t) = &c.timing else { continue };
        if c.accuracy.is_none() || !scenes.contains(&&c.case.scene) {
            continue;
        }
        let l = label(c);
        match out.iter_mut().find(|(k, _)| *k == l) {
            Some((_, v)) => v.push((t.x_floor, rmse(c))),
            None => out.push((l, vec![(t.x_floor, rmse(c))])),
        }
    }
    let n = report
        .config
        .scenes
        .iter()
        .filter(|s| ok(report, "frontier").any(|c| &c.case.scene == *s))
        .count();
    out.retain(|(_, v)| v.len() == n && n > 0);
    out
}

/// For budgets in multiples of the copy floor (portable across adapters):
/// among the settings that fit the budget on every scene (their largest x
/// floor), the one with the lowest median RMSE against the truth over all
/// scenes; its worst scene beside it.
fn presets(md: &mut String, report: &Report) {
    let table = settings_table(report);
    if table.is_empty() {
        return;
    }
    let _ = writeln!(
        md,
        "\n## Recommended settings per time budget (all {} scenes, against the truth)\n",
        table[0].1.len()
    );
    let _ = writeln!(
        md,
        "Chosen by the median RMSE over the scenes among settings whose slowest scene fits the budget.\n"
    );
    let _ = writeln!(
        md,
        "| budget (x copy floor) | setting | x floor (slowest scene) | median RMSE | worst-scene RMSE |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|");
    let summary: Vec<(&String, f64, f64, f64)> = table
        .iter()
        .map(|(l, v)| {
            // Not empty: the table keeps settings measured on every scene.
            let x: Vec<f64> = v.iter().map(|p| p.0).collect();
            let e = Stats::of(&v.iter().map(|p| p.1).collect::<Vec<_>>());
            (l, Stats::of(&x).max, e.median, e.max)
        })
        .collect();
    for budget in [4.0, 8.0, 16.0, 32.0, 64.0] {
        let pick = summary
            .iter()
            .filter(|p| p.1 <= budget)
            .min_by(|a, b| a.2.total_cmp(&b.2));
        match pick {
            Some((l, x, m, w)) => {
                let _ = writeln!(md, "| {budget} | {l} | {x:.2} | {m:.4} | {w:.4} |");
            }
            None => {
                let _ = writeln!(md, "| {budget} | nothing measured fits | | | |");
            }
        }
    }
    for (group, scene) in frontier_groups(report) {
        let cases: Vec<&CaseResult> = report
            .cases
            .iter()
            .filter(|c| c.error.is_none() && on_frontier(group, c) && &c.case.scene == scene)
            .collect();
        let front = frontier(cases.iter().copied());
        let Some(first) = cases.first() else {
            continue;
        };
        let _ = writeln!(
            md,
            "\nTruth frontier of {} at {}x{}: {}",
            short(scene),
            first.case.width,
            first.case.height,
            front
                .iter()
                .map(|c| format!("{} ({:.2} ms, {:.4})", label(c), time(c), rmse(c)))
                .collect::<Vec<_>>()
                .join("; ")
        );
    }
}

/// The vertex AO group: builds, the hierarchy's error, and what each sum
/// costs on each device (measured, or extrapolated and not run).
fn vertex_ao(md: &mut String, report: &Report) {
    if report.vertex_ao.is_empty() {
        return;
    }
    let c = &report.config.vertex_ao;
    let mb = |bytes: usize| bytes as f64 / 1e6;
    let _ = writeln!(md, "\n## Vertex AO: time to compute\n");
    let _ = writeln!(
        md,
        "adapter: {}; CPU: rayon on {}. {} passes, descend {}; medians of up to {} runs (no warm-up), fewer where another run would pass the {} s limit; a measurement estimated above the limit is extrapolated, not run (estimates: see how each was made below). Memory: elements + the tree walked (the flat list for the exact sum), plus for the GPU the buffers it allocates (nodes 48 B and weights 4 B per node, 64 B per receiver, a 32 B uniform).\n",
        report.adapter, report.cpu, c.passes, c.descend, c.runs, c.limit_s
    );
    let _ = writeln!(
        md,
        "| scene | triangles | elements (build ms, MB) | tree nodes (build ms, MB) | flat list (build ms, MB) | hierarchy vs exact, pass 1: RMSE / max / bias (receivers) | nodes visited per receiver |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for r in &report.vertex_ao {
        let build = |b: &Option<Build>| {
            b.as_ref().map_or_else(String::new, |b| {
                format!("{} ({:.1} ms, {:.2} MB)", b.count, b.ms, mb(b.bytes))
            })
        };
        let (check, visits) = r.check.as_ref().map_or_else(Default::default, |k| {
            (
                format!(
                    "{:.4} / {:.4} / {:+.4} ({})",
                    k.rmse, k.max, k.bias, k.receivers
                ),
                format!("{:.0}", k.mean_visits),
            )
        });
        let (name, tris) = match &r.error {
            Some(e) => (r.scene.as_str(), format!("failed: {e}")),
            None => (short(&r.scene), r.triangles.to_string()),
        };
        let _ = writeln!(
            md,
            "| {name} | {tris} | {} | {} | {} | {check} | {visits} |",
            build(&r.elements),
            build(&r.tree),
            build(&r.flat)
        );
    }
    let _ = writeln!(md);
    let _ = writeln!(
        md,
        "| scene | triangles | elements | method | device | ms median (min..max), runs | estimated beforehand | memory MB | hierarchy RMSE vs exact |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    for r in report.vertex_ao.iter().filter(|r| r.error.is_none()) {
        let n = r.elements.as_ref().map_or(0, |b| b.count);
        for m in &r.measurements {
            let time = match (&m.time, &m.error) {
                (_, Some(e)) => format!("failed: {e}"),
                (Some(t), None) => format!(
                    "{:.1} ({:.1}..{:.1}), {}",
                    t.median_ms, t.min_ms, t.max_ms, t.runs
                ),
                (None, None) => format!(
                    "~{:.1} s extrapolated ({})",
                    m.estimate_s.unwrap_or_default(),
                    m.estimate_how.as_deref().unwrap_or_default()
                ),
            };
            let estimate = match (m.extrapolated, m.estimate_s) {
                (false, Some(e)) => format!("{e:.3} s"),
                _ => String::new(),
            };
            let rmse = match (m.sum, &r.check) {
                (Sum::Hierarchical, Some(k)) => format!("{:.4}", k.rmse),
                _ => String::new(),
            };
            let _ = writeln!(
                md,
                "| {} | {} | {n} | {} | {} | {time} | {estimate} | {:.2} | {rmse} |",
                short(&r.scene),
                r.triangles,
                m.sum,
                m.device,
                mb(m.host_bytes + m.device_bytes)
            );
        }
    }
    let estimated: Vec<String> = report
        .vertex_ao
        .iter()
        .flat_map(|r| r.measurements.iter().map(move |m| (r, m)))
        .filter(|(_, m)| !m.extrapolated && m.estimate_how.is_some())
        .map(|(r, m)| {
            format!(
                "{} {} {}: {}",
                short(&r.scene),
                m.sum,
                m.device,
                m.estimate_how.as_deref().unwrap_or_default()
            )
        })
        .collect();
    if !estimated.is_empty() {
        let _ = writeln!(
            md,
            "\nHow the estimates of the measured rows were made: {}.",
            estimated.join("; ")
        );
    }
}

/// A Chrome trace (the JSON array format of chrome://tracing and Perfetto):
/// one track per case group, each case's passes laid end to end with their
/// median durations.
pub fn chrome_trace(report: &Report) -> String {
    let mut events = Vec::new();
    let mut clock_us = 0.0;
    for r in &report.cases {
        let Some(t) = &r.timing else { continue };
        let case = format!(
            "{} {} {}x{}",
            label(r),
            short(&r.case.scene),
            r.case.width,
            r.case.height
        );
        for p in &t.passes {
            events.push(serde_json::json!({
                "name": p.pass, "cat": r.case.group, "ph": "X", "pid": 1, "tid": r.case.group,
                "ts": clock_us, "dur": p.ms * 1e3, "args": { "case": case },
            }));
            clock_us += p.ms * 1e3;
        }
        clock_us += 100.0;
    }
    serde_json::Value::Array(events).to_string()
}
