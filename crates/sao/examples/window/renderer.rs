//! The example's frame, independent of any windowing library: a procedural
//! scene (ground, boxes, a sphere), its depth prepass, the SAO node and a
//! shading pass that multiplies the ambient term by the node's visibility.
//!
//! Per frame, [`Renderer::render`]:
//! 1. (re)creates the depth target when the size changed;
//! 2. `SaoNode::prepare` with that depth texture and the projection's
//!    [`sao::SaoCamera`] (the node reallocates its own targets on a size change);
//! 3. records the depth prepass, then `SaoNode::encode`, then the shading
//!    pass (which reads `SaoNode::output` with `textureLoad`), in one encoder.

use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3};

/// The depth prepass's format. Reversed-Z: cleared to 0 (the sky), nearer
/// surfaces have larger depth.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Vertical field of view, radians.
pub const FOV_Y: f32 = 1.0;
/// Near plane distance, world units (the far plane is at infinity).
pub const NEAR: f32 = 0.1;
/// The clear colour where no geometry is drawn (linear RGB).
pub const SKY: wgpu::Color = wgpu::Color {
    r: 0.42,
    g: 0.58,
    b: 0.82,
    a: 1.0,
};
/// The camera orbits the origin at this many radians a second.
pub const ORBIT_SPEED: f32 = 0.15;
/// AO sampling radius, world units (the boxes are 1 to 2.5 units tall).
pub const AO_RADIUS: f32 = 1.0;

/// One vertex of the scene mesh: world position, face normal, albedo.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Vertex {
    position: [f32; 3],
    normal: [f32; 3],
    albedo: [f32; 3],
}

/// The shading uniform block (matches `Frame` in scene.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct FrameUniform {
    view_proj: [[f32; 4]; 4],
    sun_dir: [f32; 4],
    sun_color: [f32; 4],
    ambient: [f32; 4],
}

/// An axis-aligned box turned about the vertical axis.
#[derive(Clone, Copy, Debug)]
pub struct SceneBox {
    /// Centre, world units.
    pub center: Vec3,
    /// Half the size along each local axis.
    pub half: Vec3,
    /// Rotation about +y, radians.
    pub yaw: f32,
    /// Linear RGB.
    pub albedo: [f32; 3],
}

/// The boxes standing on the ground (y = 0).
pub const BOXES: [SceneBox; 3] = [
    SceneBox {
        center: Vec3::new(0.0, 0.75, 0.0),
        half: Vec3::new(0.75, 0.75, 0.75),
        yaw: 0.0,
        albedo: [0.85, 0.45, 0.3],
    },
    SceneBox {
        center: Vec3::new(-2.2, 1.25, -1.3),
        half: Vec3::new(0.5, 1.25, 0.5),
        yaw: 0.5,
        albedo: [0.35, 0.55, 0.85],
    },
    SceneBox {
        center: Vec3::new(2.3, 0.3, -1.8),
        half: Vec3::new(0.9, 0.3, 0.6),
        yaw: -0.3,
        albedo: [0.5, 0.8, 0.45],
    },
];
/// The sphere resting on the ground: centre and radius.
pub const SPHERE: (Vec3, f32) = (Vec3::new(1.8, 0.7, 1.7), 0.7);
/// Half the side of the square ground plane.
pub const GROUND_HALF: f32 = 20.0;

/// Where the camera is at `time` seconds: (eye, look-at point).
pub fn camera(time: f32) -> (Vec3, Vec3) {
    let angle = time * ORBIT_SPEED;
    let eye = Vec3::new(6.5 * angle.cos(), 3.0, 6.5 * angle.sin());
    (eye, Vec3::new(0.0, 0.6, 0.0))
}

/// World to clip space at `time` for a `size` target: right-handed view,
/// reversed-Z infinite-far perspective (the projection
/// [`sao_camera`] describes to the node).
pub fn view_proj(size: (u32, u32), time: f32) -> Mat4 {
    let (eye, target) = camera(time);
    let aspect = size.0 as f32 / size.1.max(1) as f32;
    // wgpu's clip space is DirectX's: y up, depth in [0, 1].
    glam::camera::rh::proj::directx::perspective_infinite_reverse(FOV_Y, aspect, NEAR)
        * glam::camera::rh::view::look_at_mat4(eye, target, Vec3::Y)
}

/// The projection as the node needs it: the same field of view, near plane,
/// infinite far plane and reversed-Z as [`view_proj`].
pub fn sao_camera() -> sao::SaoCamera {
    sao::SaoCamera::perspective(
        f64::from(FOV_Y),
        f64::from(NEAR),
        f64::INFINITY,
        sao::DepthConvention::ReversedZ,
    )
}

/// What to ask the device for: the node's features and limits, raised to
/// the adapter's texture size limits so any window size works.
pub fn device_descriptor(adapter: &wgpu::Adapter) -> wgpu::DeviceDescriptor<'static> {
    wgpu::DeviceDescriptor {
        label: Some("sao example"),
        required_features: sao::SaoNode::required_features(),
        required_limits: sao::SaoNode::required_limits().using_resolution(adapter.limits()),
        ..Default::default()
    }
}

/// The scene mesh, the two pipelines, the depth target and the node.
pub struct Renderer {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
    uniform: wgpu::Buffer,
    layout: wgpu::BindGroupLayout,
    depth_pipeline: wgpu::RenderPipeline,
    shade_pipeline: wgpu::RenderPipeline,
    /// The depth target and its view (its size is the last frame's).
    depth: Option<(wgpu::Texture, wgpu::TextureView)>,
    node: sao::SaoNode,
    settings: sao::SaoSettings,
}

impl Renderer {
    /// Builds the scene and pipelines for colour targets of `color_format`
    /// (an sRGB format: the shader writes linear colour).
    pub fn new(
        device: &wgpu::Device,
        color_format: wgpu::TextureFormat,
    ) -> Result<Self, sao::SaoError> {
        use wgpu::util::DeviceExt;

        let (vertices, indices) = scene_mesh();
        let index_count = indices.len() as u32;
        let vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("scene vertices"),
            contents: bytemuck::cast_slice(&vertices),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let indices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("scene indices"),
            contents: bytemuck::cast_slice(&indices),
            usage: wgpu::BufferUsages::INDEX,
        });
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("scene frame"),
            size: std::mem::size_of::<FrameUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("scene"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    // R32Float is not filterable (without FLOAT32_FILTERABLE).
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("scene"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("scene.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("scene.wgsl").into()),
        });
        let vertex_layout = [Some(wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<Vertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x3],
        })];
        let pipeline = |label, fragment: Option<wgpu::FragmentState>, write, compare| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs"),
                    compilation_options: Default::default(),
                    buffers: &vertex_layout,
                },
                fragment,
                // Closed boxes and a sphere: no culling needed for
                // correctness, and the winding need not be consistent.
                primitive: wgpu::PrimitiveState::default(),
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(write),
                    depth_compare: Some(compare),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: Default::default(),
                multiview_mask: None,
                cache: None,
            })
        };
        // Reversed-Z: nearer is greater.
        let depth_pipeline = pipeline("depth prepass", None, true, wgpu::CompareFunction::Greater);
        let targets = [Some(wgpu::ColorTargetState {
            format: color_format,
            blend: None,
            write_mask: wgpu::ColorWrites::ALL,
        })];
        let shade_pipeline = pipeline(
            "shading",
            Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs"),
                compilation_options: Default::default(),
                targets: &targets,
            }),
            false,
            wgpu::CompareFunction::GreaterEqual,
        );
        Ok(Self {
            vertices,
            indices,
            index_count,
            uniform,
            layout,
            depth_pipeline,
            shade_pipeline,
            depth: None,
            node: sao::SaoNode::new(device, &sao::SaoDescriptor::default())?,
            settings: sao::SaoSettings {
                radius: AO_RADIUS,
                ..Default::default()
            },
        })
    }

    /// Renders one frame at `time` seconds into `target` (`size` pixels, the
    /// colour format given to [`Renderer::new`]) and submits it. With
    /// `ao_on` false the node is neither prepared nor encoded and the
    /// ambient term is unoccluded (visibility 1).
    pub fn render(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        target: &wgpu::TextureView,
        size: (u32, u32),
        ao_on: bool,
        time: f32,
    ) -> Result<(), sao::SaoError> {
        let (width, height) = (size.0.max(1), size.1.max(1));
        let stale = self
            .depth
            .as_ref()
            .is_none_or(|(t, _)| (t.width(), t.height()) != (width, height));
        if stale {
            let texture = device.create_texture(&wgpu::TextureDescriptor {
                label: Some("depth prepass"),
                size: wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: DEPTH_FORMAT,
                // TEXTURE_BINDING: the node reads it.
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            });
            let view = texture.create_view(&Default::default());
            self.depth = Some((texture, view));
        }
        let Some((depth, depth_view)) = &self.depth else {
            unreachable!("the depth target was just made");
        };

        let sun = Vec3::new(0.5, 0.8, 0.35).normalize();
        let frame = FrameUniform {
            view_proj: view_proj((width, height), time).to_cols_array_2d(),
            sun_dir: [sun.x, sun.y, sun.z, 0.0],
            sun_color: [0.5, 0.47, 0.42, 0.0],
            ambient: [0.5, 0.54, 0.62, if ao_on { 1.0 } else { 0.0 }],
        };
        queue.write_buffer(&self.uniform, 0, bytemuck::bytes_of(&frame));

        if ao_on {
            let inputs = sao::SaoInputs {
                depth,
                normals: None,
                second_layer: None,
            };
            self.node
                .prepare(device, queue, &inputs, &sao_camera(), &self.settings)?;
        }
        // After `prepare`, which may have reallocated the output. Cheap; an
        // engine would cache it until the output texture changes.
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("scene"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.uniform.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(self.node.output()),
                },
            ],
        });

        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("frame"),
        });
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("depth prepass"),
                color_attachments: &[],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: depth_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(0.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            self.draw_scene(&mut pass, &self.depth_pipeline, &bind_group);
        }
        if ao_on {
            // Compute passes: depth in, visibility out.
            self.node.encode(&mut encoder);
        }
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("shading"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: target,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(SKY),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                // The prepass's depth, tested but not written.
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: depth_view,
                    depth_ops: None,
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            self.draw_scene(&mut pass, &self.shade_pipeline, &bind_group);
        }
        queue.submit([encoder.finish()]);
        Ok(())
    }

    fn draw_scene(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        pipeline: &wgpu::RenderPipeline,
        bind_group: &wgpu::BindGroup,
    ) {
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, bind_group, &[]);
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..self.index_count, 0, 0..1);
    }
}

/// The whole scene as one world-space triangle list.
fn scene_mesh() -> (Vec<Vertex>, Vec<u32>) {
    let mut vertices = Vec::new();
    let mut indices = Vec::new();
    let mut quad = |corners: [Vec3; 4], normal: Vec3, albedo: [f32; 3]| {
        let base = vertices.len() as u32;
        for c in corners {
            vertices.push(Vertex {
                position: c.into(),
                normal: normal.into(),
                albedo,
            });
        }
        indices.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
    };
    let g = GROUND_HALF;
    quad(
        [
            Vec3::new(-g, 0.0, -g),
            Vec3::new(-g, 0.0, g),
            Vec3::new(g, 0.0, g),
            Vec3::new(g, 0.0, -g),
        ],
        Vec3::Y,
        [0.62, 0.6, 0.56],
    );
    for b in BOXES {
        let rotation = glam::Quat::from_rotation_y(b.yaw);
        // Each face: its outward axis and the two axes spanning it.
        for (n, u, v) in [
            (Vec3::X, Vec3::Y, Vec3::Z),
            (Vec3::Y, Vec3::Z, Vec3::X),
            (Vec3::Z, Vec3::X, Vec3::Y),
        ] {
            for sign in [1.0, -1.0] {
                let (n, u) = (n * sign, u * sign);
                let corner = |a: f32, c: f32| b.center + rotation * ((n + u * a + v * c) * b.half);
                quad(
                    [
                        corner(-1.0, -1.0),
                        corner(1.0, -1.0),
                        corner(1.0, 1.0),
                        corner(-1.0, 1.0),
                    ],
                    rotation * n,
                    b.albedo,
                );
            }
        }
    }
    // A UV sphere.
    let (center, radius) = SPHERE;
    let (rings, segments) = (16u32, 32u32);
    let base = vertices.len() as u32;
    for i in 0..=rings {
        let theta = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..=segments {
            let phi = std::f32::consts::TAU * j as f32 / segments as f32;
            let n = Vec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            );
            vertices.push(Vertex {
                position: (center + n * radius).into(),
                normal: n.into(),
                albedo: [0.9, 0.9, 0.88],
            });
        }
    }
    for i in 0..rings {
        for j in 0..segments {
            let a = base + i * (segments + 1) + j;
            let b = a + segments + 1;
            indices.extend([a, b, a + 1, a + 1, b, b + 1]);
        }
    }
    (vertices, indices)
}
