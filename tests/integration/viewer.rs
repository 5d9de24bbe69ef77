//! The interactive viewer (`lightprop view`), driven in a real window under Xvfb by a script:
//! each kind of edit (a mouse orbit, a light move, a transfer-function edit, a pipeline
//! switch, a parameter edit, a pipeline file and the scene file edited on disk) is captured as the window shows it and
//! compared with an offline `lightprop render` of the state the viewer saved beside it. A bad
//! edit of the watched pipeline file must show its located error and keep the last frame, and
//! 300 frames must not grow the process.

use crate::harness::root;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The most FLIP between the viewer's frame and `render` of the same state (issue target).
const MAX_FLIP: f64 = 0.01;
/// The most the resident set may grow from frame 50 to frame 300 of a steady view, KiB.
const MAX_GROWTH_KIB: i64 = 8 * 1024;
const SIZE: (u32, u32) = (128, 128);

/// `xvfb-run`, or `None` after recording the skip (CI refuses skipped tests).
fn xvfb() -> Option<PathBuf> {
    let found = std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|d| d.join("xvfb-run"))
            .find(|p| p.is_file())
    });
    if found.is_none() {
        crate::harness::record_skip("xvfb-run is not installed (apt-get install xvfb xauth)");
    }
    found
}

fn view(xvfb: &Path, dir: &Path, args: &[&str]) -> std::process::Output {
    Command::new(xvfb)
        .args(["-a", "-s", "-screen 0 1024x768x24"])
        .arg(env!("CARGO_BIN_EXE_lightprop"))
        .arg("view")
        .args(args)
        .current_dir(dir)
        .env("RUST_BACKTRACE", "0")
        .output()
        .expect("running xvfb-run")
}

fn png(path: &Path) -> image::RgbImage {
    image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgb8()
}

/// Renders a capture's saved state offline and returns the FLIP between the two.
fn flip_against_render(dir: &Path, capture: &str, size: (u32, u32)) -> f64 {
    let out = dir.join(format!("offline_{capture}"));
    let r = Command::new(env!("CARGO_BIN_EXE_lightprop"))
        .arg("render")
        .arg(dir.join(format!("{capture}.scene.ron")))
        .arg("--pipeline")
        .arg(dir.join(format!("{capture}.pipeline.ron")))
        .arg("--size")
        .arg(format!("{}x{}", size.0, size.1))
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        r.status.success(),
        "render of {capture}'s state: {}",
        String::from_utf8_lossy(&r.stderr)
    );
    lightprop::metrics::flip(&png(&dir.join(capture)), &png(&out))
        .unwrap()
        .mean
}

fn mean_abs_diff(a: &image::RgbImage, b: &image::RgbImage) -> f64 {
    a.as_raw()
        .iter()
        .zip(b.as_raw())
        .map(|(x, y)| (f64::from(*x) - f64::from(*y)).abs())
        .sum::<f64>()
        / a.as_raw().len() as f64
}

#[test]
fn the_viewer_shows_what_render_renders_through_every_kind_of_edit() {
    let Some(xvfb) = xvfb() else { return };
    let _gpu = crate::harness::gpu_lock();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::write(dir.join("scene.ron"), lightprop::scene::DEFAULT_SCENE_RON).unwrap();
    let good = std::fs::read_to_string(root().join("pipelines/mixed_hard.ron")).unwrap();
    std::fs::write(dir.join("p.ron"), &good).unwrap();
    let scene_text = lightprop::scene::DEFAULT_SCENE_RON;
    let edited_scene = scene_text.replace(
        "background: (0.22, 0.28, 0.36)",
        "background: (0.45, 0.25, 0.1)",
    );
    assert_ne!(
        edited_scene, scene_text,
        "the default scene sets its background"
    );
    let broken_scene = edited_scene.replace("lights: [", "lights: [[");
    let bad = "Pipeline(\n    name: \"broken\",\n    frame: [\n        Node(name: \"plan\", pass: SlicePlanner(spacing: Sideways(1.0))),\n    ],\n)\n";
    let script = format!(
        r#"[
    Settle, Capture(path: "rest.png"),
    Drag(dx: 70.0, dy: 20.0, button: Primary), Frames(1), Settle, Capture(path: "orbit.png"),
    Drag(dx: 15.0, dy: -10.0, button: Secondary), Scroll(120.0), Settle, Capture(path: "pan.png"),
    Do(Light(index: 0, direction: Some((0.5, -1.0, 0.35)))), Settle, Capture(path: "light.png"),
    Do(Transfer(volume: 0, transfer: (extinction: [(0.0, 0.0), (0.4, 0.2), (1.0, 1.6)], albedo: [(0.0, (0.95, 0.7, 0.5))], density_scale: 14.0))),
    Settle, Capture(path: "transfer.png"),
    Do(Pipeline("mixed_soft_multiple.ron")), Settle, Capture(path: "switch.png"),
    Do(Param(node: "resolve", label: "exposure", value: "0.7")), Settle, Capture(path: "param.png"),
    Do(Pipeline("p.ron")), Settle, Capture(path: "file.png"),
    Screenshot(path: "shot.png", size: Some((96, 72))),
    WriteFile(path: "p.ron", text: {bad:?}), WaitReload(20.0), ExpectError("p.ron:4:"),
    Frames(2), Capture(path: "after_bad.png"),
    WriteFile(path: "p.ron", text: {good:?}), WaitReload(20.0), ExpectNoError,
    WriteFile(path: "scene.ron", text: {edited_scene:?}), WaitReload(20.0), ExpectNoError,
    Settle, Capture(path: "scene_edit.png"),
    WriteFile(path: "scene.ron", text: {broken_scene:?}), WaitReload(20.0), ExpectError("scene.ron:"),
    Frames(2), Capture(path: "after_bad_scene.png"),
    Frames(300),
]"#
    );
    std::fs::write(dir.join("script.ron"), script).unwrap();
    let size = format!("{}x{}", SIZE.0, SIZE.1);
    let out = view(
        &xvfb,
        dir,
        &[
            "scene.ron",
            "--pipeline",
            "p.ron",
            "--size",
            &size,
            "--script",
            "script.ron",
            "--report",
            "report.json",
        ],
    );
    assert!(
        out.status.success(),
        "the viewer failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["ok"], true, "{report:#}");

    // Every capture is what `render` makes of the state it saved.
    let captures = [
        "rest.png",
        "orbit.png",
        "pan.png",
        "light.png",
        "transfer.png",
        "switch.png",
        "param.png",
        "file.png",
        "scene_edit.png",
    ];
    for c in captures {
        let f = flip_against_render(dir, c, SIZE);
        assert!(f <= MAX_FLIP, "{c}: FLIP {f} against `render` of its state");
    }
    assert!(flip_against_render(dir, "shot.png", (96, 72)) <= MAX_FLIP);
    // Each edit changed what the window shows.
    for pair in captures.windows(2) {
        let d = mean_abs_diff(&png(&dir.join(pair[0])), &png(&dir.join(pair[1])));
        assert!(
            d > 0.5,
            "{} -> {}: the view did not change ({d})",
            pair[0],
            pair[1]
        );
    }
    // The bad edits kept the last good frame, and their errors named the file's line.
    assert_eq!(png(&dir.join("file.png")), png(&dir.join("after_bad.png")));
    assert_eq!(
        png(&dir.join("scene_edit.png")),
        png(&dir.join("after_bad_scene.png"))
    );
    let steps = report["steps"].as_array().unwrap();
    let shown = steps
        .iter()
        .find(|s| s["what"].as_str().unwrap().starts_with("ExpectError"))
        .and_then(|s| s["message"].as_str())
        .unwrap();
    assert!(shown.contains("Sideways"), "{shown}");

    // 300 steady frames: the resident set stays flat.
    let frames = report["frames"].as_array().unwrap();
    assert!(frames.len() >= 300, "{} frames", frames.len());
    let last = &frames[frames.len() - 250..];
    let rss = |f: &serde_json::Value| f["rss_kib"].as_i64().unwrap();
    let growth = rss(&last[last.len() - 1]) - rss(&last[0]);
    eprintln!(
        "viewer: resident set {} KiB at frame {}, {} KiB at frame {} ({growth:+} KiB)",
        rss(&last[0]),
        last[0]["index"],
        rss(&last[last.len() - 1]),
        last[last.len() - 1]["index"]
    );
    assert!(
        growth <= MAX_GROWTH_KIB,
        "the resident set grew {growth} KiB over 250 frames"
    );
}

/// Runs `lightprop view ARGS` in a fresh folder holding `files`, with no display; its stderr.
fn view_without_display(files: &[(&str, &str)], args: &[&str]) -> String {
    let tmp = tempfile::tempdir().unwrap();
    for (name, text) in files {
        std::fs::write(tmp.path().join(name), text).unwrap();
    }
    let out = Command::new(env!("CARGO_BIN_EXE_lightprop"))
        .arg("view")
        .args(args)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .current_dir(tmp.path())
        .output()
        .unwrap();
    assert!(!out.status.success());
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn the_viewer_without_a_display_says_how_to_get_one() {
    let err = view_without_display(&[], &["--size", "64x64"]);
    assert!(err.contains("xvfb-run"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn a_bad_script_is_refused_at_its_line_before_a_window_opens() {
    let err = view_without_display(
        &[("s.ron", "[\n  Settle,\n  Orbit(1.0),\n]")],
        &["--script", "s.ron"],
    );
    assert!(err.contains("s.ron:3:"), "{err}");
}
