//! Image tests: the scenes in scenes/ rendered small and compared with committed images.
//! `tests/data/golden/manifest.ron` records every image: the adapter it was blessed on, the
//! commit, the reason, its FLIP against the previous image and against the reference. On the
//! blessing adapter a render must equal its image byte for byte (identical code gives
//! identical images there); on another adapter it must lie within [`CROSS_ADAPTER_FLIP`]. On
//! failure `<name>-actual.png` and `<name>-difference.png` are written to
//! target/test-artifacts/.
//!
//! `LIGHTPROP_BLESS=1 LIGHTPROP_BLESS_REASON="why" cargo test --release --test integration
//! images::` rewrites the images and their records (`cargo xtask bless "why"`); blessing
//! without a reason is refused.
use crate::harness::{gpu, gpu_lock, pipeline, render, root};
use lightprop::metrics::{HdrImage, Tonemap, compare};
use lightprop::scene::Scene;
use lightprop_reference::{Mode, ReferenceCache, RenderSettings};
use serde::{Deserialize, Serialize};

/// FLIP mean allowed between a render and its image on an adapter other than the one that
/// blessed it. Measured across adapters: the default scene on GL llvmpipe against Vulkan
/// lavapipe, 0.015 (`cli::default_scene_renders_on_gl_and_agrees_with_vulkan`).
const CROSS_ADAPTER_FLIP: f64 = 0.02;
/// Samples per pixel of the reference a blessing compares with.
const BLESS_SPP: u32 = 256;

/// One committed image's record.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct Golden {
    image: String,
    scene: String,
    pipeline: String,
    /// `GpuContext::describe` of the adapter that rendered it.
    adapter: String,
    commit: String,
    reason: String,
    /// FLIP mean against the image it replaced, if any.
    flip_previous: Option<f64>,
    /// FLIP mean (ACES) of the render's HDR against the reference's, and the reference used.
    flip_reference: f64,
    /// The same for the image it replaced (from that image's record), so that each blessing
    /// says whether the change moved the image toward the reference or away from it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    flip_reference_previous: Option<f64>,
    reference: String,
}

fn manifest_path() -> std::path::PathBuf {
    root().join("tests/data/golden/manifest.ron")
}

fn manifest() -> Vec<Golden> {
    let path = manifest_path();
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    ron::from_str(&text).unwrap_or_else(|e| panic!("{}:{e}", path.display()))
}

/// Single scattering's truth for the single-scattering pipelines, full transport otherwise.
fn truth_mode(pipeline_file: &str) -> Mode {
    if ["multiple", "forward", "octaves"]
        .iter()
        .any(|m| pipeline_file.contains(m))
    {
        Mode::Multiple
    } else {
        Mode::Single
    }
}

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
        scene.clone(),
        &pipeline(pipeline_file, "VoxelSpacing(1.0)"),
        (128, 128),
    );
    let actual = image::DynamicImage::ImageRgba8(out.display).to_rgb8();
    let golden_path = root().join("tests/data/golden").join(format!("{name}.png"));
    if std::env::var("LIGHTPROP_BLESS").is_ok_and(|v| v == "1") {
        bless(
            name,
            scene_file,
            pipeline_file,
            &scene,
            &out.hdr,
            &actual,
            gpu.describe(),
        );
        return;
    }
    let record = manifest()
        .into_iter()
        .find(|g| g.image == name)
        .unwrap_or_else(|| {
            panic!("{name}: no record in tests/data/golden/manifest.ron; bless it with a reason")
        });
    assert_eq!(
        (record.scene.as_str(), record.pipeline.as_str()),
        (scene_file, pipeline_file),
        "{name}: the record names another scene or pipeline"
    );
    let golden = image::open(&golden_path)
        .unwrap_or_else(|e| panic!("{}: {e}; bless it with a reason", golden_path.display()))
        .to_rgb8();
    let result = lightprop::metrics::flip(&actual, &golden).unwrap_or_else(|e| panic!("{e}"));
    let same_adapter = record.adapter == gpu.describe();
    let ok = if same_adapter {
        actual.as_raw() == golden.as_raw()
    } else {
        result.mean <= CROSS_ADAPTER_FLIP
    };
    println!(
        "{name}: FLIP mean {:.5} against the image blessed on {}{}",
        result.mean,
        record.adapter,
        if same_adapter {
            " (this adapter: must be identical)"
        } else {
            ""
        }
    );
    if !ok {
        let dir = root().join("target/test-artifacts");
        std::fs::create_dir_all(&dir).unwrap();
        actual.save(dir.join(format!("{name}-actual.png"))).unwrap();
        result
            .error_map
            .save(dir.join(format!("{name}-difference.png")))
            .unwrap();
        panic!(
            "{name}: FLIP mean {:.5} against its image ({}); see {}/{name}-actual.png and \
             -difference.png. If the change is meant, bless it with a reason: \
             LIGHTPROP_BLESS=1 LIGHTPROP_BLESS_REASON=\"...\"",
            result.mean,
            if same_adapter {
                "identical required on the blessing adapter".to_owned()
            } else {
                format!("at most {CROSS_ADAPTER_FLIP} across adapters")
            },
            dir.display()
        );
    }
}

/// Writes the image and its record: the FLIP against the image it replaces and against the
/// reference, the adapter, the commit and the reason. Refused without a reason.
fn bless(
    name: &str,
    scene_file: &str,
    pipeline_file: &str,
    scene: &Scene,
    hdr: &HdrImage,
    actual: &image::RgbImage,
    adapter: String,
) {
    let reason = std::env::var("LIGHTPROP_BLESS_REASON").unwrap_or_default();
    assert!(
        !reason.trim().is_empty(),
        "blessing {name} needs a reason: LIGHTPROP_BLESS_REASON=\"what changed and why\""
    );
    let golden_path = root().join("tests/data/golden").join(format!("{name}.png"));
    let old = image::open(&golden_path).ok().map(|o| o.to_rgb8());
    let mut all: Vec<Golden> = if manifest_path().exists() {
        manifest()
    } else {
        Vec::new()
    };
    let previous = all.iter().find(|g| g.image == name).cloned();
    // An image this adapter reproduces exactly keeps its record: a blessing records changes.
    if let (Some(old), Some(p)) = (&old, &previous)
        && old == actual
        && p.adapter == adapter
        && p.pipeline == pipeline_file
        && p.scene == scene_file
    {
        return;
    }
    let flip_previous = old.as_ref().map(|old| {
        lightprop::metrics::flip(actual, old)
            .unwrap_or_else(|e| panic!("{e}"))
            .mean
    });
    let mode = truth_mode(pipeline_file);
    let settings = RenderSettings {
        width: hdr.width,
        height: hdr.height,
        mode,
        spp: BLESS_SPP,
        ..RenderSettings::default()
    };
    let truth = ReferenceCache::new(root().join("target/lightprop-cache/reference"))
        .get_or_render(scene, &settings, None)
        .unwrap_or_else(|e| panic!("reference: {e}"))
        .image;
    let flip_reference = compare(hdr, &truth, Tonemap::Aces, 0.0).unwrap().flip_mean;
    let commit = std::process::Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .current_dir(root())
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map_or("unknown".to_owned(), |o| {
            String::from_utf8_lossy(&o.stdout).trim().to_owned()
        });
    std::fs::create_dir_all(golden_path.parent().unwrap()).unwrap();
    actual.save(&golden_path).unwrap();
    all.retain(|g| g.image != name);
    all.push(Golden {
        image: name.to_owned(),
        scene: scene_file.to_owned(),
        pipeline: pipeline_file.to_owned(),
        adapter,
        commit,
        reason,
        flip_previous,
        flip_reference,
        flip_reference_previous: previous.map(|p| p.flip_reference),
        reference: format!("{mode:?} {BLESS_SPP} spp"),
    });
    all.sort_by(|a, b| a.image.cmp(&b.image));
    let text = ron::ser::to_string_pretty(&all, ron::ser::PrettyConfig::default()).unwrap();
    std::fs::write(
        manifest_path(),
        format!(
            "// Written by blessing (tests/integration/images.rs); edit by blessing only.\n{text}\n"
        ),
    )
    .unwrap();
}

#[test]
fn every_golden_image_has_a_record() {
    let records = manifest();
    let dir = root().join("tests/data/golden");
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "png") {
            let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
            let record = records
                .iter()
                .find(|g| g.image == stem)
                .unwrap_or_else(|| panic!("{}: no record in manifest.ron", path.display()));
            assert!(!record.reason.trim().is_empty(), "{stem}: no reason");
            assert!(record.flip_reference.is_finite(), "{stem}");
        }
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
