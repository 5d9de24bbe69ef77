//! The shared harness of the pass crates' criterion benches: each pass crate has one bench per
//! pass under `benches/`, run with `cargo bench -p <crate>`.
//!
//! A bench renders whole frames with [`Renderer`] and reports one node's own time from the
//! frame report, not the frame's: its GPU time ([`Measure::Gpu`], timestamp queries summed
//! over its invocations, so graph overhead and the other passes are excluded) or the CPU time
//! of its per-frame `update` ([`Measure::Update`], for nodes that record no GPU work). Points
//! run at 128² and 256² with 32 and 64 slices (`Count(n)` in place of the pipeline's
//! `VoxelSpacing(1.0)`), 10 samples of one frame each after a probe and a warm-up frame, so a
//! point takes a dozen frames (seconds on lavapipe). The device is created once per bench
//! binary ([`gpu`]).

use lightprop_gpu::{AdapterChoice, GpuContext};
use lightprop_renderer::{EMBEDDED_PIPELINES, PipelineFile, RenderOptions, Renderer};
use lightprop_scene::Scene;

use criterion::{BenchmarkId, Criterion, SamplingMode, Throughput};
use lightprop_frame_graph::{FrameReport, TimingSource};
/// The scene crate, for the benches' scene constructors.
pub use lightprop_scene as scene;
use std::path::Path;
use std::sync::OnceLock;
use std::time::Duration;

/// Image sizes of the bench points (square).
pub const SIZES: [u32; 2] = [128, 256];
/// Slice counts of the bench points.
pub const SLICES: [u32; 2] = [32, 64];
/// Samples per point.
pub const SAMPLES: usize = 10;

/// Which of a node's times a bench reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Measure {
    /// GPU time of the node's recorded work, summed over its invocations.
    Gpu,
    /// CPU time of the node's per-frame `update`.
    Update,
}

/// What a bench group renders and which node it times.
#[derive(Clone, Copy, Debug)]
pub struct Case<'a> {
    /// Makes the scene (called once per point).
    pub scene: fn() -> Scene,
    /// Embedded pipeline file name (see [`EMBEDDED_PIPELINES`]).
    pub pipeline: &'a str,
    /// The timed node.
    pub node: &'a str,
    pub measure: Measure,
    /// Rewrites the pipeline text before the slice count is set (to add a node, say).
    pub edit: Option<fn(&str) -> String>,
}

impl<'a> Case<'a> {
    /// The GPU time of `node` in `pipeline` rendering `scene`.
    pub fn gpu(scene: fn() -> Scene, pipeline: &'a str, node: &'a str) -> Case<'a> {
        Case {
            scene,
            pipeline,
            node,
            measure: Measure::Gpu,
            edit: None,
        }
    }

    /// The CPU time of `node`'s per-frame update in `pipeline` rendering `scene`.
    pub fn update(scene: fn() -> Scene, pipeline: &'a str, node: &'a str) -> Case<'a> {
        Case {
            measure: Measure::Update,
            ..Case::gpu(scene, pipeline, node)
        }
    }

    /// The same case with the pipeline text rewritten by `edit`.
    pub fn edited(self, edit: fn(&str) -> String) -> Case<'a> {
        Case {
            edit: Some(edit),
            ..self
        }
    }
}

/// The bench binary's device, created on first use (a hardware GPU if there is one, else a
/// software adapter).
pub fn gpu() -> &'static GpuContext {
    static GPU: OnceLock<GpuContext> = OnceLock::new();
    GPU.get_or_init(|| {
        let gpu = GpuContext::new(&AdapterChoice::Auto)
            .expect("benches need an adapter (apt-get install mesa-vulkan-drivers)");
        eprintln!(
            "bench adapter: {} ({:?}, {:?})",
            gpu.info.name, gpu.info.backend, gpu.info.device_type
        );
        gpu
    })
}

/// Load a scene file, panicking with its error.
pub fn load_scene(path: impl AsRef<Path>) -> Scene {
    let path = path.as_ref();
    Scene::load(path).unwrap_or_else(|e| panic!("bench scene {}: {e}", path.display()))
}

/// The embedded pipeline `file`, rewritten by `edit`, with `slices` slices.
pub fn pipeline(file: &str, slices: u32, edit: Option<fn(&str) -> String>) -> PipelineFile {
    let (_, text) = EMBEDDED_PIPELINES
        .iter()
        .find(|(n, _)| *n == file)
        .unwrap_or_else(|| panic!("no embedded pipeline {file}"));
    let text = edit.map_or_else(|| text.to_string(), |f| f(text));
    assert!(
        text.contains("VoxelSpacing(1.0)"),
        "{file}: no `VoxelSpacing(1.0)` to replace with a slice count"
    );
    let text = text.replace("VoxelSpacing(1.0)", &format!("Count({slices})"));
    PipelineFile::parse(&format!("{file} (bench, {slices} slices)"), &text)
        .unwrap_or_else(|e| panic!("bench pipeline {file}: {e}"))
}

/// `node`'s time in one frame's report, and its invocations.
fn node_time(report: &FrameReport, node: &str, measure: Measure) -> (Duration, u32) {
    let t = report
        .timings
        .iter()
        .find(|t| t.node == node)
        .unwrap_or_else(|| panic!("no timing for node `{node}`"));
    let ms = match measure {
        Measure::Gpu => t.gpu_ms,
        Measure::Update => t.update_ms,
    };
    (Duration::from_secs_f64(ms.max(0.0) / 1e3), t.invocations)
}

/// Gives criterion's plots (HTML reports) the charts' font: plotters, built with `ab_glyph`,
/// has no other, and criterion panics drawing a plot without one.
pub fn chart_font() {
    lightprop_ablation::register_chart_font().unwrap_or_else(|e| panic!("bench plots: {e}"));
}

/// Bench group `group`: `case`'s node at every size and slice count.
pub fn bench_node(c: &mut Criterion, group: &str, case: &Case<'_>) {
    chart_font();
    let gpu = gpu();
    let mut g = c.benchmark_group(group);
    // Criterion sizes iteration counts from wall time, which here is a whole frame: a 1 ms
    // warm-up runs one frame and a 10 ms target one frame a sample, the fewest it allows
    // (criterion warns that 10 samples do not fit and prints the time they take instead).
    g.sample_size(SAMPLES)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_millis(1))
        .measurement_time(Duration::from_millis(10));
    for size in SIZES {
        for slices in SLICES {
            let mut r = Renderer::new(
                gpu,
                (case.scene)(),
                &pipeline(case.pipeline, slices, case.edit),
                RenderOptions {
                    size: (size, size),
                    ..Default::default()
                },
            )
            .unwrap_or_else(|e| panic!("{group}: renderer: {e}"));
            let mut frame = move || {
                let out = r
                    .render(gpu)
                    .unwrap_or_else(|e| panic!("{group}: frame: {e}"));
                let (time, invocations) = node_time(&out.report, case.node, case.measure);
                (time, invocations, out.report.timing_source)
            };
            // A probe frame (it also warms caches) checks the node is timed.
            let (probe, invocations, source) = frame();
            assert!(
                probe > Duration::ZERO,
                "{group}: node `{}` measured zero time; a node without GPU work needs Measure::Update",
                case.node
            );
            if case.measure == Measure::Gpu && source != TimingSource::Gpu {
                eprintln!("{group}: the adapter has no timestamp queries: times are wall clock");
            }
            if case.measure == Measure::Gpu {
                g.throughput(Throughput::Elements(
                    u64::from(size) * u64::from(size) * u64::from(invocations),
                ));
            }
            g.bench_function(BenchmarkId::new(format!("{size}x{size}"), slices), |b| {
                b.iter_custom(|iters| (0..iters).map(|_| frame().0).sum())
            });
        }
    }
    g.finish();
}
