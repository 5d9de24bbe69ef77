//! Criterion bench of `SurfaceShade`'s GPU time (node `surfaces`) on the default mixed scene with
//! mixed_hard.ron, at 128² and 256² with 64 and 128 slices.
//! Run: `cargo bench -p lightprop-compositor --bench surface_shade`.
use criterion::{Criterion, criterion_group, criterion_main};
use lightprop_bench::scene::Scene;
use lightprop_bench::{Case, bench_node};

fn surface_shade(c: &mut Criterion) {
    bench_node(
        c,
        "surface_shade",
        &Case::gpu(Scene::default_scene, "mixed_hard.ron", "surfaces"),
    );
}

criterion_group!(benches, surface_shade);
criterion_main!(benches);
