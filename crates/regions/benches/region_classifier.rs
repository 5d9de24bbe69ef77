//! Criterion bench of `RegionClassifier` (node `regions`): the CPU time of its per-frame
//! update, since it records no GPU work, on the default mixed scene with mixed_hard.ron, at
//! 128² and 256² with 64 and 128 slices.
//! Run: `cargo bench -p lightprop-regions --bench region_classifier`.
use criterion::{Criterion, criterion_group, criterion_main};
use lightprop_bench::scene::Scene;
use lightprop_bench::{Case, bench_node};

fn region_classifier(c: &mut Criterion) {
    bench_node(
        c,
        "region_classifier",
        &Case::update(Scene::default_scene, "mixed_hard.ron", "regions"),
    );
}

criterion_group!(benches, region_classifier);
criterion_main!(benches);
