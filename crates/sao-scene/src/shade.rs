//! The shading composite (`shade.wgsl`): reads the prepass normals and the
//! SAO visibility, writes an Rgba8Unorm image (sun plus ambient, the ambient
//! term times visibility).

use glam::Vec3;

/// The shading formula (`shading.wgsl`: `SKY_COLOR`, `shade_lit`,
/// `display_encode`), for a composite of one's own to prepend to its
/// source, as `shade.wgsl` and the viewer's display pass do.
pub const SHADING_WGSL: &str = include_str!("shading.wgsl");

/// A shader module of `source` with [`SHADING_WGSL`] prepended, so that
/// `source` can call the shading formula.
pub fn shading_module(device: &wgpu::Device, label: &str, source: &str) -> wgpu::ShaderModule {
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(format!("{SHADING_WGSL}\n{source}").into()),
    })
}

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
        let module = shading_module(device, "shade", include_str!("shade.wgsl"));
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
        let bind_group = crate::pipeline::bind_group(
            device,
            "shade",
            &self.pipeline.get_bind_group_layout(0),
            &[
                self.uniform.as_entire_binding(),
                wgpu::BindingResource::TextureView(normals),
                wgpu::BindingResource::TextureView(ao),
                wgpu::BindingResource::TextureView(&out_view),
            ],
        );
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("shade"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.dispatch_workgroups(out.width().div_ceil(8), out.height().div_ceil(8), 1);
    }
}
