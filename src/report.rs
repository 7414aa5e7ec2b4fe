//! Turns a sweep [`Report`] into what people read: `sweep.json` (every
//! figure, the settings and the adapter), `sweep.md` (tables, the checks the
//! issue asks for, a preset per time budget read off the frontier) and PNG
//! plots (see [`crate::plots`]).

use crate::sweep::{CaseResult, Report};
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

/// Pareto-optimal cases (no other case is both faster and more accurate),
/// by increasing time, among `cases` that have timing and accuracy.
pub fn frontier<'a>(cases: impl Iterator<Item = &'a CaseResult>) -> Vec<&'a CaseResult> {
    let mut v: Vec<&CaseResult> = cases
        .filter(|c| c.timing.is_some() && c.accuracy.is_some())
        .collect();
    v.sort_by(|a, b| time(a).total_cmp(&time(b)));
    let mut best = f64::INFINITY;
    v.into_iter()
        .filter(|c| {
            let e = rmse(c);
            let keep = e < best;
            best = best.min(e);
            keep
        })
        .collect()
}

/// Median whole-node ms of a timed case.
pub fn time(c: &CaseResult) -> f64 {
    c.timing.as_ref().map_or(f64::NAN, |t| t.total_ms)
}

/// RMSE against the screen-space reference of a scored case.
pub fn rmse(c: &CaseResult) -> f64 {
    c.accuracy.as_ref().map_or(f64::NAN, |a| a.rmse)
}

/// A short label of the settings that vary in the sweep.
pub fn label(c: &CaseResult) -> String {
    let k = &c.case;
    let defaults = sao::SaoSettings::default();
    let mut s = format!("s={}", k.samples);
    if !k.blur {
        s += " no blur";
    } else if (k.blur_radius, k.blur_stride) != (defaults.blur_radius, defaults.blur_stride) {
        let _ = write!(s, " blur R{}x{}", k.blur_radius, k.blur_stride);
    }
    if !k.pyramid {
        s += " no pyramid";
    }
    match k.resolution {
        sao::Resolution::Full => {}
        sao::Resolution::Half => s += " half res",
        sao::Resolution::Quarter => s += " quarter res",
    }
    if k.bent_normals {
        s += " + bent normals";
    }
    s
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
        "{} timed runs after {} warm-up per case, medians; references: {}x{} stratified taps (screen space), {} rays/pixel (ray-traced). x floor = whole node / R32Float copy pass, same size, interleaved in the same run.\n",
        c.runs, c.warmup, c.reference_steps.0, c.reference_steps.1, c.rays
    );
    let _ = writeln!(md, "## Scenes\n");
    let _ = writeln!(
        md,
        "| scene | triangles | radius | median depth | gap between the references (RMSE) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|");
    for s in &report.scenes {
        match &s.error {
            Some(e) => {
                let _ = writeln!(md, "| {} | failed: {e} | | | |", s.name);
            }
            None => {
                let _ = writeln!(
                    md,
                    "| {} | {} | {} | {:.2} | {:.4} |",
                    short(&s.name),
                    s.triangles,
                    s.radius,
                    s.median_depth,
                    s.reference_gap_rmse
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
        "| group | scene | size | settings | depth | normals | r | ms | x floor | RMSE | p99 | SSIM | FLIP | edge RMSE | RMSE vs traced | per pass ms |"
    );
    let _ = writeln!(
        md,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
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
            let _ = writeln!(md, "{head} failed: {e} | | | | | | | | |");
            continue;
        }
        let tm = r.timing.as_ref().expect("ok case has timing");
        let acc = r.accuracy.as_ref().map_or_else(
            || "| | | | | |".to_string(),
            |a| {
                format!(
                    "{:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} |",
                    a.rmse, a.p99, a.ssim, a.flip, a.edge_rmse, a.rmse_vs_traced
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

/// The file name of a path-like scene name.
pub fn short(name: &str) -> &str {
    name.rsplit('/').next().unwrap_or(name)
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
        // Issue 8 sets targets for half resolution only.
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
    for c in ok(report, "frontier").filter(|c| {
        c.case.samples == 11 && c.case.blur && c.case.resolution == sao::Resolution::Full
    }) {
        if let Some(a) = &c.accuracy {
            let _ = writeln!(
                md,
                "- defaults on {}: RMSE {:.4} against the screen-space reference (target <= 0.03), {:.4} against the ray-traced one",
                short(&c.case.scene),
                a.rmse,
                a.rmse_vs_traced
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

/// For budgets in multiples of the copy floor (portable across adapters), the
/// most accurate frontier setting of the first scene that fits.
fn presets(md: &mut String, report: &Report) {
    let Some(first) = report.config.scenes.first() else {
        return;
    };
    let front = frontier(ok(report, "frontier").filter(|c| &c.case.scene == first));
    if front.is_empty() {
        return;
    }
    let _ = writeln!(
        md,
        "\n## Recommended settings per time budget ({}, read off the frontier)\n",
        short(first)
    );
    let _ = writeln!(
        md,
        "| budget (x copy floor) | setting | x floor | ms here | RMSE |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|");
    for budget in [4.0, 8.0, 16.0, 32.0, 64.0] {
        let pick = front
            .iter()
            .filter(|c| c.timing.as_ref().is_some_and(|t| t.x_floor <= budget))
            .min_by(|a, b| rmse(a).total_cmp(&rmse(b)));
        match pick {
            Some(c) => {
                let t = c.timing.as_ref().expect("timed");
                let _ = writeln!(
                    md,
                    "| {budget} | {} | {:.2} | {:.2} | {:.4} |",
                    label(c),
                    t.x_floor,
                    t.total_ms,
                    rmse(c)
                );
            }
            None => {
                let _ = writeln!(md, "| {budget} | nothing measured fits | | | |");
            }
        }
    }
    let _ = writeln!(
        md,
        "\nFrontier points: {}",
        front
            .iter()
            .map(|c| format!("{} ({:.2} ms, {:.4})", label(c), time(c), rmse(c)))
            .collect::<Vec<_>>()
            .join("; ")
    );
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
        let build = |b: &Option<crate::vertex_ao::Build>| {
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
                (crate::vertex_ao::Sum::Hierarchical, Some(k)) => format!("{:.4}", k.rmse),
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
