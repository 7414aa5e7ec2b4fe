//! The sum as a wgpu compute kernel (`shaders/disk_ao.wgsl`): the same walk,
//! tree and pass logic as [`crate::cpu`]. Inputs per pass: the node array, the
//! receivers, per-node weights; output per receiver: `vec4(Σ shadow·v, Σ shadow)`,
//! read back so the next pass's weights can be built. Receivers are dispatched
//! in chunks, one submission each, so no single submission runs long.

use crate::passes::{self, Gathered};
use crate::{Elements, Error, Settings, ShadowForm, Tree, VertexAo};
use glam::Vec3;
use wgpu::util::DeviceExt;

/// The kernel's WGSL source.
pub const SHADER: &str = include_str!("shaders/disk_ao.wgsl");

/// Threads per workgroup (the shader's `@workgroup_size`).
const WORKGROUP: u32 = 64;
/// Receivers per submission.
const CHUNK: u32 = 1 << 15;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Params {
    node_count: u32,
    receiver_offset: u32,
    receiver_count: u32,
    row: u32,
    descend: f32,
    _pad: [u32; 3],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Receiver {
    position: [f32; 3],
    element: u32,
    normal: [f32; 3],
    _pad: u32,
}

/// What a binding holds; binding indices follow the slice order.
#[derive(Clone, Copy)]
enum Slot {
    Uniform,
    Read,
    ReadWrite,
}

const SLOTS: [Slot; 5] = [
    Slot::Uniform,
    Slot::Read,
    Slot::Read,
    Slot::Read,
    Slot::ReadWrite,
];

/// Compiled pipelines (one per [`ShadowForm`]). Creation compiles; [`GpuVertexAo::compute`]
/// uploads, dispatches and reads back. Needs only default limits; meshes
/// whose nodes exceed the device's `max_storage_buffer_binding_size` (48 bytes
/// per node, about 2 nodes per vertex for the hierarchy) give [`Error::TooLarge`].
pub struct GpuVertexAo {
    layout: wgpu::BindGroupLayout,
    printed: wgpu::ComputePipeline,
    solid_angle: wgpu::ComputePipeline,
}

impl GpuVertexAo {
    /// Compiles the kernel for both shadow forms.
    pub fn new(device: &wgpu::Device) -> Self {
        let entries: Vec<_> = SLOTS
            .iter()
            .enumerate()
            .map(|(i, slot)| wgpu::BindGroupLayoutEntry {
                binding: i as u32,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: match slot {
                        Slot::Uniform => wgpu::BufferBindingType::Uniform,
                        Slot::Read => wgpu::BufferBindingType::Storage { read_only: true },
                        Slot::ReadWrite => wgpu::BufferBindingType::Storage { read_only: false },
                    },
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            })
            .collect();
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("vertex ao"),
            entries: &entries,
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("vertex ao"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("vertex ao"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = |form: ShadowForm| {
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some("vertex ao"),
                layout: Some(&pipeline_layout),
                module: &module,
                entry_point: Some("main"),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants: &[("FORM", f64::from(form.code()))],
                    zero_initialize_workgroup_memory: false,
                },
                cache: None,
            })
        };
        Self {
            printed: pipeline(ShadowForm::Printed),
            solid_angle: pipeline(ShadowForm::SolidAngle),
            layout,
        }
    }

    /// Accessibility and bent normals of every element (builds the tree
    /// `settings.method` asks for). Blocks until the GPU is done.
    pub fn compute(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        elements: &Elements,
        settings: &Settings,
    ) -> Result<VertexAo, Error> {
        settings.validate()?;
        let tree = settings.tree(elements);
        self.compute_with(device, queue, elements, &tree, settings)
    }

    /// [`GpuVertexAo::compute`] over a tree built beforehand from `elements`.
    pub fn compute_with(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        elements: &Elements,
        tree: &Tree,
        settings: &Settings,
    ) -> Result<VertexAo, Error> {
        settings.validate()?;
        let n = elements.len();
        if n == 0 {
            return Ok(VertexAo::default());
        }
        let limit = device
            .limits()
            .max_storage_buffer_binding_size
            .min(device.limits().max_buffer_size);
        let node_bytes = tree.bytes().max(size_of::<crate::Node>()) as u64;
        if node_bytes > limit || (n as u64) * 32 > limit || n >= u32::MAX as usize {
            return Err(Error::TooLarge(format!(
                "{} nodes ({node_bytes} bytes) and {n} receivers; the binding limit is {limit} bytes",
                tree.nodes().len()
            )));
        }
        let storage = |label, contents: &[u8], usage| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage: wgpu::BufferUsages::STORAGE | usage,
            })
        };
        let padding = [crate::Node::default()];
        let node_slice = if tree.nodes().is_empty() {
            &padding[..]
        } else {
            tree.nodes()
        };
        let nodes = storage(
            "vertex ao nodes",
            bytemuck::cast_slice(node_slice),
            wgpu::BufferUsages::empty(),
        );
        let receivers: Vec<Receiver> = (0..n)
            .map(|i| Receiver {
                position: elements.positions()[i].to_array(),
                element: i as u32,
                normal: elements.normals()[i].to_array(),
                _pad: 0,
            })
            .collect();
        let receivers = storage(
            "vertex ao receivers",
            bytemuck::cast_slice(&receivers),
            wgpu::BufferUsages::empty(),
        );
        let out_size = (n * 16) as u64;
        let out = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("vertex ao gathered"),
            size: out_size,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("vertex ao readback"),
            size: out_size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let ones = vec![1.0f32; node_slice.len()];
        let weights = storage(
            "vertex ao weights",
            bytemuck::cast_slice(&ones),
            wgpu::BufferUsages::COPY_DST,
        );
        let pipeline = match settings.form {
            ShadowForm::Printed => &self.printed,
            ShadowForm::SolidAngle => &self.solid_angle,
        };
        let node_count = tree.nodes().len() as u32;
        let descend = settings.descend();
        passes::run(tree, elements.normals(), settings, |w| {
            queue.write_buffer(&weights, 0, bytemuck::cast_slice(w.unwrap_or(&ones)));
            for offset in (0..n as u32).step_by(CHUNK as usize) {
                let count = CHUNK.min(n as u32 - offset);
                let groups = count.div_ceil(WORKGROUP);
                let gx = groups.min(65535);
                let gy = groups.div_ceil(gx);
                let params = Params {
                    node_count,
                    receiver_offset: offset,
                    receiver_count: count,
                    row: gx * WORKGROUP,
                    descend,
                    _pad: [0; 3],
                };
                let params = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("vertex ao params"),
                    contents: bytemuck::bytes_of(&params),
                    usage: wgpu::BufferUsages::UNIFORM,
                });
                let resources = [&params, &nodes, &receivers, &weights, &out];
                let entries: Vec<_> = resources
                    .iter()
                    .enumerate()
                    .map(|(i, b)| wgpu::BindGroupEntry {
                        binding: i as u32,
                        resource: b.as_entire_binding(),
                    })
                    .collect();
                let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("vertex ao"),
                    layout: &self.layout,
                    entries: &entries,
                });
                let mut encoder = device.create_command_encoder(&Default::default());
                {
                    let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                        label: Some("vertex ao"),
                        timestamp_writes: None,
                    });
                    pass.set_pipeline(pipeline);
                    pass.set_bind_group(0, &bind, &[]);
                    pass.dispatch_workgroups(gx, gy, 1);
                }
                queue.submit([encoder.finish()]);
            }
            read(device, queue, &out, &readback, out_size)
        })
    }
}

/// Copies `out` into `readback`, waits, and decodes one [`Gathered`] per receiver.
fn read(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    out: &wgpu::Buffer,
    readback: &wgpu::Buffer,
    size: u64,
) -> Result<Vec<Gathered>, Error> {
    let mut encoder = device.create_command_encoder(&Default::default());
    encoder.copy_buffer_to_buffer(out, 0, readback, 0, size);
    queue.submit([encoder.finish()]);
    let slice = readback.slice(..);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| Error::Gpu(e.to_string()))?;
    rx.recv()
        .map_err(|e| Error::Gpu(e.to_string()))?
        .map_err(|e| Error::Gpu(e.to_string()))?;
    let view = slice
        .get_mapped_range()
        .map_err(|e| Error::Gpu(e.to_string()))?;
    let result = bytemuck::cast_slice::<u8, [f32; 4]>(&view)
        .iter()
        .map(|v| Gathered {
            shadow: v[3],
            towards: Vec3::new(v[0], v[1], v[2]),
        })
        .collect();
    drop(view);
    readback.unmap();
    Ok(result)
}
