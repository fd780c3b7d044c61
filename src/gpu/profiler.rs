//! GPU time per pass from timestamp queries written at each pass's start and end.
//!
//! Passes ask for their `timestamp_writes` by name; after submission the profiler
//! resolves and reads the pairs back. On devices without timestamp support every call
//! is a no-op and `read` returns nothing, so callers fall back to CPU wall time.
//!
//! Each frame's pairs go to one of [`READBACK_SLOTS`] mappable buffers. `bench` waits
//! for the frame it just submitted ([`GpuProfiler::read`]); the viewer takes the newest
//! frame the GPU has finished ([`GpuProfiler::read_latest`]) and never waits, so that the
//! CPU's work on the next frame overlaps the GPU's on this one. On lavapipe a submit runs
//! most of its frame before it returns, so this gains only about 1 ms of the viewer's
//! 45 ms frame at 640×360; on a GPU, waiting idles the CPU for the GPU's whole frame.
//!
//! lavapipe writes a timestamp only when it next flushes its rasterizer, and a compute
//! dispatch does not flush: the timestamp that opens a compute pass was written after
//! the dispatch had run, so the pass read near zero and its time fell between passes
//! (froxel's injection: 0.01 ms by timestamps in a 1.8 s frame). Beginning a render pass
//! flushes, so on a CPU device the compute pass's opening timestamp is written by an
//! empty render pass just before it.

use std::ops::Range;
use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::Arc;

/// Timed passes a frame may hold: the epipolar technique at its largest initial step
/// (256: eight split rounds) records 34, and a split view runs two techniques beside the
/// base frame's four; beyond this a pass would go untimed.
pub const MAX_PASSES: u32 = 96;

/// Frames whose timestamps may be in flight at once: the frame latency the viewer's
/// surface allows (2), and one being read.
pub const READBACK_SLOTS: usize = 3;

/// Timestamp queries for up to [`MAX_PASSES`] passes a frame, and the buffers that read them back.
pub struct GpuProfiler {
    queries: Option<wgpu::QuerySet>,
    resolve: Option<wgpu::Buffer>,
    slots: Vec<Slot>,
    /// The slot the last [`GpuProfiler::resolve`] copied into, not yet asked to map.
    written: Option<usize>,
    /// Frames resolved so far: a slot's age.
    resolved: u64,
    names: Vec<&'static str>,
    period_ns: f32,
    /// A 1×1 target for the empty render pass that opens each compute pass's interval
    /// (CPU devices only; see the module's note).
    flush_target: Option<wgpu::TextureView>,
}

/// Milliseconds per named pass, in submission order.
pub type PassTimes = Vec<(&'static str, f64)>;

impl GpuProfiler {
    /// A profiler on `device`; with `enabled` false (no timestamp support) every call is a no-op.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, enabled: bool) -> Self {
        let cpu = device.adapter_info().device_type == wgpu::DeviceType::Cpu;
        let size = (MAX_PASSES * 2 * 8) as u64;
        let make = |usage, label| {
            device.create_buffer(&wgpu::BufferDescriptor { label: Some(label), size, usage, mapped_at_creation: false })
        };
        GpuProfiler {
            queries: enabled.then(|| {
                device.create_query_set(&wgpu::QuerySetDescriptor {
                    label: Some("pass timestamps"),
                    ty: wgpu::QueryType::Timestamp,
                    count: MAX_PASSES * 2,
                })
            }),
            resolve: enabled
                .then(|| make(wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC, "ts resolve")),
            slots: (0..if enabled { READBACK_SLOTS } else { 0 })
                .map(|_| Slot::new(make(wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ, "ts readback")))
                .collect(),
            written: None,
            resolved: 0,
            names: Vec::with_capacity(MAX_PASSES as usize),
            period_ns: queue.get_timestamp_period(),
            flush_target: (enabled && cpu).then(|| {
                let usage = wgpu::TextureUsages::RENDER_ATTACHMENT;
                super::one_texel_texture(device, "ts flush target", wgpu::TextureFormat::R8Unorm, usage)
                    .create_view(&Default::default())
            }),
        }
    }

    /// Whether timestamps are recorded.
    pub fn enabled(&self) -> bool {
        self.queries.is_some()
    }

    /// Forgets the last frame's passes; call before asking for this frame's timestamp writes.
    pub fn begin_frame(&mut self) {
        self.names.clear();
    }

    fn next_pair(&mut self, name: &'static str) -> Option<Range<u32>> {
        self.queries.as_ref()?;
        if self.names.len() as u32 >= MAX_PASSES {
            return None;
        }
        let i = self.names.len() as u32 * 2;
        self.names.push(name);
        Some(i..i + 2)
    }

    /// Timestamp writes for a render pass named `name`; `None` when disabled or once [`MAX_PASSES`]
    /// have asked this frame.
    pub fn render_pass(&mut self, name: &'static str) -> Option<wgpu::RenderPassTimestampWrites<'_>> {
        let r = self.next_pair(name)?;
        Some(wgpu::RenderPassTimestampWrites {
            query_set: self.queries.as_ref()?,
            beginning_of_pass_write_index: Some(r.start),
            end_of_pass_write_index: Some(r.start + 1),
        })
    }

    /// Timestamp writes for a compute pass named `name`, which the caller must begin next
    /// in `enc`; `None` when disabled or once [`MAX_PASSES`] have asked this frame. On a CPU
    /// device the opening timestamp is written here, by an empty render pass (see the
    /// module's note).
    pub fn compute_pass(
        &mut self,
        enc: &mut wgpu::CommandEncoder,
        name: &'static str,
    ) -> Option<wgpu::ComputePassTimestampWrites<'_>> {
        let r = self.next_pair(name)?;
        let query_set = self.queries.as_ref()?;
        let mut beginning = Some(r.start);
        if let Some(view) = &self.flush_target {
            enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("ts flush"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    // A clear needs no initialisation tracking, which a load of a
                    // discarded texture would pay for with a clear pass of its own.
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                        store: wgpu::StoreOp::Discard,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: Some(wgpu::RenderPassTimestampWrites {
                    query_set,
                    beginning_of_pass_write_index: beginning.take(),
                    end_of_pass_write_index: None,
                }),
                occlusion_query_set: None,
                multiview_mask: None,
            });
        }
        Some(wgpu::ComputePassTimestampWrites {
            query_set,
            beginning_of_pass_write_index: beginning,
            end_of_pass_write_index: Some(r.start + 1),
        })
    }

    /// Records the resolve and the copy into a free readback slot (or over the last
    /// frame's copy, where nothing read it); call before submit. Where every slot is still
    /// in flight (a reader that falls behind), this frame's timestamps are dropped.
    pub fn resolve(&mut self, encoder: &mut wgpu::CommandEncoder) {
        let (Some(q), Some(res)) = (&self.queries, &self.resolve) else {
            return;
        };
        let n = self.names.len() as u32 * 2;
        if n == 0 {
            return;
        }
        // A copy not yet read is replaced: its frame's timestamps were never asked for.
        let Some(i) = self.written.or_else(|| self.slots.iter().position(|s| !s.mapping)) else {
            return;
        };
        encoder.resolve_query_set(q, 0..n, res, 0);
        let slot = &mut self.slots[i];
        encoder.copy_buffer_to_buffer(res, 0, &slot.buffer, 0, n as u64 * 8);
        slot.names.clone_from(&self.names);
        self.resolved += 1;
        (slot.frame, self.written) = (self.resolved, Some(i));
    }

    /// Blocks until the timestamps of the frame just submitted are available and returns
    /// them (nothing where that frame's were dropped).
    pub fn read(&mut self, device: &wgpu::Device) -> PassTimes {
        let Some(i) = self.written.take() else {
            return Vec::new();
        };
        self.slots[i].map();
        if device.poll(wgpu::PollType::wait_indefinitely()).is_err() {
            return Vec::new();
        }
        self.slots[i].take(self.period_ns).unwrap_or_default()
    }

    /// The timestamps of the newest frame the GPU has finished, without waiting; `None`
    /// where no frame finished since the last call. Older finished frames are dropped.
    pub fn read_latest(&mut self, device: &wgpu::Device) -> Option<PassTimes> {
        if let Some(i) = self.written.take() {
            self.slots[i].map();
        }
        let _ = device.poll(wgpu::PollType::Poll);
        let newest =
            self.slots.iter().enumerate().filter(|(_, s)| s.mapped() == Some(true)).max_by_key(|(_, s)| s.frame);
        let newest = newest.map(|(i, _)| i);
        let mut times = None;
        for (i, slot) in self.slots.iter_mut().enumerate() {
            match slot.mapped() {
                Some(true) if Some(i) == newest => times = slot.take(self.period_ns),
                Some(_) => slot.free(),
                None => {}
            }
        }
        times
    }
}

/// One frame's timestamps on their way back: the mappable buffer, the frame's pass names,
/// and the map's outcome as the callback left it.
struct Slot {
    buffer: wgpu::Buffer,
    names: Vec<&'static str>,
    /// Asked to map and not yet freed. A slot that is not is free, unless it is the
    /// profiler's `written` one.
    mapping: bool,
    frame: u64,
    /// 0 while mapping, 1 mapped, 2 failed.
    outcome: Arc<AtomicU8>,
}

impl Slot {
    fn new(buffer: wgpu::Buffer) -> Self {
        let names = Vec::with_capacity(MAX_PASSES as usize);
        Slot { buffer, names, mapping: false, frame: 0, outcome: Arc::new(AtomicU8::new(0)) }
    }

    /// Asks for the copy to be mapped; call after the submit that holds it.
    fn map(&mut self) {
        self.outcome.store(0, Ordering::Relaxed);
        let outcome = self.outcome.clone();
        self.buffer.slice(..self.bytes()).map_async(wgpu::MapMode::Read, move |r| {
            outcome.store(if r.is_ok() { 1 } else { 2 }, Ordering::Release);
        });
        self.mapping = true;
    }

    /// The copy's size: a start and an end tick per pass.
    fn bytes(&self) -> u64 {
        self.names.len() as u64 * 16
    }

    /// While mapping: `Some(true)` once mapped, `Some(false)` once the map failed.
    fn mapped(&self) -> Option<bool> {
        let outcome = self.outcome.load(Ordering::Acquire);
        (self.mapping && outcome != 0).then_some(outcome == 1)
    }

    /// Unmaps (where mapped) and frees the slot.
    fn free(&mut self) {
        if self.outcome.load(Ordering::Acquire) == 1 {
            self.buffer.unmap();
        }
        self.mapping = false;
    }

    /// The mapped frame's milliseconds per pass; frees the slot.
    fn take(&mut self, period_ns: f32) -> Option<PassTimes> {
        let times = (self.mapped() == Some(true)).then(|| self.times(period_ns)).flatten();
        self.free();
        times
    }

    fn times(&self, period_ns: f32) -> Option<PassTimes> {
        let view = self.buffer.slice(..self.bytes()).get_mapped_range().ok()?;
        let ticks = view.chunks_exact(8).map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")));
        let mut pairs = ticks.clone().step_by(2).zip(ticks.skip(1).step_by(2));
        // Passes that share a name (the levels of a tree) are one entry: their sum.
        let mut out: PassTimes = Vec::with_capacity(self.names.len());
        for name in &self.names {
            let (start, end) = pairs.next()?;
            let ms = end.saturating_sub(start) as f64 * period_ns as f64 * 1e-6;
            match out.iter_mut().find(|(n, _)| n == name) {
                Some((_, total)) => *total += ms,
                None => out.push((name, ms)),
            }
        }
        Some(out)
    }
}
