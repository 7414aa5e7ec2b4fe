//! Timing helpers for the benchmark harness: the copy-pass floor every SAO
//! pass is judged against (timed with `sao`'s [`sao::GpuTimer`], as the
//! node times its passes), and wall-clock timing of a submission.

use sao_testkit::Gpu;
use std::time::Instant;

/// A compute pass that copies an R32Float texture: the cheapest full-screen
/// pass, timed with the same timestamp queries as the SAO passes.
pub struct CopyFloor {
    pipeline: wgpu::ComputePipeline,
    bind_group: wgpu::BindGroup,
    timer: sao::GpuTimer,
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
        Self {
            pipeline,
            bind_group,
            timer: sao::GpuTimer::new(d, 1),
            size: (width, height),
        }
    }

    /// Runs the copy once; returns (GPU timestamp ms, wall ms from submit to completion).
    pub fn run(&self, gpu: &Gpu) -> (f64, f64) {
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("copy floor"),
                timestamp_writes: Some(self.timer.compute_writes(0)),
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &self.bind_group, &[]);
            pass.dispatch_workgroups(self.size.0.div_ceil(8), self.size.1.div_ceil(8), 1);
        }
        self.timer.resolve(&mut encoder, 1);
        let wall = time_submission(gpu, encoder);
        let period = gpu.queue.get_timestamp_period();
        let gpu_ms = self
            .timer
            .read_blocking(&gpu.device, period)
            .expect("timestamp readback")
            .map_or(f64::NAN, |(_, ms)| ms[0]);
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

/// Whether an adapter's timestamps time its passes: the node's timestamps
/// (summed over its passes, one submission) within 20% of that submission's
/// wall time less an empty submission's (the submit and wait overhead).
/// Medians in ms. Mesa 25's lavapipe agrees; Mesa 22.3.6's does not (its
/// timestamps sum to about 1% of the wall time).
pub fn timestamps_agree(timestamp_ms: f64, wall_ms: f64, empty_submission_ms: f64) -> bool {
    let busy = (wall_ms - empty_submission_ms).max(1e-9);
    timestamp_ms.is_finite() && (timestamp_ms - busy).abs() <= 0.2 * busy
}

/// The node's timings of the submission just waited for (by
/// [`time_submission`]): `SaoNode::read_timings` never waits, so this polls
/// the (idle) device until the frame's readback has landed. `Ok(None)`
/// without timestamps.
pub fn finished_timings(
    gpu: &Gpu,
    node: &sao::SaoNode,
) -> Result<Option<sao::SaoTimings>, sao::SaoError> {
    for _ in 0..8 {
        if let Some(t) = node.read_timings(&gpu.device)? {
            return Ok(Some(t));
        }
        gpu.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| sao::SaoError::Readback(e.to_string()))?;
    }
    Ok(None)
}
