//! Repeated frames with one `Renderer` do not grow resident memory. A test binary of its own,
//! so no other test allocates in the process while it measures.
//!
//! Mesa 22.3's lavapipe leaked a specialised shader per eye-composite draw (about 2 MB per
//! slice per frame) while the frame constants were uniform buffers; they are read-only
//! storage buffers now (`lightprop_kit::gpu::CONSTANTS`).
use lightprop::gpu::{AdapterChoice, GpuContext};
use lightprop::scene::Scene;
use lightprop::{PipelineFile, RenderOptions, Renderer};

/// Resident set size in bytes, from /proc (Linux).
fn resident_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

#[test]
fn forty_frames_do_not_grow_resident_memory() {
    if std::env::var("LIGHTPROP_SKIP_GPU_TESTS").is_ok_and(|v| v == "1") {
        return;
    }
    assert!(
        resident_bytes().is_some(),
        "cannot measure resident memory here (no VmRSS in /proc/self/status)"
    );
    let gpu = GpuContext::new(&AdapterChoice::Auto)
        .unwrap_or_else(|e| panic!("GPU tests need an adapter: {e}"));
    // The default scene: a cloud, a fog slab and meshes, 89 slices a frame.
    let scene = Scene::default_scene();
    let pipeline = PipelineFile::default_for(&scene);
    let mut renderer = Renderer::new(
        &gpu,
        scene,
        &pipeline,
        RenderOptions {
            size: (64, 64),
            ..Default::default()
        },
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let mut after_five = 0;
    let mut slices = 0;
    for frame in 1..=40 {
        let out = renderer.render(&gpu).unwrap_or_else(|e| panic!("{e}"));
        slices = out.regions.slices.len();
        if frame == 5 {
            after_five = resident_bytes().expect("VmRSS reads");
        }
    }
    let end = resident_bytes().expect("VmRSS reads");
    let growth = end.saturating_sub(after_five) as f64 / (1024.0 * 1024.0);
    assert!(
        slices > 32,
        "the scene should run many slices, ran {slices}"
    );
    assert!(
        growth < 16.0,
        "resident memory grew by {growth:.1} MB from frame 5 to frame 40 ({slices} slices a frame)"
    );
}
