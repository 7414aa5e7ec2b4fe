//! Test meshes (tessellated quads, UV spheres), the shared scene folder, and a
//! headless device.
#![allow(dead_code)]

use glam::Vec3;
use std::path::PathBuf;

/// A triangle mesh.
pub struct Mesh {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub indices: Vec<u32>,
}

impl Mesh {
    /// Appends another mesh.
    pub fn add(mut self, other: Mesh) -> Mesh {
        let base = self.positions.len() as u32;
        self.positions.extend(other.positions);
        self.normals.extend(other.normals);
        self.indices.extend(other.indices.iter().map(|i| i + base));
        self
    }
}

/// A square of side `side` centred at `centre`, spanned by unit axes `u`, `v`,
/// split into `cells` x `cells` quads; its normal is `u × v`.
pub fn quad(centre: Vec3, u: Vec3, v: Vec3, side: f32, cells: u32) -> Mesh {
    let n = u.cross(v).normalize();
    let mut positions = Vec::new();
    for j in 0..=cells {
        for i in 0..=cells {
            let s = (i as f32 / cells as f32 - 0.5) * side;
            let t = (j as f32 / cells as f32 - 0.5) * side;
            positions.push(centre + u * s + v * t);
        }
    }
    let w = cells + 1;
    let mut indices = Vec::new();
    for j in 0..cells {
        for i in 0..cells {
            let a = j * w + i;
            indices.extend([a, a + 1, a + w + 1, a, a + w + 1, a + w]);
        }
    }
    let normals = vec![n; positions.len()];
    Mesh {
        positions,
        normals,
        indices,
    }
}

/// A closed UV sphere (single pole vertices), outward normals.
pub fn sphere(centre: Vec3, radius: f32, rings: u32, segments: u32) -> Mesh {
    let mut positions = vec![centre + Vec3::Y * radius];
    for r in 1..rings {
        let theta = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..segments {
            let phi = std::f32::consts::TAU * s as f32 / segments as f32;
            let d = Vec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            );
            positions.push(centre + d * radius);
        }
    }
    positions.push(centre - Vec3::Y * radius);
    let last = positions.len() as u32 - 1;
    let ring = |r: u32, s: u32| 1 + (r - 1) * segments + s % segments;
    let mut indices = Vec::new();
    for s in 0..segments {
        indices.extend([0, ring(1, s + 1), ring(1, s)]);
        indices.extend([last, ring(rings - 1, s), ring(rings - 1, s + 1)]);
    }
    for r in 1..rings - 1 {
        for s in 0..segments {
            let (a, b, c, d) = (
                ring(r, s),
                ring(r, s + 1),
                ring(r + 1, s),
                ring(r + 1, s + 1),
            );
            indices.extend([a, b, d, a, d, c]);
        }
    }
    let normals = positions
        .iter()
        .map(|p| (*p - centre).normalize())
        .collect();
    Mesh {
        positions,
        normals,
        indices,
    }
}

/// The shared scene folder: `$SAO_SCENES`, else `../shared/scenes` beside the
/// workspace. Panics with a clear message when it is missing (no silent skip).
pub fn scenes_dir() -> PathBuf {
    let dir = std::env::var_os("SAO_SCENES")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/scenes")
        });
    assert!(
        dir.join("SOURCES.md").exists(),
        "shared scenes not found at {} (set SAO_SCENES to the folder holding SOURCES.md)",
        dir.display()
    );
    dir
}

/// A headless device, or a panic with the lavapipe install hint.
pub fn device() -> (wgpu::Adapter, wgpu::Device, wgpu::Queue) {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter =
        pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions::default()))
            .unwrap_or_else(|e| panic!("{} ({e})", sao_testkit::NO_ADAPTER_HELP));
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("vertex ao test"),
        ..Default::default()
    }))
    .expect("request_device");
    device.on_uncaptured_error(std::sync::Arc::new(|e: wgpu::Error| {
        panic!("wgpu validation error: {e}")
    }));
    (adapter, device, queue)
}
