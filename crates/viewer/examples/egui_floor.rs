//! The cost floor of egui itself on this adapter: an empty 1280x720 eframe
//! window repainting continuously, or one showing a single 680x670 texture
//! (the size of the viewer's view at that window size) either as an egui
//! image (`--image`) or through the viewer's paint-callback blit (`--blit`).
//! Prints the median frame interval over 40 frames and exits.
//!
//! `cargo run --release -p sao-viewer --example egui_floor -- [--image | --blit]`

use eframe::egui;
use eframe::egui_wgpu::wgpu;

const SIZE: [usize; 2] = [680, 670];

#[derive(Clone, Copy, PartialEq)]
enum Mode {
    Empty,
    Image,
    Blit,
}

struct Floor {
    mode: Mode,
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
        let size = egui::vec2(SIZE[0] as f32, SIZE[1] as f32);
        match self.mode {
            Mode::Empty => {}
            Mode::Image => {
                let texture = self.texture.get_or_insert_with(|| {
                    let pixels = vec![egui::Color32::from_rgb(120, 180, 200); SIZE[0] * SIZE[1]];
                    let image = egui::ColorImage::new(SIZE, pixels);
                    ui.ctx()
                        .load_texture("floor", image, egui::TextureOptions::LINEAR)
                });
                ui.image((texture.id(), size));
            }
            Mode::Blit => {
                let (rect, _) = ui.allocate_exact_size(size, egui::Sense::hover());
                ui.painter().add(sao_viewer::ViewBlit::callback(rect));
            }
        }
        ui.ctx().request_repaint();
        if self.intervals_ms.len() == 40 {
            self.intervals_ms.sort_by(f64::total_cmp);
            let what = match self.mode {
                Mode::Empty => "empty window",
                Mode::Image => "one 680x670 egui image",
                Mode::Blit => "one 680x670 texture through the viewer's blit",
            };
            println!(
                "median frame interval over 40 frames: {:.1} ms ({what})",
                self.intervals_ms[20]
            );
            ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }
}

/// A blank texture for the blit to show.
fn install_blit(rs: &eframe::egui_wgpu::RenderState) {
    sao_viewer::ViewBlit::install(rs);
    let texture = rs.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("floor"),
        size: wgpu::Extent3d {
            width: SIZE[0] as u32,
            height: SIZE[1] as u32,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8Unorm,
        usage: wgpu::TextureUsages::TEXTURE_BINDING,
        view_formats: &[],
    });
    let view = texture.create_view(&Default::default());
    sao_viewer::ViewBlit::set_view(&mut rs.renderer.write(), &rs.device, &view);
}

fn main() -> Result<(), eframe::Error> {
    let has = |flag: &str| std::env::args().any(|a| a == flag);
    let mode = if has("--blit") {
        Mode::Blit
    } else if has("--image") {
        Mode::Image
    } else {
        Mode::Empty
    };
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default().with_inner_size([1280.0, 720.0]),
        renderer: eframe::Renderer::Wgpu,
        ..Default::default()
    };
    eframe::run_native(
        "egui floor",
        options,
        Box::new(move |cc| {
            if mode == Mode::Blit {
                install_blit(
                    cc.wgpu_render_state
                        .as_ref()
                        .ok_or("no wgpu render state")?,
                );
            }
            Ok(Box::new(Floor {
                mode,
                texture: None,
                last: None,
                intervals_ms: Vec::new(),
            }))
        }),
    )
}
