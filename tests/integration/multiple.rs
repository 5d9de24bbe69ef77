//! Multiple scattering (crates/scatter's `Scattering` and `ScatterPropagate`): energy, the
//! albedo-0 limit, slice-count convergence, finite values at the extremes, and each model
//! against the path tracer's full transport (`reference --mode multiple`).
use crate::harness::{gpu, gpu_lock, root, scene};
use crate::targets;
use lightprop::gpu::GpuContext;
use lightprop::metrics::{HdrImage, Tonemap, compare};
use lightprop::scene::Scene;
use lightprop::{PipelineFile, RenderOptions, RenderOutput, Renderer};
use lightprop_reference::{Mode, ReferenceCache, RenderSettings};

/// The pipelines with a scattering model, and the single-scattering one they extend.
const VOLUME_MODELS: [&str; 3] = ["volume_forward", "volume_multiple", "volume_octaves"];

/// `pipelines/<name>.ron` with its slice spacing replaced by `spacing` (e.g. `Count(64)`).
fn pipeline(name: &str, spacing: &str) -> PipelineFile {
    let file = format!("{name}.ron");
    let text = std::fs::read_to_string(root().join("pipelines").join(&file))
        .expect("pipeline file")
        .replace("VoxelSpacing(1.0)", spacing);
    PipelineFile::parse(&file, &text).unwrap_or_else(|e| panic!("{e}"))
}

/// The single-scattering pipeline `name` with the eye composite the scattering pipelines use
/// (`in_slab: false`, see their files), so that a comparison isolates the scattering model.
fn single_like_scattering(name: &str, spacing: &str) -> PipelineFile {
    let file = format!("{name}.ron");
    let text = std::fs::read_to_string(root().join("pipelines").join(&file))
        .expect("pipeline file")
        .replace("VoxelSpacing(1.0)", spacing);
    let eye = "EyeComposite()";
    assert!(text.contains(eye), "{file} has no plain EyeComposite");
    PipelineFile::parse(&file, &text.replace(eye, "EyeComposite(in_slab: false)"))
        .unwrap_or_else(|e| panic!("{e}"))
}

/// Renders keeping the final light, scattered and back channels for readback.
fn render(
    gpu: &GpuContext,
    scene: Scene,
    p: &PipelineFile,
    size: (u32, u32),
) -> (Renderer, RenderOutput) {
    let mut r = Renderer::new(
        gpu,
        scene,
        p,
        RenderOptions {
            size,
            strict: false,
            keep_alive: vec![
                "light_next".into(),
                "scatter_next".into(),
                "back_next".into(),
            ],
            volume_bricks: Default::default(),
        },
    )
    .unwrap_or_else(|e| panic!("{}: {e}", p.spec.name));
    let out = r
        .render(gpu)
        .unwrap_or_else(|e| panic!("{}: {e}", p.spec.name));
    (r, out)
}

/// A resource's texels (RGBA f32) and its size, taken from the data length and the light
/// buffer's aspect ratio.
fn channel(r: &Renderer, gpu: &GpuContext, name: &str, scale: f32) -> (Vec<f32>, (u32, u32)) {
    let (w, h) = r.light_size();
    let size = (
        ((w as f32 * scale).round() as u32).max(1),
        ((h as f32 * scale).round() as u32).max(1),
    );
    let data = r.read(name, gpu).unwrap_or_else(|e| panic!("{name}: {e}"));
    assert_eq!(
        data.len(),
        (4 * size.0 * size.1) as usize,
        "{name}: unexpected size"
    );
    (data, size)
}

/// The red channel of texel (x, y) of an RGBA image `size` wide, sampled at the light-buffer
/// coordinate uv.
fn red_at(data: &[f32], size: (u32, u32), u: f32, v: f32) -> f32 {
    let x = ((u * size.0 as f32) as u32).min(size.0 - 1);
    let y = ((v * size.1 as f32) as u32).min(size.1 - 1);
    data[(4 * (y * size.0 + x)) as usize]
}

/// A slab of albedo `albedo`, optical thickness `tau` top to bottom, lit straight down by a
/// unit directional light and seen from above (the light buffer is then a plan view).
fn slab(albedo: f32, tau: f32, g: f32) -> Scene {
    scene(&format!(
        r#"Scene(
    camera: Orthographic(eye: (0.0, 5.0, 0.0), target: (0.0, 0.25, 0.0), up: (0.0, 0.0, 1.0), height: 5.0),
    lights: [Directional(direction: (0.0, -1.0, 0.0), irradiance: (1.0, 1.0, 1.0))],
    volumes: [Volume(bounds: (min: (-2.0, 0.0, -2.0), max: (2.0, 0.5, 2.0)),
        data: Procedural((kind: Homogeneous, resolution: (8, 8, 8))),
        transfer: (extinction: [(0.0, 1.0), (1.0, 1.0)], albedo: [(0.0, ({albedo}, {albedo}, {albedo}))], density_scale: {sigma}))],
    phase_g: {g},
)"#,
        sigma = tau / 0.5
    ))
}

#[test]
fn light_in_the_buffers_never_exceeds_the_incident_flux() {
    let Some(gpu) = gpu() else { return };
    let _g = gpu_lock();
    // Albedo 1: nothing is absorbed, so only the model's bookkeeping can create light.
    for tau in [0.5f32, 2.0, 8.0] {
        for name in ["volume_forward", "volume_multiple"] {
            let (r, out) = render(
                gpu,
                slab(1.0, tau, 0.5),
                &pipeline(name, "Count(64)"),
                (64, 64),
            );
            let (light, lsize) = channel(&r, gpu, "light_next", 1.0);
            let (scattered, ssize) = channel(&r, gpu, "scatter_next", 0.5);
            let (back, _) = channel(&r, gpu, "back_next", 0.5);
            // The middle of the slab, away from its sides (light leaves there sideways).
            let uv = out
                .plan
                .light_frame
                .uv_of(out.plan.axis, glam::Vec3::new(0.0, 0.0, 0.0));
            let (mut worst, mut mean_t, mut mean_s, mut n) = (0.0f32, 0.0f32, 0.0f32, 0.0f32);
            for dy in -4..=4 {
                for dx in -4..=4 {
                    let (u, v) = (uv.x + dx as f32 * 0.01, uv.y + dy as f32 * 0.01);
                    let t = red_at(&light, lsize, u, v);
                    let s = red_at(&scattered, ssize, u, v);
                    let b = red_at(&back, ssize, u, v);
                    assert!(t.is_finite() && s.is_finite() && b.is_finite());
                    worst = worst.max(t + s + b);
                    mean_t += t;
                    mean_s += s;
                    n += 1.0;
                }
            }
            let (mean_t, mean_s) = (mean_t / n, mean_s / n);
            println!(
                "{name} tau {tau}: direct {mean_t:.4} (exp(-tau) = {:.4}), scattered {mean_s:.4}, most in the buffers {worst:.4}",
                (-tau).exp()
            );
            assert!(
                worst <= 1.01,
                "{name}, tau {tau}: the buffers hold {worst:.4} of the incident flux (limit 1.01)"
            );
            assert!(
                (mean_t - (-tau).exp()).abs() < 0.01 + 0.02 * (-tau).exp(),
                "{name}, tau {tau}: direct light {mean_t} is not exp(-tau)"
            );
            // The model keeps light the single-scattering buffer loses.
            assert!(
                mean_s > 0.05 * (1.0 - (-tau).exp()),
                "{name}, tau {tau}: scattered channel holds only {mean_s}"
            );
        }
    }
}

/// The single-scattering pipeline `single` with the eye composite `model`'s file uses
/// (in-slab attenuation on or off), so that a comparison isolates the scattering model.
fn single_for(single: &str, model: &str, spacing: &str) -> PipelineFile {
    let text = std::fs::read_to_string(root().join("pipelines").join(format!("{model}.ron")))
        .expect("pipeline file");
    if text.contains("in_slab: false") {
        single_like_scattering(single, spacing)
    } else {
        pipeline(single, spacing)
    }
}

#[test]
fn at_albedo_zero_every_model_equals_single_scattering() {
    let Some(gpu) = gpu() else { return };
    let _g = gpu_lock();
    let dark = |text: &str| scene(&text.replace("(0.95, 0.95, 0.95)", "(0.0, 0.0, 0.0)"));
    let volume = dark(&cloud_text(8.0));
    for name in VOLUME_MODELS {
        let (_, single) = render(
            gpu,
            volume.clone(),
            &single_for("volume_hard", name, "Count(48)"),
            (48, 48),
        );
        let (_, out) = render(gpu, volume.clone(), &pipeline(name, "Count(48)"), (48, 48));
        assert_eq!(
            out.hdr.data, single.hdr.data,
            "{name} differs from single scattering at albedo 0"
        );
    }
    // Mixed: surfaces under the medium receive direct light only.
    let mixed = dark(MIXED);
    let (_, single) = render(
        gpu,
        mixed.clone(),
        &single_for("mixed_hard", "mixed_multiple", "Count(48)"),
        (48, 48),
    );
    let (_, out) = render(
        gpu,
        mixed,
        &pipeline("mixed_multiple", "Count(48)"),
        (48, 48),
    );
    assert_eq!(
        out.hdr.data, single.hdr.data,
        "mixed_multiple differs from mixed_hard at albedo 0"
    );
}

#[test]
fn scattered_light_converges_with_slice_count() {
    let Some(gpu) = gpu() else { return };
    let _g = gpu_lock();
    let size = (64, 64);
    for name in ["volume_forward", "volume_multiple"] {
        // The scattered light's share of the image: the model's render less single scattering's
        // at the same slices.
        let contribution = |slices: u32| -> Vec<f32> {
            let spacing = format!("Count({slices})");
            let (_, model) = render(gpu, cloud(8.0), &pipeline(name, &spacing), size);
            let (_, single) = render(gpu, cloud(8.0), &pipeline("volume_hard", &spacing), size);
            let flat = |img: &HdrImage| img.data.iter().flatten().copied().collect::<Vec<f32>>();
            flat(&model.hdr)
                .iter()
                .zip(flat(&single.hdr))
                .map(|(a, b)| a - b)
                .collect()
        };
        let [c64, c128, c256] = [64, 128, 256].map(contribution);
        let norm = |a: &[f32]| a.iter().map(|v| v.abs() as f64).sum::<f64>();
        let diff = |a: &[f32], b: &[f32]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs() as f64)
                .sum::<f64>()
                / norm(b)
        };
        let (d64, d128) = (diff(&c64, &c256), diff(&c128, &c256));
        let total = norm(&c256) / norm(&scene_total(gpu, size));
        println!(
            "{name}: scattered light is {:.1}% of the image; relative L1 change to 256 slices: 64 slices {d64:.4}, 128 slices {d128:.4}",
            100.0 * total
        );
        assert!(
            total > 0.02,
            "{name}: the scattered light is only {total} of the image"
        );
        assert!(
            d128 < d64,
            "{name}: scattered light does not converge ({d64} then {d128})"
        );
        assert!(
            d128 < 0.05,
            "{name}: 128 and 256 slices differ by {d128:.4} (limit 0.05)"
        );
    }
}

/// The single-scattering image's L1 mass at 256 slices (the scale of the scattered share).
fn scene_total(gpu: &GpuContext, size: (u32, u32)) -> Vec<f32> {
    let out = render(
        gpu,
        cloud(8.0),
        &pipeline("volume_hard", "Count(256)"),
        size,
    )
    .1;
    out.hdr.data.iter().flatten().copied().collect()
}

#[test]
fn extremes_stay_finite() {
    let Some(gpu) = gpu() else { return };
    let _g = gpu_lock();
    for g in [-0.5f32, 0.0, 0.9] {
        for (albedo, tau) in [(1.0f32, 1e4f32), (1.0, 1.0), (0.5, 1e4)] {
            for name in VOLUME_MODELS {
                let (r, out) = render(
                    gpu,
                    slab(albedo, tau, g),
                    &pipeline(name, "Count(32)"),
                    (32, 32),
                );
                let bad = out
                    .hdr
                    .data
                    .iter()
                    .flatten()
                    .filter(|v| !v.is_finite())
                    .count();
                assert_eq!(
                    bad, 0,
                    "{name}, g {g}, albedo {albedo}, tau {tau}: {bad} NaN/Inf values"
                );
                if name != "volume_octaves" {
                    let (s, _) = channel(&r, gpu, "scatter_next", 0.5);
                    assert!(
                        s.iter().all(|v| v.is_finite()),
                        "{name}, g {g}: scattered channel"
                    );
                }
            }
        }
    }
}

/// A cloud of albedo 0.95 (g 0.6) lit from above and in front; `DENSITY` sets its optical
/// depth.
const CLOUD: &str = r#"Scene(
    camera: Perspective(eye: (0.0, 0.9, 3.4), target: (0.0, 0.0, 0.0), up: (0.0, 1.0, 0.0), fov_y_deg: 42.0),
    lights: [Directional(direction: (0.35, -1.0, -0.45), irradiance: (6.0, 6.0, 6.0))],
    volumes: [Volume(
        bounds: (min: (-1.0, -0.5, -0.7), max: (1.0, 0.5, 0.7)),
        data: Procedural((kind: Clouds(seed: 5, ellipsoids: 8, octaves: 4, disturbance: 0.5), resolution: (64, 32, 48))),
        transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, (0.95, 0.95, 0.95))], density_scale: DENSITY),
    )],
    phase_g: 0.6,
    background: (0.3, 0.4, 0.55),
)"#;

fn cloud_text(density: f32) -> String {
    CLOUD.replace("DENSITY", &format!("{density:.1}"))
}

fn cloud(density: f32) -> Scene {
    scene(&cloud_text(density))
}

/// The cloud over a floor with a torus between them.
const MIXED: &str = r#"Scene(
    camera: Perspective(eye: (0.0, 1.5, 3.6), target: (0.0, 0.2, 0.0), up: (0.0, 1.0, 0.0), fov_y_deg: 42.0),
    lights: [Directional(direction: (0.3, -1.0, -0.35), irradiance: (5.0, 5.0, 5.0))],
    volumes: [Volume(
        bounds: (min: (-1.0, 0.5, -0.7), max: (1.0, 1.3, 0.7)),
        data: Procedural((kind: Clouds(seed: 5, ellipsoids: 8, octaves: 4, disturbance: 0.5), resolution: (64, 32, 48))),
        transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, (0.95, 0.95, 0.95))], density_scale: 16.0),
    )],
    meshes: [
        Mesh(source: Plane(size: (4.0, 3.0)), material: (albedo: (0.7, 0.7, 0.7))),
        Mesh(source: Torus(major: 0.3, minor: 0.1), transform: (translate: (0.4, 0.25, 0.2), rotate_deg: (70.0, 0.0, 0.0)), material: (albedo: (0.8, 0.5, 0.3))),
    ],
    phase_g: 0.6,
    background: (0.2, 0.25, 0.3),
)"#;

/// The homogeneous slab of the issue: albedo 0.8, optical thickness 1.5, isotropic.
const SLAB: &str = r#"Scene(
    camera: Perspective(eye: (0.0, 1.6, 3.2), target: (0.0, 0.0, 0.0), up: (0.0, 1.0, 0.0), fov_y_deg: 42.0),
    lights: [Directional(direction: (0.3, -1.0, -0.2), irradiance: (5.0, 5.0, 5.0))],
    volumes: [Volume(
        bounds: (min: (-1.0, -0.25, -1.0), max: (1.0, 0.25, 1.0)),
        data: Procedural((kind: Homogeneous, resolution: (8, 8, 8))),
        transfer: (extinction: [(0.0, 3.0), (1.0, 3.0)], albedo: [(0.0, (0.8, 0.8, 0.8))], density_scale: 1.0),
    )],
    phase_g: 0.0,
    background: (0.2, 0.25, 0.3),
)"#;

const REF_SIZE: (u32, u32) = (96, 96);
const REF_SPP: u32 = 512;

fn reference(scene: &Scene, name: &str, seed: u64) -> HdrImage {
    reference_with(scene, name, seed, None)
}

/// Full transport, or with `Some(0)` surface bounces, the medium's multiple scattering with
/// surfaces lit by direct light only.
fn reference_with(scene: &Scene, name: &str, seed: u64, surface_bounces: Option<u32>) -> HdrImage {
    let settings = RenderSettings {
        width: REF_SIZE.0,
        height: REF_SIZE.1,
        mode: Mode::Multiple,
        spp: REF_SPP,
        seed,
        surface_bounces,
        ..RenderSettings::default()
    };
    let cache = ReferenceCache::new(root().join("target/lightprop-cache/reference"));
    cache
        .get_or_render(scene, &settings, None)
        .unwrap_or_else(|e| panic!("{name}: {e}"))
        .image
}

/// The largest optical depth any light ray crosses: from the single-scattering light buffer.
fn optical_depth(gpu: &GpuContext, scene: &Scene, single: &str) -> f32 {
    let (r, _) = render(
        gpu,
        scene.clone(),
        &pipeline(single, "VoxelSpacing(1.0)"),
        REF_SIZE,
    );
    let (light, _) = channel(&r, gpu, "light_next", 1.0);
    let least = light.chunks(4).map(|t| t[0]).fold(1.0f32, f32::min);
    -least.max(1e-30).ln()
}

#[test]
fn models_against_the_multiple_scattering_reference() {
    let Some(gpu) = gpu() else { return };
    let backlit = std::fs::read_to_string(root().join("scenes/clouds_backlit.ron")).unwrap();
    let cases: [(&str, String, bool); 5] = [
        ("cloud, density 8", cloud_text(8.0), false),
        ("cloud, density 32", cloud_text(32.0), false),
        ("clouds_backlit", backlit, false),
        ("slab", SLAB.to_owned(), false),
        ("cloud over meshes", MIXED.to_owned(), true),
    ];
    let mut table = Vec::new();
    for (name, text, mixed) in cases {
        let scene = scene(&text);
        let truth = reference(&scene, name, 1);
        let noise = compare(&reference(&scene, name, 2), &truth, Tonemap::Aces, 0.0)
            .unwrap()
            .flip_mean;
        let _g = gpu_lock();
        let (single, models): (&str, &[&str]) = if mixed {
            ("mixed_hard", &["mixed_multiple"])
        } else {
            ("volume_hard", &VOLUME_MODELS)
        };
        let depth = optical_depth(gpu, &scene, single);
        let flip = |p: &str| {
            let (_, out) = render(
                gpu,
                scene.clone(),
                &pipeline(p, "VoxelSpacing(1.0)"),
                REF_SIZE,
            );
            compare(&out.hdr, &truth, Tonemap::Aces, 0.0)
                .unwrap()
                .flip_mean
        };
        let base = flip(single);
        let rows: Vec<(&str, f64)> = models.iter().map(|&m| (m, flip(m))).collect();
        table.push((name, depth, noise, base, rows));
    }
    println!(
        "FLIP against `reference --mode multiple` ({REF_SPP} spp, {}x{}):",
        REF_SIZE.0, REF_SIZE.1
    );
    for (name, depth, noise, base, rows) in &table {
        let models: Vec<String> = rows.iter().map(|(m, f)| format!("{m} {f:.4}")).collect();
        println!(
            "  {name:<20} optical depth {depth:>6.1}, reference noise {noise:.4}: single {base:.4}; {}",
            models.join(", ")
        );
    }
    let mut held = std::collections::BTreeSet::new();
    for (name, _, noise, base, rows) in &table {
        assert!(
            *noise < 0.5 * base,
            "{name}: the reference's own noise (FLIP {noise:.4}) is not well below single scattering's error {base:.4}"
        );
        for (m, f) in rows {
            assert!(
                f < base,
                "{name}: {m} (FLIP {f:.4}) is no closer to full transport than single scattering ({base:.4})"
            );
        }
        let multiple = rows
            .iter()
            .find(|(m, _)| m.ends_with("_multiple"))
            .map(|r| r.1)
            .unwrap();
        // Forward + back scattering removes at least 40% of single scattering's error on the
        // front-lit clouds and 15% elsewhere (measured: 45-50% and 12-49%; see the table).
        let bound = if name.starts_with("cloud,") {
            0.6
        } else {
            0.85
        };
        assert!(
            multiple <= bound * base,
            "{name}: forward + back scattering FLIP {multiple:.4} is above {bound} x single's {base:.4}"
        );
        // What users need: half of single scattering's error gone, on every scene.
        let id = format!("multiple.halves_single_error.{name}");
        let ratio = multiple / base;
        targets::hold(&id, ratio <= 0.5, ratio, "at most 0.5 x single's FLIP");
        held.insert(id);
    }
    targets::all_held("multiple.halves_single_error.", &held);
}

/// Volume-only scenes on a black background under a tilted directional light, at albedo 0.9
/// to 0.99 and optical depth 1 to 30: the range where the scattering models must keep the
/// light's energy (issue: mean radiance within 5% of full transport).
fn energy_scene(albedo: f32, g: f32, density: f32, kind: &str) -> String {
    format!(
        r#"Scene(
    camera: Perspective(eye: (1.6, 1.4, 2.9), target: (0.0, 0.0, 0.0), up: (0.0, 1.0, 0.0), fov_y_deg: 45.0),
    lights: [Directional(direction: (-0.5, -1.0, 0.3), irradiance: (4.0, 4.0, 4.0))],
    volumes: [Volume(
        bounds: (min: (-1.0, -0.6, -0.8), max: (1.0, 0.6, 0.8)),
        data: Procedural((kind: {kind}, resolution: (48, 32, 40))),
        transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, ({albedo}, {albedo}, {albedo}))], density_scale: {density:.1}),
    )],
    phase_g: {g},
    ambient: (0.0, 0.0, 0.0),
    background: (0.0, 0.0, 0.0),
)"#
    )
}

/// volume_multiple.ron with the paper's cones in place of the energy-keeping streams.
fn paper_cones() -> PipelineFile {
    let text = std::fs::read_to_string(root().join("pipelines/volume_multiple.ron")).unwrap();
    let cones = text.replace("Cone(", "Cone(energy: Cones, ");
    assert_ne!(cones, text, "volume_multiple.ron has no Cone model");
    PipelineFile::parse("volume_multiple.ron", &cones).unwrap_or_else(|e| panic!("{e}"))
}

/// The image's mean radiance (mean of r, g and b over every pixel).
fn mean_radiance(image: &HdrImage) -> f64 {
    let n = image.data.len().max(1);
    image
        .data
        .iter()
        .map(|p| (p[0] + p[1] + p[2]) as f64 / 3.0)
        .sum::<f64>()
        / n as f64
}

#[test]
fn multiple_scattering_keeps_the_energy_of_full_transport() {
    let Some(gpu) = gpu() else { return };
    const CLOUDS: &str = "Clouds(seed: 11, ellipsoids: 7, octaves: 3, disturbance: 0.4)";
    let cases = [
        (
            "cloud, albedo 0.9, g 0.3",
            energy_scene(0.9, 0.3, 12.0, CLOUDS),
        ),
        (
            "cloud, albedo 0.99, g 0.7",
            energy_scene(0.99, 0.7, 24.0, CLOUDS),
        ),
        (
            "thin cloud, albedo 0.95, g 0.5",
            energy_scene(0.95, 0.5, 3.0, CLOUDS),
        ),
        (
            "slab, albedo 0.95, g 0",
            energy_scene(0.95, 0.0, 2.0, "Homogeneous"),
        ),
    ];
    let mut rows = Vec::new();
    for (name, text) in cases {
        let scene = scene(&text);
        let truth = reference(&scene, name, 1);
        let _g = gpu_lock();
        let depth = optical_depth(gpu, &scene, "volume_hard");
        let measure = |p: &PipelineFile| {
            let (_, out) = render(gpu, scene.clone(), p, REF_SIZE);
            let report = compare(&out.hdr, &truth, Tonemap::Aces, 0.0).unwrap();
            (mean_radiance(&out.hdr) / mean_radiance(&truth), report.rmse)
        };
        let single = measure(&pipeline("volume_hard", "VoxelSpacing(1.0)"));
        let multiple = measure(&pipeline("volume_multiple", "VoxelSpacing(1.0)"));
        let cones = measure(&paper_cones());
        rows.push((name, depth, single, multiple, cones));
    }
    println!(
        "mean radiance over full transport's, and RMSE ({REF_SPP} spp, {}x{}):",
        REF_SIZE.0, REF_SIZE.1
    );
    for (name, depth, s, m, c) in &rows {
        println!(
            "  {name:<32} optical depth {depth:>5.1}: single {:.3} (RMSE {:.4}), volume_multiple {:.3} (RMSE {:.4}, {:.2} x single's), the paper's cones {:.3} (RMSE {:.4})",
            s.0,
            s.1,
            m.0,
            m.1,
            m.1 / s.1,
            c.0,
            c.1
        );
    }
    let mut held = std::collections::BTreeSet::new();
    for (name, _, s, m, _) in &rows {
        assert!(m.0.is_finite() && m.1.is_finite(), "{name}: {m:?}");
        let id = format!("multiple.keeps_energy.{name}");
        targets::hold(
            &id,
            (m.0 - 1.0).abs() <= 0.05,
            m.0,
            "mean radiance within 5% of full transport's",
        );
        held.insert(id);
        let id = format!("multiple.rmse.{name}");
        let ratio = m.1 / s.1;
        targets::hold(
            &id,
            ratio <= 0.4,
            ratio,
            "RMSE at most 0.4 x single scattering's",
        );
        held.insert(id);
    }
    targets::all_held("multiple.keeps_energy.", &held);
    targets::all_held("multiple.rmse.", &held);
}

/// The directional light of [`fog_over_floor`], tilted 35 degrees from the vertical.
const TILTED: &str = "Directional(direction: (0.45, -1.0, -0.5), irradiance: (4.0, 4.0, 4.0))";

/// A fog slab over a floor of albedo `floor` under `light`, in general position: the camera
/// oblique, nothing else in the scene (black background, no ambient), so that all of the
/// slab's light from below is the floor's bounce.
fn fog_over_floor(floor: f32, light: &str) -> String {
    format!(
        r#"Scene(
    camera: Perspective(eye: (2.3, 1.9, 2.7), target: (0.0, 0.45, 0.0), up: (0.0, 1.0, 0.0), fov_y_deg: 40.0),
    lights: [{light}],
    volumes: [Volume(
        bounds: (min: (-0.9, 0.45, -0.9), max: (0.9, 0.95, 0.9)),
        data: Procedural((kind: Homogeneous, resolution: (8, 8, 8))),
        transfer: (extinction: [(0.0, 2.0), (1.0, 2.0)], albedo: [(0.0, (0.85, 0.85, 0.85))], density_scale: 1.0),
    )],
    meshes: [Mesh(source: Plane(size: (5.0, 5.0)), material: (albedo: ({floor}, {floor}, {floor})))],
    phase_g: 0.2,
    ambient: (0.0, 0.0, 0.0),
    background: (0.0, 0.0, 0.0),
)"#
    )
}

/// The light bounced once off opaque surfaces (`SurfaceBounce`, in mixed_multiple.ron)
/// against full transport: it must add light and bring mixed_multiple closer to the truth
/// than it is without the node (mixed_multiple_no_bounce.ron) on scenes with a bright floor
/// under the medium (the target: mean radiance within 5% of the truth's), and change nothing
/// where the surfaces are black.
#[test]
fn surface_bounce_returns_the_light_surfaces_reflect() {
    let Some(gpu) = gpu() else { return };
    let point = "Point(position: (0.8, 2.6, -0.9), intensity: (14.0, 14.0, 14.0))";
    // A spot whose cone lights the slab and only part of the floor around its shadow.
    let spot = "Spot(position: (-1.1, 2.7, 0.9), direction: (0.45, -1.0, -0.35), intensity: (16.0, 16.0, 16.0), outer_deg: 32.0, inner_deg: 22.0)";
    let cases = [
        ("fog over a white floor", fog_over_floor(0.9, TILTED)),
        ("fog over a grey floor", fog_over_floor(0.5, TILTED)),
        (
            "fog over a white floor, spot light",
            fog_over_floor(0.9, spot),
        ),
        (
            "fog over a white floor, point light",
            fog_over_floor(0.9, point),
        ),
        ("cloud over meshes", MIXED.to_owned()),
    ];
    let without = pipeline("mixed_multiple_no_bounce", "VoxelSpacing(1.0)");
    let with = pipeline("mixed_multiple", "VoxelSpacing(1.0)");
    {
        // A black floor reflects nothing: the bounce must leave the image as it was (the
        // window's steps are the same; only their float arithmetic differs).
        let scene = scene(&fog_over_floor(0.0, TILTED));
        let _g = gpu_lock();
        let (_, a) = render(gpu, scene.clone(), &without, REF_SIZE);
        let (_, b) = render(gpu, scene, &with, REF_SIZE);
        let worst = a
            .hdr
            .data
            .iter()
            .zip(&b.hdr.data)
            .flat_map(|(p, q)| (0..3).map(move |c| (p[c] - q[c]).abs()))
            .fold(0.0f32, f32::max);
        let mean = mean_radiance(&a.hdr) as f32;
        assert!(
            worst <= 1e-4 * mean,
            "over a black floor the bounce changed a pixel by {worst} (mean radiance {mean})"
        );
    }
    let mut rows = Vec::new();
    for (name, text) in cases {
        let scene = scene(&text);
        let truth = reference(&scene, name, 1);
        let _g = gpu_lock();
        let measure = |p: &PipelineFile| {
            let (_, out) = render(gpu, scene.clone(), p, REF_SIZE);
            let report = compare(&out.hdr, &truth, Tonemap::Aces, 0.0).unwrap();
            (
                mean_radiance(&out.hdr) / mean_radiance(&truth),
                report.flip_mean,
            )
        };
        let hard = measure(&pipeline("mixed_hard", "VoxelSpacing(1.0)"));
        rows.push((name, hard, measure(&without), measure(&with)));
    }
    println!(
        "mean radiance over full transport's, and FLIP against it ({REF_SPP} spp, {}x{}):",
        REF_SIZE.0, REF_SIZE.1
    );
    for (name, h, m, b) in &rows {
        println!(
            "  {name:<36} mixed_hard {:.3} (FLIP {:.4}), without the bounce {:.3} ({:.4}), mixed_multiple {:.3} ({:.4})",
            h.0, h.1, m.0, m.1, b.0, b.1
        );
    }
    let mut held = std::collections::BTreeSet::new();
    for (name, _, m, b) in &rows {
        assert!(
            b.0 > m.0 && b.1 < m.1,
            "{name}: with the bounce mean radiance {:.3} of the truth's and FLIP {:.4}, without \
             {:.3} and {:.4}: the bounce must add light and come closer to full transport",
            b.0,
            b.1,
            m.0,
            m.1
        );
        let id = format!("bounce.keeps_energy.{name}");
        targets::hold(
            &id,
            (b.0 - 1.0).abs() <= 0.05,
            b.0,
            "mixed_multiple's mean radiance within 5% of full transport's",
        );
        held.insert(id);
    }
    targets::all_held("bounce.keeps_energy.", &held);

    // The light the bounce adds against the light surfaces add in the truth, where the eye
    // sees only the medium: the fog slab from its side, the floor under it out of view. There
    // full transport less `--surface-bounces 0` is the medium lit by the floor (and the few
    // paths that meet the floor twice), what the node models.
    let side = fog_over_floor(0.9, TILTED).replace(
        "eye: (2.3, 1.9, 2.7), target: (0.0, 0.45, 0.0), up: (0.0, 1.0, 0.0), fov_y_deg: 40.0",
        "eye: (0.0, 0.5, 3.5), target: (0.0, 0.75, 0.0), up: (0.0, 1.0, 0.0), fov_y_deg: 14.0",
    );
    let scene = scene(&side);
    let full = reference(&scene, "fog seen from its side", 1);
    let direct = reference_with(&scene, "fog seen from its side", 1, Some(0));
    let _g = gpu_lock();
    let (_, a) = render(gpu, scene.clone(), &without, REF_SIZE);
    let (_, b) = render(gpu, scene, &with, REF_SIZE);
    let added = mean_radiance(&b.hdr) - mean_radiance(&a.hdr);
    let truth = mean_radiance(&full) - mean_radiance(&direct);
    let ratio = added / truth;
    println!(
        "fog seen from its side: the bounce adds {added:.5} of mean radiance, surfaces add \
         {truth:.5} in the truth (ratio {ratio:.3}); without the bounce {:.3} of full \
         transport's mean, with it {:.3}",
        mean_radiance(&a.hdr) / mean_radiance(&full),
        mean_radiance(&b.hdr) / mean_radiance(&full)
    );
    assert!(
        truth > 0.05 * mean_radiance(&full),
        "the side view's surface light ({truth:.5}) is too small a share of full transport's \
         mean radiance ({:.5}) to measure the bounce by",
        mean_radiance(&full)
    );
    targets::hold(
        "bounce.adds_what_surfaces_add.fog seen from its side",
        (ratio - 1.0).abs() <= 0.1,
        ratio,
        "the light the bounce adds within 10% of what surfaces add in full transport",
    );
}
