//! GPU timestamps around each pass: a query set written by the passes'
//! `timestamp_writes`, resolved and copied to a mappable buffer by `encode`,
//! and read back on request.

use crate::{SaoError, SaoPass};

const PASSES: u32 = SaoPass::ALL.len() as u32;

pub(crate) struct Timestamps {
    queries: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    readback: wgpu::Buffer,
}

impl Timestamps {
    /// Bytes of its two buffers (the query set's storage is the driver's).
    pub fn bytes(&self) -> u64 {
        self.resolve.size() + self.readback.size()
    }

    pub fn new(device: &wgpu::Device) -> Self {
        let size = u64::from(2 * PASSES) * 8;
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
                label: Some("sao timestamps"),
                ty: wgpu::QueryType::Timestamp,
                count: 2 * PASSES,
            }),
            resolve: buffer(
                "sao timestamp resolve",
                wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            ),
            readback: buffer(
                "sao timestamp readback",
                wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            ),
        }
    }

    /// Begin/end writes for one pass.
    pub fn writes(&self, pass: SaoPass) -> wgpu::ComputePassTimestampWrites<'_> {
        let i = pass as u32;
        wgpu::ComputePassTimestampWrites {
            query_set: &self.queries,
            beginning_of_pass_write_index: Some(2 * i),
            end_of_pass_write_index: Some(2 * i + 1),
        }
    }

    /// Begin/end writes for a pass recorded as a render pass.
    pub fn render_writes(&self, pass: SaoPass) -> wgpu::RenderPassTimestampWrites<'_> {
        let i = pass as u32;
        wgpu::RenderPassTimestampWrites {
            query_set: &self.queries,
            beginning_of_pass_write_index: Some(2 * i),
            end_of_pass_write_index: Some(2 * i + 1),
        }
    }

    pub fn resolve(&self, encoder: &mut wgpu::CommandEncoder) {
        encoder.resolve_query_set(&self.queries, 0..2 * PASSES, &self.resolve, 0);
        encoder.copy_buffer_to_buffer(&self.resolve, 0, &self.readback, 0, None);
    }

    /// Blocks until the last submitted frame's timestamps are readable and
    /// returns (pass, milliseconds) for the passes in `ran`.
    pub fn read(
        &self,
        device: &wgpu::Device,
        period_ns: f32,
        ran: &[SaoPass],
    ) -> Result<Vec<(SaoPass, f64)>, SaoError> {
        let slice = self.readback.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| SaoError::Readback(e.to_string()))?;
        rx.recv()
            .map_err(|e| SaoError::Readback(e.to_string()))?
            .map_err(|e| SaoError::Readback(e.to_string()))?;
        let ticks: Vec<u64> = {
            let view = slice
                .get_mapped_range()
                .map_err(|e| SaoError::Readback(e.to_string()))?;
            bytemuck::pod_collect_to_vec(&view)
        };
        self.readback.unmap();
        Ok(ran
            .iter()
            .map(|&p| {
                let i = 2 * p as usize;
                let dt = ticks[i + 1].saturating_sub(ticks[i]);
                (p, dt as f64 * f64::from(period_ns) * 1e-6)
            })
            .collect())
    }
}
