//! The wgpu kernel against the CPU reference: exact and hierarchical sums,
//! both shadow forms, several passes, more receivers than one dispatch chunk.
//! Tolerance 1e-4 on accessibility and 1e-3 on bent normals (f32 sums in a
//! different order; set on lavapipe, Mesa's Vulkan on the CPU).

use crate::common;

use common::{quad, sphere};
use glam::Vec3;
use sao_vertex_ao::gpu::GpuVertexAo;
use sao_vertex_ao::{Combine, Elements, Method, Settings, ShadowForm, VertexAo, cpu};

fn compare(what: &str, gpu: &VertexAo, cpu: &VertexAo) {
    assert_eq!(gpu.len(), cpu.len());
    for i in 0..cpu.len() {
        let (a, b) = (gpu.accessibility[i], cpu.accessibility[i]);
        assert!((a - b).abs() < 1e-4, "{what}: vertex {i}: gpu {a} cpu {b}");
        let (a, b) = (gpu.bent_normals[i], cpu.bent_normals[i]);
        assert!(a.distance(b) < 1e-3, "{what}: vertex {i}: gpu {a} cpu {b}");
    }
}

#[test]
fn gpu_matches_cpu() {
    let (_adapter, device, queue) = common::device();
    let kernel = GpuVertexAo::new(&device);
    // A sphere resting on a floor, and a wall: contact and open areas.
    let m = quad(Vec3::ZERO, Vec3::X, Vec3::NEG_Z, 4.0, 24)
        .add(sphere(Vec3::Y * 0.6, 0.6, 12, 24))
        .add(quad(Vec3::new(0.0, 1.0, -1.0), Vec3::X, Vec3::Y, 2.0, 10));
    let e = Elements::from_mesh("scene", &m.positions, &m.normals, &m.indices).unwrap();
    for form in [ShadowForm::SolidAngle, ShadowForm::Printed] {
        for method in [Method::Exact, Method::Hierarchical { descend: 4.0 }] {
            for (passes, combine) in [(1, Combine::Last), (3, Combine::MeanOfLastTwo)] {
                let s = Settings {
                    form,
                    passes,
                    combine,
                    method,
                };
                let g = kernel.compute(&device, &queue, &e, &s).unwrap();
                compare(&format!("{s:?}"), &g, &cpu::compute(&e, &s).unwrap());
            }
        }
    }
    // An empty mesh gives an empty result.
    let empty = Elements::from_mesh("empty", &[], &[], &[]).unwrap();
    assert!(
        kernel
            .compute(&device, &queue, &empty, &Settings::default())
            .unwrap()
            .is_empty()
    );
}

#[test]
fn gpu_matches_cpu_past_one_chunk() {
    // 201² + sphere vertices > 32768 receivers per submission: two chunks.
    let (_adapter, device, queue) = common::device();
    let kernel = GpuVertexAo::new(&device);
    let m = quad(Vec3::ZERO, Vec3::X, Vec3::NEG_Z, 4.0, 200).add(sphere(Vec3::Y * 0.5, 0.5, 8, 16));
    let e = Elements::from_mesh("big", &m.positions, &m.normals, &m.indices).unwrap();
    assert!(e.len() > 1 << 15);
    let s = Settings::default();
    let g = kernel.compute(&device, &queue, &e, &s).unwrap();
    let c = cpu::compute(&e, &s).unwrap();
    compare("two chunks", &g, &c);
    // The floor under the sphere is occluded, in both.
    assert!(c.accessibility.iter().any(|&a| a < 0.8));
}
