//! The scene panel: the glTF node tree, one row per node with an expand
//! arrow, a colour swatch, a visibility checkbox, an opacity, a display mode
//! (shaded, AO only, hidden) and the name (elided to the panel's width;
//! click to select; Ctrl/Shift-click adds); a name search; isolate, hide, show all, frame
//! and an opacity slider for the selection; select all / none. The list is virtualised: only the rows in
//! view are laid out (the row list itself is rebuilt only when the
//! expansion or the search changes), so 400,000 roots cost what 30 do.

use crate::app::ViewerApp;
use crate::egui;
use crate::nodes::{NodeMode, NodeTree};

pub(super) fn show(app: &mut ViewerApp, ui: &mut egui::Ui) {
    ui.heading("Scene");
    ui.add(egui::Label::new(&app.scene.name).truncate());
    ui.horizontal_wrapped(|ui| {
        if ui.button("Select all").clicked() {
            app.nodes.set_all_visible(true);
        }
        if ui.button("Select none").clicked() {
            app.nodes.set_all_visible(false);
        }
        if ui
            .button("Reset colours")
            .on_hover_text("Every node back to its file's colours")
            .clicked()
        {
            app.nodes.reset_colors();
        }
    });
    ui.horizontal_wrapped(|ui| {
        ui.label("All:");
        for mode in NodeMode::ALL {
            if ui
                .small_button(mode.label())
                .on_hover_text(mode_help(mode))
                .clicked()
            {
                app.nodes.mode.fill(mode);
            }
        }
    });
    ui.horizontal(|ui| {
        let label = ui.label("Find:");
        let mut query = app.nodes.search().to_string();
        if ui
            .add(egui::TextEdit::singleline(&mut query).desired_width(140.0))
            .labelled_by(label.id)
            .on_hover_text("List the nodes whose name contains this (case-insensitive)")
            .changed()
        {
            app.nodes.set_search(&query);
        }
    });
    let selected = app.nodes.selection().len();
    ui.horizontal_wrapped(|ui| {
        ui.label(format!("{selected} selected:"));
        ui.add_enabled_ui(selected > 0, |ui| {
            if ui
                .small_button("Isolate")
                .on_hover_text("Show only the selection (with its descendants)")
                .clicked()
            {
                app.nodes.isolate_selection();
            }
            if ui
                .small_button("Hide")
                .on_hover_text("Clear the selection's checkboxes")
                .clicked()
            {
                app.nodes.hide_selection();
            }
            if ui
                .small_button("Frame")
                .on_hover_text("Point the camera at the selection")
                .clicked()
            {
                app.frame_selection();
            }
        });
        if ui
            .small_button("Show all")
            .on_hover_text("Every node visible, hidden modes back to shaded")
            .clicked()
        {
            app.nodes.show_all();
        }
    });
    ui.horizontal_wrapped(|ui| {
        let mut opacity = app
            .nodes
            .selection()
            .first()
            .map_or(1.0, |&i| app.nodes.opacity[i]);
        ui.spacing_mut().slider_width = 100.0;
        if ui
            .add_enabled(
                selected > 0,
                egui::Slider::new(&mut opacity, 0.0..=1.0).text("opacity"),
            )
            .on_hover_text("The selection's opacity: below 1 it is drawn see-through (order-independent), and SAO sees through it")
            .changed()
        {
            app.nodes.set_selection_opacity(opacity);
        }
    });
    ui.checkbox(&mut app.pick_through, "Click picks through see-through")
        .on_hover_text("Off: a click in the view selects the nearest node under the cursor, see-through ones included; on: the first opaque node behind them. Alt-click does the other");
    egui::CollapsingHeader::new("Clipping")
        .default_open(false)
        .show(ui, |ui| clipping(app, ui));
    ui.separator();
    let row_height = ui.spacing().interact_size.y;
    let rows = app.nodes.rows().len();
    // Rows fit the panel's width (names elided, deep indents capped), so the
    // list scrolls only vertically and never widens the panel.
    let mut area = egui::ScrollArea::vertical().auto_shrink([false, false]);
    if let Some(node) = app.scroll_to_node.take()
        && let Some(at) = app.nodes.rows().iter().position(|&(i, _)| i == node)
    {
        let spacing = ui.spacing().item_spacing.y;
        area = area.vertical_scroll_offset((at as f32 * (row_height + spacing) - 40.0).max(0.0));
    }
    area.show_rows(ui, row_height, rows, |ui, range| {
        let shown: Vec<(usize, u32)> = app.nodes.rows()[range].to_vec();
        app.rows_laid_out = shown.len();
        for (i, depth) in shown {
            node_row(&mut app.nodes, ui, i, depth, row_height);
        }
    });
}

/// Three planes, each an axis preset (position across the scene, side kept)
/// or free (normal, offset, "face camera"); which one the view's Ctrl-drag
/// and Ctrl-click act on; a hint saying how.
fn clipping(app: &mut ViewerApp, ui: &mut egui::Ui) {
    use crate::clip::ClipAxis;
    let mut face = None;
    let scene = &app.scene;
    for (k, c) in app.clip.iter_mut().enumerate() {
        ui.horizontal_wrapped(|ui| {
            ui.checkbox(&mut c.enabled, format!("clip {}", k + 1))
                .on_hover_text("Cut the scene here: the prepass, SAO, the second layer and the see-through pass all leave the far side out");
            let before = c.axis;
            egui::ComboBox::new(("clip axis", k), "axis")
                .width(48.0)
                .selected_text(c.axis.label())
                .show_ui(ui, |ui| {
                    for axis in ClipAxis::ALL {
                        ui.selectable_value(&mut c.axis, axis, axis.label());
                    }
                });
            if c.axis == ClipAxis::Free && before != ClipAxis::Free {
                // Free starts as the preset it was: nothing moves.
                c.axis = before;
                c.make_free(scene);
            }
            ui.radio_value(&mut app.clip_target, k, "drag")
                .on_hover_text("Ctrl-drag in the view moves this plane along its normal; Ctrl-click turns it to face the camera");
        });
        ui.horizontal_wrapped(|ui| {
            ui.add_space(18.0);
            if c.axis == ClipAxis::Free {
                ui.label("n");
                for v in [&mut c.normal.x, &mut c.normal.y, &mut c.normal.z] {
                    ui.add(egui::DragValue::new(v).speed(0.01).range(-1.0..=1.0).max_decimals(3))
                        .on_hover_text("The plane's normal (world space; the side it points to is kept)");
                }
                let radius = crate::clip::scene_centre(scene).map_or(1.0, |(_, r)| r);
                ui.add(
                    egui::DragValue::new(&mut c.offset)
                        .speed(radius * 0.005)
                        .range(-radius..=radius)
                        .max_decimals(3)
                        .prefix("offset "),
                )
                .on_hover_text("Distance of the plane from the scene's centre along its normal, world units");
                if ui
                    .small_button(format!("Face camera {}", k + 1))
                    .on_hover_text("Normal = the view direction, through the scene's centre: cuts away the near half")
                    .clicked()
                {
                    face = Some(k);
                }
            } else {
                ui.spacing_mut().slider_width = 80.0;
                ui.add(egui::Slider::new(&mut c.at, 0.0..=1.0).show_value(false))
                    .on_hover_text("Where the plane lies across the scene's bounds along the axis");
                ui.checkbox(&mut c.flip, "flip")
                    .on_hover_text("Keep the other side");
            }
        });
        if c.enabled
            && let Some(problem) = c.problem()
        {
            ui.colored_label(ui.visuals().warn_fg_color, problem);
        }
    }
    if let Some(k) = face {
        app.face_camera(k, None);
    }
    ui.weak(format!(
        "In the view: Ctrl-drag moves clip {} along its normal; Ctrl-click turns it to face the camera through the point clicked (\"drag\" picks the plane).",
        app.clip_target + 1
    ));
}

fn mode_help(mode: NodeMode) -> &'static str {
    match mode {
        NodeMode::Shaded => "Draw it with the view's shading",
        NodeMode::AoOnly => "Draw its ambient visibility alone (grey), in every shaded view",
        NodeMode::Hidden => "Do not draw it (it casts no occlusion either)",
    }
}

/// The width a row's widgets other than the indent and the name take, points
/// (with the row's narrower spacing), and the least the name gets.
const ROW_WIDGETS: f32 = 170.0;
const ROW_NAME_MIN: f32 = 40.0;

fn node_row(nodes: &mut NodeTree, ui: &mut egui::Ui, i: usize, depth: u32, height: f32) {
    // The row takes exactly the panel's width: whatever it holds (a deep
    // indent, a long name) is elided or clipped, never widening the panel.
    let (rect, _) = ui.allocate_exact_size(
        egui::vec2(ui.available_width(), height),
        egui::Sense::hover(),
    );
    let mut row = ui.new_child(
        egui::UiBuilder::new()
            .max_rect(rect)
            .layout(egui::Layout::left_to_right(egui::Align::Center)),
    );
    row.set_clip_rect(rect.intersect(ui.clip_rect()));
    let ui = &mut row;
    {
        let spacing = ui.spacing_mut();
        spacing.item_spacing.x = 4.0;
        spacing.interact_size.x = 28.0;
    }
    // Deep rows indent only as far as leaves the name its room.
    let room = (ui.available_width() - ROW_WIDGETS - ROW_NAME_MIN).max(0.0);
    ui.add_space((12.0 * depth.min(40) as f32).min(room));
    if nodes.children[i].is_empty() {
        // The expand button's room, so that the columns line up.
        ui.add_visible(false, egui::Button::new("+").small());
    } else {
        let open = nodes.is_expanded(i);
        if ui
            .small_button(if open { "-" } else { "+" })
            .on_hover_text(format!("{} children", nodes.children[i].len()))
            .clicked()
        {
            nodes.set_expanded(i, !open);
        }
    }
    let mut rgb = nodes.colors[i];
    if egui::color_picker::color_edit_button_rgb(ui, &mut rgb)
        .on_hover_text("This node's colour (click to change it)")
        .changed()
    {
        nodes.set_color(i, rgb);
    }
    ui.checkbox(&mut nodes.visible[i], "")
        .on_hover_text("Visible (with its descendants)");
    let mut opacity = nodes.opacity[i];
    if ui
        .add(
            egui::DragValue::new(&mut opacity)
                .range(0.0..=1.0)
                .speed(0.01)
                .fixed_decimals(2),
        )
        .on_hover_text("Opacity of this node and its children (1 opaque, 0 hidden)")
        .changed()
    {
        nodes.set_opacity(i, opacity);
    }
    let mut mode = nodes.mode[i];
    ui.menu_button(format!("{} v", mode.label()), |ui| {
        for m in NodeMode::ALL {
            if ui
                .selectable_value(&mut mode, m, m.label())
                .on_hover_text(mode_help(m))
                .clicked()
            {
                ui.close();
            }
        }
    })
    .response
    .on_hover_text("Display mode of this node and its children");
    if mode != nodes.mode[i] {
        nodes.set_mode_recursive(i, mode);
    }
    // Last, elided to the room left (the full name in the tooltip).
    let name = nodes.names[i].clone();
    let r = ui
        .add(egui::Button::selectable(nodes.selected[i], name.as_str()).truncate())
        .on_hover_text(format!(
            "{name}\n{} triangles in this node, depth {depth}; click: select, Ctrl/Shift-click: add",
            nodes.triangles[i]
        ));
    if r.clicked() {
        let add = ui.input(|inp| inp.modifiers.command || inp.modifiers.shift);
        if add {
            nodes.selected[i] = !nodes.selected[i];
        } else {
            nodes.select_only(Some(i));
        }
    }
}
