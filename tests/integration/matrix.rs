//! Every shipped pipeline under every kind of light, in a general position (an oblique camera,
//! tilted lights): each renders a finite, non-negative image that the light reaches; the soft
//! pipelines render as their hard twins do under lights without a shape (point, spot,
//! directional: the documented claim) and differently under rect and disk lights (the feature
//! is on).
use crate::harness::{gpu, gpu_lock, render, root, scene};
use lightprop::PipelineFile;
use lightprop::metrics::{HdrImage, Tonemap, compare};

const LIGHTS: [(&str, &str); 5] = [
    (
        "directional",
        "Directional(direction: (-0.35, -1.0, -0.3), irradiance: (2.5, 2.4, 2.2))",
    ),
    (
        "point",
        "Point(position: (-1.6, 2.2, 1.4), intensity: (9.0, 8.0, 7.0))",
    ),
    (
        "spot",
        "Spot(position: (-1.2, 2.6, 1.6), direction: (0.4, -1.0, -0.5), intensity: (14.0, 13.0, 12.0), outer_deg: 40.0, inner_deg: 25.0)",
    ),
    (
        "rect",
        "RectArea(center: (0.4, 2.8, 1.6), direction: (-0.15, -1.0, -0.5), up: (0.0, 0.0, 1.0), size: (0.9, 0.6), radiance: (9.0, 11.0, 14.0))",
    ),
    (
        "disk",
        "DiskArea(center: (-0.6, 2.6, 1.2), direction: (0.3, -1.0, -0.4), radius: 0.45, radiance: (12.0, 11.0, 10.0))",
    ),
];

/// The three-lights scene's cloud, fog box, floor and torus under `light` alone, seen
/// obliquely; no background or ambient light, so every lit pixel is the light's.
fn scene_text(light: &str, meshes: bool) -> String {
    let meshes = if meshes {
        "Mesh(source: Plane(size: (5.0, 4.0)), material: (albedo: (0.7, 0.68, 0.62))),
         Mesh(source: Torus(major: 0.32, minor: 0.1), transform: (translate: (0.85, 0.95, 0.0), rotate_deg: (70.0, 0.0, 0.0)), material: (albedo: (0.85, 0.45, 0.25))),"
    } else {
        ""
    };
    format!(
        "Scene(
            camera: Perspective(eye: (-1.9, 2.3, 3.6), target: (-0.05, 0.5, 0.0), up: (0.0, 1.0, 0.0), fov_y_deg: 45.0),
            lights: [{light}],
            volumes: [
                Volume(
                    bounds: (min: (-1.6, 0.45, -0.85), max: (0.0, 1.45, 0.85)),
                    data: Procedural((kind: Clouds(seed: 3, ellipsoids: 9, octaves: 4, disturbance: 0.5), resolution: (32, 20, 32))),
                    transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, (0.97, 0.97, 0.97))], density_scale: 30.0),
                ),
                Volume(
                    bounds: (min: (0.05, 0.0, -0.95), max: (1.75, 0.33, 0.95)),
                    data: Procedural((kind: Box(min: (0.03, 0.0, 0.03), max: (0.97, 0.9, 0.97)), resolution: (24, 6, 24))),
                    transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, (0.8, 0.88, 0.97))], density_scale: 14.0),
                ),
            ],
            meshes: [{meshes}],
            phase_g: 0.3,
            ambient: (0.0, 0.0, 0.0),
            background: (0.0, 0.0, 0.0),
        )"
    )
}

fn shipped(name: &str) -> PipelineFile {
    let file = format!("{name}.ron");
    let text = std::fs::read_to_string(root().join("pipelines").join(&file))
        .unwrap()
        .replace("VoxelSpacing(1.0)", "Count(32)");
    PipelineFile::parse(&file, &text).unwrap_or_else(|e| panic!("{e}"))
}

fn flip(a: &HdrImage, b: &HdrImage) -> f64 {
    compare(a, b, Tonemap::Aces, 0.0).unwrap().flip_mean
}

#[test]
fn every_shipped_pipeline_renders_every_light_kind() {
    let Some(gpu) = gpu() else { return };
    let mut names: Vec<String> = std::fs::read_dir(root().join("pipelines"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names.len(), 12, "{names:?}");
    let size = (40, 40);
    let mut images = std::collections::BTreeMap::new();
    let mut problems = Vec::new();
    for (kind, light) in LIGHTS {
        for name in &names {
            let meshes = name.starts_with("mixed");
            let s = scene(&scene_text(light, meshes));
            let out = {
                let _g = gpu_lock();
                render(gpu, s, &shipped(name), size).1
            };
            let finite = out
                .hdr
                .data
                .iter()
                .all(|p| p.iter().all(|c| c.is_finite() && *c >= 0.0));
            let mean = out.hdr.data.iter().map(|p| p[0] + p[1] + p[2]).sum::<f32>()
                / (3 * out.hdr.data.len()) as f32;
            if !finite {
                problems.push(format!(
                    "{name} under a {kind} light: a non-finite or negative pixel"
                ));
            }
            if mean.is_nan() || mean <= 1e-3 {
                problems.push(format!(
                    "{name} under a {kind} light: mean radiance {mean}, the light does not reach \
                     the image"
                ));
            }
            images.insert((kind, name.clone()), out.hdr);
        }
    }
    // The soft twins: equal under lights without a shape, different under area lights.
    for (soft, hard) in [
        ("volume_soft", "volume_hard"),
        ("mixed_soft", "mixed_hard"),
        ("mixed_soft_multiple", "mixed_multiple"),
    ] {
        for (kind, _) in LIGHTS {
            let f = flip(
                &images[&(kind, soft.to_owned())],
                &images[&(kind, hard.to_owned())],
            );
            println!("{soft} against {hard} under a {kind} light: FLIP {f:.6}");
            let area = matches!(kind, "rect" | "disk");
            // Without a shape the soft pipelines run the hard shading exactly (FLIP 0); a
            // light's shape changes some pixels.
            if !area && f > 0.0 {
                problems.push(format!(
                    "{soft} under a {kind} light differs from {hard} by FLIP {f:.6}; without a \
                     light shape it must render as {hard} does"
                ));
            }
            if area && f < 2e-4 {
                problems.push(format!(
                    "{soft} under a {kind} light renders as {hard} does (FLIP {f:.6}): its soft \
                     shadows are not on"
                ));
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
