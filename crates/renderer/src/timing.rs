//! GPU time of each render pass of a frame, from timestamp queries (`wgpu::Features::TIMESTAMP_QUERY`).
//!
//! Passes are registered by name as they are recorded, so a frame only resolves the queries it
//! actually wrote: a pass that is skipped (blur off, no attenuation) leaves no unwritten query
//! behind, which some drivers would otherwise wait on or report as garbage. The same timer serves
//! `glossy bench` and the viewer's per-pass graph.
//!
//! Use: [`GpuTimer::begin_frame`], record the frame (every pass takes
//! [`GpuTimer::pass_writes`] or a block from [`GpuTimer::reflector_timestamps`]), then
//! [`GpuTimer::resolve`] into the same encoder, submit, and [`GpuTimer::read`].

use crate::{FrameWatch, RenderError};
use glossy_reflect::{PassTimestamps, ReflectionPass};
use std::cell::RefCell;

/// Each pass's pair of timestamps is resolved to its own aligned slot of the resolve buffer.
const SLOT_BYTES: u64 = wgpu::QUERY_RESOLVE_BUFFER_ALIGNMENT;

/// The time one pass took on the GPU.
#[derive(Clone, Debug, PartialEq)]
pub struct PassTime {
    /// The pass's name, e.g. `main`, `reflected`, `blur`.
    pub name: &'static str,
    /// Milliseconds from its beginning to its end.
    pub ms: f64,
}

/// The GPU times of one frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameTimings {
    /// Each timed pass, in recording order.
    pub passes: Vec<PassTime>,
    /// Milliseconds from the first pass's beginning to the last pass's end (includes the gaps
    /// between passes, so it is at least the sum of the passes).
    pub span_ms: f64,
}

#[derive(Clone, Copy, Debug)]
struct Slot {
    name: &'static str,
    /// Index of the pass's first query (its end is `index + 1`).
    index: u32,
}

#[derive(Debug, Default)]
struct FrameSlots {
    slots: Vec<Slot>,
    next_index: u32,
    overflowed: bool,
}

/// Timestamp queries for up to `capacity` passes per frame, with their resolve and read-back
/// buffers.
#[derive(Debug)]
pub struct GpuTimer {
    query_set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    readback: wgpu::Buffer,
    capacity: u32,
    period_ns: f64,
    frame: RefCell<FrameSlots>,
}

impl GpuTimer {
    /// Passes a frame can time: the main pass and four passes of each of
    /// [`crate::MAX_REFLECTORS`] reflections (accum-16's main pass and 33 fit too).
    pub const FRAME_CAPACITY: u32 = 1 + 4 * crate::MAX_REFLECTORS;

    /// A timer for `capacity` passes a frame, or `None` where the device lacks
    /// `TIMESTAMP_QUERY` (callers then time on the CPU).
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, capacity: u32) -> Option<Self> {
        if !device.features().contains(wgpu::Features::TIMESTAMP_QUERY) || capacity == 0 {
            return None;
        }
        let query_set = device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("glossy pass timestamps"),
            ty: wgpu::QueryType::Timestamp,
            count: capacity * 2,
        });
        let size = SLOT_BYTES * u64::from(capacity);
        let resolve = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("glossy timestamp resolve"),
            size,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("glossy timestamp readback"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Some(Self {
            query_set,
            resolve,
            readback,
            capacity,
            period_ns: f64::from(queue.get_timestamp_period()),
            frame: RefCell::new(FrameSlots::default()),
        })
    }

    /// Passes one frame can time.
    pub fn capacity(&self) -> u32 {
        self.capacity
    }

    /// Forgets the previous frame's passes.
    pub fn begin_frame(&self) {
        *self.frame.borrow_mut() = FrameSlots::default();
    }

    /// Timestamp writes for the next pass, registered under `name`; `None` once the frame's
    /// capacity is used up (that pass then goes untimed, and [`read`](Self::read) says so).
    pub fn pass_writes(&self, name: &'static str) -> Option<wgpu::RenderPassTimestampWrites<'_>> {
        let index = self.allocate(2)?;
        self.frame.borrow_mut().slots.push(Slot { name, index });
        Some(wgpu::RenderPassTimestampWrites {
            query_set: &self.query_set,
            beginning_of_pass_write_index: Some(index),
            end_of_pass_write_index: Some(index + 1),
        })
    }

    /// A block of queries for glossy-reflect's [`PreparedFrame::record`]: two for each pass of
    /// `recorded` ([`PreparedFrame::recorded_passes`]), registered under the passes' names in
    /// that order.
    ///
    /// [`PreparedFrame::record`]: glossy_reflect::PreparedFrame::record
    /// [`PreparedFrame::recorded_passes`]: glossy_reflect::PreparedFrame::recorded_passes
    pub fn reflector_timestamps(&self, recorded: &[ReflectionPass]) -> Option<PassTimestamps<'_>> {
        let first_index = self.allocate(2 * recorded.len() as u32)?;
        let mut frame = self.frame.borrow_mut();
        for (k, pass) in recorded.iter().enumerate() {
            frame.slots.push(Slot {
                name: pass.name(),
                index: first_index + 2 * k as u32,
            });
        }
        Some(PassTimestamps {
            query_set: &self.query_set,
            first_index,
        })
    }

    fn allocate(&self, queries: u32) -> Option<u32> {
        let mut frame = self.frame.borrow_mut();
        if frame.next_index + queries > 2 * self.capacity {
            frame.overflowed = true;
            return None;
        }
        let index = frame.next_index;
        frame.next_index += queries;
        Some(index)
    }

    /// Resolves this frame's queries and copies them for reading; record after the last timed
    /// pass, in the same or a later submission.
    pub fn resolve(&self, encoder: &mut wgpu::CommandEncoder) {
        let frame = self.frame.borrow();
        for (slot_number, slot) in frame.slots.iter().enumerate() {
            encoder.resolve_query_set(
                &self.query_set,
                slot.index..slot.index + 2,
                &self.resolve,
                slot_number as u64 * SLOT_BYTES,
            );
        }
        if !frame.slots.is_empty() {
            encoder.copy_buffer_to_buffer(
                &self.resolve,
                0,
                &self.readback,
                0,
                frame.slots.len() as u64 * SLOT_BYTES,
            );
        }
    }

    /// Waits for the frame's work (at most `watch`'s timeout: else
    /// [`RenderError::FrameTimeout`]) and returns its pass times. Call after submitting the
    /// encoder that [`resolve`](Self::resolve)d, as the latest submission.
    pub fn read(
        &self,
        device: &wgpu::Device,
        watch: &FrameWatch,
    ) -> Result<FrameTimings, RenderError> {
        let frame = self.frame.borrow();
        if frame.overflowed {
            return Err(RenderError::Gpu(format!(
                "more passes than the timer's capacity of {}",
                self.capacity
            )));
        }
        if frame.slots.is_empty() {
            return Ok(FrameTimings::default());
        }
        let bytes = frame.slots.len() as u64 * SLOT_BYTES;
        let slice = self.readback.slice(..bytes);
        let (sender, receiver) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |result| {
            let _ = sender.send(result);
        });
        watch.wait(device, None)?;
        // The finished wait ran the mapping's callback.
        receiver
            .recv_timeout(watch.timeout)
            .map_err(|e| RenderError::Gpu(format!("the timestamps' mapping never came: {e}")))?
            .map_err(|e| RenderError::Gpu(e.to_string()))?;
        let ticks: Vec<[u64; 2]> = {
            let data = slice
                .get_mapped_range()
                .map_err(|e| RenderError::Gpu(e.to_string()))?;
            frame
                .slots
                .iter()
                .enumerate()
                .map(|(n, _)| {
                    let at = n * SLOT_BYTES as usize;
                    let read = |o: usize| {
                        let mut b = [0u8; 8];
                        b.copy_from_slice(&data[at + o..at + o + 8]);
                        u64::from_le_bytes(b)
                    };
                    [read(0), read(8)]
                })
                .collect()
        };
        self.readback.unmap();
        let to_ms = |t: u64| t as f64 * self.period_ns * 1e-6;
        let passes = frame
            .slots
            .iter()
            .zip(&ticks)
            .map(|(slot, [begin, end])| PassTime {
                name: slot.name,
                // Timestamps of separate passes may be taken on different engines; a pass whose
                // end precedes its beginning is reported as 0 rather than wrapping around.
                ms: to_ms(end.saturating_sub(*begin)),
            })
            .collect();
        let first = ticks.iter().map(|t| t[0]).min().unwrap_or(0);
        let last = ticks.iter().map(|t| t[1]).max().unwrap_or(0);
        Ok(FrameTimings {
            passes,
            span_ms: to_ms(last.saturating_sub(first)),
        })
    }
}

impl glossy_peers::PassTimer for GpuTimer {
    fn pass_writes(&self, name: &'static str) -> Option<wgpu::RenderPassTimestampWrites<'_>> {
        GpuTimer::pass_writes(self, name)
    }
}
