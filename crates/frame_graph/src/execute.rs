//! Execute: clear accumulators, run the frame nodes and `slice_count` slices with ping-pong,
//! submit in chunks, wait, and time every node.

use std::time::{Duration, Instant};

use crate::compiled::{CompiledGraph, CompiledNode, OrderEntry, Phase};
use crate::context::{Externals, RecordContext, SliceIndex, UpdateContext};
use crate::data::{FrameData, SliceCount, SweepSplit, SweepStep, Sweeps};
use crate::draft::NodeLevel;
use crate::error::{GraphError, Location};
use crate::pass::{Datum, PassError, PreparedPass};
use crate::prepare::{ErrorScopes, GpuResource};
use crate::resource::{Access, ResourceDesc};
use crate::timing::{FrameReport, GpuTimer, NodeTiming, QueryAllocator, SweepTiming, TimingSource};

/// Slices recorded per command buffer before it is submitted, to bound command memory.
const SLICES_PER_SUBMIT: u32 = 64;
/// Slices per light-loop run that timestamp queries are reserved for at least: a run's count
/// is known only once it updates (more, once seen, is reserved in later frames).
const SWEEP_SLICES_RESERVED: u32 = 2048;
const FRAME_LABEL: &str = "lightprop-frame-graph frame";

/// A compiled graph with its GPU resources and prepared passes; executes frames.
pub struct PreparedGraph {
    pub(crate) graph: CompiledGraph,
    /// Each node's prepared pass, by node index.
    pub(crate) passes: Vec<Box<dyn PreparedPass>>,
    pub(crate) gpu: Vec<GpuResource>,
    pub(crate) timer: GpuTimer,
    /// Slices of the last execute: which ping-pong texture holds a carried resource's final value.
    pub(crate) last_slice_count: u32,
    /// The most slices any run of the light loop ran so far (to size its timestamp queries).
    pub(crate) most_sweep_slices: u32,
}

impl std::fmt::Debug for PreparedGraph {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PreparedGraph")
            .field("graph", &self.graph)
            .field("passes", &self.passes.len())
            .field("gpu", &self.gpu)
            .field("last_slice_count", &self.last_slice_count)
            .finish_non_exhaustive()
    }
}

impl PreparedGraph {
    /// The compiled graph (order, resources, memory).
    pub fn graph(&self) -> &CompiledGraph {
        &self.graph
    }

    /// Runs one frame: every node's `update` in order (frame data, uniforms), then records:
    /// clears Accumulate resources before their first use, runs the frame nodes in order and
    /// the per-slice nodes `SliceCount` times with ping-pong swaps (submitting every 64
    /// slices), waits for the GPU, and reports per-node times. `data` is the blackboard: the
    /// caller's inputs go in before, the nodes' products are there after.
    ///
    /// With a light loop, the nodes before it update and record once; then each run of a
    /// sweep (`Sweeps` on the data) puts its inputs on the data, updates, records and submits
    /// the loop's nodes, and the loop's sums (Accumulate resources read after it) collect every
    /// run, cleared only before the first; the nodes after it run once at the end.
    pub fn execute(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        data: &mut FrameData,
        externals: &Externals,
    ) -> Result<FrameReport, GraphError> {
        let started = Instant::now();
        check_externals(&self.graph, externals)?;
        let PreparedGraph {
            ref graph,
            ref mut passes,
            ref gpu,
            ref mut timer,
            ref mut last_slice_count,
            ref mut most_sweep_slices,
        } = *self;
        let n = graph.nodes.len();
        let lights = graph.light_loop.as_ref();
        let sweeps = match lights {
            None => None,
            Some(ll) => match data.get::<Sweeps>() {
                Some(sweeps) => Some(sweeps.clone()),
                None => {
                    return Err(missing_datum(
                        (&ll.location, &ll.name, crate::spec::LIGHT_LOOP),
                        format!(
                            "no Sweeps on the frame data: {} must supply what the light loop \
                             iterates",
                            Sweeps::PRODUCER
                        ),
                    ));
                }
            },
        };
        let count = sweeps.as_ref().map_or(1, |s| s.0.count());
        let mut step = SweepStep {
            sweep: 0,
            count,
            second: false,
            weight: 1.0,
        };
        // Puts run `step`'s inputs on the data (a second run keeps its first's split).
        let begin_run = |sweeps: &Sweeps, step: &SweepStep, data: &mut FrameData| {
            data.insert(*step);
            if !step.second {
                data.remove::<SweepSplit>();
            }
            sweeps.0.begin(step, data);
        };
        if let (Some(sweeps), Some(ll)) = (&sweeps, lights) {
            if count == 0 {
                return Err(missing_datum(
                    (&ll.location, &ll.name, crate::spec::LIGHT_LOOP),
                    "the light loop has no sweep to run (the scene has no light)".into(),
                ));
            }
            begin_run(sweeps, &step, data);
        }
        check_inputs(graph, data)?;
        let (pre, body) = match lights {
            None => (0..n, n..n),
            Some(ll) => (0..ll.steps.first, ll.steps.first..ll.steps.last + 1),
        };
        let post = body.end.max(pre.end)..n;
        let entries = graph.order.len();
        let body_entries = lights.map_or(entries..entries, |ll| ll.entries.clone());
        let pre_entries = 0..body_entries.start.min(entries);
        let post_entries = body_entries.end..entries;
        let mut node_update_ms = vec![0.0; n];
        let update_steps =
            |passes: &mut [Box<dyn PreparedPass>],
             data: &mut FrameData,
             steps: std::ops::Range<usize>,
             ms: &mut [f64]| { update(device, queue, graph, passes, data, steps, ms) };
        // Without a light loop `pre` is every node.
        update_steps(passes, data, pre, &mut node_update_ms)?;
        let slice_count = |data: &FrameData| -> Result<u32, GraphError> {
            match &graph.slice_loop {
                None => Ok(0),
                Some(lp) => match data.get::<SliceCount>() {
                    Some(count) => Ok(count.0),
                    None => Err(missing_datum(
                        (&lp.location, &lp.name, crate::spec::SLICE_LOOP),
                        format!(
                            "no SliceCount on the frame data: {} must produce it",
                            SliceCount::PRODUCER
                        ),
                    )),
                },
            }
        };
        let gpu_timing = device.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        // A run past the reserve leaves the rest of its invocations untimed in that frame only.
        let capacity = match lights {
            // Every sweep may run twice (a split).
            Some(_) => query_capacity(
                graph,
                (*most_sweep_slices).max(SWEEP_SLICES_RESERVED),
                2 * count as u64,
            ),
            None => query_capacity(graph, slice_count(data)?, 1),
        };
        if gpu_timing {
            timer.reserve(device, capacity);
        }
        let file = Location::in_file(&graph.file);
        let scopes = ErrorScopes::push(device);
        let mut run = Run {
            device,
            queue,
            graph,
            gpu,
            externals,
            queries: gpu_timing.then(|| timer.allocator(capacity)),
            encoder: None,
            record: Duration::ZERO,
            wait: Duration::ZERO,
            node_wall: vec![Duration::ZERO; n],
            invocations: vec![0; n],
            after_loop: false,
            first_run: true,
            sums: lights.map_or(&[], |ll| ll.sums.as_slice()),
        };
        let mut sweep_timings = Vec::new();
        let mut last_slices = 0;
        let ran = (|| -> Result<Vec<f64>, GraphError> {
            let Some(sweeps) = &sweeps else {
                let slices = slice_count(data)?;
                last_slices = slices;
                run.entries(passes, data, 0..entries, slices)?;
                return run.finish();
            };
            let pre_slices = if graph.order[pre_entries.clone()].contains(&OrderEntry::SliceLoop) {
                slice_count(data)?
            } else {
                0
            };
            run.entries(passes, data, pre_entries.clone(), pre_slices)?;
            let slice_in_body = graph.order[body_entries.clone()].contains(&OrderEntry::SliceLoop);
            let before_body = run.after_loop;
            let mut pending_second: Option<f32> = None;
            loop {
                let run_started = Instant::now();
                if step.sweep > 0 || step.second {
                    begin_run(sweeps, &step, data);
                }
                update_steps(passes, data, body.clone(), &mut node_update_ms)?;
                if !step.second {
                    let split = data
                        .get::<SweepSplit>()
                        .and_then(|s| s.0)
                        .filter(|w| *w < 1.0)
                        .map(|w| w.clamp(0.0, 1.0));
                    if let Some(w) = split {
                        step.weight = w;
                        data.insert(step);
                    }
                    pending_second = split.map(|w| 1.0 - w);
                }
                let slices = slice_count(data)?;
                last_slices = slices;
                *most_sweep_slices = (*most_sweep_slices).max(slices);
                if slice_in_body {
                    run.after_loop = before_body;
                }
                run.entries(passes, data, body_entries.clone(), slices)?;
                run.first_run = false;
                run.submit_chunk();
                run.wait_idle()?;
                sweeps.0.end(&step, data);
                sweep_timings.push(SweepTiming {
                    sweep: step.sweep,
                    second: step.second,
                    weight: step.weight,
                    slices,
                    ms: run_started.elapsed().as_secs_f64() * 1e3,
                });
                step = match pending_second.take() {
                    Some(rest) if !step.second => SweepStep {
                        second: true,
                        weight: rest,
                        ..step
                    },
                    _ if step.sweep + 1 < count => SweepStep {
                        sweep: step.sweep + 1,
                        second: false,
                        weight: 1.0,
                        ..step
                    },
                    _ => break,
                };
            }
            update_steps(passes, data, post.clone(), &mut node_update_ms)?;
            run.entries(passes, data, post_entries.clone(), last_slices)?;
            run.finish()
        })();
        let captured = scopes.pop(&file, "executing the frame");
        let node_ms = ran?;
        captured?;
        *last_slice_count = last_slices;

        let update_ms = node_update_ms.iter().sum::<f64>();
        let frame = started.elapsed();
        let frame_ms = frame.as_secs_f64() * 1e3;
        let record_ms = run.record.as_secs_f64() * 1e3;
        let wait_ms = run.wait.as_secs_f64() * 1e3;
        let timings = graph
            .nodes
            .iter()
            .enumerate()
            .map(|(i, node)| NodeTiming {
                node: node.name.clone(),
                gpu_ms: node_ms[i],
                update_ms: node_update_ms[i],
                invocations: run.invocations[i],
            })
            .collect();
        Ok(FrameReport {
            timings,
            timing_source: if gpu_timing {
                TimingSource::Gpu
            } else {
                TimingSource::WallClock
            },
            frame_ms,
            update_ms,
            record_ms,
            overhead_ms: (frame_ms - update_ms - record_ms - wait_ms).max(0.0),
            memory_bytes: graph.memory_bytes(),
            sweeps: sweep_timings,
        })
    }

    /// The physical texture holding `resource`'s final value after the last `execute` (for a
    /// carried resource, the final state); `None` for unknown names, buffers and externals, and
    /// when a later resource shares (and so overwrote) the texture.
    pub fn texture(&self, resource: &str) -> Option<&wgpu::Texture> {
        let graph = &self.graph;
        let index = graph.resources.iter().position(|r| r.name == resource)?;
        let physical = graph.physical_for(index, Phase::AfterLoop(self.last_slice_count))?;
        let lifetime = graph.resources[index].lifetime?;
        let overwritten = graph.physical[physical].residents.iter().any(|&other| {
            other != index
                && graph.resources[other]
                    .lifetime
                    .is_some_and(|l| l.first > lifetime.last)
        });
        match &self.gpu[physical] {
            GpuResource::Texture { texture, .. } if !overwritten => Some(texture),
            _ => None,
        }
    }
}

/// Every `Slot::input` resource needs its value on the frame data.
fn check_inputs(graph: &CompiledGraph, data: &FrameData) -> Result<(), GraphError> {
    for res in &graph.resources {
        let ResourceDesc::Input(desc) = res.desc else {
            continue;
        };
        if res.writer.is_none() && !data.contains(desc.type_id) {
            let (location, readers) = readers(graph, res);
            return Err(GraphError::MissingInput {
                location,
                resource: res.name.as_str().into(),
                type_name: desc.short_name().into(),
                readers,
            });
        }
    }
    Ok(())
}

/// Every External resource needs an entry in `externals`.
fn check_externals(graph: &CompiledGraph, externals: &Externals) -> Result<(), GraphError> {
    for res in graph
        .resources
        .iter()
        .filter(|r| r.desc == ResourceDesc::External)
    {
        if externals.get(&res.name).is_none() {
            let (location, readers) = readers(graph, res);
            return Err(GraphError::MissingExternal {
                location,
                resource: res.name.as_str().into(),
                readers,
            });
        }
    }
    Ok(())
}

/// The first reader's location (the file without readers) and every reader's name, for
/// the errors about a resource the caller must supply.
fn readers(
    graph: &CompiledGraph,
    res: &crate::compiled::CompiledResource,
) -> (Location, Vec<Box<str>>) {
    let location = res.readers.first().map_or_else(
        || Location::in_file(&graph.file),
        |&n| graph.nodes[n].location.clone(),
    );
    let readers = res
        .readers
        .iter()
        .map(|&n| graph.nodes[n].name.as_str().into())
        .collect();
    (location, readers)
}

/// Timestamp queries `runs` runs of the graph's nodes may use, each with `slices` slices.
fn query_capacity(graph: &CompiledGraph, slices: u32, runs: u64) -> u32 {
    let per_slice = graph
        .nodes
        .iter()
        .filter(|n| n.level == NodeLevel::PerSlice)
        .count() as u64;
    let frame = graph.nodes.len() as u64 - per_slice;
    let invocations = runs * (frame + per_slice * u64::from(slices));
    GpuTimer::capacity(
        invocations,
        runs * (u64::from(slices / SLICES_PER_SUBMIT) + 1),
    )
}

/// Calls the `update` of nodes `steps` in step order, adding each node's milliseconds.
fn update(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    graph: &CompiledGraph,
    passes: &mut [Box<dyn PreparedPass>],
    data: &mut FrameData,
    steps: std::ops::Range<usize>,
    ms: &mut [f64],
) -> Result<(), GraphError> {
    for i in steps {
        let started = Instant::now();
        let mut ctx = UpdateContext {
            device,
            queue,
            graph,
            node: i,
            data,
        };
        let updated = passes[i].update(&mut ctx);
        updated.map_err(|e| pass_error(&graph.nodes[i], "update", e))?;
        ms[i] += started.elapsed().as_secs_f64() * 1e3;
    }
    Ok(())
}

/// The state of one `execute`.
struct Run<'a> {
    device: &'a wgpu::Device,
    queue: &'a wgpu::Queue,
    graph: &'a CompiledGraph,
    gpu: &'a [GpuResource],
    externals: &'a Externals,
    /// Some with GPU timing: then all work goes into `encoder`, submitted in chunks.
    queries: Option<QueryAllocator<'a>>,
    encoder: Option<wgpu::CommandEncoder>,
    record: Duration,
    /// Time in `queue.submit` and waiting for the device.
    wait: Duration,
    node_wall: Vec<Duration>,
    invocations: Vec<u32>,
    /// Whether the slice loop has run (frame nodes after it see its carries' final state).
    after_loop: bool,
    /// Whether no run of the light loop has recorded yet (its sums are cleared then only).
    first_run: bool,
    /// The light loop's sums.
    sums: &'a [usize],
}

impl Run<'_> {
    /// Records the order's entries `range` (a slice loop among them runs `slices` slices).
    fn entries(
        &mut self,
        passes: &[Box<dyn PreparedPass>],
        data: &FrameData,
        range: std::ops::Range<usize>,
        slices: u32,
    ) -> Result<(), GraphError> {
        let graph = self.graph;
        for entry in &graph.order[range] {
            match *entry {
                OrderEntry::Node(i) => {
                    let phase = if self.after_loop {
                        Phase::AfterLoop(slices)
                    } else {
                        Phase::BeforeLoop
                    };
                    self.invoke(passes, data, i, phase, None)?;
                }
                OrderEntry::SliceLoop => {
                    let Some(lp) = &graph.slice_loop else {
                        continue;
                    };
                    self.clear_loop_accumulators(&lp.nodes);
                    for k in 0..slices {
                        let slice = SliceIndex {
                            index: k,
                            count: slices,
                        };
                        for &i in &lp.nodes {
                            self.invoke(passes, data, i, Phase::Slice(k), Some(slice))?;
                        }
                        if (k + 1) % SLICES_PER_SUBMIT == 0 && k + 1 < slices {
                            self.submit_chunk();
                        }
                    }
                    self.after_loop = true;
                }
            }
        }
        Ok(())
    }

    /// Records one invocation of node `i`; with wall-clock timing, submits and waits for it.
    fn invoke(
        &mut self,
        passes: &[Box<dyn PreparedPass>],
        data: &FrameData,
        i: usize,
        phase: Phase,
        slice: Option<SliceIndex>,
    ) -> Result<(), GraphError> {
        let graph = self.graph;
        let node = &graph.nodes[i];
        let mut own = None;
        let device = self.device;
        let (queries, gpu) = (self.queries.as_ref(), self.gpu);
        let encoder = match queries {
            Some(_) => self
                .encoder
                .get_or_insert_with(|| new_encoder(device, FRAME_LABEL)),
            None => own.insert(new_encoder(device, &node.name)),
        };
        let skip: &[usize] = if self.first_run { &[] } else { self.sums };
        if node.level == NodeLevel::Frame {
            clear_accumulators(encoder, graph, gpu, node, phase, skip);
        }
        let mut ctx = RecordContext {
            device,
            queue: self.queue,
            encoder,
            graph,
            node: i,
            gpu,
            phase,
            slice,
            data,
            externals: self.externals,
            queries,
        };
        let recording = Instant::now();
        let recorded = passes[i].record(&mut ctx);
        self.record += recording.elapsed();
        recorded.map_err(|e| pass_error(node, "record", e))?;
        self.invocations[i] += 1;
        if let Some(encoder) = own {
            let submitted = Instant::now();
            self.submit(encoder);
            self.wait_idle()?;
            self.node_wall[i] += submitted.elapsed();
        }
        Ok(())
    }

    /// Clears the per-slice Accumulate resources once, before the first slice (also when there
    /// are no slices, so frame readers after the loop see the clear colour).
    fn clear_loop_accumulators(&mut self, nodes: &[usize]) {
        let (graph, gpu, device) = (self.graph, self.gpu, self.device);
        let mut own = None;
        let encoder = match self.queries {
            Some(_) => self
                .encoder
                .get_or_insert_with(|| new_encoder(device, FRAME_LABEL)),
            None => own.insert(new_encoder(device, "lightprop-frame-graph clear")),
        };
        let skip: &[usize] = if self.first_run { &[] } else { self.sums };
        for &i in nodes {
            clear_accumulators(encoder, graph, gpu, &graph.nodes[i], Phase::Slice(0), skip);
        }
        if let Some(encoder) = own {
            self.submit(encoder);
        }
    }

    /// With GPU timing: resolves this chunk's queries and submits the open encoder.
    fn submit_chunk(&mut self) {
        if let (Some(mut encoder), Some(queries)) = (self.encoder.take(), &self.queries) {
            queries.resolve_chunk(&mut encoder);
            self.submit(encoder);
        }
    }

    /// Submits `encoder`; the time counts as GPU time (software drivers work inside submit).
    fn submit(&mut self, encoder: wgpu::CommandEncoder) {
        let command_buffer = encoder.finish();
        let submitting = Instant::now();
        self.queue.submit([command_buffer]);
        self.wait += submitting.elapsed();
    }

    fn wait_idle(&mut self) -> Result<(), GraphError> {
        let waiting = Instant::now();
        let polled = self.device.poll(wgpu::PollType::wait_indefinitely());
        self.wait += waiting.elapsed();
        polled.map(|_| ()).map_err(|error| GraphError::Device {
            location: Location::in_file(&self.graph.file),
            context: "waiting for the frame".into(),
            message: error.to_string().into(),
        })
    }

    /// Submits the rest, waits, and returns milliseconds per node.
    fn finish(&mut self) -> Result<Vec<f64>, GraphError> {
        let Some(queries) = &self.queries else {
            self.wait_idle()?;
            return Ok(self
                .node_wall
                .iter()
                .map(|d| d.as_secs_f64() * 1e3)
                .collect());
        };
        let device = self.device;
        let mut encoder = self
            .encoder
            .take()
            .unwrap_or_else(|| new_encoder(device, FRAME_LABEL));
        queries.resolve_chunk(&mut encoder);
        queries.copy_for_readback(&mut encoder);
        let command_buffer = encoder.finish();
        let waiting = Instant::now();
        self.queue.submit([command_buffer]);
        let period = self.queue.get_timestamp_period();
        let ms = queries.read_ms(self.device, period, self.graph.nodes.len());
        self.wait += waiting.elapsed();
        ms.map_err(|message| GraphError::Device {
            location: Location::in_file(&self.graph.file),
            context: "reading back timestamps".into(),
            message: message.into(),
        })
    }
}

/// A loop's missing frame data, at update: `(location, node, kind)` name the loop.
fn missing_datum(at: (&Location, &str, &str), message: String) -> GraphError {
    GraphError::Pass {
        location: at.0.clone(),
        node: at.1.into(),
        kind: at.2.into(),
        stage: "update",
        failure: crate::pass::PassErrorKind::MissingDatum,
        message: message.into(),
    }
}

fn pass_error(node: &CompiledNode, stage: &'static str, error: PassError) -> GraphError {
    GraphError::Pass {
        location: node.location.clone(),
        node: node.name.as_str().into(),
        kind: node.kind.clone(),
        stage,
        failure: error.kind,
        message: error.message.into(),
    }
}

fn new_encoder(device: &wgpu::Device, label: &str) -> wgpu::CommandEncoder {
    device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) })
}

/// Clears `node`'s Accumulate resources (as resolved in `phase`) to their clear colours, all
/// but those in `skip` (the light loop's sums after its first run).
fn clear_accumulators(
    encoder: &mut wgpu::CommandEncoder,
    graph: &CompiledGraph,
    gpu: &[GpuResource],
    node: &CompiledNode,
    phase: Phase,
    skip: &[usize],
) {
    for binding in &node.bindings {
        let Access::Accumulate { clear } = binding.access else {
            continue;
        };
        if skip.contains(&binding.resource) {
            continue;
        }
        let Some(physical) = graph.physical_for(binding.resource, phase) else {
            continue;
        };
        match &gpu[physical] {
            GpuResource::Buffer(buffer) => encoder.clear_buffer(buffer, 0, None),
            GpuResource::Texture { texture, view } => {
                let depth = match texture.dimension() {
                    wgpu::TextureDimension::D3 => Some(texture.depth_or_array_layers()),
                    _ => None,
                };
                for depth_slice in depth.map_or(vec![None], |d| (0..d).map(Some).collect()) {
                    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                        label: Some("lightprop-frame-graph clear"),
                        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                            view,
                            depth_slice,
                            resolve_target: None,
                            ops: wgpu::Operations {
                                load: wgpu::LoadOp::Clear(clear),
                                store: wgpu::StoreOp::Store,
                            },
                        })],
                        ..Default::default()
                    });
                }
            }
        }
    }
}
