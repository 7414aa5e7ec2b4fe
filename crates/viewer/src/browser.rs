//! An in-app file browser for scenes: a path box plus a listing of the
//! current directory (folders and .gltf/.glb/.stl/.obj/.ply files); **Open
//! folder** opens the listed folder's STL, OBJ and PLY files as one scene. Written with egui
//! instead of a native dialog crate to keep GTK and portal stacks out of the
//! build; drag and drop onto the window works too.

use crate::egui;
use std::path::{Path, PathBuf};

/// Browser state.
#[derive(Clone, Debug)]
pub struct FileBrowser {
    /// Whether the window is shown.
    pub open: bool,
    /// The path typed or picked.
    pub path: String,
    dir: PathBuf,
    entries: Vec<(String, bool)>,
    listing_error: Option<String>,
}

impl Default for FileBrowser {
    fn default() -> Self {
        let dir = std::env::current_dir().unwrap_or_else(|_| PathBuf::from("."));
        let mut b = Self {
            open: false,
            path: String::new(),
            dir: PathBuf::new(),
            entries: Vec::new(),
            listing_error: None,
        };
        b.enter(dir);
        b
    }
}

fn is_scene(path: &Path) -> bool {
    sao_scene::MeshFormat::of(path).is_some()
        || path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("glb") || e.eq_ignore_ascii_case("gltf"))
}

impl FileBrowser {
    /// Lists `dir` (folders first, then scene files, each sorted by name).
    pub fn enter(&mut self, dir: PathBuf) {
        match std::fs::read_dir(&dir) {
            Ok(read) => {
                let mut entries: Vec<(String, bool)> = read
                    .filter_map(Result::ok)
                    .filter_map(|e| {
                        let is_dir = e.file_type().ok()?.is_dir();
                        let name = e.file_name().to_string_lossy().into_owned();
                        (is_dir || is_scene(Path::new(&name))).then_some((name, is_dir))
                    })
                    .collect();
                entries.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
                self.entries = entries;
                self.listing_error = None;
                self.dir = dir;
            }
            Err(e) => self.listing_error = Some(format!("cannot list {}: {e}", dir.display())),
        }
    }

    /// Draws the window; returns a path when the user asked to open one.
    pub fn ui(&mut self, ctx: &egui::Context) -> Option<PathBuf> {
        let mut chosen = None;
        let mut open = self.open;
        egui::Window::new("Open scene")
            .open(&mut open)
            .default_width(420.0)
            .show(ctx, |ui| {
                ui.horizontal(|ui| {
                    let label = ui.label("Path");
                    let edit = ui
                        .add(egui::TextEdit::singleline(&mut self.path).desired_width(280.0))
                        .labelled_by(label.id);
                    let enter = edit.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
                    if ui.button("Open file").clicked() || enter {
                        chosen = Some(PathBuf::from(self.path.trim()));
                    }
                });
                ui.horizontal(|ui| {
                    if ui.button("Up").clicked()
                        && let Some(parent) = self.dir.parent()
                    {
                        self.enter(parent.to_path_buf());
                    }
                    ui.monospace(self.dir.display().to_string());
                    if ui
                        .button("Open folder")
                        .on_hover_text(
                            "This folder's STL, OBJ and PLY files as one scene, one node per file",
                        )
                        .clicked()
                    {
                        chosen = Some(self.dir.clone());
                    }
                });
                if let Some(e) = &self.listing_error {
                    ui.colored_label(ui.visuals().error_fg_color, e);
                }
                egui::ScrollArea::vertical()
                    .max_height(300.0)
                    .show(ui, |ui| {
                        let mut enter = None;
                        for (name, is_dir) in &self.entries {
                            let full = self.dir.join(name);
                            if *is_dir {
                                if ui.selectable_label(false, format!("{name}/")).clicked() {
                                    enter = Some(full);
                                }
                            } else {
                                let r =
                                    ui.selectable_label(self.path == full.to_string_lossy(), name);
                                if r.clicked() {
                                    self.path = full.to_string_lossy().into_owned();
                                }
                                if r.double_clicked() {
                                    chosen = Some(full);
                                }
                            }
                        }
                        if let Some(dir) = enter {
                            self.enter(dir);
                        }
                    });
            });
        self.open = open && chosen.is_none();
        chosen
    }
}
