//! The one home of what the workspace's tests, examples, benches and the
//! viewer's screenshot share: a headless device ([`Gpu`]) whose absence says
//! how to install lavapipe ([`NO_ADAPTER_HELP`]), texture readback
//! ([`read_texture`]) and half-float decoding ([`f16_to_f32`], via `half`).

/// What to tell someone whose machine has no adapter (GPU tests fail with
/// it, never skip).
pub const NO_ADAPTER_HELP: &str = "no wgpu adapter found. On a machine without a GPU install Mesa's \
lavapipe (Vulkan on the CPU), Mesa 25 from Debian bookworm-backports: `sudo scripts/install-lavapipe.sh` \
(or `apt-get install -y libvulkan1 mesa-vulkan-drivers`: the stock bookworm Mesa 22.3.6 runs the node \
but has no real pass timestamps and no ray queries), then run with WGPU_BACKEND=vulkan";

/// What to tell someone whose adapter has no ray queries (the ray-query test
/// fails with it, never skips).
pub const NO_RAY_QUERY_HELP: &str = "the adapter has no ray queries (wgpu's EXPERIMENTAL_RAY_QUERY). \
Lavapipe has them from Mesa 25: on Debian bookworm run `sudo scripts/install-lavapipe.sh` (Mesa 25 from \
bookworm-backports; the stock Mesa 22.3.6 lacks VK_KHR_ray_query), then run with WGPU_BACKEND=vulkan";

/// IEEE binary16 bits to f32 (infinities stay infinite, NaN stays NaN).
pub fn f16_to_f32(bits: u16) -> f32 {
    half::f16::from_bits(bits).to_f32()
}

/// Little-endian binary16 bytes (an Rgba16Float or R16Float readback) to f32s.
pub fn f16_bytes_to_f32(bytes: &[u8]) -> Vec<f32> {
    bytes
        .chunks_exact(2)
        .map(|b| f16_to_f32(u16::from_le_bytes([b[0], b[1]])))
        .collect()
}

/// Copies mip `level` of `texture` (its depth aspect for depth formats) to
/// the CPU and returns its texels tightly packed, `bytes_per_texel` each
/// (for a depth format, 4 for Depth32Float's depth aspect). Blocks until the
/// copy is done. Errors (a failed map, a lost device) are returned as text.
pub fn read_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
    level: u32,
    bytes_per_texel: u32,
) -> Result<Vec<u8>, String> {
    let (w, h) = (
        (texture.width() >> level).max(1),
        (texture.height() >> level).max(1),
    );
    let row = (w * bytes_per_texel).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
        * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: u64::from(row * h),
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let aspect = if texture.format().is_depth_stencil_format() {
        wgpu::TextureAspect::DepthOnly
    } else {
        wgpu::TextureAspect::All
    };
    let mut encoder = device.create_command_encoder(&Default::default());
    encoder.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: level,
            origin: wgpu::Origin3d::ZERO,
            aspect,
        },
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(row),
                rows_per_image: None,
            },
        },
        wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
    );
    queue.submit([encoder.finish()]);
    let mapped = map_blocking(device, &buffer)?;
    let mut out = Vec::with_capacity((w * h * bytes_per_texel) as usize);
    for y in 0..h {
        let start = (y * row) as usize;
        out.extend_from_slice(&mapped[start..start + (w * bytes_per_texel) as usize]);
    }
    Ok(out)
}

/// Copies the first `size` bytes of `buffer` (which needs `COPY_SRC`) to
/// the CPU. Blocks until the copy is done; errors are returned as text.
pub fn read_buffer(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    buffer: &wgpu::Buffer,
    size: u64,
) -> Result<Vec<u8>, String> {
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    encoder.copy_buffer_to_buffer(buffer, 0, &staging, 0, size);
    queue.submit([encoder.finish()]);
    Ok(map_blocking(device, &staging)?.to_vec())
}

/// Maps a whole `MAP_READ` buffer, waiting for the GPU (blocking).
fn map_blocking(device: &wgpu::Device, buffer: &wgpu::Buffer) -> Result<wgpu::BufferView, String> {
    let (tx, rx) = std::sync::mpsc::channel();
    buffer.slice(..).map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| e.to_string())?;
    rx.recv()
        .map_err(|e| e.to_string())?
        .map_err(|e| e.to_string())?;
    buffer
        .slice(..)
        .get_mapped_range()
        .map_err(|e| e.to_string())
}

/// A headless device for tests, examples and benches.
pub struct Gpu {
    /// The instance (for `generate_report`: live resource counts).
    pub instance: wgpu::Instance,
    /// The adapter.
    pub adapter: wgpu::Adapter,
    /// The device; every validation error panics (tests fail on them).
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
}

impl Gpu {
    /// The first adapter (backend from WGPU_BACKEND, else all compiled in),
    /// checked with `SaoNode::check_support`, with TIMESTAMP_QUERY and
    /// DEPTH32FLOAT_STENCIL8 when it has them and its largest 2D texture
    /// size. Errors say how to install lavapipe.
    pub fn new() -> Result<Self, String> {
        Self::open(wgpu::Features::empty())
    }

    /// [`Gpu::new`] with wgpu's experimental ray queries
    /// (`EXPERIMENTAL_RAY_QUERY`) and the adapter's acceleration-structure
    /// limits; an adapter without them is an error naming the Mesa that has
    /// them ([`NO_RAY_QUERY_HELP`]).
    pub fn with_ray_query() -> Result<Self, String> {
        Self::open(wgpu::Features::EXPERIMENTAL_RAY_QUERY)
    }

    fn open(required: wgpu::Features) -> Result<Self, String> {
        let experimental = required.contains(wgpu::Features::EXPERIMENTAL_RAY_QUERY);
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter =
            pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions::default()))
                .map_err(|e| format!("{NO_ADAPTER_HELP} ({e})"))?;
        sao::SaoNode::check_support(&adapter).map_err(|e| e.to_string())?;
        if !adapter.features().contains(required) {
            let info = adapter.get_info();
            return Err(format!(
                "{NO_RAY_QUERY_HELP} (adapter: {}, {} {})",
                info.name, info.driver, info.driver_info
            ));
        }
        let limits = sao::SaoNode::required_limits().using_resolution(wgpu::Limits::default());
        let limits = if experimental {
            limits.using_acceleration_structure_values(adapter.limits())
        } else {
            limits
        };
        let optional = wgpu::Features::TIMESTAMP_QUERY | wgpu::Features::DEPTH32FLOAT_STENCIL8;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("sao headless"),
            required_features: sao::SaoNode::required_features()
                | required
                | (adapter.features() & optional),
            required_limits: wgpu::Limits {
                max_texture_dimension_2d: adapter.limits().max_texture_dimension_2d,
                ..limits
            },
            experimental_features: if experimental {
                // SAFETY: only the ray-query test asks for it; wgpu's
                // experimental ray queries may have bugs, which that test
                // exists to catch (it compares every hit with a CPU tracer).
                unsafe { wgpu::ExperimentalFeatures::enabled() }
            } else {
                wgpu::ExperimentalFeatures::disabled()
            },
            ..Default::default()
        }))
        .map_err(|e| format!("request_device failed: {e}"))?;
        device.on_uncaptured_error(std::sync::Arc::new(|e: wgpu::Error| {
            panic!("wgpu validation error: {e}")
        }));
        Ok(Self {
            instance,
            adapter,
            device,
            queue,
        })
    }

    /// Like [`Gpu::new`] but panics with the install hint (for tests).
    pub fn expect() -> Self {
        Self::new().unwrap_or_else(|e| panic!("{e}"))
    }

    /// "name (driver, backend)".
    pub fn describe(&self) -> String {
        let i = self.adapter.get_info();
        format!(
            "{} ({} {}, {:?})",
            i.name, i.driver, i.driver_info, i.backend
        )
    }

    /// [`read_texture`] on this device; panics on a failed readback (tests).
    pub fn read_texture(
        &self,
        texture: &wgpu::Texture,
        level: u32,
        bytes_per_texel: u32,
    ) -> Vec<u8> {
        read_texture(&self.device, &self.queue, texture, level, bytes_per_texel)
            .unwrap_or_else(|e| panic!("readback: {e}"))
    }

    /// An f32-per-channel texture level as f32s.
    pub fn read_f32(&self, texture: &wgpu::Texture, level: u32, channels: u32) -> Vec<f32> {
        bytemuck::pod_collect_to_vec(&self.read_texture(texture, level, 4 * channels))
    }

    /// An f16-per-channel texture level (Rgba16Float, R16Float) as f32s.
    pub fn read_f16(&self, texture: &wgpu::Texture, level: u32, channels: u32) -> Vec<f32> {
        f16_bytes_to_f32(&self.read_texture(texture, level, 2 * channels))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_floats_decode_exactly() {
        // Values checked by hand against IEEE 754 binary16.
        for (bits, value) in [
            (0x3c00u16, 1.0f32),
            (0xc000, -2.0),
            (0x3555, 0.333_251_95),
            (0x0001, 5.960_464_5e-8),
            (0x7bff, 65504.0),
        ] {
            assert_eq!(f16_to_f32(bits), value, "{bits:#06x}");
        }
        assert_eq!(f16_to_f32(0x7c00), f32::INFINITY);
        assert_eq!(f16_to_f32(0xfc00), f32::NEG_INFINITY);
        assert!(f16_to_f32(0x7e00).is_nan());
        assert_eq!(f16_bytes_to_f32(&[0x00, 0x3c, 0x00, 0xc0]), vec![1.0, -2.0]);
    }
}
