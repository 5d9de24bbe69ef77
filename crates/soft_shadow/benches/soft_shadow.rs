//! Criterion bench of `SoftShadow`'s GPU time (node `blur`, summed over slices): the clouds
//! scene lit by a 1 x 1 rect light with volume_soft.ron, at 128² and 256² with 64 and 128
//! slices. Run: `cargo bench -p lightprop-soft-shadow --bench soft_shadow`.
use criterion::{Criterion, criterion_group, criterion_main};
use lightprop_bench::scene::{Light, Scene};
use lightprop_bench::{Case, bench_node, load_scene};
use std::path::Path;

/// clouds_backlit with its light replaced by a rect light of the same direction.
fn clouds_area() -> Scene {
    let mut scene =
        load_scene(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/clouds_backlit.ron"));
    let centre = glam::Vec3::new(0.0, 3.0, 1.0);
    scene.lights = vec![Light::RectArea {
        center: centre,
        direction: -centre.normalize(),
        up: glam::Vec3::Y,
        size: (1.0, 1.0),
        radiance: glam::Vec3::splat(10.0),
    }];
    scene
}

fn soft_shadow(c: &mut Criterion) {
    bench_node(
        c,
        "soft_shadow",
        &Case::gpu(clouds_area, "volume_soft.ron", "blur"),
    );
}

criterion_group!(benches, soft_shadow);
criterion_main!(benches);
