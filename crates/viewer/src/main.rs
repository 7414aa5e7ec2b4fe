//! `sao-viewer [SCENE.glb]`: the eframe window around [`sao_viewer::ViewerApp`].

use clap::Parser;
use eframe::egui;
use sao_viewer::{Cli, ViewerApp};

struct App(ViewerApp);

impl eframe::App for App {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.0.ui(ui);
    }

    /// The panels' colour: they paint no fill of their own (see `ui::panels`).
    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        visuals.panel_fill.to_normalized_gamma_f32()
    }
}

fn main() -> Result<(), String> {
    let cli = Cli::parse();
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("SAO viewer")
            .with_inner_size([cli.width, cli.height])
            .with_drag_and_drop(true),
        renderer: eframe::Renderer::Wgpu,
        wgpu_options: eframe::WgpuConfiguration {
            wgpu_setup: sao_viewer::wgpu_setup(
                eframe::egui_wgpu::WgpuSetup::without_display_handle(),
            ),
            ..Default::default()
        },
        ..Default::default()
    };
    eframe::run_native(
        "SAO viewer",
        options,
        Box::new(move |cc| {
            let rs = cc
                .wgpu_render_state
                .as_ref()
                .ok_or_else(|| sao_viewer::NO_ADAPTER_HELP.to_string())?;
            let mut app = ViewerApp::new(rs, cli.scene.clone());
            app.apply_cli(&cli)?;
            Ok(Box::new(App(app)))
        }),
    )
    .map_err(|e| format!("{e}\n{}", sao_viewer::NO_ADAPTER_HELP))
}
