//! Shows the rendered view inside egui's own render pass with a paint
//! callback (`blit.wgsl`): reads the view texture, writes the view's
//! rectangle of the framebuffer, no blending. egui's image path (a textured,
//! alpha-blended quad) cost llvmpipe about four times as much for the same
//! rectangle, the largest single item of a frame after the render itself.

use crate::{egui, egui_wgpu, wgpu};

/// Draws an Rgba8Unorm (gamma-encoded) texture into a rectangle of egui's
/// frame: the pipeline and the current texture's bind group, kept in
/// egui-wgpu's callback resources. `install` once, `set_view` whenever the
/// texture is (re)allocated, then add `callback(rect)` to a painter.
pub struct ViewBlit {
    pipeline: wgpu::RenderPipeline,
    sampler: wgpu::Sampler,
    bind_group: Option<wgpu::BindGroup>,
}

impl ViewBlit {
    /// Builds the pipeline for the window's framebuffer format and stores it
    /// in the renderer's callback resources.
    pub fn install(render_state: &egui_wgpu::RenderState) {
        let device = &render_state.device;
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("viewer blit"),
            source: wgpu::ShaderSource::Wgsl(include_str!("blit.wgsl").into()),
        });
        let format = render_state.target_format;
        let srgb = [("SRGB_TARGET", if format.is_srgb() { 1.0 } else { 0.0 })];
        let options = wgpu::PipelineCompilationOptions {
            constants: &srgb,
            ..Default::default()
        };
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("viewer blit"),
            layout: None,
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_main"),
                compilation_options: options,
                targets: &[Some(format.into())],
            }),
            primitive: Default::default(),
            depth_stencil: None,
            multisample: Default::default(),
            multiview_mask: None,
            cache: None,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("viewer blit"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        render_state
            .renderer
            .write()
            .callback_resources
            .insert(Self {
                pipeline,
                sampler,
                bind_group: None,
            });
    }

    /// Points the blit at a (new) view texture.
    pub fn set_view(
        renderer: &mut egui_wgpu::Renderer,
        device: &wgpu::Device,
        view: &wgpu::TextureView,
    ) {
        let Some(blit) = renderer.callback_resources.get_mut::<Self>() else {
            return;
        };
        blit.bind_group = Some(device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("viewer blit"),
            layout: &blit.pipeline.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&blit.sampler),
                },
            ],
        }));
    }

    /// The paint callback that draws the view into `rect`.
    pub fn callback(rect: egui::Rect) -> egui::PaintCallback {
        egui_wgpu::Callback::new_paint_callback(rect, Paint)
    }
}

struct Paint;

impl egui_wgpu::CallbackTrait for Paint {
    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        render_pass: &mut wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        let Some(blit) = resources.get::<ViewBlit>() else {
            return;
        };
        let Some(bind_group) = &blit.bind_group else {
            return;
        };
        render_pass.set_pipeline(&blit.pipeline);
        render_pass.set_bind_group(0, bind_group, &[]);
        render_pass.draw(0..3, 0..1);
    }
}
