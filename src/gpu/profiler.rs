//! GPU time per pass from timestamp queries written at each pass's start and end.
//!
//! Passes ask for their `timestamp_writes` by name; after submission the profiler
//! resolves and reads the pairs back. On devices without timestamp support every call
//! is a no-op and `read` returns nothing, so callers fall back to CPU wall time.
//!
//! lavapipe writes a timestamp only when it next flushes its rasterizer, and a compute
//! dispatch does not flush: the timestamp that opens a compute pass was written after
//! the dispatch had run, so the pass read near zero and its time fell between passes
//! (froxel's injection: 0.01 ms by timestamps in a 1.8 s frame). Beginning a render pass
//! flushes, so on a CPU device the compute pass's opening timestamp is written by an
//! empty render pass just before it.

use std::ops::Range;

const MAX_PASSES: u32 = 32;

/// Timestamp queries for up to 32 passes a frame, and the buffers that read them back.
pub struct GpuProfiler {
    queries: Option<wgpu::QuerySet>,
    resolve: Option<wgpu::Buffer>,
    readback: Option<wgpu::Buffer>,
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
            readback: enabled.then(|| make(wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ, "ts readback")),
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

    /// Timestamp writes for a render pass named `name`; `None` when disabled or once 32 passes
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
    /// in `enc`; `None` when disabled or once 32 passes have asked this frame. On a CPU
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

    /// Records the resolve and the copy into the mappable buffer; call before submit.
    pub fn resolve(&self, encoder: &mut wgpu::CommandEncoder) {
        let (Some(q), Some(res), Some(rb)) = (&self.queries, &self.resolve, &self.readback) else {
            return;
        };
        let n = self.names.len() as u32 * 2;
        if n == 0 {
            return;
        }
        encoder.resolve_query_set(q, 0..n, res, 0);
        encoder.copy_buffer_to_buffer(res, 0, rb, 0, n as u64 * 8);
    }

    /// Blocks until the frame's timestamps are available and returns them.
    pub fn read(&self, device: &wgpu::Device) -> PassTimes {
        let Some(rb) = &self.readback else {
            return Vec::new();
        };
        let n = self.names.len() as u64 * 2;
        if n == 0 {
            return Vec::new();
        }
        let slice = rb.slice(..n * 8);
        slice.map_async(wgpu::MapMode::Read, |_| {});
        if device.poll(wgpu::PollType::wait_indefinitely()).is_err() {
            return Vec::new();
        }
        let ticks: Vec<u64> = match slice.get_mapped_range() {
            Ok(view) => view.chunks_exact(8).map(|b| u64::from_le_bytes(b.try_into().unwrap())).collect(),
            Err(_) => return Vec::new(),
        };
        rb.unmap();
        // Passes that share a name (the levels of a tree) are one entry: their sum.
        let mut out: PassTimes = Vec::with_capacity(self.names.len());
        for (name, t) in self.names.iter().zip(ticks.chunks_exact(2)) {
            let ms = t[1].saturating_sub(t[0]) as f64 * self.period_ns as f64 * 1e-6;
            match out.iter_mut().find(|(n, _)| n == name) {
                Some((_, total)) => *total += ms,
                None => out.push((name, ms)),
            }
        }
        out
    }
}
