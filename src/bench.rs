//! Timing helpers for the benchmark harness: the copy-pass floor every SAO
//! pass is judged against, and robust statistics.

use crate::Gpu;
use std::time::Instant;

/// Median, minimum and maximum of a sample (NaN-free input).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stats {
    /// Median.
    pub median: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

impl Stats {
    /// Statistics of `values` (must not be empty).
    pub fn of(values: &[f64]) -> Self {
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let median = if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        };
        Self {
            median,
            min: v[0],
            max: v[n - 1],
        }
    }
}

/// A compute pass that copies an R32Float texture: the cheapest full-screen
/// pass, timed with the same timestamp queries as the SAO passes.
pub struct CopyFloor {
    pipeline: wgpu::ComputePipeline,
    bind_group: wgpu::BindGroup,
    queries: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    readback: wgpu::Buffer,
    size: (u32, u32),
}

impl CopyFloor {
    /// A copy of a `width` x `height` R32Float texture.
    pub fn new(gpu: &Gpu, width: u32, height: u32) -> Self {
        let d = &gpu.device;
        let tex = |usage| {
            d.create_texture(&wgpu::TextureDescriptor {
                label: Some("copy floor"),
                size: wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::R32Float,
                usage,
                view_formats: &[],
            })
        };
        let src = tex(wgpu::TextureUsages::TEXTURE_BINDING);
        let dst = tex(wgpu::TextureUsages::STORAGE_BINDING);
        let module = d.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("copy floor"),
            source: wgpu::ShaderSource::Wgsl(include_str!("copy_floor.wgsl").into()),
        });
        let pipeline = d.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("copy floor"),
            layout: None,
            module: &module,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        });
        let bind_group = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("copy floor"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(
                        &src.create_view(&Default::default()),
                    ),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(
                        &dst.create_view(&Default::default()),
                    ),
                },
            ],
        });
        let buffer = |usage| {
            d.create_buffer(&wgpu::BufferDescriptor {
                label: None,
                size: 16,
                usage,
                mapped_at_creation: false,
            })
        };
        Self {
            pipeline,
            bind_group,
            queries: d.create_query_set(&wgpu::QuerySetDescriptor {
                label: None,
                ty: wgpu::QueryType::Timestamp,
                count: 2,
            }),
            resolve: buffer(wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC),
            readback: buffer(wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST),
            size: (width, height),
        }
    }

    /// Runs the copy once; returns (GPU timestamp ms, wall ms from submit to completion).
    pub fn run(&self, gpu: &Gpu) -> (f64, f64) {
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("copy floor"),
                timestamp_writes: Some(wgpu::ComputePassTimestampWrites {
                    query_set: &self.queries,
                    beginning_of_pass_write_index: Some(0),
                    end_of_pass_write_index: Some(1),
                }),
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &self.bind_group, &[]);
            pass.dispatch_workgroups(self.size.0.div_ceil(8), self.size.1.div_ceil(8), 1);
        }
        encoder.resolve_query_set(&self.queries, 0..2, &self.resolve, 0);
        encoder.copy_buffer_to_buffer(&self.resolve, 0, &self.readback, 0, None);
        let wall = time_submission(gpu, encoder);
        self.readback
            .slice(..)
            .map_async(wgpu::MapMode::Read, |r| r.expect("map"));
        gpu.device
            .poll(wgpu::PollType::wait_indefinitely())
            .expect("poll");
        let ticks: Vec<u64> = bytemuck::pod_collect_to_vec(
            &self.readback.slice(..).get_mapped_range().expect("range"),
        );
        self.readback.unmap();
        let gpu_ms = ticks[1].saturating_sub(ticks[0]) as f64
            * f64::from(gpu.queue.get_timestamp_period())
            * 1e-6;
        (gpu_ms, wall)
    }
}

/// Submits `encoder` and blocks until the GPU is done; wall milliseconds.
pub fn time_submission(gpu: &Gpu, encoder: wgpu::CommandEncoder) -> f64 {
    let start = Instant::now();
    gpu.queue.submit([encoder.finish()]);
    gpu.device
        .poll(wgpu::PollType::wait_indefinitely())
        .expect("poll");
    start.elapsed().as_secs_f64() * 1e3
}
