//! Criterion bench of `SlicePlanner` (node `plan`): the CPU time of its per-frame update, since it
//! records no GPU work, on the default mixed scene with mixed_hard.ron, at 128² and 256² with
//! 64 and 128 slices. Run: `cargo bench -p lightprop-slicing --bench slice_planner`.
use criterion::{Criterion, criterion_group, criterion_main};
use lightprop_bench::scene::Scene;
use lightprop_bench::{Case, bench_node};

fn slice_planner(c: &mut Criterion) {
    bench_node(
        c,
        "slice_planner",
        &Case::update(Scene::default_scene, "mixed_hard.ron", "plan"),
    );
}

criterion_group!(benches, slice_planner);
criterion_main!(benches);
