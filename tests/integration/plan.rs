//! `lightprop plan` and `render --auto`: the plan's table and pipeline file, and the errors of
//! bad input (a missing scene, a budget out of range, an output that exists).
use crate::harness::{gpu, gpu_lock, root};
use std::process::Command;

fn lightprop() -> Command {
    Command::new(env!("CARGO_BIN_EXE_lightprop"))
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("lightprop-plan-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn plan_names_a_missing_scene() {
    let r = lightprop()
        .args(["plan", "no/such/scene.ron"])
        .output()
        .unwrap();
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("no/such/scene.ron"), "{err}");
}

#[test]
fn plan_refuses_budgets_out_of_range() {
    let scene = root().join("scenes/smoke.ron");
    for (flag, value, says) in [
        ("--error-budget", "-0.1", "(0, 1]"),
        ("--error-budget", "2", "(0, 1]"),
        ("--error-budget", "abc", "not a number"),
        ("--time-budget", "-5", "positive frame time"),
        ("--time-budget", "0", "positive frame time"),
    ] {
        let r = lightprop()
            .arg("plan")
            .arg(&scene)
            .args([flag, value])
            .output()
            .unwrap();
        assert!(!r.status.success(), "{flag} {value} was accepted");
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(
            err.contains(flag) && err.contains(says),
            "{flag} {value}: {err}"
        );
    }
}

#[test]
fn plan_writes_the_pipeline_and_refuses_to_overwrite_without_force() {
    let dir = temp_dir("out");
    let out = dir.join("planned.ron");
    std::fs::write(&out, b"precious").unwrap();
    let scene = root().join("scenes/mixed_default.ron");
    let r = lightprop()
        .arg("plan")
        .arg(&scene)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("--force"), "{err}");
    assert_eq!(std::fs::read(&out).unwrap(), b"precious");

    let r = lightprop()
        .arg("plan")
        .arg(&scene)
        .args([
            "--size",
            "128x128",
            "--error-budget",
            "0.03",
            "--force",
            "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let stdout = String::from_utf8_lossy(&r.stdout);
    for key in [
        "features",
        "choices",
        "candidates",
        "scattering",
        "shadows",
        "pipeline",
        "parameters",
        "mixed_",
    ] {
        assert!(stdout.contains(key), "the plan lacks `{key}`:\n{stdout}");
    }
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.contains("PolygonPrepass"), "{text}");
    // The written pipeline validates against the scene.
    let r = lightprop()
        .arg("validate")
        .arg(&out)
        .arg(&scene)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn plan_json_is_json_with_the_choice() {
    let r = lightprop()
        .arg("plan")
        .arg(root().join("scenes/smoke.ron"))
        .args(["--json", "--size", "128x128"])
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).expect("plan --json prints JSON");
    let pipeline = v["pipeline"].as_str().expect("a pipeline");
    assert!(pipeline.starts_with("volume_"), "{pipeline}");
    assert!(v["config"]["spacing"].as_f64().is_some());
    assert!(v["decisions"].as_array().is_some_and(|d| !d.is_empty()));
}

#[test]
fn plan_fit_needs_an_output_and_a_results_folder() {
    let r = lightprop()
        .args(["plan", "--fit", "docs/ablations/planner"])
        .current_dir(root())
        .output()
        .unwrap();
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("-o"));
    let dir = temp_dir("fit");
    let r = lightprop()
        .args(["plan", "--fit"])
        .arg(&dir)
        .arg("-o")
        .arg(dir.join("model.json"))
        .output()
        .unwrap();
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("results.json") && err.contains("sweep"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn plan_fit_gains_needs_an_output_and_writes_the_committed_gains() {
    let r = lightprop()
        .args(["plan", "--fit-gains", "docs/accuracy"])
        .current_dir(root())
        .output()
        .unwrap();
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("-o GAINS.json"));
    let dir = temp_dir("fit-gains");
    // A folder without a suite report: named, with the file it looked for.
    let r = lightprop()
        .args(["plan", "--fit-gains"])
        .arg(&dir)
        .arg("-o")
        .arg(dir.join("gains.json"))
        .output()
        .unwrap();
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("results.json"), "{err}");
    assert!(!dir.join("gains.json").exists());
    // From the committed report: the committed gains, byte for byte.
    let out = dir.join("gains.json");
    let r = lightprop()
        .args(["plan", "--fit-gains", "docs/accuracy", "-o"])
        .arg(&out)
        .current_dir(root())
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(String::from_utf8_lossy(&r.stdout).contains("leave-one-out"));
    assert_eq!(
        std::fs::read_to_string(&out).unwrap(),
        std::fs::read_to_string(root().join("crates/planner/src/gains.json")).unwrap()
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn render_auto_prints_the_plan_and_renders_with_it() {
    if gpu().is_none() {
        return;
    }
    let _g = gpu_lock();
    let dir = temp_dir("auto");
    let out = dir.join("auto.png");
    let r = lightprop()
        .arg("render")
        .arg(root().join("scenes/smoke.ron"))
        .args([
            "--auto",
            "--error-budget",
            "0.05",
            "--size",
            "32x32",
            "--force",
            "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(
        stdout.contains("lightprop plan") && stdout.contains("lightprop render"),
        "{stdout}"
    );
    assert!(stdout.contains("<planned pipelines/volume_"), "{stdout}");
    let img = image::open(&out).unwrap();
    assert_eq!((img.width(), img.height()), (32, 32));
    // --auto and --pipeline do not mix; a budget needs --auto.
    let r = lightprop()
        .args(["render", "--auto", "--pipeline", "volume_hard.ron"])
        .output()
        .unwrap();
    assert!(!r.status.success());
    let r = lightprop()
        .args(["render", "--error-budget", "0.05"])
        .output()
        .unwrap();
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("--auto"));
    std::fs::remove_dir_all(&dir).ok();
}
