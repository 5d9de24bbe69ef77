//! Faults a render must survive as errors: an image that would hold NaN or Inf is refused and
//! the node that first wrote one is named; a device lost mid-session gives an error, not a
//! panic.

use crate::harness::{gpu, gpu_lock, pipeline, scene};
use lightprop::gpu::{AdapterChoice, GpuContext};
use lightprop::{RenderOptions, Renderer, RendererError};

/// The default scene with two lights at the same place whose powers, summed into one sweep,
/// overflow f32: the eye buffer is the first to hold infinities.
fn overflowing_scene() -> lightprop::scene::Scene {
    let light = "Directional(direction: (-0.35, -1.0, -0.3), irradiance: (3e38, 3e38, 3e38))";
    let text = lightprop::scene::DEFAULT_SCENE_RON.replace(
        "lights: [Directional(direction: (-0.35, -1.0, -0.3), irradiance: (5.0, 4.8, 4.4))]",
        &format!("lights: [{light}, {light}]"),
    );
    assert_ne!(text, lightprop::scene::DEFAULT_SCENE_RON);
    scene(&text)
}

#[test]
fn an_image_with_nan_or_inf_is_refused_and_names_the_node() {
    let Some(g) = gpu() else { return };
    let _lock = gpu_lock();
    let p = pipeline("mixed_hard.ron", "Count(32)");
    let mut r = Renderer::new(
        g,
        overflowing_scene(),
        &p,
        RenderOptions {
            size: (32, 24),
            ..RenderOptions::default()
        },
    )
    .unwrap();
    let e = r.render(g).unwrap_err();
    assert!(matches!(e, RendererError::NonFinite { .. }), "{e}");
    let m = e.to_string();
    assert!(
        m.contains("NaN or infinite") && m.contains("node `eye`"),
        "{m}"
    );
    // The renderer goes on: a sane light renders again.
    let sane = scene(lightprop::scene::DEFAULT_SCENE_RON);
    r.set_lights(sane.lights.clone()).unwrap();
    let out = r.render(g).unwrap();
    assert!(out.hdr.data.iter().flatten().all(|v| v.is_finite()));
}

#[test]
fn the_cli_writes_no_image_when_it_would_hold_inf() {
    let Some(_) = gpu() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let text = lightprop::scene::DEFAULT_SCENE_RON.replace(
        "irradiance: (5.0, 4.8, 4.4))]",
        "irradiance: (3e38, 3e38, 3e38)), Directional(direction: (-0.35, -1.0, -0.3), irradiance: (3e38, 3e38, 3e38))]",
    );
    std::fs::write(tmp.path().join("s.ron"), text).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_lightprop"))
        .args(["render", "s.ron", "--size", "32x24", "-o", "x.exr"])
        .current_dir(tmp.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("NaN or infinite") && !err.contains("panicked"),
        "{err}"
    );
    assert!(!tmp.path().join("x.exr").exists());
}

#[test]
fn a_lost_device_is_an_error_not_a_panic() {
    let Some(_) = gpu() else { return };
    let _lock = gpu_lock();
    // A device of its own, destroyed under the renderer.
    let g = GpuContext::new(&AdapterChoice::Auto).unwrap();
    let p = pipeline("mixed_hard.ron", "Count(16)");
    let mut r = Renderer::new(
        &g,
        scene(lightprop::scene::DEFAULT_SCENE_RON),
        &p,
        RenderOptions {
            size: (16, 16),
            ..RenderOptions::default()
        },
    )
    .unwrap();
    r.render(&g).unwrap();
    g.device.destroy();
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| r.render(&g)));
    match result {
        Ok(Err(e)) => {
            assert!(matches!(e, RendererError::DeviceLost { .. }), "{e}");
            assert!(e.to_string().contains("was lost"), "{e}");
        }
        Ok(Ok(_)) => panic!("a destroyed device rendered a frame"),
        Err(_) => panic!("a destroyed device made the render panic"),
    }
}
