//! The right panel: view mode, every SAO setting (with units, valid range and
//! a tooltip; presets; reset), and the live timings.

use crate::app::ViewerApp;
use crate::egui;
use crate::render::ViewMode;
use crate::vertex_ao::{AoMethod, ONE_PASS_ABOVE_VERTICES, VertexAoStatus};
use sao::{Estimator, Quality, Resolution, SaoSettings};
use sao_scene::effects::{AoEffect, Effects, Environment, EnvironmentEffect};

pub(super) fn show(app: &mut ViewerApp, ui: &mut egui::Ui) {
    egui::CollapsingHeader::new("View")
        .default_open(true)
        .show(ui, |ui| view_options(app, ui));
    egui::CollapsingHeader::new("Scene effects")
        .default_open(true)
        .show(ui, |ui| scene_effects(app, ui));
    egui::CollapsingHeader::new("SAO settings")
        .default_open(true)
        .show(ui, |ui| {
            budget(app, ui);
            sao_settings(app, ui);
        });
    egui::CollapsingHeader::new("Timings").default_open(true).show(ui, |ui| {
        ui.label(format!("Adapter: {}", app.adapter));
        ui.checkbox(&mut app.options.continuous, "Render continuously")
            .on_hover_text("Render every frame to keep the timings live; otherwise the view renders only when something changes.");
        app.timings.ui(ui);
    });
}

fn view_options(app: &mut ViewerApp, ui: &mut egui::Ui) {
    ao_method(app, ui);
    let o = &mut app.options;
    // Wrapped rows, so the AO method row above costs no height.
    ui.horizontal_wrapped(|ui| {
        for mode in ViewMode::ALL {
            ui.selectable_value(&mut o.mode, mode, mode.label());
        }
    });
    if o.mode == ViewMode::Split {
        ui.add(egui::Slider::new(&mut o.split, 0.0..=1.0).text("divider"))
            .on_hover_text("Or drag the divider in the view");
    }
    if o.mode == ViewMode::Mip {
        ui.add(egui::Slider::new(&mut o.mip, 0..=12).text("mip level"))
            .on_hover_text(
                "Level of the node's camera-space z pyramid (clamped to the levels built)",
            );
    }
    ui.checkbox(&mut o.prepass_normals, "Normals from the prepass")
        .on_hover_text("Feed the prepass's view-space normals to the node; off: the node reconstructs them from depth (the paper's setting)");
    let cost = match app.layer_ms {
        [Some(without), Some(with)] => format!(" (frame {with:.0} ms, without {without:.0} ms)"),
        [_, Some(with)] => format!(" (frame {with:.0} ms)"),
        [Some(without), None] => format!(" (frame without: {without:.0} ms)"),
        [None, None] => String::new(),
    };
    let o = &mut app.options;
    ui.checkbox(&mut o.second_layer, format!("Second depth layer{cost}"))
        .on_hover_text("Render the surfaces behind the visible ones (a depth peel at the SAO separation) and let SAO count them: organs inside organs, the far side of objects. Costs a second geometry pass and a second set of taps; the frame times with and without are the last measured");
    ui.add(egui::Slider::new(&mut o.render_scale, 0.25..=1.0).text("render scale"))
        .on_hover_text("Render resolution relative to the view's size in pixels; lower is faster on software adapters");
}

/// SAO, vertex AO or both for this scene (one row), and, once a vertex-AO
/// method is chosen, where its computation stands.
fn ao_method(app: &mut ViewerApp, ui: &mut egui::Ui) {
    let vertices: usize = app.scene.objects.iter().map(|o| o.positions.len()).sum();
    let one_pass = if vertices > ONE_PASS_ABOVE_VERTICES {
        format!(
            " This scene has {vertices} vertices (over {ONE_PASS_ABOVE_VERTICES}): 1 pass instead of the mean of 2, about half the time, somewhat darker."
        )
    } else {
        String::new()
    };
    ui.horizontal_wrapped(|ui| {
        ui.label("AO:");
        for method in AoMethod::ALL {
            let tip = match method {
                AoMethod::Sao => "Screen-space SAO, every frame (the SAO settings below)".to_string(),
                AoMethod::Vertex => format!(
                    "Per-vertex disk AO (Bunnell): computed once per scene on the CPU in the background (SAO meanwhile), then free per frame; sees geometry hidden from the depth buffer.{one_pass}"
                ),
                AoMethod::Both => "SAO visibility times vertex AO accessibility".to_string(),
            };
            ui.selectable_value(&mut app.ao_method, method, method.label())
                .on_hover_text(tip);
        }
    });
    if !app.ao_method.needs_vertex_ao() {
        return;
    }
    let passes = |n: u32| if n == 1 { "1 pass" } else { "2 passes" };
    match app.vertex_ao_status() {
        VertexAoStatus::NotComputed => {
            ui.horizontal_wrapped(|ui| {
                ui.spinner();
                ui.label(if app.vertex_ao_busy() {
                    "waiting for the previous scene's vertex AO; SAO meanwhile"
                } else {
                    "starting vertex AO…"
                });
            });
        }
        VertexAoStatus::Computing {
            started,
            vertices,
            passes: n,
        } => {
            ui.horizontal_wrapped(|ui| {
                ui.spinner();
                ui.label(format!(
                    "computing vertex AO… {:.0} s; SAO meanwhile",
                    started.elapsed().as_secs_f64()
                ))
                .on_hover_text(format!("{vertices} vertices, {}.{one_pass}", passes(n)));
            });
        }
        VertexAoStatus::Ready(ao) => {
            ui.weak(format!(
                "vertex AO: {} vertices, {}, {:.2} s",
                ao.vertices,
                passes(ao.passes),
                ao.elapsed.as_secs_f64()
            ))
            .on_hover_text(format!(
                "Computed once on the CPU for this scene.{one_pass}"
            ));
        }
        VertexAoStatus::Failed(e) => {
            ui.colored_label(
                ui.visuals().error_fg_color,
                "no vertex AO (see the error above); SAO shown",
            )
            .on_hover_text(e);
        }
    }
}

/// The scene's declared effects and the user's override of them (what the
/// "Scene effects" view renders through the render graph).
fn scene_effects(app: &mut ViewerApp, ui: &mut egui::Ui) {
    let declared = app.effects.declared;
    ui.label(format!("Declared by {}:", app.effects.origin));
    ui.weak(describe(&declared));
    let scene_radius = app.scene.ao_radius;
    let e = &mut app.effects.current;
    let mut ao = e.ao.is_some();
    if ui
        .checkbox(&mut ao, "AO (SAO)")
        .on_hover_text("Off: the graph culls the SAO node; none of its passes run")
        .changed()
    {
        e.ao = ao.then_some(AoEffect {
            radius: app.settings.radius,
            bent_normals: false,
        });
    }
    if let Some(a) = &mut e.ao {
        ui.checkbox(&mut a.bent_normals, "bent normals")
            .on_hover_text("Computed only when environment lighting reads them (the cone axis)");
        // The radius slider below is the AO radius.
        a.radius = app.settings.radius;
    }
    let mut env_on = e.environment.is_some();
    if ui
        .checkbox(&mut env_on, "environment lighting")
        .on_hover_text("SH environment in a cone around the bent normal whose width follows the visibility; off: the plain sun + ambient shading")
        .changed()
    {
        e.environment = env_on.then_some(EnvironmentEffect {
            environment: Environment::Sky,
            intensity: 1.0,
        });
    }
    if let Some(env) = &mut e.environment {
        egui::ComboBox::from_label("environment")
            .selected_text(env.environment.name())
            .show_ui(ui, |ui| {
                for choice in Environment::ALL {
                    ui.selectable_value(&mut env.environment, choice, choice.name());
                }
            });
        ui.add(egui::Slider::new(&mut env.intensity, 0.0..=4.0).text("intensity"))
            .on_hover_text("Multiplies the environment's radiance; 0..=100 in files");
    }
    ui.horizontal(|ui| {
        if ui
            .button("Reset to the scene's")
            .on_hover_text("Drop the overrides made here")
            .clicked()
        {
            app.effects.current = declared;
            app.settings.radius = declared.ao.map_or(scene_radius, |a| a.radius);
        }
        if ui
            .button("Show")
            .on_hover_text("Switch the view to the scene's effects through the render graph")
            .clicked()
        {
            app.options.mode = ViewMode::SceneEffects;
        }
    });
    if app.options.mode == ViewMode::SceneEffects {
        // Shown while the view is on, where it matters (it costs the panel
        // a few lines).
        ui.weak("Colours, opacity and clipping apply here; nodes drawn as AO only are shaded, and vertex AO is not used (the graph's AO is SAO).")
            .on_hover_text("See-through nodes are left out of the graph (and its AO) and drawn over its picture; the planes cut the scene's triangles for the graph");
    }
}

fn describe(e: &Effects) -> String {
    let ao = e.ao.map_or("no AO".to_string(), |a| {
        format!(
            "AO r = {:.3}{}",
            a.radius,
            if a.bent_normals {
                " + bent normals"
            } else {
                ""
            }
        )
    });
    let env = e
        .environment
        .map_or("no environment lighting".to_string(), |v| {
            format!(
                "environment `{}` x {:.2}",
                v.environment.name(),
                v.intensity
            )
        });
    format!("{ao}; {env}")
}

/// Budget mode: a time budget instead of fixed resolution and samples.
fn budget(app: &mut ViewerApp, ui: &mut egui::Ui) {
    let mut on = app.budget.is_some();
    ui.horizontal(|ui| {
        ui.checkbox(&mut on, "time budget").on_hover_text(
            "Choose resolution and sample count each frame to stay under the budget, from measured times (GPU timestamps, or the render's wall time where they disagree). Renders continuously.",
        );
        let mut ms = app.budget_ms;
        ui.add_enabled(
            on,
            egui::DragValue::new(&mut ms)
                .range(0.01..=10_000.0)
                .speed(1.0)
                .suffix(" ms"),
        )
        .on_hover_text("Milliseconds per frame; >= 0.01");
        if (on != app.budget.is_some() || ms != app.budget_ms)
            && let Err(e) = app.set_budget(on.then_some(ms))
        {
            app.error = Some(e);
        }
    });
    if let Some(b) = &app.budget {
        let r = b.rung();
        let measured = b
            .measured_ms()
            .map_or_else(|| "measuring".to_string(), |ms| format!("{ms:.1} ms"));
        ui.label(format!(
            "budget picks: {:?} resolution, s = {}, blur {} ({measured})",
            r.resolution,
            r.samples,
            if r.blur { "on" } else { "off" }
        ));
    }
}

/// A slider row with a tooltip naming the unit and valid range.
fn slider<N: egui::emath::Numeric>(
    ui: &mut egui::Ui,
    value: &mut N,
    range: std::ops::RangeInclusive<N>,
    text: &str,
    help: &str,
    log: bool,
) -> egui::Response {
    ui.add(egui::Slider::new(value, range).text(text).logarithmic(log))
        .on_hover_text(help)
}

fn sao_settings(app: &mut ViewerApp, ui: &mut egui::Ui) {
    let scene_radius = app.scene.ao_radius;
    let s = &mut app.settings;
    ui.horizontal(|ui| {
        let current = s.quality();
        egui::ComboBox::from_label("preset")
            .selected_text(format!("{current:?}"))
            .show_ui(ui, |ui| {
                for q in [
                    Quality::Low,
                    Quality::Medium,
                    Quality::High,
                    Quality::Ultra,
                    Quality::Authors,
                ] {
                    if ui
                        .selectable_label(current == q, format!("{q:?}"))
                        .clicked()
                    {
                        *s = SaoSettings {
                            radius: s.radius,
                            ..SaoSettings::preset(q)
                        };
                    }
                }
            });
        if ui
            .button("Reset to defaults")
            .on_hover_text("The Medium preset and the scene's suggested radius")
            .clicked()
        {
            *s = SaoSettings {
                radius: scene_radius,
                ..SaoSettings::default()
            };
        }
    });
    let r = scene_radius.max(1e-6);
    slider(
        ui,
        &mut s.radius,
        r * 0.01..=r * 100.0,
        "radius r (world units)",
        &format!(
            "World-space sampling radius, in the scene's units (scene suggestion {r:.3}); > 0"
        ),
        true,
    );
    let budgeted = app.budget.is_some();
    ui.add_enabled_ui(!budgeted, |ui| {
        ui.horizontal(|ui| {
            ui.label("resolution");
            for (r, name, help) in [
                (Resolution::Full, "full", "Sample every pixel"),
                (
                    Resolution::Half,
                    "half",
                    "Sample and blur at half resolution, then a depth-aware upsample",
                ),
                (
                    Resolution::Quarter,
                    "quarter",
                    "Sample and blur at quarter resolution, then a depth-aware upsample",
                ),
            ] {
                ui.selectable_value(&mut s.resolution, r, name)
                    .on_hover_text(help);
            }
        });
        slider(
            ui,
            &mut s.samples,
            1..=99,
            "samples s (taps)",
            "Taps per pixel; 1..=99",
            false,
        );
    });
    let mut auto_turns = s.spiral_turns.is_none();
    ui.horizontal(|ui| {
        ui.checkbox(&mut auto_turns, "auto turns")
            .on_hover_text("Use the minimum-discrepancy spiral turns for this tap count");
        let mut t = s.turns();
        let changed = ui
            .add_enabled(
                !auto_turns,
                egui::Slider::new(&mut t, 1..=100).text("spiral turns τ"),
            )
            .on_hover_text("Turns of the tap spiral; 1..=1000 (slider to 100)")
            .changed();
        s.spiral_turns = if auto_turns {
            None
        } else if changed {
            Some(t)
        } else {
            Some(s.spiral_turns.unwrap_or(t))
        };
    });
    slider(
        ui,
        &mut s.intensity,
        0.0..=10.0,
        "intensity σ (×)",
        "Scales the obscurance sum; dimensionless, 0..=100 (slider to 10)",
        false,
    );
    slider(
        ui,
        &mut s.bias,
        0.0..=0.5,
        "bias β (× r)",
        "Against self-occlusion; reference estimator: in units of r, paper estimator: times view depth; 0..1 (slider to 0.5)",
        false,
    );
    slider(
        ui,
        &mut s.contrast,
        0.1..=10.0,
        "contrast k (exponent)",
        "Exponent on visibility; 0.1..=10",
        true,
    );
    ui.horizontal(|ui| {
        let mut finite = s.thickness.is_some();
        ui.checkbox(&mut finite, "thin surfaces")
            .on_hover_text("Off: every depth sample is infinitely thick (the authors' estimator)");
        let mut t = s.thickness.unwrap_or(0.2);
        ui.add_enabled(
            finite,
            egui::Slider::new(&mut t, 0.01..=1.0)
                .logarithmic(true)
                .text("thickness t (× r)"),
        )
        .on_hover_text(
            "A tap more than t r in front of the receiver counts less, nothing from 2 t r; 0.01..=1000 (slider to 1)",
        );
        s.thickness = finite.then_some(t);
    });
    slider(
        ui,
        &mut s.epsilon,
        1e-6..=1.0,
        "epsilon ε (× r²)",
        "Added to the tap distance² in the denominator, as a fraction of r²; 1e-6..=1",
        true,
    );
    slider(
        ui,
        &mut s.log2_q,
        3..=5,
        "log2 q (mip switch)",
        "Taps at screen distance h read mip floor(log2 h) - log2 q; 3..=5",
        false,
    );
    slider(
        ui,
        &mut s.max_mip_level,
        0..=12,
        "max mip level",
        "Highest z-pyramid level; 0..=12",
        false,
    );
    ui.checkbox(&mut s.mip_pyramid, "mip pyramid")
        .on_hover_text(
            "Read distant taps from the z pyramid (the point of SAO); off: every tap reads mip 0",
        );
    ui.horizontal(|ui| {
        ui.label("estimator");
        ui.selectable_value(&mut s.estimator, Estimator::Reference, "reference")
            .on_hover_text("The authors' shader: (r² - v·v)³ falloff, bounded at r");
        ui.selectable_value(&mut s.estimator, Estimator::Paper, "paper")
            .on_hover_text("The paper's equation, no falloff");
        ui.selectable_value(&mut s.estimator, Estimator::Horizon, "horizon")
            .on_hover_text(
                "Cosine-weighted visible arc per slice (GTAO-style), with the reference falloff",
            );
    });
    let mut temporal = s.temporal.is_some();
    if ui
        .checkbox(&mut temporal, "temporal")
        .on_hover_text(
            "Accumulate frames: a still view converges (up to 32 frames, then an exponential \
             average); camera moves reproject the history, uncovered surfaces start afresh",
        )
        .changed()
    {
        s.temporal = temporal.then_some(32);
    }
    let two_layers = app.options.second_layer;
    ui.add_enabled_ui(two_layers, |ui| {
        slider(
            ui,
            &mut s.layer_separation,
            0.01..=2.0,
            "layer separation (r)",
            "The second depth layer holds the nearest surface at least this far (in units of r) behind the first",
            true,
        );
        ui.horizontal(|ui| {
            ui.label("layers combine");
            ui.selectable_value(&mut s.layer_combine, sao::LayerCombine::Sum, "sum")
                .on_hover_text("Each tap adds its visible and its hidden occluder");
            ui.selectable_value(&mut s.layer_combine, sao::LayerCombine::Max, "max")
                .on_hover_text("Each tap counts the larger of the two");
        });
    });
    ui.checkbox(&mut s.blur, "bilateral blur")
        .on_hover_text("Run the two reconstruction passes");
    ui.add_enabled_ui(s.blur, |ui| {
        slider(
            ui,
            &mut s.blur_radius,
            1..=15,
            "blur radius R (taps)",
            "Taps each side of the centre; 1..=15",
            false,
        );
        slider(
            ui,
            &mut s.blur_stride,
            1..=8,
            "blur stride (px)",
            "Pixels between taps; 1..=8, R × stride ≤ 64",
            false,
        );
        slider(
            ui,
            &mut s.edge_sharpness,
            0.0..=20.0,
            "edge sharpness (×)",
            "How strongly the blur stops at depth edges; 0 ignores depth; 0..=100 (slider to 20)",
            false,
        );
    });
    while s.blur_radius * s.blur_stride > 64 && s.blur_stride > 1 {
        s.blur_stride -= 1;
    }
}
