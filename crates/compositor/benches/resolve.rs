//! Criterion bench of `Resolve`'s GPU time (node `resolve`) on the default mixed scene with
//! mixed_hard.ron, at 128² and 256² with 64 and 128 slices.
//! Run: `cargo bench -p lightprop-compositor --bench resolve`.
use criterion::{Criterion, criterion_group, criterion_main};
use lightprop_bench::scene::Scene;
use lightprop_bench::{Case, bench_node};

fn resolve(c: &mut Criterion) {
    bench_node(
        c,
        "resolve",
        &Case::gpu(Scene::default_scene, "mixed_hard.ron", "resolve"),
    );
}

criterion_group!(benches, resolve);
criterion_main!(benches);
