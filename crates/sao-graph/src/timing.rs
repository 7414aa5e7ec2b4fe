//! GPU timestamps around the graph's own passes: one query pair per pass,
//! resolved at the end of [`crate::Graph::encode`] and read back without
//! waiting (the latest finished frame).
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

/// The graph's timer: `sao`'s [`sao::GpuTimer`] with a count of the pairs
/// handed out this frame.
pub(crate) struct GpuTimer {
    timer: sao::GpuTimer,
    period_ns: f32,
    /// Passes given a query pair this frame, in query order.
    used: u32,
}

impl GpuTimer {
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue) -> Self {
        Self {
            timer: sao::GpuTimer::new(device, MAX_TIMED_PASSES),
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
        self.timer.compute_writes(pair)
    }

    /// Brackets work recorded by code that takes no timestamp writes
    /// (sao-scene's prepass and composite): see [`sao::GpuTimer::mark`].
    pub fn mark(&self, encoder: &mut wgpu::CommandEncoder, pair: u32, end: bool) {
        self.timer.mark(encoder, pair, end);
    }

    /// This frame's number, or None when nothing was timed or the ring of
    /// unread frames is full (see [`sao::GpuTimer::resolve`]).
    pub fn resolve(&self, encoder: &mut wgpu::CommandEncoder) -> Option<u64> {
        self.timer.resolve(encoder, self.used)
    }

    /// Whether `frame` may still be returned by [`Self::read`] (see
    /// [`sao::GpuTimer::holds`]).
    pub fn holds(&self, frame: u64) -> bool {
        self.timer.holds(frame)
    }

    /// Never waits: the latest finished frame's number and milliseconds
    /// per query pair, in pair order (see [`sao::GpuTimer::try_read`]).
    pub fn read(&self, device: &wgpu::Device) -> Result<Option<(u64, Vec<f64>)>, GraphError> {
        self.timer
            .try_read(device, self.period_ns)
            .map_err(|e| match e {
                sao::SaoError::Readback(why) => GraphError::Readback(why),
                other => GraphError::Readback(other.to_string()),
            })
    }
}
