//! The SAO node in an ordinary winit + wgpu app: a procedural scene with its
//! own reversed-Z depth prepass, ambient occlusion from the node, and a
//! shading pass that darkens the ambient term by the node's visibility.
//!
//! ```text
//! cargo run -p sao --example window
//! ```
//!
//! Space toggles ambient occlusion, Escape quits. The frame itself
//! (scene, passes, node) is in `window/renderer.rs`, which knows nothing of
//! windows: this file only owns the surface and the event loop, and hands
//! the renderer each frame's surface texture.

#[path = "window/renderer.rs"]
mod renderer;

use std::sync::Arc;
use std::time::Instant;

use winit::application::ApplicationHandler;
use winit::event::{ElementState, KeyEvent, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

/// Everything that exists once the window does.
struct Gpu {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    device: wgpu::Device,
    queue: wgpu::Queue,
    config: wgpu::SurfaceConfiguration,
    renderer: renderer::Renderer,
}

struct App {
    instance: wgpu::Instance,
    gpu: Option<Gpu>,
    ao_on: bool,
    start: Instant,
    /// Frames since `fps_since`, for a frame-rate line every few seconds.
    frames: u32,
    fps_since: Instant,
    /// The error that ended the app, returned from `main`.
    error: Option<String>,
}

impl App {
    fn init(&self, event_loop: &ActiveEventLoop) -> Result<Gpu, String> {
        let attributes = Window::default_attributes()
            .with_title("sao: Space toggles ambient occlusion, Escape quits")
            .with_inner_size(winit::dpi::LogicalSize::new(960.0, 600.0));
        let window = Arc::new(
            event_loop
                .create_window(attributes)
                .map_err(|e| format!("cannot create a window: {e}"))?,
        );
        let surface = self
            .instance
            .create_surface(window.clone())
            .map_err(|e| format!("cannot create a surface: {e}"))?;
        let adapter =
            pollster::block_on(self.instance.request_adapter(&wgpu::RequestAdapterOptions {
                compatible_surface: Some(&surface),
                ..Default::default()
            }))
            .map_err(|e| format!("no adapter can present to this window: {e}"))?;
        let info = adapter.get_info();
        println!(
            "adapter: {} ({:?}, {})",
            info.name, info.backend, info.driver
        );
        sao::SaoNode::check_support(&adapter).map_err(|e| e.to_string())?;
        let (device, queue) =
            pollster::block_on(adapter.request_device(&renderer::device_descriptor(&adapter)))
                .map_err(|e| format!("request_device failed: {e}"))?;

        let size = window.inner_size();
        let caps = surface.get_capabilities(&adapter);
        // The shader writes linear colour: prefer an sRGB surface format.
        let format = caps
            .formats
            .iter()
            .copied()
            .find(wgpu::TextureFormat::is_srgb)
            .or_else(|| caps.formats.first().copied())
            .ok_or("the surface supports no format")?;
        let config = wgpu::SurfaceConfiguration {
            format,
            present_mode: wgpu::PresentMode::AutoVsync,
            ..surface
                .get_default_config(&adapter, size.width.max(1), size.height.max(1))
                .ok_or("the surface is not supported by the adapter")?
        };
        surface.configure(&device, &config);
        let renderer = renderer::Renderer::new(&device, format).map_err(|e| e.to_string())?;
        println!("surface: {format:?}, {}x{}", config.width, config.height);
        println!("Space: ambient occlusion on/off, Escape: quit");
        Ok(Gpu {
            window,
            surface,
            device,
            queue,
            config,
            renderer,
        })
    }

    fn fail(&mut self, event_loop: &ActiveEventLoop, error: String) {
        self.error = Some(error);
        event_loop.exit();
    }
}

impl Gpu {
    fn resize(&mut self, width: u32, height: u32) {
        // A minimised window reports 0x0: keep the last configuration.
        if width == 0 || height == 0 {
            return;
        }
        self.config.width = width;
        self.config.height = height;
        self.surface.configure(&self.device, &self.config);
        // The renderer recreates its depth target and the node reallocates
        // its targets in the next frame's `prepare`.
    }

    fn redraw(&mut self, ao_on: bool, time: f32) -> Result<(), String> {
        let (frame, suboptimal) = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t) => (t, false),
            // Draw this one; reconfigure before the next.
            wgpu::CurrentSurfaceTexture::Suboptimal(t) => (t, true),
            wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => {
                return Ok(());
            }
            wgpu::CurrentSurfaceTexture::Outdated => {
                let size = self.window.inner_size();
                self.resize(size.width, size.height);
                return Ok(());
            }
            wgpu::CurrentSurfaceTexture::Lost => {
                return Err("the surface was lost".into());
            }
            wgpu::CurrentSurfaceTexture::Validation => {
                return Err("get_current_texture raised a validation error".into());
            }
        };
        let view = frame.texture.create_view(&Default::default());
        let size = (frame.texture.width(), frame.texture.height());
        self.renderer
            .render(&self.device, &self.queue, &view, size, ao_on, time)
            .map_err(|e| format!("sao: {e}"))?;
        self.window.pre_present_notify();
        self.queue.present(frame);
        if suboptimal {
            let size = self.window.inner_size();
            self.resize(size.width, size.height);
        }
        Ok(())
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.gpu.is_some() {
            return;
        }
        match self.init(event_loop) {
            Ok(gpu) => {
                gpu.window.request_redraw();
                self.gpu = Some(gpu);
            }
            Err(e) => self.fail(event_loop, e),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        let Some(gpu) = self.gpu.as_mut() else {
            return;
        };
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => gpu.resize(size.width, size.height),
            WindowEvent::KeyboardInput {
                event:
                    KeyEvent {
                        logical_key,
                        state: ElementState::Pressed,
                        repeat: false,
                        ..
                    },
                ..
            } => match logical_key {
                Key::Named(NamedKey::Escape) => event_loop.exit(),
                Key::Named(NamedKey::Space) => {
                    self.ao_on = !self.ao_on;
                    println!(
                        "ambient occlusion {}",
                        if self.ao_on { "on" } else { "off" }
                    );
                }
                _ => {}
            },
            WindowEvent::RedrawRequested => {
                let time = self.start.elapsed().as_secs_f32();
                if let Err(e) = gpu.redraw(self.ao_on, time) {
                    self.fail(event_loop, e);
                    return;
                }
                self.frames += 1;
                let since = self.fps_since.elapsed().as_secs_f32();
                if since >= 2.0 {
                    println!(
                        "{:.1} frames/s at {}x{}",
                        self.frames as f32 / since,
                        gpu.config.width,
                        gpu.config.height
                    );
                    self.frames = 0;
                    self.fps_since = Instant::now();
                }
                // Keep the orbit moving.
                gpu.window.request_redraw();
            }
            _ => {}
        }
    }
}

fn main() -> Result<(), String> {
    let event_loop = EventLoop::new().map_err(|e| format!("no event loop: {e}"))?;
    // WGPU_BACKEND (e.g. vulkan) and the other WGPU_* variables pick the
    // backend and flags; the display handle lets GL backends present.
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_with_display_handle_from_env(
        Box::new(event_loop.owned_display_handle()),
    ));
    let mut app = App {
        instance,
        gpu: None,
        ao_on: true,
        start: Instant::now(),
        frames: 0,
        fps_since: Instant::now(),
        error: None,
    };
    event_loop
        .run_app(&mut app)
        .map_err(|e| format!("event loop: {e}"))?;
    app.error.map_or(Ok(()), Err)
}
