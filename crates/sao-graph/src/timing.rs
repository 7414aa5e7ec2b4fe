//! GPU timestamps around the graph's own passes: one query pair per pass,
//! resolved at the end of [`crate::Graph::encode`] and read back on request.
//! The SAO node times its own passes ([`sao::SaoNode::read_timings`]).

use crate::GraphError;

/// Most graph-recorded passes one frame can time; later ones run untimed.
pub(crate) const MAX_TIMED_PASSES: u32 = 32;

/// GPU time of one recorded pass.
#[derive(Clone, Debug, PartialEq)]
pub struct PassTiming {
    /// The node that recorded it.
    pub node: &'static str,
    /// The pass's label.
    pub pass: String,
    /// Milliseconds between its begin and end timestamps.
    pub ms: f64,
}

pub(crate) struct GpuTimer {
    queries: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    readback: wgpu::Buffer,
    period_ns: f32,
    /// Passes given a query pair this frame, in query order.
    used: u32,
}

impl GpuTimer {
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue) -> Self {
        let size = u64::from(2 * MAX_TIMED_PASSES) * 8;
        let buffer = |label, usage| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage,
                mapped_at_creation: false,
            })
        };
        Self {
            queries: device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("graph timestamps"),
                ty: wgpu::QueryType::Timestamp,
                count: 2 * MAX_TIMED_PASSES,
            }),
            resolve: buffer(
                "graph timestamp resolve",
                wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            ),
            readback: buffer(
                "graph timestamp readback",
                wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            ),
            period_ns: queue.get_timestamp_period(),
            used: 0,
        }
    }

    pub fn reset(&mut self) {
        self.used = 0;
    }

    /// The next query pair, or None when all are used.
    pub fn next(&mut self) -> Option<u32> {
        (self.used < MAX_TIMED_PASSES).then(|| {
            self.used += 1;
            self.used - 1
        })
    }

    pub fn compute_writes(&self, pair: u32) -> wgpu::ComputePassTimestampWrites<'_> {
        wgpu::ComputePassTimestampWrites {
            query_set: &self.queries,
            beginning_of_pass_write_index: Some(2 * pair),
            end_of_pass_write_index: Some(2 * pair + 1),
        }
    }

    /// An empty compute pass writing only the begin (`end` false) or end
    /// timestamp of `pair`: brackets work recorded by code that takes no
    /// timestamp writes (sao-scene's prepass and composite).
    pub fn mark(&self, encoder: &mut wgpu::CommandEncoder, pair: u32, end: bool) {
        let index = Some(2 * pair + u32::from(end));
        encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("graph timestamp"),
            timestamp_writes: Some(wgpu::ComputePassTimestampWrites {
                query_set: &self.queries,
                beginning_of_pass_write_index: index.filter(|_| !end),
                end_of_pass_write_index: index.filter(|_| end),
            }),
        });
    }

    pub fn resolve(&self, encoder: &mut wgpu::CommandEncoder) {
        if self.used > 0 {
            encoder.resolve_query_set(&self.queries, 0..2 * self.used, &self.resolve, 0);
            encoder.copy_buffer_to_buffer(
                &self.resolve,
                0,
                &self.readback,
                0,
                u64::from(2 * self.used) * 8,
            );
        }
    }

    /// Blocks until the last submitted frame's timestamps are readable;
    /// milliseconds per query pair, in pair order.
    pub fn read(&self, device: &wgpu::Device) -> Result<Vec<f64>, GraphError> {
        if self.used == 0 {
            return Ok(Vec::new());
        }
        let err = |e: String| GraphError::Readback(e);
        let slice = self.readback.slice(..u64::from(2 * self.used) * 8);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| err(e.to_string()))?;
        rx.recv()
            .map_err(|e| err(e.to_string()))?
            .map_err(|e| err(e.to_string()))?;
        let ticks: Vec<u64> = {
            let view = slice.get_mapped_range().map_err(|e| err(e.to_string()))?;
            bytemuck::pod_collect_to_vec(&view)
        };
        self.readback.unmap();
        Ok(ticks
            .chunks_exact(2)
            .map(|t| t[1].saturating_sub(t[0]) as f64 * f64::from(self.period_ns) * 1e-6)
            .collect())
    }
}
