//! A tiny ablation sweep on the real renderer: rows, timings, scores against the truth, resume.
use crate::harness::{gpu, gpu_lock, root};
use lightprop::ablation::{Results, RunOptions, Sweep, run};

#[test]
fn a_tiny_sweep_runs_scores_and_resumes() {
    let Some(gpu) = gpu() else { return };
    let dir = root().join("target/test-artifacts/sweep");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let r = root();
    let text = format!(
        "Sweep(\n  scenes: [\"{}\"],\n  pipelines: [\"{}\"],\n  grid: {{\"nodes.plan.spacing\": [VoxelSpacing(1.0), VoxelSpacing(4.0)]}},\n  size: (32, 32),\n  repeats: 2,\n  reference: (truth_spp: 64, ladder: [4], cache: \"{}\"),\n)\n",
        r.join("scenes/analytic.ron").display(),
        r.join("pipelines/volume_hard.ron").display(),
        r.join("target/lightprop-cache/reference").display(),
    );
    std::fs::write(dir.join("tiny.ron"), text).unwrap();
    let sweep = Sweep::load(&dir.join("tiny.ron")).unwrap_or_else(|e| panic!("{e}"));
    let backend = lightprop::GpuBackend::new(gpu);
    let opts = RunOptions {
        out: dir.join("out"),
        shard: None,
        repeats: None,
        force: false,
        batch: 8,
        progress: false,
    };
    let _g = gpu_lock();
    let summary = run(&sweep, &backend, &opts).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(summary.ran, 3);
    let results = Results::read(&summary.dir).unwrap().unwrap();
    let [reference, fine, coarse] = &results.rows[..] else {
        panic!("{:?}", results.rows)
    };
    assert!(reference.is_reference() && reference.parameters[0].1 == "4");
    assert_eq!(fine.parameters[0].1, "VoxelSpacing(1.0)");
    assert!(fine.adapter == gpu.describe() && fine.repeats == 2);
    // Four times the spacing: fewer slices, more error, and every node timed.
    assert!(
        coarse.slices.unwrap() * 2 < fine.slices.unwrap(),
        "{coarse:?} {fine:?}"
    );
    assert!(coarse.flip > fine.flip, "{} vs {}", coarse.flip, fine.flip);
    assert!(fine.node_gpu_ms.iter().any(|(n, _)| n == "eye"));
    assert!(fine.frame_ms > 0.0 && fine.memory_bytes > 0);
    // The path tracer at 4 spp is noisier than the slicer at voxel spacing.
    assert!(reference.rmse > fine.rmse);
    assert!(dir.join("out/results.csv").is_file());
    // Resuming finds every row done.
    let again = run(&sweep, &backend, &opts).unwrap();
    assert_eq!((again.ran, again.resumed), (0, 3));
}
