//! The scatter crate's `LightBlur` against analytic answers, inserted into the hard-shadow
//! pipeline with one RON line (a `Modify` of the light buffer's next state).
use crate::harness::{Texels, gpu, gpu_lock, render, scene};
use lightprop::PipelineFile;

/// Directional light straight down, orthographic camera straight down: the slice axis is the
/// light direction, slices are parallel to the slab, and the light buffer is a plan view.
/// A faint slab covers x, z in [-2, 2]; a dense box covers its x < 0 half in the slab's top
/// 6% (where the light enters), so the light buffer holds a step along x at x = 0 after the
/// first slices, and every later slice only attenuates it uniformly and blurs it.
const SCENE: &str = r#"Scene(
    camera: Orthographic(eye: (0.0, 5.0, 0.0), target: (0.0, 0.25, 0.0), up: (0.0, 0.0, 1.0), height: 5.0),
    lights: [Directional(direction: (0.0, -1.0, 0.0), irradiance: (1.0, 1.0, 1.0))],
    volumes: [
        Volume(bounds: (min: (-2.0, 0.0, -2.0), max: (2.0, 0.5, 2.0)),
            data: Procedural((kind: Homogeneous, resolution: (8, 8, 8))),
            transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, (0.8, 0.8, 0.8))], density_scale: 0.1)),
        Volume(bounds: (min: (-2.0, 0.0, -2.0), max: (2.0, 0.5, 2.0)),
            data: Procedural((kind: Box(min: (0.0, 0.94, 0.0), max: (0.5, 1.0, 1.0)), resolution: (128, 64, 8))),
            transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, (0.8, 0.8, 0.8))], density_scale: 30.0)),
    ],
)"#;

const SLICES: u32 = 16;

/// volume_hard.ron with `Count(16)` slices and, when given, one blur node after the light.
fn pipeline(blur: Option<&str>) -> PipelineFile {
    let text = std::fs::read_to_string(crate::harness::root().join("pipelines/volume_hard.ron"))
        .expect("pipeline file")
        .replace("VoxelSpacing(1.0)", &format!("Count({SLICES})"));
    let text = match blur {
        Some(node) => text.replace(
            "Node(name: \"light\", pass: LightAttenuate()),",
            &format!("Node(name: \"light\", pass: LightAttenuate()),\n{node}"),
        ),
        None => text,
    };
    PipelineFile::parse("volume_hard+blur.ron", &text).unwrap_or_else(|e| panic!("{e}"))
}

/// The final light buffer's red channel along x through the middle row, the world size of a
/// texel, and the frame's image.
fn light_profile(blur: Option<&str>) -> (Vec<f32>, f32, lightprop::metrics::HdrImage) {
    let gpu = gpu().expect("checked by the caller");
    let (r, out) = render(gpu, scene(SCENE), &pipeline(blur), (128, 128));
    assert_eq!(out.regions.slices.len() as u32, SLICES);
    let size = r.light_size();
    let t = Texels::read(&r, gpu, "light_next", size);
    let lf = &out.plan.light_frame;
    let left = lf.uv_of(out.plan.axis, glam::Vec3::new(-1.0, 0.25, 0.0));
    let right = lf.uv_of(out.plan.axis, glam::Vec3::new(1.0, 0.25, 0.0));
    // World units per texel along the row: 2 world units span |right - left| of the buffer.
    let texel = 2.0 / ((right - left).length() * size.0 as f32);
    // The row through z = 0 runs along x in light-buffer u or v, whichever changes.
    let along_u = (right.x - left.x).abs() > (right.y - left.y).abs();
    let profile = if along_u {
        let y = (left.y * size.1 as f32) as u32;
        (0..size.0).map(|x| t.red(x, y)).collect::<Vec<_>>()
    } else {
        let x = (left.x * size.0 as f32) as u32;
        (0..size.1).map(|y| t.red(x, y)).collect::<Vec<_>>()
    };
    let increasing = if along_u {
        right.x > left.x
    } else {
        right.y > left.y
    };
    let profile = if increasing {
        profile
    } else {
        profile.into_iter().rev().collect()
    };
    (profile, texel, out.hdr)
}

/// Distance in texels between where the step crosses 10% and 90% of its height, the height
/// taken a quarter of the way in from each side (a world unit from the step and from the
/// medium's borders, whose own blurred edges must not count).
fn edge_width(profile: &[f32]) -> f32 {
    let n = profile.len();
    let lo = profile[n / 4];
    let hi = profile[3 * n / 4];
    let cross = |f: f32| {
        let level = lo + f * (hi - lo);
        let i = profile
            .windows(2)
            .position(|w| w[0] <= level && w[1] > level)
            .unwrap_or(0);
        let (a, b) = (profile[i], profile[i + 1]);
        i as f32 + (level - a) / (b - a).max(1e-9)
    };
    cross(0.9) - cross(0.1)
}

#[test]
fn a_zero_radius_blur_changes_nothing() {
    if gpu().is_none() {
        return;
    }
    let _g = gpu_lock();
    let (plain, _, a) = light_profile(None);
    let (blurred, _, b) =
        light_profile(Some("Node(name: \"blur\", pass: LightBlur(radius: 0.0)),"));
    assert_eq!(plain, blurred);
    let report = lightprop::metrics::compare(&b, &a, Default::default(), 0.0).unwrap();
    assert!(report.rmse < 1e-7, "{report}");
}

#[test]
fn blur_widens_the_shadow_edge_as_a_gaussian_chain_and_keeps_the_light() {
    if gpu().is_none() {
        return;
    }
    let _g = gpu_lock();
    let (plain, texel, _) = light_profile(None);
    let sharp = edge_width(&plain);
    assert!(sharp < 2.0, "the unblurred step is sharp: {sharp} texels");
    for radius in [0.025f32, 0.05] {
        let node = format!("Node(name: \"blur\", pass: LightBlur(radius: {radius})),");
        let (blurred, _, _) = light_profile(Some(&node));
        let sigma = radius / texel;
        let width = edge_width(&blurred);
        // A step blurred by a Gaussian of std s has a 10-90% width of 2.563 s, and a chain
        // of n blurs is one of std s sqrt(n). The step is made in the first slices (the box
        // is the slab's top 6%, one slice of 16) and every slice after it blurs once more:
        // between N - 1 and N blurs.
        let (least, most) = (
            2.563 * sigma * ((SLICES - 1) as f32).sqrt(),
            2.563 * sigma * (SLICES as f32).sqrt(),
        );
        println!(
            "radius {radius}: sigma {sigma:.2} texels, edge {width:.2} texels (bounds {least:.2}..{most:.2})"
        );
        assert!(
            width > 0.95 * least && width < 1.05 * most,
            "radius {radius}: edge {width} texels outside [{least}, {most}]"
        );
        // Far from the edge the blur changes nothing; the mean light is kept (normalized
        // weights, clamped borders, and later slices attenuate uniformly, which commutes).
        let mean = |p: &[f32]| p.iter().sum::<f32>() / p.len() as f32;
        let rel = (mean(&blurred) - mean(&plain)).abs() / mean(&plain);
        assert!(rel < 0.01, "radius {radius}: mean light changed by {rel}");
        // A quarter of the way in from each side: about x = -1 and x = 1, a world unit from
        // the step at x = 0 and from the medium's borders at x = -2 and x = 2.
        let n = plain.len();
        for i in [n / 4, 3 * n / 4] {
            assert!(
                (blurred[i] - plain[i]).abs() < 0.01,
                "radius {radius}: texel {i} far from the edge changed: {} vs {}",
                blurred[i],
                plain[i]
            );
        }
    }
}
