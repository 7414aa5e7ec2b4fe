//! The SAO demo viewer: a glTF (or the procedural courtyard) rendered with the
//! `sao` node into offscreen textures and shown inside egui's render pass, with
//! per-node visibility and display mode, every SAO setting, debug views,
//! live per-pass GPU timings, and a second AO method (per-vertex disk AO,
//! computed once per scene in the background) alone or times SAO.
//!
//! [`ViewerApp`] holds all state and draws the whole UI into an [`egui::Ui`],
//! so `main.rs` (eframe) and the egui_kittest tests drive the same code. Its
//! GPU work only needs a [`wgpu::Device`] and [`wgpu::Queue`] shared with
//! egui, taken from an [`egui_wgpu::RenderState`] that was created with
//! [`wgpu_setup`]'s device descriptor.

mod app;
mod blit;
mod browser;
mod camera;
mod cli;
mod clip;
mod effects;
mod nodes;
mod render;
mod screenshot;
mod timings;
mod ui;
mod vertex_ao;

pub use app::{
    CPU_RENDER_SCALE, CPU_SECOND_LAYER_MAX_TRIANGLES, ShotOptions, ViewOptions, ViewerApp,
    second_layer_by_default,
};
pub use blit::ViewBlit;
pub use camera::{CameraController, CameraMode};
pub use cli::{Capture, Cli, ResolutionArg, SecondLayerArg};
pub use clip::{ClipAxis, ClipSetting, drag_distance, scene_centre};
pub use effects::{GraphFrame, GraphPass, SceneEffects};
pub use nodes::{NodeMode, NodeTree};
pub use render::{FrameStats, PixelHit, PixelProbe, RenderError, Renderer, ViewMode};
pub use ui::{SCENE_PANEL_DEFAULT, SCENE_PANEL_MAX, SCENE_PANEL_MIN, scene_panel_max};
pub use vertex_ao::{
    AoMethod, ComputedVertexAo, ONE_PASS_ABOVE_VERTICES, VertexAoStatus, settings_for,
};

use eframe::{egui, egui_wgpu, wgpu};
use std::sync::Arc;

/// What to tell someone whose machine has no adapter (sao-testkit's text).
pub use sao_testkit::NO_ADAPTER_HELP;

/// The device the viewer needs from `adapter`: the SAO node's features and
/// limits, textures up to 8192 texels (egui's own need), and
/// `TIMESTAMP_QUERY` when the adapter has it (for the per-pass timings).
pub fn device_descriptor(adapter: &wgpu::Adapter) -> wgpu::DeviceDescriptor<'static> {
    let optional = wgpu::Features::TIMESTAMP_QUERY;
    wgpu::DeviceDescriptor {
        label: Some("sao viewer"),
        required_features: sao::SaoNode::required_features() | (adapter.features() & optional),
        required_limits: wgpu::Limits {
            max_texture_dimension_2d: adapter.limits().max_texture_dimension_2d.min(8192),
            ..sao::SaoNode::required_limits().using_resolution(wgpu::Limits::default())
        },
        ..Default::default()
    }
}

/// `base` (e.g. egui-wgpu's or egui_kittest's default setup) with
/// [`device_descriptor`] as its device request.
pub fn wgpu_setup(base: egui_wgpu::WgpuSetup) -> egui_wgpu::WgpuSetup {
    match base {
        egui_wgpu::WgpuSetup::CreateNew(mut create) => {
            create.device_descriptor = Arc::new(device_descriptor);
            egui_wgpu::WgpuSetup::CreateNew(create)
        }
        existing => existing,
    }
}

/// Mean absolute difference per channel (0..=255) between two equally sized
/// RGBA images, over the rectangle `rect` in pixels. Used by the tests and the
/// `--compare` check; `None` if the sizes differ or the rectangle is empty.
pub fn mean_abs_diff(a: &image::RgbaImage, b: &image::RgbaImage, rect: egui::Rect) -> Option<f64> {
    if a.dimensions() != b.dimensions() {
        return None;
    }
    let (w, h) = a.dimensions();
    let x0 = rect.min.x.max(0.0) as u32;
    let y0 = rect.min.y.max(0.0) as u32;
    let x1 = (rect.max.x as u32).min(w);
    let y1 = (rect.max.y as u32).min(h);
    if x0 >= x1 || y0 >= y1 {
        return None;
    }
    let mut sum = 0u64;
    for y in y0..y1 {
        for x in x0..x1 {
            let (p, q) = (a.get_pixel(x, y), b.get_pixel(x, y));
            sum += (0..3).map(|c| u64::from(p[c].abs_diff(q[c]))).sum::<u64>();
        }
    }
    Some(sum as f64 / f64::from((x1 - x0) * (y1 - y0) * 3))
}
