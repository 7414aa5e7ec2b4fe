//! The viewport passes (`viewport.wgsl`) of a camera whose viewport is
//! smaller than its render target: [`ViewportPipelines`] (created with the
//! other pipelines) and the recording of `crop` (the viewport rectangle of
//! Bevy's target-sized prepass depth and normals to viewport-sized
//! textures, before SAO's passes) and `place` (SAO's visibility into the
//! rectangle of the target-sized output PBR reads, after them).

use std::num::NonZeroU64;

use bevy::asset::{Assets, Handle};
use bevy::color::LinearRgba;
use bevy::core_pipeline::prepass::NORMAL_PREPASS_FORMAT;
use bevy::render::render_resource::binding_types::{
    texture_2d, texture_depth_2d, uniform_buffer_sized,
};
use bevy::render::render_resource::*;
use bevy::render::renderer::RenderDevice;
use bevy::shader::Shader;

use crate::view::ViewportRect;

/// Depth format of the cropped depth (Bevy's prepass depth format).
pub(crate) const CROP_DEPTH_FORMAT: TextureFormat = TextureFormat::Depth32Float;
/// Format of the cropped normals (Bevy's normal prepass format).
pub(crate) const CROP_NORMAL_FORMAT: TextureFormat = NORMAL_PREPASS_FORMAT;

/// The shader asset (main world, cloned to the render world).
pub(crate) fn add_shader(assets: &mut Assets<Shader>) -> Handle<Shader> {
    assets.add(Shader::from_wgsl(
        include_str!("viewport.wgsl"),
        "bevy_sao/viewport.wgsl",
    ))
}

/// The crop and place pipelines and their layouts.
pub(crate) struct ViewportPipelines {
    pub crop_layout: BindGroupLayoutDescriptor,
    pub place_layout: BindGroupLayoutDescriptor,
    pub crop: CachedRenderPipelineId,
    pub place: CachedRenderPipelineId,
}

impl ViewportPipelines {
    /// Queues both pipelines; `output` is the visibility texture's format.
    pub fn new(cache: &PipelineCache, shader: &Handle<Shader>, output: TextureFormat) -> Self {
        let rect = uniform_buffer_sized(
            false,
            NonZeroU64::new(std::mem::size_of::<ViewportRect>() as u64),
        );
        let float = TextureSampleType::Float { filterable: false };
        let f = ShaderStages::FRAGMENT;
        let crop_layout = BindGroupLayoutDescriptor::new(
            "sao viewport crop",
            &BindGroupLayoutEntries::sequential(f, (rect, texture_depth_2d(), texture_2d(float))),
        );
        let place_layout = BindGroupLayoutDescriptor::new(
            "sao viewport place",
            &BindGroupLayoutEntries::with_indices(f, ((0, rect), (3, texture_2d(float)))),
        );
        let vertex = VertexState {
            shader: shader.clone(),
            entry_point: Some("vs".into()),
            ..Default::default()
        };
        let target = |format| {
            vec![Some(ColorTargetState {
                format,
                blend: None,
                write_mask: ColorWrites::ALL,
            })]
        };
        let crop = cache.queue_render_pipeline(RenderPipelineDescriptor {
            label: Some("sao viewport crop".into()),
            layout: vec![crop_layout.clone()],
            vertex: vertex.clone(),
            fragment: Some(FragmentState {
                shader: shader.clone(),
                entry_point: Some("crop".into()),
                targets: target(CROP_NORMAL_FORMAT),
                ..Default::default()
            }),
            depth_stencil: Some(DepthStencilState {
                format: CROP_DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(CompareFunction::Always),
                stencil: StencilState::default(),
                bias: DepthBiasState::default(),
            }),
            ..Default::default()
        });
        let place = cache.queue_render_pipeline(RenderPipelineDescriptor {
            label: Some("sao viewport place".into()),
            layout: vec![place_layout.clone()],
            vertex,
            fragment: Some(FragmentState {
                shader: shader.clone(),
                entry_point: Some("place".into()),
                targets: target(output),
                ..Default::default()
            }),
            ..Default::default()
        });
        Self {
            crop_layout,
            place_layout,
            crop,
            place,
        }
    }
}

/// Records the crop: `depth` and `normals` (target-sized) inside `rect`
/// into `depth_out` and `normals_out` (viewport-sized).
#[allow(clippy::too_many_arguments)]
pub(crate) fn encode_crop(
    encoder: &mut CommandEncoder,
    device: &RenderDevice,
    pipeline: &RenderPipeline,
    layout: &BindGroupLayout,
    rect: &Buffer,
    depth: &TextureView,
    normals: &TextureView,
    (depth_out, normals_out): (&TextureView, &TextureView),
) {
    let group = device.create_bind_group(
        "sao viewport crop",
        layout,
        &BindGroupEntries::sequential((rect.as_entire_binding(), depth, normals)),
    );
    let mut pass = encoder.begin_render_pass(&RenderPassDescriptor {
        label: Some("sao viewport crop"),
        color_attachments: &[Some(RenderPassColorAttachment {
            view: normals_out,
            depth_slice: None,
            resolve_target: None,
            ops: Operations {
                load: LoadOp::Clear(LinearRgba::BLACK.into()),
                store: StoreOp::Store,
            },
        })],
        depth_stencil_attachment: Some(RenderPassDepthStencilAttachment {
            view: depth_out,
            depth_ops: Some(Operations {
                load: LoadOp::Clear(0.0),
                store: StoreOp::Store,
            }),
            stencil_ops: None,
        }),
        ..Default::default()
    });
    pass.set_pipeline(pipeline);
    pass.set_bind_group(0, &group, &[]);
    pass.draw(0..3, 0..1);
}

/// Records the place: `visibility` (viewport-sized) into `rect` of `output`
/// (target-sized, cleared to 1 outside it).
#[allow(clippy::too_many_arguments)]
pub(crate) fn encode_place(
    encoder: &mut CommandEncoder,
    device: &RenderDevice,
    pipeline: &RenderPipeline,
    layout: &BindGroupLayout,
    rect_buffer: &Buffer,
    rect: ViewportRect,
    visibility: &TextureView,
    output: &TextureView,
) {
    let group = device.create_bind_group(
        "sao viewport place",
        layout,
        &BindGroupEntries::with_indices(((0, rect_buffer.as_entire_binding()), (3, visibility))),
    );
    let mut pass = encoder.begin_render_pass(&RenderPassDescriptor {
        label: Some("sao viewport place"),
        color_attachments: &[Some(RenderPassColorAttachment {
            view: output,
            depth_slice: None,
            resolve_target: None,
            ops: Operations {
                load: LoadOp::Clear(LinearRgba::WHITE.into()),
                store: StoreOp::Store,
            },
        })],
        ..Default::default()
    });
    pass.set_viewport(
        rect.origin[0] as f32,
        rect.origin[1] as f32,
        rect.size[0] as f32,
        rect.size[1] as f32,
        0.0,
        1.0,
    );
    pass.set_pipeline(pipeline);
    pass.set_bind_group(0, &group, &[]);
    pass.draw(0..3, 0..1);
}
