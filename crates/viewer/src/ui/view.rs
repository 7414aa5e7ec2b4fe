//! The central view: sizes the render to the panel, shows it as an egui
//! image, and turns mouse and keys on it into camera moves (and the split
//! divider's drag); a click picks the node under the cursor; Ctrl-drag
//! moves a clipping plane along its normal and Ctrl-click turns it to face
//! the camera.

use crate::app::ViewerApp;
use crate::camera::CameraMode;
use crate::egui;
use crate::render::ViewMode;

pub(super) fn show(app: &mut ViewerApp, ui: &mut egui::Ui) {
    let rect = ui.available_rect_before_wrap();
    let ppp = ui.ctx().pixels_per_point();
    let scale = app.options.render_scale.clamp(0.25, 1.0) * ppp;
    let size = [
        ((rect.width() * scale).round() as u32).clamp(1, 8192),
        ((rect.height() * scale).round() as u32).clamp(1, 8192),
    ];
    if rect.width() < 1.0 || rect.height() < 1.0 {
        return;
    }
    if !app.render_view(size) {
        ui.centered_and_justified(|ui| ui.label("No renderer: see the error above."));
        return;
    }
    let response = ui.allocate_rect(rect, egui::Sense::click_and_drag());
    ui.painter().add(crate::blit::ViewBlit::callback(rect));
    app.view_rect = Some(rect);

    let mut divider_active = false;
    if app.options.mode == ViewMode::Split {
        let x = rect.left() + app.options.split * rect.width();
        let handle = egui::Rect::from_x_y_ranges(x - 6.0..=x + 6.0, rect.y_range());
        let r = ui
            .interact(
                handle,
                ui.scope_id().with("split divider"),
                egui::Sense::drag(),
            )
            .on_hover_cursor(egui::CursorIcon::ResizeHorizontal);
        if r.dragged()
            && let Some(p) = r.interact_pointer_pos()
        {
            app.options.split = ((p.x - rect.left()) / rect.width()).clamp(0.0, 1.0);
        }
        divider_active = r.dragged() || r.hovered();
        let painter = ui.painter_at(rect);
        let font = egui::FontId::proportional(14.0);
        let color = egui::Color32::from_rgb(255, 220, 60);
        painter.text(
            rect.left_top() + egui::vec2(8.0, 8.0),
            egui::Align2::LEFT_TOP,
            "before: no AO",
            font.clone(),
            color,
        );
        painter.text(
            rect.right_top() + egui::vec2(-8.0, 8.0),
            egui::Align2::RIGHT_TOP,
            format!("after: {}", app.drawn_ao_method().describe()),
            font,
            color,
        );
    }
    if !divider_active {
        let (command, alt) = ui.input(|i| (i.modifiers.command, i.modifiers.alt));
        let pixel = |pos: egui::Pos2| {
            let [w, h] = app.render_size;
            let u = (pos - rect.min) / rect.size();
            ((0.0..1.0).contains(&u.x) && (0.0..1.0).contains(&u.y))
                .then_some(((u.x * w as f32) as u32, (u.y * h as f32) as u32))
        };
        // A click (no drag) picks the node under the cursor (see-through
        // ones included, or through them: the panel's box, Alt); Ctrl-click
        // turns the target clipping plane to face the camera there.
        if response.clicked()
            && let Some((x, y)) = response.interact_pointer_pos().and_then(pixel)
        {
            if command {
                app.face_camera_at(x, y);
            } else {
                // Alt-click picks the other way from the panel's box.
                app.pick_with(x, y, app.pick_through != alt);
            }
        }
        // Ctrl-drag moves the target clipping plane instead of the camera.
        if command
            && response.dragged_by(egui::PointerButton::Primary)
            && let Some(pos) = response.interact_pointer_pos()
        {
            let origin = if response.drag_started() {
                ui.input(|i| i.pointer.press_origin()).unwrap_or(pos)
            } else {
                pos - response.drag_delta()
            };
            app.drag_clip(pos, origin, rect.size());
        } else {
            app.end_clip_drag();
            camera_input(app, ui, &response, rect);
        }
    }
}

fn camera_input(app: &mut ViewerApp, ui: &egui::Ui, response: &egui::Response, rect: egui::Rect) {
    let cam = &mut app.camera;
    let d = response.drag_delta();
    if response.dragged_by(egui::PointerButton::Primary) {
        cam.rotate(f64::from(d.x), f64::from(d.y));
    } else if response.dragged_by(egui::PointerButton::Secondary)
        || response.dragged_by(egui::PointerButton::Middle)
    {
        cam.pan(f64::from(d.x), f64::from(d.y), f64::from(rect.height()));
    }
    if response.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if scroll != 0.0 {
            cam.scroll(f64::from(scroll));
        }
    }
    if cam.mode == CameraMode::Fly && !ui.ctx().egui_wants_keyboard_input() {
        let (f, r, u, fast, dt) = ui.input(|i| {
            let axis = |pos: egui::Key, neg: egui::Key| {
                f64::from(u8::from(i.key_down(pos))) - f64::from(u8::from(i.key_down(neg)))
            };
            (
                axis(egui::Key::W, egui::Key::S),
                axis(egui::Key::D, egui::Key::A),
                axis(egui::Key::E, egui::Key::Q),
                i.modifiers.shift,
                f64::from(i.stable_dt.min(0.1)),
            )
        });
        if f != 0.0 || r != 0.0 || u != 0.0 {
            cam.fly(f, r, u, if fast { dt * 4.0 } else { dt });
            ui.ctx().request_repaint();
        }
    }
}
