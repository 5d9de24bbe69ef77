//! The half-angle slicer against analytic answers: Beer-Lambert, slice-count independence,
//! both axis cases, shadow position, and extreme media.
use crate::harness::{Texels, gpu, gpu_lock, pipeline, render, scene};
use glam::{Vec2, Vec3};

fn fmt(v: Vec3) -> String {
    format!("({:.6}, {:.6}, {:.6})", v.x, v.y, v.z)
}

/// A homogeneous slab y in [0, thickness] over x, z in [-2, 2].
fn slab_volume(thickness: f32, sigma: f32) -> String {
    format!(
        "Volume(bounds: (min: (-2.0, 0.0, -2.0), max: (2.0, {thickness}, 2.0)),
            data: Procedural((kind: Homogeneous, resolution: (8, 8, 8))),
            transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, (0.8, 0.8, 0.8))], density_scale: {sigma}))"
    )
}

fn slab_scene(camera: &str, light: Vec3, volumes: &str) -> String {
    format!(
        "Scene(camera: {camera}, lights: [Directional(direction: {}, irradiance: (1.0, 1.0, 1.0))], volumes: [{volumes}])",
        fmt(light)
    )
}

/// Light-buffer transmittance after the slab, averaged around the ray through `p`.
fn transmittance_through(
    camera: &str,
    light: Vec3,
    p: Vec3,
    spacing: &str,
    block: i32,
) -> (f32, lightprop::slicing::SliceOrder) {
    let Some(gpu) = gpu() else {
        return (f32::NAN, lightprop::slicing::SliceOrder::FrontToBack);
    };
    let _g = gpu_lock();
    let s = scene(&slab_scene(camera, light, &slab_volume(0.5, 2.0)));
    let (r, out) = render(gpu, s, &pipeline("volume_hard.ron", spacing), (96, 96));
    let t = Texels::read(&r, gpu, "light_next", r.light_size());
    let uv = out.plan.light_frame.uv_of(out.plan.axis, p);
    (t.mean_red_around(uv, block), out.plan.order)
}

#[test]
fn beer_lambert_slab_at_several_light_angles() {
    if gpu().is_none() {
        return;
    }
    // Camera mirrored about the slab normal: the slice axis is exactly -y, so slices are
    // parallel to the slab and |l.s| = cos(theta) varies with the light angle.
    for theta_deg in [0.0f32, 20.0, 40.0] {
        let th = theta_deg.to_radians();
        let l = Vec3::new(th.sin(), -th.cos(), 0.0);
        let v = Vec3::new(-th.sin(), -th.cos(), 0.0);
        let target = Vec3::new(0.0, 0.25, 0.0);
        let camera = format!(
            "Orthographic(eye: {}, target: {}, up: (0.0, 0.0, 1.0), height: 5.0)",
            fmt(target - v * 5.0),
            fmt(target)
        );
        let (t, _) = transmittance_through(&camera, l, Vec3::ZERO, "Count(50)", 2);
        let expected = (-2.0f32 * 0.5 / th.cos()).exp();
        let rel = (t - expected).abs() / expected;
        println!("theta {theta_deg}: T = {t:.5}, exp(-tau) = {expected:.5}, rel err {rel:.2e}");
        assert!(
            rel < 0.01,
            "theta {theta_deg}: transmittance {t} vs Beer-Lambert {expected} ({rel:.3} > 1%)"
        );
    }
}

#[test]
fn both_axis_cases_agree_on_transmittance() {
    if gpu().is_none() {
        return;
    }
    let l = Vec3::new(0.0, -1.0, 0.0);
    let above = "Perspective(eye: (0.0, 3.0, 3.0), target: (0.0, 0.25, 0.0), fov_y_deg: 40.0)";
    let below = "Perspective(eye: (0.0, -3.0, 3.0), target: (0.0, 0.25, 0.0), fov_y_deg: 40.0)";
    let (ta, oa) = transmittance_through(above, l, Vec3::ZERO, "Count(256)", 12);
    let (tb, ob) = transmittance_through(below, l, Vec3::ZERO, "Count(256)", 12);
    assert_eq!(oa, lightprop::slicing::SliceOrder::FrontToBack);
    assert_eq!(ob, lightprop::slicing::SliceOrder::BackToFront);
    let expected = (-1.0f32).exp();
    println!("front-to-back T = {ta:.5}, back-to-front T = {tb:.5}, exp(-1) = {expected:.5}");
    assert!(
        (ta - tb).abs() / expected < 0.01,
        "the two slice orders disagree: {ta} vs {tb}"
    );
    assert!(
        (ta - expected).abs() / expected < 0.02,
        "front-to-back {ta} vs {expected}"
    );
    assert!(
        (tb - expected).abs() / expected < 0.02,
        "back-to-front {tb} vs {expected}"
    );
}

fn rel_l1(a: &lightprop::metrics::HdrImage, b: &lightprop::metrics::HdrImage) -> f64 {
    let num: f64 = a
        .data
        .iter()
        .zip(&b.data)
        .map(|(x, y)| (0..3).map(|c| (x[c] - y[c]).abs() as f64).sum::<f64>())
        .sum();
    let den: f64 = b
        .data
        .iter()
        .map(|y| (0..3).map(|c| y[c].abs() as f64).sum::<f64>())
        .sum();
    num / den
}

#[test]
fn slice_count_independence() {
    let Some(gpu) = gpu() else { return };
    let text = "Scene(
        camera: Perspective(eye: (2.2, 1.6, 3.0), target: (0.0, 0.0, 0.0), fov_y_deg: 35.0),
        lights: [Directional(direction: (-0.6, -1.0, -0.3), irradiance: (4.0, 4.0, 4.0))],
        volumes: [Volume(bounds: (min: (-0.7, -0.5, -0.6), max: (0.7, 0.5, 0.6)),
            data: Procedural((kind: Homogeneous, resolution: (16, 16, 16))),
            transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, (0.9, 0.9, 0.9))], density_scale: 2.5))],
        ambient: (0.02, 0.02, 0.02))";
    let mut images = Vec::new();
    for n in [64, 128, 256, 512] {
        let _g = gpu_lock();
        let (_, out) = render(
            gpu,
            scene(text),
            &pipeline("volume_hard.ron", &format!("Count({n})")),
            (80, 80),
        );
        images.push((n, out.hdr));
    }
    let finest = &images[3].1;
    let mut errors = Vec::new();
    for (n, img) in &images[..3] {
        let e = rel_l1(img, finest);
        println!("{n} slices vs 512: relative L1 {e:.4}");
        errors.push(e);
    }
    // Stated tolerance: slab-boundary quantization makes the per-pixel error first order in the
    // slab thickness D. Every count must be within 8% (relative L1) of the 512-slice image,
    // 256 slices within 3%, and each doubling must cut the difference by at least 1.3x.
    assert!(errors.iter().all(|e| *e < 0.08), "{errors:?}");
    assert!(
        errors[2] < 0.03,
        "256 slices differ by {} from 512",
        errors[2]
    );
    for w in errors.windows(2) {
        assert!(
            w[0] > 1.3 * w[1],
            "error does not fall with slice count: {errors:?}"
        );
    }
}

#[test]
fn sphere_shadow_lands_where_the_light_projects_it() {
    let Some(gpu) = gpu() else { return };
    let _g = gpu_lock();
    let l = Vec3::new(0.5, -1.0, 0.0).normalize();
    let centre = Vec3::new(0.0, 1.0, 0.0);
    let text = format!(
        "Scene(
        camera: Orthographic(eye: (0.0, 5.0, 0.0), target: (0.0, 0.0, 0.0), up: (0.0, 0.0, -1.0), height: 3.2),
        lights: [Directional(direction: {}, irradiance: (3.0, 3.0, 3.0))],
        volumes: [
            Volume(bounds: (min: (-1.6, 0.0, -1.6), max: (1.6, 0.05, 1.6)),
                data: Procedural((kind: Homogeneous, resolution: (8, 4, 8))),
                transfer: (albedo: [(0.0, (1.0, 1.0, 1.0))], density_scale: 8.0)),
            Volume(bounds: (min: (-0.2, 0.8, -0.2), max: (0.2, 1.2, 0.2)),
                data: Procedural((kind: Sphere(center: (0.5, 0.5, 0.5), radius: 0.45), resolution: (32, 32, 32))),
                transfer: (albedo: [(0.0, (1.0, 1.0, 1.0))], density_scale: 300.0)),
        ])",
        fmt(l)
    );
    let size = 160u32;
    let (r, out) = render(
        gpu,
        scene(&text),
        &pipeline("volume_hard.ron", "VoxelSpacing(0.5)"),
        (size, size),
    );
    // Predicted: the sphere centre projected along l onto the slab's mid-plane.
    let predicted = centre + l * ((0.025 - centre.y) / l.y);
    // Measure the shadow's centroid (darkness-weighted) in a window around it that excludes
    // the sphere itself.
    let px_world = 3.2 / size as f32;
    let world = |x: u32, y: u32| {
        Vec2::new(
            (x as f32 + 0.5) * px_world - 1.6,
            (y as f32 + 0.5) * px_world - 1.6,
        )
    };
    let lum = |x: u32, y: u32| {
        let c = out.hdr.get(x, y);
        c[0] + c[1] + c[2]
    };
    let lit = lum(size / 2, size - 10);
    let (mut sum, mut wsum) = (Vec2::ZERO, 0.0f32);
    for y in 0..size {
        for x in 0..size {
            let w = world(x, y);
            if w.x < 0.25 || w.x > 0.75 || w.y.abs() > 0.3 {
                continue;
            }
            let dark = (lit - lum(x, y)).max(0.0);
            sum += w * dark;
            wsum += dark;
        }
    }
    assert!(wsum > 0.0, "no shadow found near the predicted position");
    let measured = sum / wsum;
    // Image row y grows toward +z (image up is -z).
    let err = (measured - Vec2::new(predicted.x, predicted.z)).length();
    let lf = &out.plan.light_frame;
    let texel = ((lf.uv_max - lf.uv_min)
        / Vec2::new(r.light_size().0 as f32, r.light_size().1 as f32))
    .max_element();
    println!(
        "shadow centroid {measured}, predicted ({}, {}), error {err:.4} = {:.2} light texels",
        predicted.x,
        predicted.z,
        err / texel
    );
    assert!(
        err < 1.5 * texel,
        "shadow is {:.2} light texels from where the light projects it",
        err / texel
    );
}

#[test]
fn empty_and_extremely_dense_media_stay_finite() {
    let Some(gpu) = gpu() else { return };
    let camera = "Perspective(eye: (0.0, 2.0, 4.0), target: (0.0, 0.5, 0.0), fov_y_deg: 40.0)";
    let l = Vec3::new(0.3, -1.0, 0.2);
    for (name, sigma, thickness) in [("empty", 0.0f32, 1.0f32), ("optical depth 1e4", 1.0e4, 1.0)] {
        let _g = gpu_lock();
        let s = scene(&format!(
            "Scene(camera: {camera}, lights: [Directional(direction: {}, irradiance: (1.0, 1.0, 1.0))],
                volumes: [{}], background: (0.1, 0.2, 0.3))",
            fmt(l),
            slab_volume(thickness, sigma)
        ));
        let (r, out) = render(
            gpu,
            s,
            &pipeline("volume_hard.ron", "VoxelSpacing(1.0)"),
            (64, 64),
        );
        assert!(
            out.hdr.data.iter().flatten().all(|v| v.is_finite()),
            "{name}: non-finite radiance"
        );
        if sigma == 0.0 {
            for p in &out.hdr.data {
                assert!(
                    (p[0] - 0.1).abs() < 1e-3 && (p[2] - 0.3).abs() < 1e-3,
                    "{name}: {p:?} is not the background"
                );
            }
        } else {
            let t = Texels::read(&r, gpu, "light_next", r.light_size());
            assert!(
                t.data.iter().all(|v| v.is_finite()),
                "{name}: non-finite light buffer"
            );
            let uv = out
                .plan
                .light_frame
                .uv_of(out.plan.axis, Vec3::new(0.0, 0.0, 0.0));
            assert!(
                t.mean_red_around(uv, 2) < 1e-6,
                "{name}: light passes a slab of optical depth 1e4"
            );
        }
    }
}

#[test]
fn spot_light_projects_its_texture() {
    let Some(gpu) = gpu() else { return };
    let _g = gpu_lock();
    // Left half of the gobo black, right half white. Looking down the spot's axis (-y), the
    // texture's u axis is world +z (image rows grow with +z here), so only rows of +z are lit.
    let dir = std::env::temp_dir().join(format!("lightprop-gobo-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let gobo = image::RgbaImage::from_fn(16, 16, |x, _| {
        if x < 8 {
            image::Rgba([0, 0, 0, 255])
        } else {
            image::Rgba([255; 4])
        }
    });
    gobo.save(dir.join("gobo.png")).unwrap();
    let text = format!(
        "Scene(camera: Orthographic(eye: (0.0, 5.0, 0.0), target: (0.0, 0.0, 0.0), up: (0.0, 0.0, -1.0), height: 3.0),
            lights: [Spot(position: (0.0, 3.0, 0.0), direction: (0.0, -1.0, 0.0), intensity: (9.0, 9.0, 9.0),
                outer_deg: 40.0, inner_deg: 35.0, texture: Some(\"gobo.png\"))],
            volumes: [{}])",
        slab_volume(0.1, 4.0)
    );
    let s = lightprop::scene::Scene::parse(&text, "<spot test>", &dir)
        .unwrap_or_else(|e| panic!("{e}"));
    let (_, out) = render(gpu, s, &pipeline("volume_hard.ron", "Count(16)"), (64, 64));
    let lum = |x: u32, y: u32| out.hdr.get(x, y).iter().sum::<f32>();
    let (left, right) = (lum(32, 20), lum(32, 44));
    println!("black half {left}, white half {right}");
    assert!(
        right > 0.01,
        "the white half of the gobo lights the slab ({right})"
    );
    assert!(
        left < 0.02 * right,
        "the black half of the gobo must block the light ({left} vs {right})"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The shaders are specialised for the lights a renderer is built with (`LIGHT_KIND`):
/// `set_lights` takes lights of that kind and renders them as a new renderer would, and
/// refuses another kind instead of rendering it with the wrong code.
#[test]
fn set_lights_keeps_the_light_kind_the_shaders_were_built_for() {
    let Some(gpu) = gpu() else {
        return;
    };
    let _g = gpu_lock();
    let camera = "Orthographic(eye: (0.0, 0.0, 3.0), target: (0.0, 0.0, 0.0), up: (0.0, 1.0, 0.0), height: 2.5)";
    let volume = slab_volume(0.5, 2.0);
    let moved = Vec3::new(0.3, -1.0, -0.2);
    let p = pipeline("volume_hard.ron", "Count(32)");
    let (mut r, _) = render(
        gpu,
        scene(&slab_scene(camera, Vec3::new(0.0, -1.0, -0.3), &volume)),
        &p,
        (48, 48),
    );
    r.set_lights(vec![lightprop::scene::Light::Directional {
        direction: moved,
        irradiance: Vec3::ONE,
    }])
    .expect("a directional light for a directional renderer");
    let swept = r.render(gpu).unwrap_or_else(|e| panic!("{e}"));
    let (_, fresh) = render(
        gpu,
        scene(&slab_scene(camera, moved, &volume)),
        &p,
        (48, 48),
    );
    let rms = swept
        .hdr
        .data
        .iter()
        .zip(&fresh.hdr.data)
        .map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).powi(2)).sum::<f32>())
        .sum::<f32>()
        .sqrt();
    assert!(
        rms < 1e-5,
        "the moved light renders as a new renderer would: {rms}"
    );
    let err = r
        .set_lights(vec![lightprop::scene::Light::Point {
            position: Vec3::new(0.0, 2.0, 0.0),
            intensity: Vec3::ONE,
            falloff: true,
        }])
        .expect_err("a point light for a renderer built for a directional one");
    assert!(
        err.to_string().contains("all directional") && err.to_string().contains("all point"),
        "{err}"
    );
}
