//! The `window` example's frame, headless: the same renderer module renders
//! one frame with ambient occlusion on and one with it off into an
//! offscreen sRGB texture, and the two are compared where the answer is
//! known (a box's contact with the ground, open ground, the sky).

#[path = "../examples/window/renderer.rs"]
mod renderer;

use glam::{Vec3, Vec4Swizzles};

const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
const SIZE: (u32, u32) = (320, 240);
/// The frame's time: the camera at its start angle, looking along -x at
/// the first box's +x face.
const TIME: f32 = 0.0;
/// Pixels each side of a probe's centre (a 5x5 window).
const HALF_WINDOW: i32 = 2;

/// What to do on a machine without an adapter.
const NO_ADAPTER_HELP: &str = "no wgpu adapter found. On a machine without a GPU install Mesa's \
lavapipe (Vulkan on the CPU): `sudo scripts/install-lavapipe.sh` (or `apt-get install -y \
libvulkan1 mesa-vulkan-drivers`), then run with WGPU_BACKEND=vulkan";

fn device() -> (wgpu::Device, wgpu::Queue, String) {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = pollster::block_on(instance.request_adapter(&Default::default()))
        .unwrap_or_else(|e| panic!("{NO_ADAPTER_HELP} ({e})"));
    sao::SaoNode::check_support(&adapter).unwrap_or_else(|e| panic!("{e}"));
    let (device, queue) =
        pollster::block_on(adapter.request_device(&renderer::device_descriptor(&adapter)))
            .unwrap_or_else(|e| panic!("request_device failed: {e}"));
    device.on_uncaptured_error(std::sync::Arc::new(|e: wgpu::Error| {
        panic!("wgpu validation error: {e}")
    }));
    (device, queue, adapter.get_info().name)
}

/// An RGBA8 image, rows top to bottom.
struct Image {
    width: u32,
    height: u32,
    rgba: Vec<u8>,
}

impl Image {
    fn pixel(&self, x: u32, y: u32) -> [u8; 4] {
        let i = 4 * (y * self.width + x) as usize;
        [
            self.rgba[i],
            self.rgba[i + 1],
            self.rgba[i + 2],
            self.rgba[i + 3],
        ]
    }

    /// Mean of R + G + B over the window around `(x, y)`.
    fn mean_rgb_sum(&self, (x, y): (i32, i32)) -> f64 {
        let mut sum = 0.0;
        let mut n = 0.0;
        for dy in -HALF_WINDOW..=HALF_WINDOW {
            for dx in -HALF_WINDOW..=HALF_WINDOW {
                let p = self.pixel((x + dx) as u32, (y + dy) as u32);
                sum += f64::from(p[0]) + f64::from(p[1]) + f64::from(p[2]);
                n += 1.0;
            }
        }
        sum / n
    }
}

/// Renders one frame at `size` and reads it back.
fn frame(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    renderer: &mut renderer::Renderer,
    size: (u32, u32),
    ao_on: bool,
) -> Image {
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("offscreen target"),
        size: wgpu::Extent3d {
            width: size.0,
            height: size.1,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let view = texture.create_view(&Default::default());
    renderer
        .render(device, queue, &view, size, ao_on, TIME)
        .unwrap_or_else(|e| panic!("render: {e}"));

    let row = (size.0 * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
        * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: u64::from(row * size.1),
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&Default::default());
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
    queue.submit([encoder.finish()]);
    let (tx, rx) = std::sync::mpsc::channel();
    buffer
        .slice(..)
        .map_async(wgpu::MapMode::Read, move |r| tx.send(r).unwrap());
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .expect("poll");
    rx.recv().unwrap().expect("map the readback buffer");
    let mapped = buffer.slice(..).get_mapped_range().expect("mapped range");
    let mut rgba = Vec::with_capacity((size.0 * size.1 * 4) as usize);
    for y in 0..size.1 {
        let start = (y * row) as usize;
        rgba.extend_from_slice(&mapped[start..start + (size.0 * 4) as usize]);
    }
    Image {
        width: size.0,
        height: size.1,
        rgba,
    }
}

/// The pixel a world point lands on in the test's frame.
fn project(p: Vec3) -> (i32, i32) {
    let clip = renderer::view_proj(SIZE, TIME) * p.extend(1.0);
    let ndc = clip.xy() / clip.w;
    let x = (ndc.x * 0.5 + 0.5) * SIZE.0 as f32;
    let y = (0.5 - ndc.y * 0.5) * SIZE.1 as f32;
    let pixel = (x as i32, y as i32);
    let margin = HALF_WINDOW + 1;
    assert!(
        clip.w > 0.0
            && (margin..SIZE.0 as i32 - margin).contains(&pixel.0)
            && (margin..SIZE.1 as i32 - margin).contains(&pixel.1),
        "{p} projects to {pixel:?}, outside the {SIZE:?} frame"
    );
    pixel
}

/// A linear colour channel as an 8-bit sRGB value.
fn srgb8(linear: f64) -> u8 {
    let c = if linear <= 0.0031308 {
        12.92 * linear
    } else {
        1.055 * linear.powf(1.0 / 2.4) - 0.055
    };
    (c * 255.0).round() as u8
}

#[test]
fn ambient_occlusion_darkens_contacts_and_leaves_open_ground_and_sky() {
    let (device, queue, adapter) = device();
    println!("adapter: {adapter}");
    let mut renderer = renderer::Renderer::new(&device, FORMAT).expect("renderer");

    // A first, smaller frame: the measured frames below come after a resize
    // (a new depth target; the node reallocates in `prepare`).
    let small = frame(&device, &queue, &mut renderer, (200, 150), true);
    let on = frame(&device, &queue, &mut renderer, SIZE, true);
    let off = frame(&device, &queue, &mut renderer, SIZE, false);

    // The sky: the top row of every frame is exactly the clear colour.
    let sky = [
        srgb8(renderer::SKY.r),
        srgb8(renderer::SKY.g),
        srgb8(renderer::SKY.b),
        255,
    ];
    for (name, image) in [("small", &small), ("on", &on), ("off", &off)] {
        for x in 0..image.width {
            let p = image.pixel(x, 0);
            assert!(
                p.iter().zip(sky).all(|(&a, b)| a.abs_diff(b) <= 1),
                "{name}: sky pixel ({x}, 0) is {p:?}, the clear colour is {sky:?}"
            );
        }
        assert!(
            (0..image.width * image.height).all(|i| image.rgba[4 * i as usize + 3] == 255),
            "{name}: every pixel is opaque"
        );
    }

    // Ambient occlusion only darkens: no channel of any pixel is brighter
    // with it on (one level for rounding).
    let mut darker = 0;
    for (i, (a, b)) in on.rgba.iter().zip(&off.rgba).enumerate() {
        assert!(
            *a <= b.saturating_add(1),
            "pixel {} channel {}: {a} with AO on, {b} off",
            i / 4,
            i % 4
        );
        if b.saturating_sub(*a) > 8 {
            darker += 1;
        }
    }
    let total = (SIZE.0 * SIZE.1 * 3) as f64;
    println!(
        "channels darker by more than 8 levels with AO on: {darker} ({:.1}%)",
        100.0 * f64::from(darker) / total
    );
    assert!(
        f64::from(darker) > 0.005 * total,
        "AO darkened almost nothing ({darker} channels)"
    );

    // The crease where the first box's +x face meets the ground, 0.1 units
    // in front of the face: half the hemisphere there is box (lavapipe: about
    // 55 levels of R+G+B darker; 30 required).
    let b = renderer::BOXES[0];
    let crease = project(Vec3::new(b.center.x + b.half.x + 0.1, 0.0, b.center.z));
    let (crease_on, crease_off) = (on.mean_rgb_sum(crease), off.mean_rgb_sum(crease));
    println!(
        "crease at {crease:?}: R+G+B {crease_on:.1} with AO, {crease_off:.1} without ({:.1} darker)",
        crease_off - crease_on
    );
    assert!(
        crease_off - crease_on >= 30.0,
        "the crease should be at least 30 levels (R+G+B) darker with AO: {crease_on:.1} on, {crease_off:.1} off"
    );

    // Open ground, more than 1.5 radii from every object: unoccluded
    // (lavapipe: identical; 3 levels of R+G+B allowed).
    for p in [Vec3::new(-4.0, 0.0, 3.5), Vec3::new(-4.0, 0.0, -4.5)] {
        let px = project(p);
        let (a, b) = (on.mean_rgb_sum(px), off.mean_rgb_sum(px));
        println!("open ground {p} at {px:?}: R+G+B {a:.1} with AO, {b:.1} without");
        assert!(
            (a - b).abs() <= 3.0,
            "open ground at {p} should not change with AO (R+G+B within 3): {a:.1} on, {b:.1} off"
        );
    }
}
