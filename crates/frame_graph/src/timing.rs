//! GPU time per node: begin/end timestamp pairs handed to passes through `RecordContext`,
//! resolved in the encoder that wrote them, read back after the frame; and the frame report.

use std::cell::{Cell, RefCell};
use std::fmt;
use std::sync::mpsc;

use crate::compiled::human_bytes;

/// Queries per query set (wgpu's maximum).
const QUERIES_PER_SET: u32 = wgpu::QUERY_SET_MAX_QUERIES;
/// Resolve offsets must be 256-byte aligned: chunks start at multiples of 32 queries.
const ALIGN_QUERIES: u32 = (wgpu::QUERY_RESOLVE_BUFFER_ALIGNMENT / 8) as u32;
const QUERY_BYTES: u64 = 8;

/// Query sets with their resolve and readback buffers, grown as frames need more.
#[derive(Debug, Default)]
pub(crate) struct GpuTimer {
    sets: Vec<wgpu::QuerySet>,
    resolve: Vec<wgpu::Buffer>,
    readback: Vec<wgpu::Buffer>,
}

impl GpuTimer {
    /// Queries needed for `invocations` timed passes split into `chunks` submissions.
    pub fn capacity(invocations: u64, chunks: u64) -> u32 {
        let queries = 2 * invocations + u64::from(ALIGN_QUERIES) * (chunks + 1);
        u32::try_from(queries).unwrap_or(u32::MAX)
    }

    /// Makes sure `capacity` queries exist.
    pub fn reserve(&mut self, device: &wgpu::Device, capacity: u32) {
        let bytes = u64::from(QUERIES_PER_SET) * QUERY_BYTES;
        while (self.sets.len() as u64) * u64::from(QUERIES_PER_SET) < u64::from(capacity) {
            self.sets
                .push(device.create_query_set(&wgpu::QuerySetDescriptor {
                    label: Some("lightprop-frame-graph timestamps"),
                    ty: wgpu::QueryType::Timestamp,
                    count: QUERIES_PER_SET,
                }));
            self.resolve
                .push(device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("lightprop-frame-graph timestamp resolve"),
                    size: bytes,
                    usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                    mapped_at_creation: false,
                }));
            self.readback
                .push(device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("lightprop-frame-graph timestamp readback"),
                    size: bytes,
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                }));
        }
    }

    /// An allocator for one frame over up to `capacity` queries.
    pub fn allocator(&self, capacity: u32) -> QueryAllocator<'_> {
        QueryAllocator {
            timer: self,
            capacity: capacity.min(self.sets.len() as u32 * QUERIES_PER_SET),
            next: Cell::new(0),
            chunk_start: Cell::new(0),
            owners: RefCell::new(Vec::new()),
        }
    }
}

/// Hands out begin/end query pairs during one frame and remembers which node owns each.
pub(crate) struct QueryAllocator<'q> {
    timer: &'q GpuTimer,
    capacity: u32,
    next: Cell<u32>,
    chunk_start: Cell<u32>,
    owners: RefCell<Vec<(usize, u32)>>,
}

impl<'q> QueryAllocator<'q> {
    /// A pair (`index`, `index + 1`) in one query set for `node`, or `None` when exhausted.
    pub fn allocate(&self, node: usize) -> Option<(&'q wgpu::QuerySet, u32)> {
        let query = self.next.get();
        if query + 2 > self.capacity {
            return None;
        }
        self.next.set(query + 2);
        self.owners.borrow_mut().push((node, query));
        let timer: &'q GpuTimer = self.timer;
        Some((
            &timer.sets[(query / QUERIES_PER_SET) as usize],
            query % QUERIES_PER_SET,
        ))
    }

    /// Resolves the queries written since the last chunk into the resolve buffers; call in the
    /// encoder that wrote them, before submitting it.
    pub fn resolve_chunk(&self, encoder: &mut wgpu::CommandEncoder) {
        let (start, end) = (self.chunk_start.get(), self.next.get());
        let mut first = start;
        while first < end {
            let set = first / QUERIES_PER_SET;
            let local = first % QUERIES_PER_SET;
            let last = end.min((set + 1) * QUERIES_PER_SET);
            encoder.resolve_query_set(
                &self.timer.sets[set as usize],
                local..local + (last - first),
                &self.timer.resolve[set as usize],
                u64::from(local) * QUERY_BYTES,
            );
            first = last;
        }
        let aligned = end.next_multiple_of(ALIGN_QUERIES).min(self.capacity);
        self.next.set(aligned);
        self.chunk_start.set(aligned);
    }

    /// Copies the resolved queries of every used set into the readback buffers.
    pub fn copy_for_readback(&self, encoder: &mut wgpu::CommandEncoder) {
        for (set, bytes) in self.used_bytes() {
            let (from, to) = (&self.timer.resolve[set], &self.timer.readback[set]);
            encoder.copy_buffer_to_buffer(from, 0, to, 0, bytes);
        }
    }

    /// After the frame's work completed: GPU milliseconds per node index (of `nodes` nodes).
    pub fn read_ms(
        &self,
        device: &wgpu::Device,
        period_ns: f32,
        nodes: usize,
    ) -> Result<Vec<f64>, String> {
        let used = self.used_bytes();
        let (sender, receiver) = mpsc::channel();
        for &(set, bytes) in &used {
            let sender = sender.clone();
            self.timer.readback[set].map_async(wgpu::MapMode::Read, 0..bytes, move |result| {
                let _ = sender.send(result);
            });
        }
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| e.to_string())?;
        for _ in &used {
            receiver
                .try_recv()
                .map_err(|_| "timestamp readback did not complete".to_owned())?
                .map_err(|e| e.to_string())?;
        }
        let mut ticks: Vec<u64> = Vec::new();
        for &(set, bytes) in &used {
            let buffer = &self.timer.readback[set];
            {
                let view = buffer
                    .get_mapped_range(0..bytes)
                    .map_err(|e| e.to_string())?;
                ticks.extend(
                    view.chunks_exact(8)
                        .map(|b| u64::from_le_bytes(b.try_into().unwrap_or([0; 8]))),
                );
            }
            buffer.unmap();
        }
        let mut ms = vec![0.0; nodes];
        for &(node, query) in self.owners.borrow().iter() {
            let (q, slot) = (query as usize, ms.get_mut(node));
            if let (Some(begin), Some(end), Some(slot)) = (ticks.get(q), ticks.get(q + 1), slot) {
                *slot += end.saturating_sub(*begin) as f64 * f64::from(period_ns) / 1.0e6;
            }
        }
        Ok(ms)
    }

    /// `(set, bytes)` of every set that holds used queries.
    fn used_bytes(&self) -> Vec<(usize, u64)> {
        let used = self.next.get();
        (0..used.div_ceil(QUERIES_PER_SET))
            .map(|set| {
                let count = (used - set * QUERIES_PER_SET).min(QUERIES_PER_SET);
                (set as usize, u64::from(count) * QUERY_BYTES)
            })
            .filter(|&(_, bytes)| bytes > 0)
            .collect()
    }
}

/// Where the per-node times come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimingSource {
    /// GPU timestamps around each pass (`Features::TIMESTAMP_QUERY`).
    Gpu,
    /// Wall clock around submit-and-wait of each invocation (no timestamp support).
    WallClock,
}

/// Time of one node summed over its invocations in a frame.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeTiming {
    /// Node name.
    pub node: String,
    /// Milliseconds (GPU, or wall clock per `FrameReport::timing_source`).
    pub gpu_ms: f64,
    /// CPU milliseconds of the node's `update` (planning, frame data, uniform writes).
    pub update_ms: f64,
    /// Invocations this frame (1 for frame nodes, the slice count for per-slice nodes).
    pub invocations: u32,
}

/// One run of the light loop.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepTiming {
    /// The sweep (`SweepStep::sweep`).
    pub sweep: usize,
    /// Whether it was the second run of a split sweep.
    pub second: bool,
    /// Its weight in the loop's sums.
    pub weight: f32,
    /// Slices its slice loop ran.
    pub slices: u32,
    /// Wall time of the run: its nodes' updates, recording, submission and the wait.
    pub ms: f64,
}

/// What one `execute` measured.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameReport {
    /// Every node, in execution order.
    pub timings: Vec<NodeTiming>,
    /// GPU timestamps or wall clock.
    pub timing_source: TimingSource,
    /// Wall time of the whole `execute`.
    pub frame_ms: f64,
    /// CPU time of every node's `Pass::update` (planning, frame data, uniform writes).
    pub update_ms: f64,
    /// CPU time inside `Pass::record`.
    pub record_ms: f64,
    /// Wall time in the executor outside `record`, submission and waiting for the GPU.
    pub overhead_ms: f64,
    /// Memory of the graph's physical resources.
    pub memory_bytes: u64,
    /// The light loop's runs, in order (empty without a light loop).
    pub sweeps: Vec<SweepTiming>,
}

impl fmt::Display for FrameReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let source = match self.timing_source {
            TimingSource::Gpu => "GPU timestamps",
            TimingSource::WallClock => "wall clock (no timestamp queries)",
        };
        writeln!(
            f,
            "frame {:.3} ms (update {:.3} ms, record {:.3} ms, executor overhead {:.3} ms), memory {}; node times: {source}",
            self.frame_ms,
            self.update_ms,
            self.record_ms,
            self.overhead_ms,
            human_bytes(self.memory_bytes)
        )?;
        writeln!(
            f,
            "  {:<24} {:>10} {:>8} {:>10}",
            "node", "ms", "calls", "update ms"
        )?;
        for t in &self.timings {
            writeln!(
                f,
                "  {:<24} {:>10.3} {:>8} {:>10.3}",
                t.node, t.gpu_ms, t.invocations, t.update_ms
            )?;
        }
        Ok(())
    }
}
