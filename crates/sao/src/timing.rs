//! [`GpuTimer`]: GPU timestamps around passes, one query pair per pass,
//! resolved into a ring of mappable buffers and read back without waiting:
//! a read returns the latest frame whose results the GPU has finished, a
//! frame or two late. The node times its passes with it; sao-graph and the
//! benchmark harness use it too.

use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::{Arc, Mutex};

use crate::{SaoError, SaoPass, SaoTimings};

/// Readback buffers in the ring: a frame's results wait in one while the
/// next frames resolve into the others. With more frames in flight than
/// this, a frame's timestamps are dropped (never waited for).
pub const TIMER_FRAMES_IN_FLIGHT: usize = 3;

const FREE: u8 = 0;
const RESOLVED: u8 = 1;
const MAPPING: u8 = 2;
const READY: u8 = 3;
const FAILED: u8 = 4;

struct Slot {
    buffer: wgpu::Buffer,
    /// FREE, RESOLVED (copy recorded), MAPPING (map requested), READY or
    /// FAILED (set by the map callback).
    state: Arc<AtomicU8>,
    frame: u64,
    pairs: u32,
}

struct Ring {
    slots: Vec<Slot>,
    next_frame: u64,
    dropped: u64,
    /// The last frame `try_read` returned: an older one that finishes later
    /// is released unread, so the frames returned only go forward.
    last_read: Option<u64>,
}

/// A fixed number of timestamp query pairs: pass `pair`'s begin and end
/// timestamps go to queries `2 pair` and `2 pair + 1` (through
/// [`Self::compute_writes`], [`Self::render_writes`] or [`Self::mark`]);
/// [`Self::resolve`] copies the first pairs of this frame into a free
/// buffer of a ring of [`TIMER_FRAMES_IN_FLIGHT`] inside the frame's
/// encoder, and [`Self::try_read`], after submission, returns the latest
/// frame the GPU has finished without waiting for it.
///
/// The device needs `Features::TIMESTAMP_QUERY` (creating the query set
/// fails validation otherwise). On adapters whose timestamps are not
/// meaningful (Mesa 22.3.6's llvmpipe writes them when the pass is recorded,
/// not when it runs) compare wall clock too.
///
/// ```no_run
/// # fn f(device: &wgpu::Device, queue: &wgpu::Queue) -> Result<(), sao::SaoError> {
/// let timer = sao::GpuTimer::new(device, 1);
/// // every frame:
/// let mut encoder = device.create_command_encoder(&Default::default());
/// drop(encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
///     label: Some("timed"),
///     timestamp_writes: Some(timer.compute_writes(0)),
/// }));
/// timer.resolve(&mut encoder, 1);
/// queue.submit([encoder.finish()]);
/// // never waits: Some for the latest finished frame, None before the first
/// if let Some((frame, ms)) = timer.try_read(device, queue.get_timestamp_period())? {
///     println!("frame {frame}: {:.3} ms", ms[0]);
/// }
/// # Ok(()) }
/// ```
pub struct GpuTimer {
    queries: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    ring: Mutex<Ring>,
    pairs: u32,
}

impl GpuTimer {
    /// A timer of `pairs` query pairs, clamped to 1..=2048
    /// (`wgpu::QUERY_SET_MAX_QUERIES / 2`), its resolve buffer and
    /// [`TIMER_FRAMES_IN_FLIGHT`] readback buffers of `16 pairs` bytes each.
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
        let slots = (0..TIMER_FRAMES_IN_FLIGHT)
            .map(|_| Slot {
                buffer: buffer(
                    "timestamp readback",
                    wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                ),
                state: Arc::new(AtomicU8::new(FREE)),
                frame: 0,
                pairs: 0,
            })
            .collect();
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
            ring: Mutex::new(Ring {
                slots,
                next_frame: 0,
                dropped: 0,
                last_read: None,
            }),
            pairs,
        }
    }

    /// How many query pairs it has.
    pub fn pairs(&self) -> u32 {
        self.pairs
    }

    /// Bytes of its buffers (the query set's storage is the driver's).
    pub fn bytes(&self) -> u64 {
        self.resolve.size() * (1 + TIMER_FRAMES_IN_FLIGHT as u64)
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

    /// Copies the first `pairs` pairs (clamped to [`Self::pairs`]) into a
    /// free readback buffer of the ring and returns this frame's number
    /// (counting resolves from 0), or `None`, recording nothing, for 0 pairs
    /// or when every buffer still holds an unread frame (that frame's
    /// timestamps are dropped, never waited for: [`Self::dropped`]).
    /// Submit the encoder before the next [`Self::try_read`].
    pub fn resolve(&self, encoder: &mut wgpu::CommandEncoder, pairs: u32) -> Option<u64> {
        let n = pairs.min(self.pairs);
        if n == 0 {
            return None;
        }
        let mut ring = self.ring.lock().unwrap_or_else(|e| e.into_inner());
        let frame = ring.next_frame;
        ring.next_frame += 1;
        let Some(slot) = ring
            .slots
            .iter_mut()
            .find(|s| s.state.load(Ordering::Acquire) == FREE)
        else {
            ring.dropped += 1;
            return None;
        };
        encoder.resolve_query_set(&self.queries, 0..2 * n, &self.resolve, 0);
        encoder.copy_buffer_to_buffer(&self.resolve, 0, &slot.buffer, 0, u64::from(2 * n) * 8);
        slot.frame = frame;
        slot.pairs = n;
        slot.state.store(RESOLVED, Ordering::Release);
        Some(frame)
    }

    /// Frames whose timestamps were dropped because every readback buffer
    /// was still waiting to be read.
    pub fn dropped(&self) -> u64 {
        self.ring.lock().unwrap_or_else(|e| e.into_inner()).dropped
    }

    /// Whether `frame` (a number [`Self::resolve`] returned) still holds a
    /// readback buffer, so a later [`Self::try_read`] may return it: what
    /// a caller keeps per frame (the passes it recorded) can be released
    /// once this is false.
    pub fn holds(&self, frame: u64) -> bool {
        self.ring
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .slots
            .iter()
            .any(|s| s.frame == frame && s.state.load(Ordering::Acquire) != FREE)
    }

    /// Never waits. Asks for the frames resolved since the last call to be
    /// mapped (their encoders must have been submitted), lets the device
    /// make progress without blocking (`PollType::Poll`), and returns the
    /// latest frame the GPU has finished: its number (as returned by
    /// [`Self::resolve`]) and milliseconds (end minus begin, never
    /// negative) for each of its pairs; older finished frames are released
    /// unread. `Ok(None)` while no frame has finished. `period_ns` is the
    /// queue's `get_timestamp_period()`.
    pub fn try_read(
        &self,
        device: &wgpu::Device,
        period_ns: f32,
    ) -> Result<Option<(u64, Vec<f64>)>, SaoError> {
        let err = |e: String| SaoError::Readback(e);
        let mut ring = self.ring.lock().unwrap_or_else(|e| e.into_inner());
        for slot in &ring.slots {
            if slot.state.load(Ordering::Acquire) == RESOLVED {
                slot.state.store(MAPPING, Ordering::Release);
                let state = Arc::clone(&slot.state);
                slot.buffer
                    .slice(..u64::from(2 * slot.pairs) * 8)
                    .map_async(wgpu::MapMode::Read, move |r| {
                        state.store(if r.is_ok() { READY } else { FAILED }, Ordering::Release);
                    });
            }
        }
        device
            .poll(wgpu::PollType::Poll)
            .map_err(|e| err(e.to_string()))?;
        let newest = ring
            .slots
            .iter()
            .filter(|s| matches!(s.state.load(Ordering::Acquire), READY | FAILED))
            .filter(|s| ring.last_read.is_none_or(|last| s.frame > last))
            .max_by_key(|s| s.frame)
            .map(|s| s.frame);
        let mut out = Ok(None);
        for slot in &ring.slots {
            match slot.state.load(Ordering::Acquire) {
                READY => {
                    if Some(slot.frame) == newest {
                        let ticks: Result<Vec<u64>, _> = slot
                            .buffer
                            .slice(..u64::from(2 * slot.pairs) * 8)
                            .get_mapped_range()
                            .map(|view| bytemuck::pod_collect_to_vec(&view));
                        out = ticks.map_err(|e| err(e.to_string())).map(|t| {
                            Some((
                                slot.frame,
                                t.chunks_exact(2)
                                    .map(|t| {
                                        t[1].saturating_sub(t[0]) as f64
                                            * f64::from(period_ns)
                                            * 1e-6
                                    })
                                    .collect(),
                            ))
                        });
                    }
                    slot.buffer.unmap();
                    slot.state.store(FREE, Ordering::Release);
                }
                FAILED => {
                    if Some(slot.frame) == newest {
                        out = Err(err(format!(
                            "mapping frame {}'s timestamps failed",
                            slot.frame
                        )));
                    }
                    slot.state.store(FREE, Ordering::Release);
                }
                _ => {}
            }
        }
        if newest.is_some() {
            ring.last_read = newest;
        }
        out
    }

    /// Blocks: waits for the GPU (`PollType::wait_indefinitely`) until the
    /// last resolved frame is readable and returns it, like
    /// [`Self::try_read`]. For benchmarks and tests that time one
    /// submission at a time; a renderer calls [`Self::try_read`].
    pub fn read_blocking(
        &self,
        device: &wgpu::Device,
        period_ns: f32,
    ) -> Result<Option<(u64, Vec<f64>)>, SaoError> {
        let last = {
            let ring = self.ring.lock().unwrap_or_else(|e| e.into_inner());
            ring.slots
                .iter()
                .filter(|s| s.state.load(Ordering::Acquire) != FREE)
                .map(|s| s.frame)
                .max()
        };
        let Some(last) = last else {
            return Ok(None);
        };
        loop {
            match self.try_read(device, period_ns)? {
                Some((frame, ms)) if frame >= last => return Ok(Some((frame, ms))),
                _ => {
                    device
                        .poll(wgpu::PollType::wait_indefinitely())
                        .map_err(|e| SaoError::Readback(e.to_string()))?;
                }
            }
        }
    }
}

/// The node's timer: one pair per [`SaoPass`], indexed by its discriminant,
/// and the passes each resolved frame recorded.
pub(crate) struct Timestamps {
    timer: GpuTimer,
    ran: Mutex<Vec<(u64, Vec<SaoPass>)>>,
}

const PASSES: u32 = SaoPass::ALL.len() as u32;

impl Timestamps {
    pub fn new(device: &wgpu::Device) -> Self {
        Self {
            timer: GpuTimer::new(device, PASSES),
            ran: Mutex::new(Vec::new()),
        }
    }

    pub fn bytes(&self) -> u64 {
        self.timer.bytes()
    }

    pub fn writes(&self, pass: SaoPass) -> wgpu::ComputePassTimestampWrites<'_> {
        self.timer.compute_writes(pass as u32)
    }

    pub fn render_writes(&self, pass: SaoPass) -> wgpu::RenderPassTimestampWrites<'_> {
        self.timer.render_writes(pass as u32)
    }

    /// Resolves this frame, which recorded the passes in `ran`.
    pub fn resolve(&self, encoder: &mut wgpu::CommandEncoder, ran: Vec<SaoPass>) {
        if let Some(frame) = self.timer.resolve(encoder, PASSES) {
            let mut list = self.ran.lock().unwrap_or_else(|e| e.into_inner());
            list.retain(|(f, _)| self.timer.holds(*f));
            list.push((frame, ran));
        }
    }

    /// The latest finished frame: its number and (pass, milliseconds) for
    /// the passes it recorded. Never waits.
    pub fn read(
        &self,
        device: &wgpu::Device,
        period_ns: f32,
    ) -> Result<Option<SaoTimings>, SaoError> {
        let Some((frame, ms)) = self.timer.try_read(device, period_ns)? else {
            return Ok(None);
        };
        let list = self.ran.lock().unwrap_or_else(|e| e.into_inner());
        let ran = list
            .iter()
            .find(|(f, _)| *f == frame)
            .map_or(&[][..], |(_, r)| r.as_slice());
        Ok(Some(SaoTimings {
            frame,
            passes: ran.iter().map(|&p| (p, ms[p as usize])).collect(),
        }))
    }
}
