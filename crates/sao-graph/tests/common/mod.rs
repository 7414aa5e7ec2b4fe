//! Shared by the GPU tests and the example: one device per test binary whose
//! validation errors panic, texture readback, and a frame of a procedural scene.
#![allow(dead_code)]

use std::sync::OnceLock;

/// What to tell someone whose machine has no adapter (GPU tests fail, never skip).
pub const NO_ADAPTER_HELP: &str = "no wgpu adapter found. On a machine without a GPU install \
Mesa's lavapipe (Vulkan on the CPU): `apt-get install -y libvulkan1 mesa-vulkan-drivers`, then \
run with WGPU_BACKEND=vulkan";

pub struct Gpu {
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
}

/// The first adapter (WGPU_BACKEND respected), with TIMESTAMP_QUERY when it
/// has it; panics with the install hint when there is none.
pub fn gpu() -> &'static Gpu {
    static GPU: OnceLock<Gpu> = OnceLock::new();
    GPU.get_or_init(|| {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter =
            pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions::default()))
                .unwrap_or_else(|e| panic!("{NO_ADAPTER_HELP} ({e})"));
        sao::SaoNode::check_support(&adapter).unwrap_or_else(|e| panic!("{e}"));
        let optional = wgpu::Features::TIMESTAMP_QUERY;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("sao-graph tests"),
            required_features: sao::SaoNode::required_features() | (adapter.features() & optional),
            required_limits:
                sao::SaoNode::required_limits().using_resolution(wgpu::Limits::default()),
            ..Default::default()
        }))
        .unwrap_or_else(|e| panic!("request_device failed: {e}"));
        device.on_uncaptured_error(std::sync::Arc::new(|e: wgpu::Error| {
            panic!("wgpu validation error: {e}")
        }));
        Gpu {
            adapter,
            device,
            queue,
        }
    })
}

/// Copies a whole single-level texture and returns its texels tightly packed.
pub fn read_bytes(gpu: &Gpu, texture: &wgpu::Texture) -> Vec<u8> {
    let bpp = texture
        .format()
        .block_copy_size(None)
        .expect("a colour format");
    let (w, h) = (texture.width(), texture.height());
    let row =
        (w * bpp).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: u64::from(row * h),
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    encoder.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(row),
                rows_per_image: None,
            },
        },
        texture.size(),
    );
    gpu.queue.submit([encoder.finish()]);
    buffer
        .slice(..)
        .map_async(wgpu::MapMode::Read, |r| r.expect("map readback"));
    gpu.device
        .poll(wgpu::PollType::wait_indefinitely())
        .expect("poll");
    let mapped = buffer.slice(..).get_mapped_range().expect("mapped");
    (0..h)
        .flat_map(|y| {
            let start = (y * row) as usize;
            mapped[start..start + (w * bpp) as usize].to_vec()
        })
        .collect()
}

/// IEEE half to f32 (the Rgba16Float targets).
pub fn half_to_f32(h: u16) -> f32 {
    let sign = if h & 0x8000 != 0 { -1.0 } else { 1.0 };
    let exp = i32::from((h >> 10) & 0x1f);
    let frac = f32::from(h & 0x3ff);
    match exp {
        0 => sign * frac * 2f32.powi(-24),
        31 if frac == 0.0 => sign * f32::INFINITY,
        31 => f32::NAN,
        e => sign * (1.0 + frac / 1024.0) * 2f32.powi(e - 15),
    }
}

/// A float texture as f32 channels (Rg32Float, R32Float, Rgba16Float).
pub fn read_floats(gpu: &Gpu, texture: &wgpu::Texture) -> Vec<f32> {
    let bytes = read_bytes(gpu, texture);
    match texture.format() {
        wgpu::TextureFormat::Rgba16Float => bytemuck::pod_collect_to_vec::<u8, u16>(&bytes)
            .into_iter()
            .map(half_to_f32)
            .collect(),
        _ => bytemuck::pod_collect_to_vec(&bytes),
    }
}

/// The camera the graph tests render with: reversed-Z, infinite far plane.
pub fn camera(view: &sao_scene::View) -> sao::SaoCamera {
    sao::SaoCamera::perspective(
        view.fov_y,
        view.near,
        f64::INFINITY,
        sao::DepthConvention::ReversedZ,
    )
}
