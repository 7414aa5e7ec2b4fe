//! [`GpuTimer`]: GPU timestamps around passes, one query pair per pass,
//! resolved into a mappable buffer and read back on request. The node times
//! its passes with it; sao-graph and the benchmark harness use it too.

use crate::{SaoError, SaoPass};

/// A fixed number of timestamp query pairs: pass `pair`'s begin and end
/// timestamps go to queries `2 pair` and `2 pair + 1` (through
/// [`Self::compute_writes`], [`Self::render_writes`] or [`Self::mark`]);
/// [`Self::resolve`] copies the first pairs to a readback buffer inside the
/// frame's encoder and [`Self::read`] maps it after submission.
///
/// The device needs `Features::TIMESTAMP_QUERY` (creating the query set
/// fails validation otherwise). On adapters whose timestamps are not
/// meaningful (llvmpipe writes them when the pass is recorded, not when it
/// runs) compare wall clock too.
///
/// ```no_run
/// # fn f(device: &wgpu::Device, queue: &wgpu::Queue) -> Result<(), sao::SaoError> {
/// let timer = sao::GpuTimer::new(device, 1);
/// let mut encoder = device.create_command_encoder(&Default::default());
/// drop(encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
///     label: Some("timed"),
///     timestamp_writes: Some(timer.compute_writes(0)),
/// }));
/// timer.resolve(&mut encoder, 1);
/// queue.submit([encoder.finish()]);
/// let ms: Vec<f64> = timer.read(device, queue.get_timestamp_period(), 1)?;
/// # let _ = ms; Ok(()) }
/// ```
pub struct GpuTimer {
    queries: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    readback: wgpu::Buffer,
    pairs: u32,
}

impl GpuTimer {
    /// A timer of `pairs` query pairs, clamped to 1..=2048
    /// (`wgpu::QUERY_SET_MAX_QUERIES / 2`), and its two buffers of
    /// `16 pairs` bytes each.
    pub fn new(device: &wgpu::Device, pairs: u32) -> Self {
        let pairs = pairs.clamp(1, wgpu::QUERY_SET_MAX_QUERIES / 2);
        let size = u64::from(2 * pairs) * 8;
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
                label: Some("timestamps"),
                ty: wgpu::QueryType::Timestamp,
                count: 2 * pairs,
            }),
            resolve: buffer(
                "timestamp resolve",
                wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            ),
            readback: buffer(
                "timestamp readback",
                wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            ),
            pairs,
        }
    }

    /// How many query pairs it has.
    pub fn pairs(&self) -> u32 {
        self.pairs
    }

    /// Bytes of its two buffers (the query set's storage is the driver's).
    pub fn bytes(&self) -> u64 {
        self.resolve.size() + self.readback.size()
    }

    /// Begin/end writes of `pair` for a compute pass. `pair` should be below
    /// [`Self::pairs`]; a larger one is clamped to the last pair.
    pub fn compute_writes(&self, pair: u32) -> wgpu::ComputePassTimestampWrites<'_> {
        let pair = pair.min(self.pairs - 1);
        wgpu::ComputePassTimestampWrites {
            query_set: &self.queries,
            beginning_of_pass_write_index: Some(2 * pair),
            end_of_pass_write_index: Some(2 * pair + 1),
        }
    }

    /// Begin/end writes of `pair` for a render pass (clamped like
    /// [`Self::compute_writes`]).
    pub fn render_writes(&self, pair: u32) -> wgpu::RenderPassTimestampWrites<'_> {
        let pair = pair.min(self.pairs - 1);
        wgpu::RenderPassTimestampWrites {
            query_set: &self.queries,
            beginning_of_pass_write_index: Some(2 * pair),
            end_of_pass_write_index: Some(2 * pair + 1),
        }
    }

    /// Records an empty compute pass writing only the begin (`end` false) or
    /// the end timestamp of `pair`: brackets work recorded by code that takes
    /// no timestamp writes (`pair` clamped like [`Self::compute_writes`]).
    pub fn mark(&self, encoder: &mut wgpu::CommandEncoder, pair: u32, end: bool) {
        let pair = pair.min(self.pairs - 1);
        let index = Some(2 * pair + u32::from(end));
        encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("timestamp"),
            timestamp_writes: Some(wgpu::ComputePassTimestampWrites {
                query_set: &self.queries,
                beginning_of_pass_write_index: index.filter(|_| !end),
                end_of_pass_write_index: index.filter(|_| end),
            }),
        });
    }

    /// Copies the first `pairs` pairs (clamped to [`Self::pairs`]) to the
    /// readback buffer; records nothing for 0.
    pub fn resolve(&self, encoder: &mut wgpu::CommandEncoder, pairs: u32) {
        let n = pairs.min(self.pairs);
        if n > 0 {
            encoder.resolve_query_set(&self.queries, 0..2 * n, &self.resolve, 0);
            encoder.copy_buffer_to_buffer(
                &self.resolve,
                0,
                &self.readback,
                0,
                u64::from(2 * n) * 8,
            );
        }
    }

    /// Blocks until the last submitted [`Self::resolve`] is readable and
    /// returns milliseconds (end minus begin, never negative) for each of
    /// the first `pairs` pairs; `period_ns` is the queue's
    /// `get_timestamp_period()`.
    pub fn read(
        &self,
        device: &wgpu::Device,
        period_ns: f32,
        pairs: u32,
    ) -> Result<Vec<f64>, SaoError> {
        let n = pairs.min(self.pairs);
        if n == 0 {
            return Ok(Vec::new());
        }
        let err = |e: String| SaoError::Readback(e);
        let slice = self.readback.slice(..u64::from(2 * n) * 8);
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
            .map(|t| t[1].saturating_sub(t[0]) as f64 * f64::from(period_ns) * 1e-6)
            .collect())
    }
}

/// The node's timer: one pair per [`SaoPass`], indexed by its discriminant.
pub(crate) struct Timestamps(GpuTimer);

const PASSES: u32 = SaoPass::ALL.len() as u32;

impl Timestamps {
    pub fn new(device: &wgpu::Device) -> Self {
        Self(GpuTimer::new(device, PASSES))
    }

    pub fn bytes(&self) -> u64 {
        self.0.bytes()
    }

    pub fn writes(&self, pass: SaoPass) -> wgpu::ComputePassTimestampWrites<'_> {
        self.0.compute_writes(pass as u32)
    }

    pub fn render_writes(&self, pass: SaoPass) -> wgpu::RenderPassTimestampWrites<'_> {
        self.0.render_writes(pass as u32)
    }

    pub fn resolve(&self, encoder: &mut wgpu::CommandEncoder) {
        self.0.resolve(encoder, PASSES);
    }

    /// (pass, milliseconds) for the passes in `ran`.
    pub fn read(
        &self,
        device: &wgpu::Device,
        period_ns: f32,
        ran: &[SaoPass],
    ) -> Result<Vec<(SaoPass, f64)>, SaoError> {
        let ms = self.0.read(device, period_ns, PASSES)?;
        Ok(ran.iter().map(|&p| (p, ms[p as usize])).collect())
    }
}
