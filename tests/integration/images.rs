//! Image tests: the scenes in scenes/ rendered small, compared with committed images by FLIP.
//! On failure `<name>-actual.png` and `<name>-difference.png` are written next to the test
//! artifacts (target/test-artifacts/). `LIGHTPROP_BLESS=1` rewrites the committed images.
use crate::harness::{gpu, gpu_lock, pipeline, render, root};
use lightprop::scene::Scene;

/// FLIP mean allowed between a render and its committed image (0 = identical, 1 = opposite).
const FLIP_THRESHOLD: f64 = 0.03;

fn check(scene_file: &str, name: &str) {
    check_with(scene_file, name, "volume_hard.ron");
}

fn check_with(scene_file: &str, name: &str, pipeline_file: &str) {
    let Some(gpu) = gpu() else { return };
    let _g = gpu_lock();
    let scene =
        Scene::load(&root().join("scenes").join(scene_file)).unwrap_or_else(|e| panic!("{e}"));
    let (_, out) = render(
        gpu,
        scene,
        &pipeline(pipeline_file, "VoxelSpacing(1.0)"),
        (128, 128),
    );
    let actual = image::DynamicImage::ImageRgba8(out.display).to_rgb8();
    let golden_path = root().join("tests/data/golden").join(format!("{name}.png"));
    if std::env::var("LIGHTPROP_BLESS").is_ok_and(|v| v == "1") {
        std::fs::create_dir_all(golden_path.parent().unwrap()).unwrap();
        actual.save(&golden_path).unwrap();
        return;
    }
    let golden = image::open(&golden_path)
        .unwrap_or_else(|e| {
            panic!(
                "{}: {e}; run with LIGHTPROP_BLESS=1 to create it",
                golden_path.display()
            )
        })
        .to_rgb8();
    let result = lightprop::metrics::flip(&actual, &golden).unwrap_or_else(|e| panic!("{e}"));
    println!("{name}: FLIP mean {:.5}", result.mean);
    if result.mean > FLIP_THRESHOLD {
        let dir = root().join("target/test-artifacts");
        std::fs::create_dir_all(&dir).unwrap();
        actual.save(dir.join(format!("{name}-actual.png"))).unwrap();
        result
            .error_map
            .save(dir.join(format!("{name}-difference.png")))
            .unwrap();
        panic!(
            "{name}: FLIP mean {:.4} exceeds {FLIP_THRESHOLD}; see {}/{name}-actual.png and -difference.png",
            result.mean,
            dir.display()
        );
    }
}

#[test]
fn clouds_backlit_image() {
    check("clouds_backlit.ron", "clouds_backlit");
}

#[test]
fn smoke_image() {
    check("smoke.ron", "smoke");
}

#[test]
fn analytic_image() {
    check("analytic.ron", "analytic");
}

#[test]
fn mixed_default_image() {
    check_with("mixed_default.ron", "mixed_default", "mixed_hard.ron");
}

#[test]
fn bunny_in_a_translucent_cube_image() {
    check_with("fig12_bunny_cube.ron", "fig12_bunny_cube", "mixed_hard.ron");
}

#[test]
fn clouds_backlit_forward_scattering_image() {
    check_with(
        "clouds_backlit.ron",
        "clouds_backlit_forward",
        "volume_forward.ron",
    );
}

#[test]
fn clouds_backlit_forward_and_back_scattering_image() {
    check_with(
        "clouds_backlit.ron",
        "clouds_backlit_multiple",
        "volume_multiple.ron",
    );
}

#[test]
fn clouds_backlit_octaves_image() {
    check_with(
        "clouds_backlit.ron",
        "clouds_backlit_octaves",
        "volume_octaves.ron",
    );
}

#[test]
fn airplane_in_clouds_multiple_scattering_image() {
    check_with(
        "fig14_airplane.ron",
        "fig14_airplane_multiple",
        "mixed_multiple.ron",
    );
}

#[test]
fn mushrooms_under_an_area_light_image() {
    check_with(
        "fig19_mushrooms_soft.ron",
        "fig19_mushrooms_soft",
        "mixed_soft.ron",
    );
}

#[test]
fn three_lights_image() {
    check_with("three_lights.ron", "three_lights_soft", "mixed_soft.ron");
}
