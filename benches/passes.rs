//! Criterion benches, one group per pass: `eye_composite` and `light_update` on the clouds
//! scene (volume_hard.ron), and `polygon_prepass`, `eye_composite_mixed`, `light_update_mixed`
//! and `surface_shade` on the default mixed scene (mixed_hard.ron), at 256^2 and 512^2 with
//! 128 and 256 slices. The device is created once;
//! each iteration renders a frame and the measurement is the pass's own GPU time (timestamp
//! queries, summed over slices), so graph overhead and the other passes are excluded. Run:
//! `cargo bench --bench passes`. On software adapters expect seconds per frame.
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use lightprop::gpu::{AdapterChoice, GpuContext};
use lightprop::scene::Scene;
use lightprop::{PipelineFile, RenderOptions, Renderer};
use std::time::Duration;

/// A benched configuration: scene, embedded pipeline file name, node to time.
struct Case {
    scene: fn() -> Scene,
    pipeline: &'static str,
}

fn clouds() -> Scene {
    Scene::parse(
        include_str!("../scenes/clouds_backlit.ron"),
        "scenes/clouds_backlit.ron",
        std::path::Path::new("scenes"),
    )
    .expect("clouds scene")
}

const VOLUME: Case = Case {
    scene: clouds,
    pipeline: "volume_hard.ron",
};

const MIXED: Case = Case {
    scene: Scene::default_scene,
    pipeline: "mixed_hard.ron",
};

fn pipeline(file: &str, slices: u32) -> PipelineFile {
    let (_, text) = lightprop::EMBEDDED_PIPELINES
        .iter()
        .find(|(n, _)| *n == file)
        .expect("embedded pipeline");
    let text = text.replace("VoxelSpacing(1.0)", &format!("Count({slices})"));
    PipelineFile::parse(&format!("{file} (bench)"), &text).expect("bench pipeline")
}

fn bench_pass(c: &mut Criterion, gpu: &GpuContext, group_name: &str, case: &Case, node: &str) {
    let mut group = c.benchmark_group(group_name);
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(100))
        .measurement_time(Duration::from_secs(2));
    for size in [256u32, 512] {
        for slices in [128u32, 256] {
            let mut r = Renderer::new(
                gpu,
                (case.scene)(),
                &pipeline(case.pipeline, slices),
                RenderOptions {
                    size: (size, size),
                    ..Default::default()
                },
            )
            .expect("renderer");
            group.throughput(Throughput::Elements(
                size as u64 * size as u64 * slices as u64,
            ));
            group.bench_function(BenchmarkId::new(format!("{size}x{size}"), slices), |b| {
                b.iter_custom(|iters| {
                    let mut total = Duration::ZERO;
                    for _ in 0..iters {
                        let out = r.render(gpu).expect("frame");
                        let t = out
                            .report
                            .timings
                            .iter()
                            .find(|t| t.node == node)
                            .expect("node timing");
                        total += Duration::from_secs_f64(t.gpu_ms / 1e3);
                    }
                    total
                })
            });
        }
    }
    group.finish();
}

fn passes(c: &mut Criterion) {
    let gpu = GpuContext::new(&AdapterChoice::Auto)
        .expect("benches need an adapter (apt-get install mesa-vulkan-drivers)");
    bench_pass(c, &gpu, "eye_composite", &VOLUME, "eye");
    bench_pass(c, &gpu, "light_update", &VOLUME, "light");
    bench_pass(c, &gpu, "polygon_prepass", &MIXED, "prepass");
    bench_pass(c, &gpu, "eye_composite_mixed", &MIXED, "eye");
    bench_pass(c, &gpu, "light_update_mixed", &MIXED, "light");
    bench_pass(c, &gpu, "surface_shade", &MIXED, "surfaces");
}

criterion_group!(benches, passes);
criterion_main!(benches);
