//! What the scene's passes (prepass, peel, transparency, shading) create
//! alike: render targets, uniform buffers, bind groups, vertex buffer
//! layouts, two-sided render pipelines with a depth test, and render passes.

use crate::View;
use crate::gpu::{COLOR_STRIDE, GpuScene};
use glam::DMat4;

/// The vertex buffer of positions and normals (slot 0; locations 0 and 1).
pub(crate) const POSITION_NORMAL: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
    array_stride: 24,
    step_mode: wgpu::VertexStepMode::Vertex,
    attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3],
};

/// The vertex colours (location 3).
pub(crate) const COLOR: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
    array_stride: COLOR_STRIDE,
    step_mode: wgpu::VertexStepMode::Vertex,
    attributes: &wgpu::vertex_attr_array![3 => Unorm8x4],
};

/// The per-vertex object indices (location 4).
pub(crate) const OBJECT_ID: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
    array_stride: 4,
    step_mode: wgpu::VertexStepMode::Vertex,
    attributes: &wgpu::vertex_attr_array![4 => Uint32],
};

/// A render target a pass writes and later passes read or copy
/// (`RENDER_ATTACHMENT | TEXTURE_BINDING | COPY_SRC`).
pub(crate) fn render_target(
    device: &wgpu::Device,
    label: &str,
    format: wgpu::TextureFormat,
    (width, height): (u32, u32),
    samples: u32,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: samples,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    })
}

/// A uniform buffer of `size` bytes, written each frame.
pub(crate) fn uniform_buffer(device: &wgpu::Device, label: &str, size: u64) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// The layout entry of a uniform buffer both stages read.
pub(crate) fn uniform_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// A pipeline layout of the one bind group `layout`.
pub(crate) fn pipeline_layout(
    device: &wgpu::Device,
    label: &str,
    layout: &wgpu::BindGroupLayout,
) -> wgpu::PipelineLayout {
    device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(label),
        bind_group_layouts: &[Some(layout)],
        immediate_size: 0,
    })
}

/// A bind group of `resources`, bound at 0, 1, 2, ... in order.
pub(crate) fn bind_group(
    device: &wgpu::Device,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    resources: &[wgpu::BindingResource<'_>],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry<'_>> = (0u32..)
        .zip(resources)
        .map(|(binding, resource)| wgpu::BindGroupEntry {
            binding,
            resource: resource.clone(),
        })
        .collect();
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout,
        entries: &entries,
    })
}

/// A depth test into `format` (`Less`, or `Greater` when `reversed_z`),
/// writing depth when `write`.
pub(crate) fn depth_test(
    format: wgpu::TextureFormat,
    write: bool,
    reversed_z: bool,
) -> wgpu::DepthStencilState {
    wgpu::DepthStencilState {
        format,
        depth_write_enabled: Some(write),
        depth_compare: Some(if reversed_z {
            wgpu::CompareFunction::Greater
        } else {
            wgpu::CompareFunction::Less
        }),
        stencil: Default::default(),
        bias: Default::default(),
    }
}

/// Everything that differs between the scene's render pipelines (all
/// two-sided triangle lists with a depth test).
pub(crate) struct ScenePipeline<'a> {
    pub label: &'a str,
    pub layout: &'a wgpu::PipelineLayout,
    pub module: &'a wgpu::ShaderModule,
    pub vs: &'a str,
    /// The fragment entry point; `None`: depth only.
    pub fs: Option<&'a str>,
    /// Pipeline-overridable constants of both stages.
    pub constants: &'a [(&'a str, f64)],
    pub buffers: &'a [Option<wgpu::VertexBufferLayout<'a>>],
    pub targets: &'a [Option<wgpu::ColorTargetState>],
    pub depth: wgpu::DepthStencilState,
    pub samples: u32,
}

impl ScenePipeline<'_> {
    /// Compiles it.
    pub(crate) fn create(&self, device: &wgpu::Device) -> wgpu::RenderPipeline {
        let compilation_options = || wgpu::PipelineCompilationOptions {
            constants: self.constants,
            ..Default::default()
        };
        device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(self.label),
            layout: Some(self.layout),
            vertex: wgpu::VertexState {
                module: self.module,
                entry_point: Some(self.vs),
                compilation_options: compilation_options(),
                buffers: self.buffers,
            },
            fragment: self.fs.map(|entry| wgpu::FragmentState {
                module: self.module,
                entry_point: Some(entry),
                compilation_options: compilation_options(),
                targets: self.targets,
            }),
            primitive: wgpu::PrimitiveState {
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(self.depth.clone()),
            multisample: wgpu::MultisampleState {
                count: self.samples,
                ..Default::default()
            },
            multiview_mask: None,
            cache: None,
        })
    }
}

/// A colour attachment cleared to `clear` and stored.
pub(crate) fn color_attachment(
    view: &wgpu::TextureView,
    clear: wgpu::Color,
) -> wgpu::RenderPassColorAttachment<'_> {
    wgpu::RenderPassColorAttachment {
        view,
        depth_slice: None,
        resolve_target: None,
        ops: wgpu::Operations {
            load: wgpu::LoadOp::Clear(clear),
            store: wgpu::StoreOp::Store,
        },
    }
}

/// Begins a render pass into `colors` and the depth (+ stencil, where
/// `depth_format` has one) `depth`: cleared to `clear` (stencil 0), or
/// loaded when `clear` is `None`; both stored.
pub(crate) fn begin_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    colors: &[Option<wgpu::RenderPassColorAttachment<'_>>],
    depth: &wgpu::TextureView,
    depth_format: wgpu::TextureFormat,
    clear: Option<f32>,
) -> wgpu::RenderPass<'e> {
    let (depth_load, stencil_load) = match clear {
        Some(d) => (wgpu::LoadOp::Clear(d), wgpu::LoadOp::Clear(0)),
        None => (wgpu::LoadOp::Load, wgpu::LoadOp::Load),
    };
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: colors,
        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
            view: depth,
            depth_ops: Some(wgpu::Operations {
                load: depth_load,
                store: wgpu::StoreOp::Store,
            }),
            stencil_ops: depth_format
                .has_stencil_aspect()
                .then_some(wgpu::Operations {
                    load: stencil_load,
                    store: wgpu::StoreOp::Store,
                }),
        }),
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

/// The view-projection and model-view matrices of `scene` seen from `view`
/// (column-major, in that order): the model-view in f64, where the scene
/// origin's translation cancels the eye's, cast last.
pub(crate) fn matrices(scene: &GpuScene, view: &View, projection: DMat4) -> [f32; 32] {
    let v = view.view_matrix() * DMat4::from_translation(scene.origin);
    let vp = projection * v;
    let mut data = [0.0f32; 32];
    data[..16].copy_from_slice(&vp.as_mat4().to_cols_array());
    data[16..].copy_from_slice(&v.as_mat4().to_cols_array());
    data
}

/// Binds the scene's positions and normals (slot 0) and indices, and draws
/// the objects whose `visible` flag is set (all when `visible` is empty).
pub(crate) fn draw(pass: &mut wgpu::RenderPass<'_>, scene: &GpuScene, visible: &[bool]) {
    pass.set_vertex_buffer(0, scene.vertices.slice(..));
    pass.set_index_buffer(scene.indices.slice(..), wgpu::IndexFormat::Uint32);
    for run in scene.visible_runs(visible) {
        pass.draw_indexed(run, 0, 0..1);
    }
}
