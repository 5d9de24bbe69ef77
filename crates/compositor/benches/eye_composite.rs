//! Criterion bench of `EyeComposite`'s GPU time (node `eye`, summed over slices): the clouds
//! scene with volume_hard.ron (group `eye_composite`) and the default mixed scene with
//! mixed_hard.ron (group `eye_composite_mixed`), at 128² and 256² with 64 and 128 slices.
//! Run: `cargo bench -p lightprop-compositor --bench eye_composite`.
use criterion::{Criterion, criterion_group, criterion_main};
use lightprop_bench::scene::Scene;
use lightprop_bench::{Case, bench_node, load_scene};
use std::path::Path;

fn clouds() -> Scene {
    load_scene(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/clouds_backlit.ron"))
}

fn eye_composite(c: &mut Criterion) {
    bench_node(
        c,
        "eye_composite",
        &Case::gpu(clouds, "volume_hard.ron", "eye"),
    );
    bench_node(
        c,
        "eye_composite_mixed",
        &Case::gpu(Scene::default_scene, "mixed_hard.ron", "eye"),
    );
}

criterion_group!(benches, eye_composite);
criterion_main!(benches);
