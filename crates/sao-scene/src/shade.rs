//! The shading composite (`shade.wgsl`): reads the prepass normals and the
//! SAO visibility, writes an Rgba8Unorm image (sun plus ambient, the ambient
//! term times visibility).

use glam::Vec3;

/// The shading formula (`shading.wgsl`: `SKY_COLOR`, `shade_lit`,
/// `display_encode`), for a composite of one's own to prepend to its
/// source, as `shade.wgsl` and the viewer's display pass do.
pub const SHADING_WGSL: &str = include_str!("shading.wgsl");

/// What the shading composite shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShadeMode {
    /// Sun plus ambient, ambient times SAO visibility.
    WithAo = 0,
    /// The same without AO.
    WithoutAo = 1,
    /// Visibility alone, grey.
    AoOnly = 2,
}

/// Composites normals and SAO visibility into an Rgba8Unorm image.
pub struct Shader {
    pipeline: wgpu::ComputePipeline,
    uniform: wgpu::Buffer,
}

impl Shader {
    /// Compiles the composite.
    pub fn new(device: &wgpu::Device) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("shade"),
            source: wgpu::ShaderSource::Wgsl(
                format!("{SHADING_WGSL}\n{}", include_str!("shade.wgsl")).into(),
            ),
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("shade"),
            layout: None,
            module: &module,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        });
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("shade"),
            size: 16,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self { pipeline, uniform }
    }

    /// Records the composite into `out` (Rgba8Unorm, `STORAGE_BINDING`).
    /// `normals`: the prepass's normal target; `ao`: the SAO node's output.
    #[allow(clippy::too_many_arguments)]
    pub fn encode(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        normals: &wgpu::TextureView,
        ao: &wgpu::TextureView,
        out: &wgpu::Texture,
        sun_view_dir: Vec3,
        mode: ShadeMode,
    ) {
        let s = sun_view_dir.normalize_or(Vec3::Z);
        queue.write_buffer(
            &self.uniform,
            0,
            bytemuck::cast_slice(&[s.x, s.y, s.z, mode as u32 as f32]),
        );
        let out_view = out.create_view(&Default::default());
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shade"),
            layout: &self.pipeline.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.uniform.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(normals),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(ao),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: wgpu::BindingResource::TextureView(&out_view),
                },
            ],
        });
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("shade"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.dispatch_workgroups(out.width().div_ceil(8), out.height().div_ceil(8), 1);
    }
}
