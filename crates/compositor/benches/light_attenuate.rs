//! Criterion bench of `LightAttenuate`'s GPU time (node `light`, summed over slices): the
//! clouds scene with volume_hard.ron (group `light_attenuate`) and the default mixed scene with
//! mixed_hard.ron (group `light_attenuate_mixed`), at 128² and 256² with 64 and 128 slices.
//! Run: `cargo bench -p lightprop-compositor --bench light_attenuate`.
use criterion::{Criterion, criterion_group, criterion_main};
use lightprop_bench::scene::Scene;
use lightprop_bench::{Case, bench_node, load_scene};
use std::path::Path;

fn clouds() -> Scene {
    load_scene(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/clouds_backlit.ron"))
}

fn light_attenuate(c: &mut Criterion) {
    bench_node(
        c,
        "light_attenuate",
        &Case::gpu(clouds, "volume_hard.ron", "light"),
    );
    bench_node(
        c,
        "light_attenuate_mixed",
        &Case::gpu(Scene::default_scene, "mixed_hard.ron", "light"),
    );
}

criterion_group!(benches, light_attenuate);
criterion_main!(benches);
