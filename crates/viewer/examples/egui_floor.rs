//! The cost floor of egui itself on this adapter: an empty 1280x720 eframe
//! window repainting continuously, or (`--image`) one showing a single
//! 680x670 texture, the size of the viewer's view at that window size.
//! Prints the median frame interval over 40 frames and exits.
//!
//! `cargo run --release -p sao-viewer --example egui_floor -- [--image]`

use eframe::egui;

struct Floor {
    image: bool,
    texture: Option<egui::TextureHandle>,
    last: Option<std::time::Instant>,
    intervals_ms: Vec<f64>,
}

impl eframe::App for Floor {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let now = std::time::Instant::now();
        if let Some(last) = self.last {
            self.intervals_ms.push((now - last).as_secs_f64() * 1e3);
        }
        self.last = Some(now);
        if self.image {
            let texture = self.texture.get_or_insert_with(|| {
                let pixels = vec![egui::Color32::from_rgb(120, 180, 200); 680 * 670];
                let image = egui::ColorImage::new([680, 670], pixels);
                ui.ctx()
                    .load_texture("floor", image, egui::TextureOptions::LINEAR)
            });
            ui.image((texture.id(), egui::vec2(680.0, 670.0)));
        }
        ui.ctx().request_repaint();
        if self.intervals_ms.len() == 40 {
            self.intervals_ms.sort_by(f64::total_cmp);
            println!(
                "median frame interval over 40 frames: {:.1} ms ({})",
                self.intervals_ms[20],
                if self.image {
                    "one 680x670 image"
                } else {
                    "empty window"
                }
            );
            ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }
}

fn main() -> Result<(), eframe::Error> {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default().with_inner_size([1280.0, 720.0]),
        renderer: eframe::Renderer::Wgpu,
        ..Default::default()
    };
    let image = std::env::args().any(|a| a == "--image");
    eframe::run_native(
        "egui floor",
        options,
        Box::new(move |_| {
            Ok(Box::new(Floor {
                image,
                texture: None,
                last: None,
                intervals_ms: Vec::new(),
            }))
        }),
    )
}
