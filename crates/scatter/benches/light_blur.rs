//! Criterion bench of `LightBlur`'s GPU time (node `blur`, summed over slices): the clouds
//! scene with volume_hard.ron plus a `LightBlur(radius: 0.02)` node after the light-buffer
//! attenuation, at 128² and 256² with 64 and 128 slices.
//! Run: `cargo bench -p lightprop-scatter --bench light_blur`.
use criterion::{Criterion, criterion_group, criterion_main};
use lightprop_bench::scene::Scene;
use lightprop_bench::{Case, bench_node, load_scene};
use std::path::Path;

fn clouds() -> Scene {
    load_scene(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/clouds_backlit.ron"))
}

/// volume_hard.ron with the blur after the attenuation, in the per-slice loop.
fn with_blur(text: &str) -> String {
    let light = r#"Node(name: "light", pass: LightAttenuate()),"#;
    assert!(text.contains(light), "volume_hard.ron has no `{light}`");
    text.replacen(
        light,
        &format!(r#"{light} Node(name: "blur", pass: LightBlur(radius: 0.02)),"#),
        1,
    )
}

fn light_blur(c: &mut Criterion) {
    bench_node(
        c,
        "light_blur",
        &Case::gpu(clouds, "volume_hard.ron", "blur").edited(with_blur),
    );
}

criterion_group!(benches, light_blur);
criterion_main!(benches);
