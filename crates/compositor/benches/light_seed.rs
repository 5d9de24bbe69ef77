//! Criterion bench of `LightSeed`'s GPU time (node `light_seed`) on the default mixed scene with
//! mixed_hard.ron, at 128² and 256² with 64 and 128 slices.
//! Run: `cargo bench -p lightprop-compositor --bench light_seed`.
use criterion::{Criterion, criterion_group, criterion_main};
use lightprop_bench::scene::Scene;
use lightprop_bench::{Case, bench_node};

fn light_seed(c: &mut Criterion) {
    bench_node(
        c,
        "light_seed",
        &Case::gpu(Scene::default_scene, "mixed_hard.ron", "light_seed"),
    );
}

criterion_group!(benches, light_seed);
criterion_main!(benches);
