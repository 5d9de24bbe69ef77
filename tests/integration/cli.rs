//! The `lightprop` binary: default render, overwrite refusal, graph, validate and export.
use crate::harness::{gpu, gpu_lock, root};
use std::process::Command;

fn lightprop() -> Command {
    Command::new(env!("CARGO_BIN_EXE_lightprop"))
}

#[test]
fn render_refuses_to_overwrite_without_force() {
    if gpu().is_none() {
        return;
    }
    let _g = gpu_lock();
    let dir = std::env::temp_dir().join(format!("lightprop-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("frame.png");
    std::fs::write(&out, b"precious").unwrap();
    let r = lightprop()
        .args(["render", "--size", "32x32", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!r.status.success());
    assert!(
        String::from_utf8_lossy(&r.stderr).contains("--force"),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    assert_eq!(std::fs::read(&out).unwrap(), b"precious");
    let r = lightprop()
        .args(["render", "--size", "48x32", "--force", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let stdout = String::from_utf8_lossy(&r.stdout);
    for key in [
        "adapter", "slices", "eye", "light", "resolve", "memory", "warnings",
    ] {
        assert!(stdout.contains(key), "summary lacks `{key}`:\n{stdout}");
    }
    let img = image::open(&out).unwrap();
    assert_eq!((img.width(), img.height()), (48, 32));
    std::fs::remove_dir_all(&dir).ok();
}

/// `render --frames N` renders N frames, reports the first apart and prints the median warm
/// frame's node table (one eye invocation per slice in it, not N times as many), and
/// refuses 0 frames.
#[test]
fn render_frames_reports_the_first_frame_apart_from_the_warm_median() {
    if gpu().is_none() {
        return;
    }
    let _g = gpu_lock();
    let dir = std::env::temp_dir().join(format!("lightprop-cli-frames-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("frames.png");
    let r = lightprop()
        .args([
            "render", "--size", "32x32", "--frames", "3", "--force", "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let stdout = String::from_utf8_lossy(&r.stdout);
    let line = stdout
        .lines()
        .find(|l| l.trim_start().starts_with("frames"))
        .unwrap_or_else(|| panic!("no frames line:\n{stdout}"));
    assert!(
        line.contains("3: first") && line.contains("warm median"),
        "{line}"
    );
    let slices: u32 = stdout
        .lines()
        .find_map(|l| l.trim_start().strip_prefix("slices"))
        .and_then(|l| l.split_whitespace().next()?.parse().ok())
        .unwrap_or_else(|| panic!("no slices line:\n{stdout}"));
    let eye_calls: u32 = stdout
        .lines()
        .find_map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            (f.first() == Some(&"eye")).then(|| f.get(2)?.parse().ok())?
        })
        .unwrap_or_else(|| panic!("no eye row:\n{stdout}"));
    assert_eq!(eye_calls, slices, "one frame's eye invocations:\n{stdout}");
    let r = lightprop()
        .args([
            "render", "--size", "32x32", "--frames", "0", "--force", "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!r.status.success());
    assert!(
        String::from_utf8_lossy(&r.stderr).contains("--frames"),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn render_names_the_supersampled_eye_size_and_refuses_a_bad_scale() {
    if gpu().is_none() {
        return;
    }
    let _g = gpu_lock();
    let dir = std::env::temp_dir().join(format!("lightprop-cli-eye-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(root().join("pipelines/mixed_hard.ron")).unwrap();
    let eye = "\"eye\": (format: Rgba32Float)";
    assert!(text.contains(eye));
    let write = |name: &str, scale: &str| {
        let path = dir.join(name);
        let t = text.replace(
            eye,
            &format!("\"eye\": (scale: {scale}, format: Rgba32Float)"),
        );
        std::fs::write(&path, t).unwrap();
        path
    };
    let good = write("ss.ron", "1.5");
    let r = lightprop()
        .args(["render", "--size", "32x24", "--force", "-o"])
        .arg(dir.join("ss.png"))
        .arg("--pipeline")
        .arg(&good)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(
        stdout.contains("eye passes 48x36 (area-filtered to the image)"),
        "{stdout}"
    );
    let png = image::open(dir.join("ss.png")).unwrap();
    assert_eq!((png.width(), png.height()), (32, 24));
    let bad = write("bad.ron", "0.0");
    let r = lightprop()
        .args(["render", "--size", "32x32", "--force", "-o"])
        .arg(dir.join("bad.png"))
        .arg("--pipeline")
        .arg(&bad)
        .output()
        .unwrap();
    assert!(!r.status.success());
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(
        stderr.contains("bad.ron") && stderr.contains("buffers.eye") && stderr.contains("positive"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn graph_prints_order_and_dot() {
    let p = root().join("pipelines/volume_hard.ron");
    let r = lightprop().arg("graph").arg(&p).output().unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let text = String::from_utf8_lossy(&r.stdout);
    assert!(
        text.contains("light_buffer") && text.contains("eye_buffer"),
        "{text}"
    );
    let r = lightprop()
        .arg("graph")
        .arg(&p)
        .arg("--dot")
        .output()
        .unwrap();
    let dot = String::from_utf8_lossy(&r.stdout);
    assert!(
        dot.trim_start().starts_with("digraph") && dot.contains("cluster"),
        "{dot}"
    );
}

#[test]
fn validate_reports_errors_with_position_and_exit_code() {
    let dir = std::env::temp_dir().join(format!("lightprop-validate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.ron");
    let text = std::fs::read_to_string(root().join("pipelines/volume_hard.ron"))
        .unwrap()
        .replace("LightAttenuate()", "LightAtenuate()");
    std::fs::write(&bad, text).unwrap();
    let r = lightprop().arg("validate").arg(&bad).output().unwrap();
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("bad.ron:") && err.contains("LightAtenuate"),
        "{err}"
    );
    // An unknown pass names its position and lists the known passes.
    assert!(
        err.contains("unknown pass `LightAtenuate`") && err.contains("LightAttenuate"),
        "{err}"
    );
    let ok = lightprop()
        .arg("validate")
        .arg(root().join("pipelines/volume_hard.ron"))
        .arg(root().join("scenes/smoke.ron"))
        .output()
        .unwrap();
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    // A scene with meshes validates against a pipeline that draws them, as `render` accepts
    // the pair, and is refused (with the reason) by one that does not.
    let mixed = lightprop()
        .arg("validate")
        .arg(root().join("pipelines/mixed_hard.ron"))
        .arg(root().join("scenes/fig12_bunny_cube.ron"))
        .output()
        .unwrap();
    assert!(
        mixed.status.success(),
        "{}",
        String::from_utf8_lossy(&mixed.stderr)
    );
    let volume_only = lightprop()
        .arg("validate")
        .arg(root().join("pipelines/volume_hard.ron"))
        .arg(root().join("scenes/fig12_bunny_cube.ron"))
        .output()
        .unwrap();
    assert!(!volume_only.status.success());
    let err = String::from_utf8_lossy(&volume_only.stderr);
    assert!(err.contains("PolygonPrepass"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

/// `lightprop passes` lists every registered kind with its scope.
#[test]
fn passes_lists_the_registry() {
    let r = lightprop().arg("passes").output().unwrap();
    assert!(r.status.success());
    let out = String::from_utf8_lossy(&r.stdout);
    for kind in [
        "SlicePlanner",
        "RegionClassifier",
        "PolygonPrepass",
        "LightSeed",
        "EyeComposite",
        "LightAttenuate",
        "LightBlur",
        "SurfaceShade",
        "Resolve",
        "SliceLoop",
    ] {
        assert!(out.contains(kind), "{kind} missing from:\n{out}");
    }
}

/// The default scene renders on GL llvmpipe too (where 32-bit float targets fall back to
/// 16-bit, which the summary says) and agrees with the Vulkan render. Measured FLIP 0.0056 at
/// 96x96 on llvmpipe GL against lavapipe, nearly all of it the f16 eye and light buffers.
#[test]
fn default_scene_renders_on_gl_and_agrees_with_vulkan() {
    if gpu().is_none() {
        return;
    }
    let _g = gpu_lock();
    let dir = std::env::temp_dir().join(format!("lightprop-gl-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let render = |backend: &str, file: &str| {
        let out = dir.join(file);
        let r = lightprop()
            .env("WGPU_BACKEND", backend)
            .args(["render", "--size", "96x96", "--force", "-o"])
            .arg(&out)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&r.stdout).into_owned();
        assert!(
            r.status.success(),
            "{backend}: {}{stdout}",
            String::from_utf8_lossy(&r.stderr)
        );
        (out, stdout)
    };
    let (gl, gl_summary) = render("gl", "gl.exr");
    let (vk, _) = render("vulkan", "vk.exr");
    assert!(gl_summary.contains("(Gl, "), "{gl_summary}");
    let a = lightprop::metrics::HdrImage::read_exr(&gl).unwrap();
    let b = lightprop::metrics::HdrImage::read_exr(&vk).unwrap();
    let flip = lightprop::metrics::compare(&a, &b, lightprop::metrics::Tonemap::default(), 0.0)
        .unwrap()
        .flip_mean;
    assert!(flip < 0.015, "GL vs Vulkan FLIP {flip}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn export_mitsuba_writes_a_scene_folder_and_refuses_to_overwrite() {
    let dir = std::env::temp_dir().join(format!("lightprop-export-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    let scene = root().join("scenes/clouds_backlit.ron");
    let export = |extra: &[&str]| {
        lightprop()
            .args(["export", "mitsuba"])
            .arg(&scene)
            .arg("-o")
            .arg(&dir)
            .args(["--size", "64x48", "--spp", "3"])
            .args(extra)
            .output()
            .unwrap()
    };
    let r = export(&["--single"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let stdout = String::from_utf8_lossy(&r.stdout);
    for key in [
        "Parameters written",
        "Not expressible",
        "volpath",
        "hg, g = 0.5",
    ] {
        assert!(stdout.contains(key), "report lacks `{key}`:\n{stdout}");
    }
    let xml = std::fs::read_to_string(dir.join("scene.xml")).unwrap();
    for key in [
        "<scene version=\"3.0.0\">",
        "<default name=\"spp\" value=\"3\"/>",
        "<default name=\"resx\" value=\"64\"/>",
        "<default name=\"resy\" value=\"48\"/>",
        "<default name=\"max_depth\" value=\"2\"/>",
        "type=\"heterogeneous\"",
    ] {
        assert!(xml.contains(key), "scene.xml lacks `{key}`");
    }
    assert!(dir.join("volumes/medium_0_sigma_t.vol").is_file());

    let r = export(&[]);
    assert!(!r.status.success());
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(
        stderr.contains(&dir.display().to_string()) && stderr.contains("--force"),
        "{stderr}"
    );
    let r = export(&["--force"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));

    let r = lightprop()
        .args(["export", "mitsuba", "scenes/does_not_exist.ron", "-o"])
        .arg(dir.join("other"))
        .output()
        .unwrap();
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("does_not_exist.ron"));
    std::fs::remove_dir_all(&dir).ok();
}

/// Without -o, `render` writes lightprop.png and a second run replaces it (no --force
/// needed); the summary and stderr carry no `error:` line even without a desktop session
/// (no XDG_RUNTIME_DIR), where Mesa's device-select layer used to print two.
#[test]
fn repeated_default_render_replaces_lightprop_png_without_error_lines() {
    if gpu().is_none() {
        return;
    }
    let _g = gpu_lock();
    let dir = std::env::temp_dir().join(format!("lightprop-cli-default-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("lightprop.png");
    std::fs::write(&out, b"an earlier default render").unwrap();
    for size in ["24x16", "16x24"] {
        let r = lightprop()
            .current_dir(&dir)
            .env_remove("XDG_RUNTIME_DIR")
            .env_remove("NODEVICE_SELECT")
            .env_remove("MESA_VK_DEVICE_SELECT")
            .args(["render", "--size", size])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert!(r.status.success(), "{stderr}");
        assert!(
            !stderr.lines().any(|l| l.contains("error")),
            "stderr of a clean run:\n{stderr}"
        );
        let stdout = String::from_utf8_lossy(&r.stdout);
        assert!(stdout.contains("wrote     lightprop.png"), "{stdout}");
        let img = image::open(&out).unwrap();
        let (w, h) = size.split_once('x').unwrap();
        assert_eq!(
            (img.width(), img.height()),
            (w.parse().unwrap(), h.parse().unwrap())
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// `compare` scores two PNGs (display values) as shown, with a warning that they are not
/// radiance, and a PNG against an EXR by tonemapping the EXR as the default pipelines' Resolve
/// does (ACES, exposure 0): the same render as .png and .exr then agree to 8-bit rounding.
#[test]
fn compare_scores_pngs_as_displayed_also_against_an_exr() {
    if gpu().is_none() {
        return;
    }
    let _g = gpu_lock();
    let dir = std::env::temp_dir().join(format!("lightprop-cli-compare-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for file in ["a.png", "b.png", "a.exr"] {
        let r = lightprop()
            .args(["render", "--size", "32x32", "--force", "-o"])
            .arg(dir.join(file))
            .output()
            .unwrap();
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    }
    let compare = |a: &str, b: &str, extra: &[&str]| {
        let r = lightprop()
            .arg("compare")
            .arg(dir.join(a))
            .arg(dir.join(b))
            .args(extra)
            .output()
            .unwrap();
        let (stdout, stderr) = (
            String::from_utf8_lossy(&r.stdout).into_owned(),
            String::from_utf8_lossy(&r.stderr).into_owned(),
        );
        assert!(r.status.success(), "{stderr}");
        let flip: f64 = stdout
            .lines()
            .find_map(|l| l.strip_prefix("FLIP:"))
            .and_then(|v| v.trim().parse().ok())
            .unwrap_or_else(|| panic!("{stdout}"));
        (stdout, stderr, flip)
    };
    let (stdout, stderr, flip) = compare("a.png", "b.png", &[]);
    assert!(
        stderr.contains("warning:") && stderr.contains("not radiance"),
        "{stderr}"
    );
    // The same render twice: identical pixels.
    assert!(stdout.contains("RMSE:   0.000000"), "{stdout}");
    assert_eq!(flip, 0.0);
    let (_, stderr, flip) = compare("a.png", "a.exr", &[]);
    assert!(
        stderr.contains("not radiance") && stderr.contains("--tonemap aces --exposure 0"),
        "{stderr}"
    );
    assert!(flip < 0.01, "PNG against its own EXR: FLIP {flip}");
    // A display transform other than the render's shows the EXR differently.
    let (_, _, other) = compare("a.png", "a.exr", &["--exposure", "2"]);
    assert!(
        other > flip + 0.01,
        "exposure +2: FLIP {other} against {flip}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// `render` and `reference` share one default size, so their default outputs compare.
#[test]
fn render_and_reference_default_to_the_same_size() {
    let size = |cmd: &str| -> String {
        let r = lightprop().args([cmd, "--help"]).output().unwrap();
        let help = String::from_utf8_lossy(&r.stdout).into_owned();
        let at = help.find("--size").unwrap_or_else(|| panic!("{help}"));
        let rest = &help[at..];
        let d = rest.find("[default: ").unwrap_or_else(|| panic!("{rest}"));
        rest[d + 10..].split(']').next().unwrap().to_owned()
    };
    assert_eq!(size("render"), size("reference"));
    assert_eq!(size("render"), "512x512");
}

#[test]
fn a_closed_pipe_ends_output_quietly() {
    // `lightprop plan SCENE | head -1` where head has gone before plan prints: the read end
    // closes at once, so every write of the child meets a closed pipe.
    let mut child = Command::new(env!("CARGO_BIN_EXE_lightprop"))
        .arg("plan")
        .arg(root().join("scenes/mixed_default.ron"))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert!(!err.contains("Broken pipe"), "{err}");
    // Ended by SIGPIPE, as the shell's tools are (no exit code).
    assert_eq!(out.status.code(), None, "{:?}: {err}", out.status);
}
