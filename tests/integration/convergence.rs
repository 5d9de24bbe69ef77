//! The GPU slicer converges to the reference path tracer: single scattering, hard shadows, on an
//! analytic medium, clouds and smoke. As slice count and light-buffer size rise, FLIP mean and
//! RMSE fall, and at the highest setting FLIP mean is at most 0.05.
use crate::harness::{gpu, gpu_lock, render, root};
use lightprop::PipelineFile;
use lightprop::metrics::{MetricReport, Tonemap, compare};
use lightprop::scene::{Light, Scene};
use lightprop_reference::{Mode, ReferenceCache, RenderSettings};

const SIZE: (u32, u32) = (96, 96);
/// Reference samples per pixel. Its own RMSE (from a second seed) is printed, must stay below
/// half the coarsest setting's error, and is subtracted in quadrature from the measured RMSE.
const REFERENCE_SPP: u32 = 1024;
/// (voxel-spacing multiple, light-buffer scale) from coarse to fine.
const SETTINGS: [(f32, f32); 3] = [(8.0, 0.25), (2.0, 0.5), (0.5, 1.0)];

fn pipeline(spacing: f32, light_scale: f32) -> PipelineFile {
    let text = std::fs::read_to_string(root().join("pipelines/volume_hard.ron")).unwrap();
    let text = text
        .replace("VoxelSpacing(1.0)", &format!("VoxelSpacing({spacing})"))
        .replace(
            "light_buffer: (scale: 1.0,",
            &format!("light_buffer: (scale: {light_scale},"),
        );
    PipelineFile::parse("volume_hard.ron (convergence)", &text).unwrap_or_else(|e| panic!("{e}"))
}

fn reference_image(scene: &Scene, name: &str, seed: u64) -> (lightprop::metrics::HdrImage, f32) {
    let settings = RenderSettings {
        width: SIZE.0,
        height: SIZE.1,
        mode: Mode::Single,
        spp: REFERENCE_SPP,
        seed,
        ..RenderSettings::default()
    };
    let cache = ReferenceCache::new(root().join("target/lightprop-cache/reference"));
    let r = cache
        .get_or_render(scene, &settings, None)
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    (r.image, r.entry.mean_rel_std_error)
}

struct Row {
    setting: String,
    gpu_ms: f64,
    metrics: MetricReport,
}

fn converge(name: &str, scene: Scene) -> Vec<Row> {
    let Some(gpu) = gpu() else { return Vec::new() };
    let (reference, ref_err) = reference_image(&scene, name, 1);
    // The reference's own RMSE, from a second independent render: rmse(a, b) / sqrt(2).
    let (second, _) = reference_image(&scene, name, 2);
    let ref_rmse =
        lightprop::metrics::rmse(&reference, &second).unwrap() / std::f64::consts::SQRT_2;
    let mut rows = Vec::new();
    for (spacing, light_scale) in SETTINGS {
        let _g = gpu_lock();
        let (_, out) = render(gpu, scene.clone(), &pipeline(spacing, light_scale), SIZE);
        let gpu_ms: f64 = out.report.timings.iter().map(|t| t.gpu_ms).sum();
        let metrics = compare(&out.hdr, &reference, Tonemap::Aces, 0.0).unwrap();
        rows.push(Row {
            setting: format!("{} slices, light x{light_scale}", out.plan.count),
            gpu_ms,
            metrics,
        });
    }
    println!(
        "{name}: reference {REFERENCE_SPP} spp, mean relative standard error {ref_err:.4}, own RMSE {ref_rmse:.5}"
    );
    // The GPU image is deterministic and the reference's noise independent of it, so
    // rmse^2 - ref_rmse^2 estimates the GPU's own squared error.
    let corrected = |rmse: f64| (rmse * rmse - ref_rmse * ref_rmse).max(0.0).sqrt();
    println!(
        "{name}: {:<28} {:>10} {:>8} {:>8} {:>14}",
        "setting", "GPU ms", "FLIP", "RMSE", "RMSE-noise"
    );
    for r in &rows {
        println!(
            "{name}: {:<28} {:>10.1} {:>8.4} {:>8.4} {:>14.4}",
            r.setting,
            r.gpu_ms,
            r.metrics.flip_mean,
            r.metrics.rmse,
            corrected(r.metrics.rmse)
        );
    }
    let (first, last) = (&rows[0].metrics, &rows[rows.len() - 1].metrics);
    assert!(
        last.flip_mean < first.flip_mean,
        "{name}: FLIP does not fall with finer settings"
    );
    assert!(
        last.rmse < first.rmse,
        "{name}: RMSE does not fall with finer settings"
    );
    assert!(
        ref_rmse < 0.5 * first.rmse,
        "{name}: reference noise (RMSE {ref_rmse:.5}) is not well below the coarse setting's error {:.5}",
        first.rmse
    );
    assert!(
        corrected(last.rmse) < corrected(first.rmse),
        "{name}: noise-corrected RMSE does not fall"
    );
    assert!(
        last.flip_mean <= 0.05,
        "{name}: FLIP mean {:.4} at the finest setting exceeds 0.05",
        last.flip_mean
    );
    rows
}

#[test]
fn analytic_medium_converges_to_the_reference() {
    let scene = Scene::load(&root().join("scenes/analytic.ron")).unwrap();
    converge("analytic", scene);
}

#[test]
fn clouds_converge_to_the_reference() {
    converge(
        "clouds",
        Scene::load(&root().join("scenes/clouds_backlit.ron")).unwrap(),
    );
}

#[test]
fn smoke_converges_to_the_reference() {
    let mut scene = Scene::load(&root().join("scenes/smoke.ron")).unwrap();
    // Hard shadows from a point light, as the convergence contract states.
    scene.lights = vec![Light::Point {
        position: glam::Vec3::new(-3.0, 2.4, 1.5),
        intensity: glam::Vec3::new(40.0, 36.0, 30.0),
        falloff: true,
    }];
    converge("smoke", scene);
}
