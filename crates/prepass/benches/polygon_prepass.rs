//! Criterion bench of `PolygonPrepass`'s GPU time (node `prepass`) on the default mixed scene with
//! mixed_hard.ron, at 128² and 256² with 64 and 128 slices.
//! Run: `cargo bench -p lightprop-prepass --bench polygon_prepass`.
use criterion::{Criterion, criterion_group, criterion_main};
use lightprop_bench::scene::Scene;
use lightprop_bench::{Case, bench_node};

fn polygon_prepass(c: &mut Criterion) {
    bench_node(
        c,
        "polygon_prepass",
        &Case::gpu(Scene::default_scene, "mixed_hard.ron", "prepass"),
    );
}

criterion_group!(benches, polygon_prepass);
criterion_main!(benches);
