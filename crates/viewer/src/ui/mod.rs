//! The viewer's panels: toolbar and error bar (top), status line (bottom),
//! scene tree (left), view options, SAO settings and timings (right), and
//! the rendered view (centre).

mod scene_panel;
mod settings_panel;
mod view;

use crate::app::ViewerApp;
use crate::camera::CameraMode;
use crate::egui;

/// The scene panel's width when the viewer starts, points.
pub const SCENE_PANEL_DEFAULT: f32 = 300.0;
/// The narrowest the scene panel can be dragged, points.
pub const SCENE_PANEL_MIN: f32 = 240.0;
/// The widest the scene panel can be dragged in any window, points.
pub const SCENE_PANEL_MAX: f32 = 560.0;

/// The widest the scene panel can be dragged in a window `window` points
/// wide: [`SCENE_PANEL_MAX`], or 40% of the window where that is less (never
/// under [`SCENE_PANEL_MIN`]).
pub fn scene_panel_max(window: f32) -> f32 {
    (0.4 * window).clamp(SCENE_PANEL_MIN, SCENE_PANEL_MAX)
}

/// Lays out every panel into `ui`.
pub(crate) fn panels(app: &mut ViewerApp, ui: &mut egui::Ui) {
    // Panels paint no fill of their own: the window is cleared to the same
    // colour (`PANEL_CLEAR`), and a CPU rasterizer pays for every painted
    // pixel (on llvmpipe the fills cost as much as the view image).
    let frame = egui::Frame::side_top_panel(ui.style()).fill(egui::Color32::TRANSPARENT);
    egui::Panel::top("toolbar")
        .frame(frame)
        .show(ui, |ui| toolbar(app, ui));
    egui::Panel::bottom("status")
        .frame(frame)
        .show(ui, |ui| status(app, ui));
    // Resizable by dragging its edge, within SCENE_PANEL_MIN..=max (at most
    // 40% of the window, so the view keeps its share). Its content fits any
    // width in that range (names are elided, rows wrap), so content never
    // widens it and moves the view.
    let max = scene_panel_max(ui.ctx().content_rect().width());
    egui::Panel::left("scene")
        .frame(frame)
        .resizable(true)
        .default_size(SCENE_PANEL_DEFAULT.min(max))
        .size_range(SCENE_PANEL_MIN..=max)
        .show(ui, |ui| scene_panel::show(app, ui));
    egui::Panel::right("settings")
        .frame(frame)
        .default_size(300.0)
        .show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| settings_panel::show(app, ui));
        });
    egui::CentralPanel::default()
        .frame(egui::Frame::NONE)
        .show(ui, |ui| view::show(app, ui));
}

fn toolbar(app: &mut ViewerApp, ui: &mut egui::Ui) {
    ui.horizontal_wrapped(|ui| {
        if ui
            .button("Open…")
            .on_hover_text("Open a .gltf / .glb / .stl / .obj / .ply file or a folder of STL, OBJ and PLY files (or drop one on the window)")
            .clicked()
        {
            app.browser.open = true;
        }
        if ui
            .button("Courtyard")
            .on_hover_text("Back to the procedural courtyard")
            .clicked()
        {
            app.error = None;
            app.set_scene(sao_scene::procedural::courtyard());
        }
        ui.separator();
        ui.label("Camera:");
        ui.selectable_value(&mut app.camera.mode, CameraMode::Orbit, "Orbit")
            .on_hover_text("Drag: orbit · right/middle drag: pan · wheel: dolly");
        ui.selectable_value(&mut app.camera.mode, CameraMode::Fly, "Fly")
            .on_hover_text(
                "Drag: look · W/A/S/D: move · Q/E: down/up · Shift: faster · wheel: speed",
            );
        if ui.button("Frame scene").clicked() {
            let scene = app.scene.clone();
            app.camera.frame(&scene);
        }
        if ui.button("Reset camera").clicked() {
            app.camera.reset();
        }
        ui.separator();
        let label = ui.label("PNG");
        ui.add(egui::TextEdit::singleline(&mut app.screenshot_path).desired_width(140.0))
            .labelled_by(label.id);
        if ui
            .button("Save PNG")
            .on_hover_text("Save the current view (the render alone) to this path")
            .clicked()
        {
            let path = std::path::PathBuf::from(app.screenshot_path.trim());
            app.notice = Some(match app.save_view_png(&path) {
                Ok(()) => format!("saved {}", path.display()),
                Err(e) => e,
            });
        }
        ui.add(
            egui::DragValue::new(&mut app.shot.width)
                .range(0..=8192)
                .prefix("width ")
                .suffix(" px"),
        )
        .on_hover_text("Offscreen screenshot width in pixels (0: the view's size; the height follows the view)");
        let mut with_ao = app.shot.with_ao.unwrap_or(app.options.mode != crate::render::ViewMode::WithoutAo);
        if ui
            .checkbox(&mut with_ao, "AO")
            .on_hover_text("The offscreen screenshot shaded with AO, or without")
            .changed()
        {
            app.shot.with_ao = Some(with_ao);
        }
        if ui
            .button("Save screenshot")
            .on_hover_text("Render the view offscreen at this width and save it to the PNG path")
            .clicked()
        {
            let path = std::path::PathBuf::from(app.screenshot_path.trim());
            let shot = app.shot;
            app.notice = Some(match app.save_screenshot(&path, shot) {
                Ok([w, h]) => format!("saved {} ({w}x{h})", path.display()),
                Err(e) => e,
            });
        }
    });
    if let Some(e) = app.error.clone() {
        ui.horizontal(|ui| {
            ui.colored_label(ui.visuals().error_fg_color, format!("Error: {e}"));
            if ui
                .small_button("Dismiss")
                .on_hover_text("Dismiss")
                .clicked()
            {
                app.error = None;
            }
        });
    }
    if app.ao_method.needs_vertex_ao()
        && let crate::vertex_ao::VertexAoStatus::Failed(e) = app.vertex_ao_status()
    {
        ui.colored_label(
            ui.visuals().error_fg_color,
            format!("Error: vertex AO failed: {e} — showing SAO"),
        );
    }
    if let Some(e) = &app.render_error {
        ui.colored_label(ui.visuals().error_fg_color, format!("Error: {e}"));
    }
}

fn status(app: &ViewerApp, ui: &mut egui::Ui) {
    ui.horizontal(|ui| {
        ui.label(format!(
            "{} · {} triangles · {} nodes",
            app.scene.name,
            app.scene.triangle_count(),
            app.nodes.len()
        ));
        ui.separator();
        let scale = app.options.render_scale;
        ui.label(if scale < 1.0 {
            format!(
                "view {}×{} px (render scale {scale:.2})",
                app.render_size[0], app.render_size[1]
            )
        } else {
            format!("view {}×{} px", app.render_size[0], app.render_size[1])
        });
        if app.settings.temporal.is_some() {
            ui.separator();
            ui.label(format!("temporal: {} frames", app.temporal_frames()));
        }
        ui.separator();
        ui.label(format!("adapter: {}", app.adapter));
        if let Some(n) = &app.notice {
            ui.separator();
            ui.label(n);
        }
    });
}
