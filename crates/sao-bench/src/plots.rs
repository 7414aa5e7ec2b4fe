//! PNG plots of a sweep (plotters, drawn into a buffer and saved with
//! `image`): error against time with its Pareto frontier per scene, time
//! against radius with and without the pyramid, time against resolution with
//! the copy floor, and per-pass stacked bars.
//!
//! Text needs a TrueType font: `SAO_PLOT_FONT`, or DejaVu Sans / Liberation
//! Sans from the system (`apt-get install -y fonts-dejavu-core`).

use crate::results::{
    CaseResult, Report, frontier, label, on_frontier, pass_order, rmse, short, stem, time,
};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const SIZE: (u32, u32) = (900, 560);
const FONTS: [&str; 3] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
];

type Plot = Result<PathBuf, String>;

/// Registers the plot font (as "sans-serif") once; the error says how to
/// get one. Every plot of the harness calls it before drawing text.
pub fn font() -> Result<(), String> {
    static FONT: OnceLock<Result<(), String>> = OnceLock::new();
    FONT.get_or_init(|| {
        let candidates: Vec<String> = std::env::var("SAO_PLOT_FONT")
            .into_iter()
            .chain(FONTS.iter().map(|s| s.to_string()))
            .collect();
        let bytes = candidates
            .iter()
            .find_map(|p| std::fs::read(p).ok())
            .ok_or_else(|| {
                format!(
                    "no TrueType font for plot text (tried {}): set SAO_PLOT_FONT or `apt-get install -y fonts-dejavu-core`",
                    candidates.join(", ")
                )
            })?;
        plotters::style::register_font("sans-serif", FontStyle::Normal, Box::leak(bytes.into()))
            .map_err(|_| "the plot font could not be parsed".to_string())
    })
    .clone()
}

/// Every plot the report has data for; one entry per plot, written or why not.
pub fn write_plots(report: &Report, dir: &Path) -> Vec<Plot> {
    if let Err(e) = font() {
        return vec![Err(e)];
    }
    let mut out = Vec::new();
    for scene in &report.config.scenes {
        let cases: Vec<&CaseResult> = report
            .cases
            .iter()
            .filter(|c| {
                c.error.is_none()
                    && c.timing.is_some()
                    && on_frontier("frontier", c)
                    && &c.case.scene == scene
            })
            .collect();
        if !cases.is_empty() {
            let name = format!("frontier_{}.png", stem(scene));
            out.push(draw(dir, &name, |root| {
                frontier_plot(root, scene, &cases, &report.adapter)
            }));
        }
    }
    if ok(report, "radius").next().is_some() {
        out.push(draw(dir, "radius.png", |root| radius_plot(root, report)));
    }
    if ok(report, "resolution").next().is_some() {
        out.push(draw(dir, "resolution.png", |root| {
            resolution_plot(root, report)
        }));
    }
    if let Some(first) = report.config.scenes.first() {
        let bars: Vec<&CaseResult> = ok(report, "frontier")
            .filter(|c| {
                &c.case.scene == first
                    && c.case.blur
                    && c.case.resolution == sao::Resolution::Full
                    && [3, 11, 64].contains(&c.case.samples)
            })
            .chain(ok(report, "resolution"))
            .collect();
        if !bars.is_empty() {
            out.push(draw(dir, "passes.png", |root| {
                passes_plot(root, &bars, &report.adapter)
            }));
        }
    }
    out
}

fn ok<'a>(report: &'a Report, group: &'a str) -> impl Iterator<Item = &'a CaseResult> + 'a {
    report
        .cases
        .iter()
        .filter(move |c| c.case.group == group && c.timing.is_some())
}

type Root<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;
type DrawResult = Result<(), Box<dyn std::error::Error>>;

fn draw(dir: &Path, name: &str, f: impl FnOnce(&Root) -> DrawResult) -> Plot {
    let mut buf = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        f(&root).map_err(|e| format!("{name}: {e}"))?;
        root.present().map_err(|e| e.to_string())?;
    }
    let path = dir.join(name);
    image::RgbImage::from_raw(SIZE.0, SIZE.1, buf)
        .ok_or("plot buffer size")?
        .save(&path)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path)
}

/// Range of `values` padded by 10%, never empty.
fn range(values: impl Iterator<Item = f64>, from_zero: bool) -> std::ops::Range<f64> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return 0.0..1.0;
    }
    let lo = if from_zero { 0.0 } else { lo };
    let pad = ((hi - lo) * 0.1).max(1e-6);
    (lo - if from_zero { 0.0 } else { pad }).max(0.0)..hi + pad
}

fn frontier_plot(root: &Root, scene: &str, cases: &[&CaseResult], adapter: &str) -> DrawResult {
    let x = range(cases.iter().map(|c| time(c)), true);
    let y = range(cases.iter().map(|c| rmse(c)), true);
    let mut chart = frame(
        root,
        format!(
            "{}: error vs time ({})",
            short(scene),
            adapter_short(adapter)
        ),
        40,
    )
    .build_cartesian_2d(x, y)?;
    chart
        .configure_mesh()
        .x_desc("whole node, ms (median)")
        .y_desc("RMSE vs ray-traced truth (reference falloff)")
        .draw()?;
    use sao::Estimator as E;
    use sao::Resolution as R;
    let orange = RGBColor(230, 130, 0);
    let series = [
        ("full res, blur on", true, R::Full, E::Reference, BLUE),
        ("full res, blur off", false, R::Full, E::Reference, RED),
        ("half res", true, R::Half, E::Reference, GREEN),
        ("quarter res", true, R::Quarter, E::Reference, MAGENTA),
        (
            "horizon estimator, blur on",
            true,
            R::Full,
            E::Horizon,
            orange,
        ),
    ];
    for (name, blur, resolution, estimator, color) in series {
        let pts: Vec<(f64, f64, String)> = cases
            .iter()
            .filter(|c| {
                c.case.blur == blur
                    && c.case.resolution == resolution
                    && c.case.estimator == estimator
            })
            .map(|c| (time(c), rmse(c), format!("s={}", c.case.samples)))
            .collect();
        chart
            .draw_series(
                pts.iter()
                    .map(|(x, y, _)| Circle::new((*x, *y), 4, color.filled())),
            )?
            .label(name)
            .legend(move |(x, y)| Circle::new((x, y), 4, color.filled()));
        chart.draw_series(pts.iter().map(|(x, y, s)| {
            Text::new(
                s.clone(),
                (*x, *y),
                ("sans-serif", 12).into_font().color(&color),
            )
        }))?;
    }
    let front: Vec<(f64, f64)> = frontier(cases.iter().copied())
        .iter()
        .map(|c| (time(c), rmse(c)))
        .collect();
    chart
        .draw_series(LineSeries::new(front, BLACK.stroke_width(1)))?
        .label("Pareto frontier")
        .legend(|(x, y)| PathElement::new([(x - 10, y), (x + 10, y)], BLACK));
    legend(&mut chart)?;
    Ok(())
}

fn radius_plot(root: &Root, report: &Report) -> DrawResult {
    let cases: Vec<&CaseResult> = ok(report, "radius").collect();
    let x = range(
        cases
            .iter()
            .filter_map(|c| c.case.radius_px)
            .map(|p| f64::from(p).log2()),
        false,
    );
    let y = range(cases.iter().map(|c| time(c)), true);
    let (w, h) = report.config.timing_size;
    let mut chart = frame(
        root,
        format!(
            "time vs radius, {w}x{h}, s = 11 ({})",
            adapter_short(&report.adapter)
        ),
        40,
    )
    .build_cartesian_2d(x, y)?;
    chart
        .configure_mesh()
        .x_desc("disk radius, pixels (log2 scale)")
        .x_label_formatter(&|v| format!("{:.0}", v.exp2()))
        .y_desc("whole node, ms (median)")
        .draw()?;
    for (pyramid, color, name) in [
        (true, BLUE, "mip pyramid (SAO)"),
        (false, RED, "naive: every tap from mip 0"),
    ] {
        let mut pts: Vec<(f64, f64)> = cases
            .iter()
            .filter(|c| c.case.pyramid == pyramid)
            .filter_map(|c| Some((f64::from(c.case.radius_px?).log2(), time(c))))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        line_with_points(&mut chart, &pts, color, name)?;
    }
    legend(&mut chart)?;
    Ok(())
}

fn resolution_plot(root: &Root, report: &Report) -> DrawResult {
    let mut cases: Vec<&CaseResult> = ok(report, "resolution").collect();
    let mp = |c: &CaseResult| f64::from(c.case.width * c.case.height) * 1e-6;
    cases.sort_by(|a, b| mp(a).total_cmp(&mp(b)));
    let x = range(cases.iter().map(|c| mp(c)), true);
    let y = range(cases.iter().map(|c| time(c)), true);
    let mut chart = frame(
        root,
        format!(
            "time vs resolution, s = 11 ({})",
            adapter_short(&report.adapter)
        ),
        40,
    )
    .build_cartesian_2d(x, y)?;
    chart
        .configure_mesh()
        .x_desc("megapixels")
        .y_desc("ms (median)")
        .draw()?;
    type Series = (&'static str, RGBColor, fn(&CaseResult) -> f64);
    let series: [Series; 2] = [
        ("whole SAO node", BLUE, time),
        ("copy floor (R32Float)", BLACK, |c| {
            c.timing.as_ref().map_or(f64::NAN, |t| t.floor_ms)
        }),
    ];
    for (name, color, f) in series {
        let pts: Vec<(f64, f64)> = cases.iter().map(|c| (mp(c), f(c))).collect();
        line_with_points(&mut chart, &pts, color, name)?;
    }
    legend(&mut chart)?;
    Ok(())
}

fn passes_plot(root: &Root, cases: &[&CaseResult], adapter: &str) -> DrawResult {
    let order = pass_order();
    let colors = [BLUE, GREEN, RED, MAGENTA, CYAN];
    let total = |c: &CaseResult| {
        c.timing
            .as_ref()
            .map_or(0.0, |t| t.passes.iter().map(|p| p.ms).sum::<f64>())
    };
    let y = range(cases.iter().map(|c| total(c)), true);
    let n = cases.len();
    let mut chart = frame(
        root,
        format!("per-pass time ({})", adapter_short(adapter)),
        70,
    )
    .build_cartesian_2d((0..n).into_segmented(), y)?;
    let names: Vec<String> = cases
        .iter()
        .map(|c| format!("{} {}x{}", label(c), c.case.width, c.case.height))
        .collect();
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(n)
        .x_label_formatter(&|v| match v {
            SegmentValue::CenterOf(i) => names.get(*i).cloned().unwrap_or_default(),
            _ => String::new(),
        })
        .x_label_style(("sans-serif", 11))
        .y_desc("ms (median per pass)")
        .draw()?;
    for (k, pass) in order.iter().enumerate() {
        let color = colors[k % colors.len()];
        let bars = cases.iter().enumerate().filter_map(|(i, c)| {
            let t = c.timing.as_ref()?;
            let below: f64 = t
                .passes
                .iter()
                .filter(|p| order.iter().position(|o| o == &p.pass) < Some(k))
                .map(|p| p.ms)
                .sum();
            let ms = t.passes.iter().find(|p| p.pass == *pass)?.ms;
            Some(Rectangle::new(
                [
                    (SegmentValue::Exact(i), below),
                    (SegmentValue::Exact(i + 1), below + ms),
                ],
                color.mix(0.7).filled(),
            ))
        });
        chart
            .draw_series(bars)?
            .label(*pass)
            .legend(move |(x, y)| Rectangle::new([(x - 6, y - 6), (x + 6, y + 6)], color.filled()));
    }
    legend(&mut chart)?;
    Ok(())
}

/// The frame every plot shares: its caption, margins and axis label areas.
fn frame<'a, 'c>(
    root: &'a Root<'c>,
    caption: String,
    x_label_area: u32,
) -> ChartBuilder<'a, 'static, BitMapBackend<'c>> {
    let mut builder = ChartBuilder::on(root);
    builder
        .caption(caption, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(x_label_area)
        .y_label_area_size(60);
    builder
}

/// A named line through `pts` with a dot on each point.
fn line_with_points(
    chart: &mut ChartContext<'_, BitMapBackend<'_>, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    pts: &[(f64, f64)],
    color: RGBColor,
    name: &str,
) -> DrawResult {
    chart
        .draw_series(LineSeries::new(pts.to_vec(), color.stroke_width(2)))?
        .label(name)
        .legend(move |(x, y)| PathElement::new([(x - 10, y), (x + 10, y)], color));
    chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, color.filled())))?;
    Ok(())
}

/// Draws the series legend, boxed, on white.
fn legend<'a, 'c: 'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, BitMapBackend<'c>, CT>,
) -> DrawResult {
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE)
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// The adapter's name without the backend details.
fn adapter_short(adapter: &str) -> &str {
    adapter.split(" (").next().unwrap_or(adapter)
}
