//! The generalization suite's small draw (crates/accuracy, docs/accuracy.md): 8 scenes drawn
//! from seed 1 at 64x64, every pipeline family that applies against the reference's truths.
//! No render or truth may hold a NaN or an infinity, and every feature's claim is held on
//! every scene (`tests/targets.ron` lists the ones that do not hold today, with the value
//! measured).
use crate::harness::{gpu, gpu_lock, root};
use crate::targets;
use lightprop::accuracy::{self, AccuracyOptions, draw::Placement};
use lightprop_reference::ReferenceCache;
use std::collections::BTreeSet;
use std::process::Command;

/// The small draw: 8 scenes of seed 1 at 64x64, truths at 128 spp, one frame per render.
/// Measured on lavapipe (llvmpipe, LLVM 15.0.6) on the 2-core machine, 2026-12-24, with
/// another build sharing the cores: `cargo test --release --test integration accuracy::`
/// took 22 s cold (no truth of the draw in `target/lightprop-cache/reference`, as in CI; the
/// 32 truths 5 s of it) and 12 s warm, so there is room under the few minutes a test may
/// take. At 128 spp the truths' own noise (FLIP between full transport at seeds 1 and 2,
/// 0.003 to 0.033) is at most a quarter of the error it judges (at 32 spp: up to 0.4).
fn small_draw(out: &str) -> AccuracyOptions {
    AccuracyOptions {
        out: root().join("target").join(out),
        force: true,
        cache: ReferenceCache::new(root().join("target/lightprop-cache/reference")),
        assets: root().join("assets"),
        noise: true,
        ..AccuracyOptions::small("unused")
    }
}

#[test]
fn the_small_draw_holds_every_claim_or_registers_it() {
    let Some(gpu) = gpu() else { return };
    let opts = small_draw("accuracy-test");
    // The truths on the CPU first, outside the GPU lock (they come from the cache on reruns).
    let cold = accuracy::prefetch_truths(&opts).unwrap_or_else(|e| panic!("{e:#}"));
    let report = {
        let _g = gpu_lock();
        accuracy::run(gpu, &opts).unwrap_or_else(|e| panic!("{e:#}"))
    };
    println!(
        "small draw: {} scenes at {}x{}, {} spp; truths {:.1} s ({}), run {:.1} s",
        report.count,
        report.size.0,
        report.size.1,
        report.spp,
        cold.iter().map(|c| c.1).sum::<f64>(),
        cold.iter()
            .map(|(id, s)| format!("{id} {s:.1}"))
            .collect::<Vec<_>>()
            .join(", "),
        report.seconds
    );
    for f in accuracy::report::summaries(&report) {
        println!(
            "  {:<22} FLIP median {:.4}, p90 {:.4}, worst {:.4} ({}), radiance ratio {:.3}",
            f.pipeline, f.flip_median, f.flip_p90, f.worst.0, f.worst.1, f.ratio_median
        );
    }
    // The truths must be good enough to judge by: their own noise (full transport at seed 1
    // against seed 2) well below the errors they judge.
    for s in &report.scenes {
        let noise = s.noise_flip.expect("the small draw measures its noise");
        let hard = s
            .rows
            .iter()
            .find(|r| r.feature == accuracy::Feature::Hard)
            .and_then(|r| r.full)
            .expect("every scene renders the hard family");
        println!(
            "  {}: truth noise FLIP {noise:.4}, hard against full transport {:.4}",
            s.id, hard.flip
        );
        assert!(
            noise < 0.5 * hard.flip,
            "{}: the truth's own noise (FLIP {noise:.4}) is not well below the error it judges ({:.4})",
            s.id,
            hard.flip
        );
    }
    // The objects lie where the draw says, as the renderer's region classifier sees them (the
    // key light's sweep), and the draw has polygons in all three regions.
    let mut regions = [0u32; 3];
    for s in &report.scenes {
        for r in s.rows.iter().filter(|r| r.error.is_none()) {
            for (k, p) in [Placement::Before, Placement::Inside, Placement::After]
                .iter()
                .enumerate()
            {
                if s.facts.objects.iter().any(|o| o.placement == *p) {
                    assert!(
                        r.regions[k] > 0,
                        "{} {}: an object drawn {p:?} the slices, yet no cluster in region {} \
                         ({:?})",
                        s.id,
                        r.pipeline,
                        k + 1,
                        r.regions
                    );
                }
                regions[k] += r.regions[k];
            }
        }
    }
    assert!(
        regions.iter().all(|&n| n > 0),
        "clusters per region over the draw: {regions:?}"
    );
    // Every family ran on every scene it applies to, and the draw met every kind of claim.
    for claim in [
        "finite",
        "soft_no_worse_than_hard",
        "multiple_no_worse_than_single",
    ] {
        assert!(
            report.claims.iter().any(|c| c.claim == claim),
            "the small draw checks no `{claim}` claim"
        );
    }
    let mut held = BTreeSet::new();
    for c in &report.claims {
        let id = format!("accuracy.{}", c.id);
        let target = if c.claim == "finite" {
            "no NaN or Inf in any render or truth, every family renders".to_owned()
        } else {
            format!(
                "{}: at most the other family's FLIP ({})",
                c.claim, c.detail
            )
        };
        targets::hold(&id, c.pass, c.value, &target);
        held.insert(id);
    }
    targets::all_held("accuracy.", &held);
    assert!(root().join("target/accuracy-test/report.md").is_file());
}

#[test]
fn accuracy_writes_renderable_scenes_and_refuses_to_overwrite() {
    let dir = tempfile_dir("accuracy-scenes");
    let run = |force: bool| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_lightprop"));
        c.args(["accuracy", "--seed", "9", "--count", "3", "--write-scenes"])
            .arg(&dir);
        if force {
            c.arg("--force");
        }
        c.output().unwrap()
    };
    let r = run(false);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    for i in 0..3 {
        let path = dir.join(format!("s9-{i:02}.ron"));
        let scene = lightprop::scene::Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
        lightprop::scene::Medium::from_scene(&scene).unwrap_or_else(|e| panic!("{e}"));
        scene.meshes_world().unwrap_or_else(|e| panic!("{e}"));
    }
    let before = std::fs::read(dir.join("s9-00.ron")).unwrap();
    let r = run(false);
    assert!(!r.status.success());
    assert!(
        String::from_utf8_lossy(&r.stderr).contains("s9-00.ron"),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    assert!(run(true).status.success());
    assert_eq!(std::fs::read(dir.join("s9-00.ron")).unwrap(), before);
    // The report folder: one that holds files is refused before any device opens.
    let r = Command::new(env!("CARGO_BIN_EXE_lightprop"))
        .args(["accuracy", "-o"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(!r.status.success());
    assert!(
        String::from_utf8_lossy(&r.stderr).contains("--force"),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn reference_refuses_a_surface_bounce_limit_in_single_mode() {
    let dir = tempfile_dir("surface-bounces");
    let r = Command::new(env!("CARGO_BIN_EXE_lightprop"))
        .args([
            "reference",
            "--mode",
            "single",
            "--surface-bounces",
            "0",
            "--size",
            "8x8",
            "-o",
        ])
        .arg(dir.join("x.exr"))
        .arg(root().join("scenes/analytic.ron"))
        .output()
        .unwrap();
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("surface_bounces") && err.contains("multiple"),
        "{err}"
    );
    assert!(!dir.join("x.exr").exists());
    std::fs::remove_dir_all(&dir).ok();
}

fn tempfile_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("lightprop-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
