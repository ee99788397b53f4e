//! How long the GPU takes to draw a frame, from timestamp queries written before and after the
//! frame's passes. Where the device lacks the features ([`TIMER_FEATURES`]) there is no timer,
//! and the studio says so.
//!
//! The results come back a frame or two late: each timed frame copies its two timestamps into
//! one of a few readback buffers, which is mapped once the GPU is done with it and read on a
//! later [`GpuTimer::poll`]. A frame that finds every buffer still in flight goes untimed.

use std::sync::{
    Arc,
    atomic::{AtomicU8, Ordering},
};

/// The device features the timer needs.
pub const TIMER_FEATURES: wgpu::Features =
    wgpu::Features::TIMESTAMP_QUERY.union(wgpu::Features::TIMESTAMP_QUERY_INSIDE_ENCODERS);

/// Readback buffers in the ring.
const SLOTS: usize = 3;

/// A readback buffer's state.
const FREE: u8 = 0;
const IN_FLIGHT: u8 = 1;
const MAPPED: u8 = 2;

/// Times frames on the GPU.
pub struct GpuTimer {
    queries: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    slots: Vec<(wgpu::Buffer, Arc<AtomicU8>)>,
    /// Nanoseconds per timestamp tick.
    period_ns: f32,
    /// The slot the frame being recorded writes, between [`Self::begin`] and [`Self::submitted`].
    open: Option<usize>,
    /// The latest frame's time, milliseconds.
    last_ms: Option<f32>,
}

impl GpuTimer {
    /// A timer on `device`, or `None` where it lacks [`TIMER_FEATURES`].
    #[must_use]
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue) -> Option<Self> {
        if !device.features().contains(TIMER_FEATURES) {
            return None;
        }
        let queries = device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("gpu_timer"),
            ty: wgpu::QueryType::Timestamp,
            count: 2,
        });
        let resolve = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("gpu_timer_resolve"),
            size: 16,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let slots = (0..SLOTS)
            .map(|_| {
                let b = device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("gpu_timer_readback"),
                    size: 16,
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                (b, Arc::new(AtomicU8::new(FREE)))
            })
            .collect();
        Some(Self { queries, resolve, slots, period_ns: queue.get_timestamp_period(), open: None, last_ms: None })
    }

    /// Marks the start of a frame's GPU work in `encoder` (before its passes), if a readback
    /// buffer is free.
    pub fn begin(&mut self, encoder: &mut wgpu::CommandEncoder) {
        self.open = self.slots.iter().position(|(_, s)| s.load(Ordering::Acquire) == FREE);
        if self.open.is_some() {
            encoder.write_timestamp(&self.queries, 0);
        }
    }

    /// Marks the end of the frame's GPU work in `encoder` (after its passes) and copies the two
    /// timestamps out.
    pub fn end(&mut self, encoder: &mut wgpu::CommandEncoder) {
        let Some(slot) = self.open else { return };
        encoder.write_timestamp(&self.queries, 1);
        encoder.resolve_query_set(&self.queries, 0..2, &self.resolve, 0);
        encoder.copy_buffer_to_buffer(&self.resolve, 0, &self.slots[slot].0, 0, 16);
    }

    /// After the encoder was submitted: asks for its timestamps to be mapped when the GPU is done.
    pub fn submitted(&mut self) {
        let Some(slot) = self.open.take() else { return };
        let (buffer, state) = &self.slots[slot];
        state.store(IN_FLIGHT, Ordering::Release);
        let state = Arc::clone(state);
        buffer.slice(..).map_async(wgpu::MapMode::Read, move |r| {
            state.store(if r.is_ok() { MAPPED } else { FREE }, Ordering::Release);
        });
    }

    /// Reads the frames the GPU has finished (without waiting) and returns the latest frame's
    /// time in milliseconds, if one has been timed.
    pub fn poll(&mut self, device: &wgpu::Device) -> Option<f32> {
        let _ = device.poll(wgpu::PollType::Poll);
        for (buffer, state) in &self.slots {
            if state.load(Ordering::Acquire) != MAPPED {
                continue;
            }
            if let Ok(data) = buffer.slice(..).get_mapped_range() {
                let tick = |k: usize| {
                    let mut b = [0u8; 8];
                    if let Some(s) = data.get(k * 8..k * 8 + 8) {
                        b.copy_from_slice(s);
                    }
                    u64::from_le_bytes(b)
                };
                let (start, end) = (tick(0), tick(1));
                if end >= start {
                    self.last_ms = Some((end - start) as f32 * self.period_ns / 1e6);
                }
            }
            buffer.unmap();
            state.store(FREE, Ordering::Release);
        }
        self.last_ms
    }
}
