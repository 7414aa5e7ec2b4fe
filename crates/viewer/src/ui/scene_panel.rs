//! The scene panel: the glTF node tree with a visibility checkbox and a
//! display mode (shaded, AO only, hidden) per node; select all / none.

use crate::app::ViewerApp;
use crate::egui;
use crate::nodes::{NodeMode, NodeTree};

pub(super) fn show(app: &mut ViewerApp, ui: &mut egui::Ui) {
    ui.heading("Scene");
    ui.label(&app.scene.name);
    ui.horizontal(|ui| {
        if ui.button("Select all").clicked() {
            app.nodes.set_all_visible(true);
        }
        if ui.button("Select none").clicked() {
            app.nodes.set_all_visible(false);
        }
    });
    ui.horizontal(|ui| {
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
    ui.separator();
    egui::ScrollArea::vertical()
        .auto_shrink([false, false])
        .show(ui, |ui| {
            let roots = app.nodes.roots.clone();
            for i in roots {
                node_row(&mut app.nodes, ui, i);
            }
        });
}

fn mode_help(mode: NodeMode) -> &'static str {
    match mode {
        NodeMode::Shaded => "Draw it with the view's shading",
        NodeMode::AoOnly => "Draw its ambient visibility alone (grey), in every shaded view",
        NodeMode::Hidden => "Do not draw it (it casts no occlusion either)",
    }
}

fn node_row(nodes: &mut NodeTree, ui: &mut egui::Ui, i: usize) {
    let header = |nodes: &mut NodeTree, ui: &mut egui::Ui| {
        let name = nodes.names[i].clone();
        ui.checkbox(&mut nodes.visible[i], name)
            .on_hover_text(format!("{} triangles in this node", nodes.triangles[i]));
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
    };
    if nodes.children[i].is_empty() {
        ui.horizontal(|ui| header(nodes, ui));
        return;
    }
    let id = ui.make_persistent_id(("node", i));
    egui::collapsing_header::CollapsingState::load_with_default_open(ui.ctx(), id, false)
        .show_header(ui, |ui| header(nodes, ui))
        .body(|ui| {
            for c in nodes.children[i].clone() {
                node_row(nodes, ui, c);
            }
        });
}
