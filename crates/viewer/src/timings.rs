//! A rolling history of frame measurements: the node's per-pass GPU
//! timestamps, the wall-clock render time and the frame interval, with the
//! table and plot that show them.

use crate::effects::GraphFrame;
use crate::egui;
use crate::render::FrameStats;
use sao::SaoPass;
use std::collections::VecDeque;

/// Frames kept for the plot and the means.
pub const HISTORY: usize = 240;

/// One rendered frame.
#[derive(Clone, Debug, Default)]
pub struct Sample {
    /// Milliseconds since the previous rendered frame started (wall clock).
    pub interval_ms: Option<f64>,
    /// Wall-clock render time (record, submit, GPU done), milliseconds.
    pub render_ms: f64,
    /// GPU timestamp per pass that ran, milliseconds.
    pub passes: Vec<(SaoPass, f64)>,
    /// In the effects view: what the render graph recorded and culled.
    pub graph: Option<GraphFrame>,
}

/// The rolling history.
#[derive(Clone, Debug, Default)]
pub struct Timings {
    samples: VecDeque<Sample>,
    frames: u64,
}

impl Timings {
    /// Adds a frame.
    pub fn push(&mut self, stats: &FrameStats, interval_ms: Option<f64>) {
        if self.samples.len() == HISTORY {
            self.samples.pop_front();
        }
        self.samples.push_back(Sample {
            interval_ms,
            render_ms: stats.wall_ms,
            passes: stats
                .passes
                .as_ref()
                .map(|t| t.passes.clone())
                .unwrap_or_default(),
            graph: stats.graph.clone(),
        });
        self.frames += 1;
    }

    /// Frames rendered since start.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// The newest sample.
    pub fn last(&self) -> Option<&Sample> {
        self.samples.back()
    }

    /// Median of the frame intervals of the newest `n` samples.
    pub fn median_interval_ms(&self, n: usize) -> Option<f64> {
        median(
            self.samples
                .iter()
                .rev()
                .take(n)
                .filter_map(|s| s.interval_ms),
        )
    }

    /// Median render time of the newest `n` samples.
    pub fn median_render_ms(&self, n: usize) -> Option<f64> {
        median(self.samples.iter().rev().take(n).map(|s| s.render_ms))
    }

    fn pass_mean(&self, pass: SaoPass) -> Option<f64> {
        let v: Vec<f64> = self
            .samples
            .iter()
            .filter_map(|s| s.passes.iter().find(|p| p.0 == pass).map(|p| p.1))
            .collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    }

    /// The passes the render graph recorded in the last effects-view frame
    /// (node, pass, GPU ms when timed) and the nodes it culled.
    fn graph_ui(graph: &GraphFrame, ui: &mut egui::Ui) {
        egui::Grid::new("graph passes")
            .striped(true)
            .show(ui, |ui| {
                ui.strong("render graph: node");
                ui.strong("pass that ran");
                ui.strong("GPU ms");
                ui.end_row();
                for p in &graph.passes {
                    ui.label(p.node);
                    ui.label(&p.pass);
                    ui.label(p.ms.map_or("—".into(), |m| format!("{m:.3}")));
                    ui.end_row();
                }
            });
        let culled = if graph.culled.is_empty() {
            "none".to_string()
        } else {
            graph.culled.join(", ")
        };
        ui.label(format!("culled (not recorded): {culled}"))
            .on_hover_text("Nodes whose outputs nothing the scene's effects need reads: never prepared, no textures allocated.");
    }

    /// The table and the rolling plot.
    pub fn ui(&self, ui: &mut egui::Ui) {
        let last = self.last();
        if let Some(graph) = last.and_then(|s| s.graph.as_ref()) {
            Self::graph_ui(graph, ui);
            ui.separator();
        }
        egui::Grid::new("timings table").striped(true).show(ui, |ui| {
            ui.strong("GPU timestamps");
            ui.strong("last ms");
            ui.strong("mean ms");
            ui.end_row();
            for pass in SaoPass::ALL {
                ui.label(pass.label());
                match last.and_then(|s| s.passes.iter().find(|p| p.0 == pass)) {
                    Some(p) => ui.label(format!("{:.3}", p.1)),
                    None => ui.weak("—"),
                };
                ui.label(self.pass_mean(pass).map_or("—".into(), |m| format!("{m:.3}")));
                ui.end_row();
            }
            let total: Option<f64> = last.map(|s| s.passes.iter().map(|p| p.1).sum());
            ui.label("SAO total (GPU)");
            ui.label(total.map_or("—".into(), |t| format!("{t:.3}")));
            ui.label("");
            ui.end_row();
            ui.strong("wall clock (CPU)");
            ui.end_row();
            ui.label("render, submit to GPU done")
                .on_hover_text("Prepass + SAO + composite, measured with the CPU clock around the blocking wait.");
            ui.label(last.map_or("—".into(), |s| format!("{:.2}", s.render_ms)));
            ui.label(self.median_render_ms(HISTORY).map_or("—".into(), |m| format!("{m:.2} med")));
            ui.end_row();
            ui.label("frame interval")
                .on_hover_text("Time between the starts of two rendered frames (includes egui and presenting). Only meaningful while rendering continuously.");
            ui.label(last.and_then(|s| s.interval_ms).map_or("—".into(), |m| format!("{m:.2}")));
            ui.label(self.median_interval_ms(HISTORY).map_or("—".into(), |m| format!("{m:.2} med")));
            ui.end_row();
        });
        ui.small("GPU timestamps come from the node's timestamp queries; software adapters such as lavapipe report compute-pass times unreliably, so trust the wall-clock rows there.");
        self.plot(ui);
    }

    fn plot(&self, ui: &mut egui::Ui) {
        use egui_plot::{Legend, Line, Plot, PlotPoints};
        let first = self.frames.saturating_sub(self.samples.len() as u64) as f64;
        let series = |f: &dyn Fn(&Sample) -> Option<f64>| -> PlotPoints<'static> {
            self.samples
                .iter()
                .enumerate()
                .filter_map(|(i, s)| f(s).map(|v| [first + i as f64, v]))
                .collect()
        };
        Plot::new("timings plot")
            .height(160.0)
            .legend(Legend::default())
            .x_axis_label("frame")
            .y_axis_label("ms")
            .include_y(0.0)
            .allow_scroll(false)
            .show(ui, |plot| {
                for pass in SaoPass::ALL {
                    let points = series(&|s| s.passes.iter().find(|p| p.0 == pass).map(|p| p.1));
                    plot.line(Line::new(pass.label().trim_start_matches("sao "), points));
                }
                plot.line(Line::new("render (wall)", series(&|s| Some(s.render_ms))));
                plot.line(Line::new(
                    "frame interval (wall)",
                    series(&|s| s.interval_ms),
                ));
            });
    }
}

fn median(values: impl Iterator<Item = f64>) -> Option<f64> {
    let mut v: Vec<f64> = values.collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[v.len() / 2])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn history_is_bounded_and_median_is_the_middle() {
        let mut t = Timings::default();
        for i in 0..(HISTORY + 10) {
            let stats = FrameStats {
                wall_ms: i as f64,
                ..Default::default()
            };
            t.push(&stats, Some(i as f64));
        }
        assert_eq!(t.frames(), (HISTORY + 10) as u64);
        assert_eq!(t.median_interval_ms(3), Some((HISTORY + 8) as f64));
        assert_eq!(t.samples.len(), HISTORY);
    }
}
