//! wgpu's ray queries against `sao-truth`'s CPU tracer: one BLAS (every
//! triangle of the procedural courtyard, in scene order) in one TLAS, a
//! compute shader tracing a grid of jittered camera rays and short rays in
//! random directions from points inside the courtyard (misses included),
//! and every ray's closest hit compared with `RayTracer::closest_hit` on the
//! same rays: same hit or miss, the same triangle (or, where coincident
//! faces make the closest hit a tie, a triangle the CPU tracer hits at the
//! same distance), distance within 1e-4 relative. This proves the path for a GPU-side truth; `sao` itself traces
//! no rays. An adapter without `EXPERIMENTAL_RAY_QUERY` fails the test with
//! the Mesa that has it (lavapipe from Mesa 25).

use glam::{DVec3, Vec3};
use sao_testkit::Gpu;
use sao_truth::RayTracer;
use wgpu::util::DeviceExt;

const SHADER: &str = r#"
enable wgpu_ray_query;

struct RayIn {
    origin: vec3<f32>,
    t_max: f32,
    dir: vec3<f32>,
    _pad: f32,
}

struct HitOut {
    t: f32,
    triangle: u32,
    kind: u32,
    geometry: u32,
}

@group(0) @binding(0) var scene: acceleration_structure;
@group(0) @binding(1) var<storage, read> rays: array<RayIn>;
@group(0) @binding(2) var<storage, read_write> hits: array<HitOut>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= arrayLength(&rays) {
        return;
    }
    let r = rays[i];
    var rq: ray_query;
    // Flags 0x1: force opaque (the closest hit is committed by the traversal).
    rayQueryInitialize(&rq, scene, RayDesc(1u, 0xFFu, 0.0, r.t_max, r.origin, r.dir));
    loop {
        if !rayQueryProceed(&rq) {
            break;
        }
    }
    let h = rayQueryGetCommittedIntersection(&rq);
    hits[i] = HitOut(h.t, h.primitive_index, h.kind, h.geometry_index);
}
"#;

/// RAY_QUERY_INTERSECTION_TRIANGLE in WGSL.
const KIND_TRIANGLE: u32 = 1;
const KIND_NONE: u32 = 0;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct RayIn {
    origin: [f32; 3],
    t_max: f32,
    dir: [f32; 3],
    _pad: f32,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct HitOut {
    t: f32,
    triangle: u32,
    kind: u32,
    geometry: u32,
}

/// Deterministic uniform numbers in [0, 1) (a 64-bit LCG's high bits).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
    fn unit(&mut self) -> Vec3 {
        let z = 2.0 * self.next() - 1.0;
        let phi = std::f32::consts::TAU * self.next();
        let r = (1.0 - z * z).max(0.0).sqrt();
        Vec3::new(r * phi.cos(), r * phi.sin(), z)
    }
}

/// Camera rays through a jittered 64x48 grid of the suggested view, then
/// 4,096 rays of length 3 m in uniform directions from points inside the
/// courtyard (many miss within that length).
fn rays(scene: &sao_scene::Scene) -> Vec<RayIn> {
    let mut rng = Lcg(0x5A0_2012);
    let v = scene.view;
    let eye = (v.eye - scene.origin).as_vec3();
    let forward = (v.target - v.eye).normalize();
    let right = forward.cross(DVec3::Y).normalize();
    let up = right.cross(forward);
    let (w, h) = (64u32, 48u32);
    let tan = (v.fov_y * 0.5).tan();
    let aspect = f64::from(w) / f64::from(h);
    let mut out = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let sx =
                (2.0 * (f64::from(x) + f64::from(rng.next())) / f64::from(w) - 1.0) * tan * aspect;
            let sy = (1.0 - 2.0 * (f64::from(y) + f64::from(rng.next())) / f64::from(h)) * tan;
            let dir = (forward + right * sx + up * sy).normalize().as_vec3();
            out.push(RayIn {
                origin: eye.to_array(),
                t_max: 1.0e4,
                dir: dir.to_array(),
                _pad: 0.0,
            });
        }
    }
    for _ in 0..4096 {
        let o = Vec3::new(
            -11.0 + 22.0 * rng.next(),
            0.05 + 5.0 * rng.next(),
            -6.5 + 13.0 * rng.next(),
        );
        out.push(RayIn {
            origin: o.to_array(),
            t_max: 3.0,
            dir: rng.unit().to_array(),
            _pad: 0.0,
        });
    }
    out
}

fn trace_on_gpu(gpu: &Gpu, scene: &sao_scene::Scene, rays: &[RayIn]) -> Vec<HitOut> {
    let device = &gpu.device;
    // One geometry: every object's triangles, concatenated in scene order,
    // so the GPU's primitive index is the CPU tracer's triangle index.
    let mut positions: Vec<[f32; 3]> = Vec::new();
    let mut indices: Vec<u32> = Vec::new();
    for o in &scene.objects {
        let base = positions.len() as u32;
        positions.extend(o.positions.iter().map(|p| p.to_array()));
        indices.extend(o.indices.iter().map(|i| base + i));
    }
    let vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("ray query vertices"),
        contents: bytemuck::cast_slice(&positions),
        usage: wgpu::BufferUsages::BLAS_INPUT,
    });
    let index_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("ray query indices"),
        contents: bytemuck::cast_slice(&indices),
        usage: wgpu::BufferUsages::BLAS_INPUT,
    });
    let size = wgpu::BlasTriangleGeometrySizeDescriptor {
        vertex_format: wgpu::VertexFormat::Float32x3,
        vertex_count: positions.len() as u32,
        index_format: Some(wgpu::IndexFormat::Uint32),
        index_count: Some(indices.len() as u32),
        flags: wgpu::AccelerationStructureGeometryFlags::OPAQUE,
    };
    let blas = device.create_blas(
        &wgpu::CreateBlasDescriptor {
            label: Some("courtyard"),
            flags: wgpu::AccelerationStructureFlags::PREFER_FAST_TRACE,
            update_mode: wgpu::AccelerationStructureUpdateMode::Build,
        },
        wgpu::BlasGeometrySizeDescriptors::Triangles {
            descriptors: vec![size.clone()],
        },
    );
    let mut tlas = device.create_tlas(&wgpu::CreateTlasDescriptor {
        label: Some("courtyard"),
        max_instances: 1,
        flags: wgpu::AccelerationStructureFlags::PREFER_FAST_TRACE,
        update_mode: wgpu::AccelerationStructureUpdateMode::Build,
    });
    let identity = [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0];
    tlas[0] = Some(wgpu::TlasInstance::new(&blas, identity, 0, 0xFF));

    let ray_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("rays"),
        contents: bytemuck::cast_slice(rays),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let hits_size = (rays.len() * std::mem::size_of::<HitOut>()) as u64;
    let hits = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("hits"),
        size: hits_size,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("ray query"),
        source: wgpu::ShaderSource::Wgsl(SHADER.into()),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("ray query"),
        layout: None,
        module: &module,
        entry_point: Some("main"),
        compilation_options: Default::default(),
        cache: None,
    });
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("ray query"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: tlas.as_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: ray_buffer.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: hits.as_entire_binding(),
            },
        ],
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    encoder.build_acceleration_structures(
        std::iter::once(&wgpu::BlasBuildEntry {
            blas: &blas,
            geometry: wgpu::BlasGeometries::TriangleGeometries(vec![wgpu::BlasTriangleGeometry {
                size: &size,
                vertex_buffer: &vertices,
                first_vertex: 0,
                vertex_stride: 12,
                index_buffer: Some(&index_buffer),
                first_index: Some(0),
                transform_buffer: None,
                transform_buffer_offset: None,
            }]),
        }),
        std::iter::once(&tlas),
    );
    {
        let mut pass = encoder.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.dispatch_workgroups((rays.len() as u32).div_ceil(64), 1, 1);
    }
    gpu.queue.submit([encoder.finish()]);
    let bytes = sao_testkit::read_buffer(device, &gpu.queue, &hits, hits_size)
        .unwrap_or_else(|e| panic!("hit readback: {e}"));
    bytemuck::cast_slice(&bytes).to_vec()
}

#[test]
fn ray_query_hits_match_the_cpu_tracer() {
    let gpu = Gpu::with_ray_query().unwrap_or_else(|e| panic!("{e}"));
    let scene = sao_scene::procedural::courtyard();
    let tracer = RayTracer::new(&scene);
    let rays = rays(&scene);
    let gpu_hits = trace_on_gpu(&gpu, &scene, &rays);
    assert_eq!(gpu_hits.len(), rays.len());

    let (mut hits, mut misses, mut ties) = (0usize, 0usize, 0usize);
    let mut worst_rel = 0.0f32;
    let mut disagreements = Vec::new();
    for (i, (r, g)) in rays.iter().zip(&gpu_hits).enumerate() {
        let cpu = tracer.closest_hit(Vec3::from(r.origin), Vec3::from(r.dir), r.t_max);
        match cpu {
            Some(c) => {
                hits += 1;
                let rel = (g.t - c.t).abs() / c.t.max(1e-6);
                // Coincident faces (a column standing on the floor: its
                // bottom and the floor's top) make some closest hits a tie;
                // there the GPU may name the other triangle, which the CPU
                // tracer hits at the same distance.
                let tie = g.triangle != c.triangle
                    && tracer
                        .triangle_hit(g.triangle, Vec3::from(r.origin), Vec3::from(r.dir), r.t_max)
                        .is_some_and(|t| (t - c.t).abs() <= 1e-6 * c.t.max(1e-6));
                if tie {
                    ties += 1;
                }
                if g.kind != KIND_TRIANGLE
                    || (g.triangle != c.triangle && !tie)
                    || g.geometry != 0
                    || rel > 1e-4
                {
                    disagreements.push(format!(
                        "ray {i}: cpu t {} tri {}, gpu kind {} t {} tri {} geometry {}",
                        c.t, c.triangle, g.kind, g.t, g.triangle, g.geometry
                    ));
                } else {
                    worst_rel = worst_rel.max(rel);
                }
            }
            None => {
                misses += 1;
                if g.kind != KIND_NONE {
                    disagreements.push(format!(
                        "ray {i}: cpu miss, gpu kind {} t {} tri {}",
                        g.kind, g.t, g.triangle
                    ));
                }
            }
        }
    }
    println!(
        "ray query on {}: {} rays, {hits} hits ({ties} ties between coincident triangles), {misses} misses, {} triangles, worst relative distance {worst_rel:.2e}",
        gpu.describe(),
        rays.len(),
        tracer.triangle_count()
    );
    // Both outcomes are exercised, or the comparison proves little; ties
    // stay rare (a wrong triangle index would not pass as one).
    assert!(hits > 3000 && misses > 500, "{hits} hits, {misses} misses");
    assert!(ties * 100 < hits, "{ties} ties of {hits} hits");
    assert!(
        disagreements.is_empty(),
        "{} of {} rays differ from the CPU tracer:\n{}",
        disagreements.len(),
        rays.len(),
        disagreements[..disagreements.len().min(20)].join("\n")
    );
}
