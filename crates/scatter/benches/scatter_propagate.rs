//! Criterion bench of `ScatterPropagate`'s GPU time (node `scatter`, summed over slices): the
//! clouds scene with volume_multiple.ron (the cone model with a 3-step back window, the
//! scattered channel at half the light buffer's size), at 128² and 256² with 64 and 128
//! slices. Run: `cargo bench -p lightprop-scatter --bench scatter_propagate`.
use criterion::{Criterion, criterion_group, criterion_main};
use lightprop_bench::scene::Scene;
use lightprop_bench::{Case, bench_node, load_scene};
use std::path::Path;

fn clouds() -> Scene {
    load_scene(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/clouds_backlit.ron"))
}

fn scatter_propagate(c: &mut Criterion) {
    bench_node(
        c,
        "scatter_propagate",
        &Case::gpu(clouds, "volume_multiple.ron", "scatter"),
    );
}

criterion_group!(benches, scatter_propagate);
criterion_main!(benches);
