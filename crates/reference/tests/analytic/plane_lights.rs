//! Lambertian plane under point, spot and disk lights against their closed forms, and a
//! semi-transparent occluder.
use crate::common::{ground_point, pixel_average, plane, run, scene, top_down};
use glam::Vec3;
use lightprop_reference::{Mode, RenderSettings};
use lightprop_scene::Light;
use std::f64::consts::PI;

const W: u32 = 24;

/// albedo / pi * I cos(theta) / r^2 at ground point g for a point light at `light`.
fn point_lit(g: Vec3, light: Vec3, intensity: f64, albedo: f64) -> f64 {
    let d = (light - g).as_dvec3();
    let r2 = d.length_squared();
    albedo / PI * intensity * (d.y / r2.sqrt()) / r2
}

#[test]
fn point_light_over_a_plane_is_inverse_square_lambert() {
    // The only noise is the pixel jitter (box filter), so the expected value is the same
    // formula averaged over 8x8 points per pixel; what is left is quadrature error
    // (< 1e-4 relative here). Tolerance: 4 se + 0.2% relative.
    let light = Vec3::new(0.3, 1.0, -0.2);
    let (intensity, albedo) = (2.0, 0.6);
    let camera = top_down(3.0);
    let s = scene(
        camera.clone(),
        vec![Light::Point {
            position: light,
            intensity: Vec3::splat(intensity as f32),
            falloff: true,
        }],
        vec![],
        vec![plane((4.0, 4.0), Vec3::ZERO, albedo as f32, 1.0)],
    );
    for mode in [Mode::Single, Mode::Multiple] {
        let settings = RenderSettings {
            width: W,
            height: W,
            mode,
            spp: 16,
            ..RenderSettings::default()
        };
        let out = run(&s, &settings);
        for (x, y) in [(0, 0), (5, 17), (12, 12), (15, 9), (23, 23), (20, 3)] {
            let expected = pixel_average(x, y, 8, |px, py| {
                point_lit(
                    ground_point(&camera, px, py, W, W),
                    light,
                    intensity,
                    albedo,
                )
            });
            let got = out.image.get(x, y)[0] as f64;
            let se = out.std_error.get(x, y)[0] as f64;
            assert!(
                (got - expected).abs() <= 4.0 * se + 2e-3 * expected,
                "{mode} pixel ({x}, {y}): {got} vs {expected} (se {se})"
            );
        }
    }
}

#[test]
fn spot_light_matches_a_point_light_inside_its_cone_and_is_dark_outside() {
    let light = Vec3::new(0.0, 1.0, 0.0);
    let camera = top_down(3.0);
    let s = scene(
        camera.clone(),
        vec![Light::Spot {
            position: light,
            direction: Vec3::NEG_Y,
            intensity: Vec3::splat(2.0),
            outer_deg: 30.0,
            inner_deg: 25.0,
            falloff: true,
            texture: None,
        }],
        vec![],
        vec![plane((4.0, 4.0), Vec3::ZERO, 0.5, 1.0)],
    );
    let settings = RenderSettings {
        width: W,
        height: W,
        mode: Mode::Single,
        spp: 16,
        ..RenderSettings::default()
    };
    let out = run(&s, &settings);
    // Pixel (12, 12) is 0.09 from the axis (5 degrees): inside the inner cone. The pixel
    // jitter is the only noise: 4 se + 0.2%.
    let expected = pixel_average(12, 12, 8, |px, py| {
        point_lit(ground_point(&camera, px, py, W, W), light, 2.0, 0.5)
    });
    let (got, se) = (
        out.image.get(12, 12)[0] as f64,
        out.std_error.get(12, 12)[0] as f64,
    );
    println!("spot {got} vs {expected} (se {se})");
    assert!(
        (got - expected).abs() <= 4.0 * se + 2e-3 * expected,
        "{got} vs {expected} (se {se})"
    );
    // Pixel (2, 12) is 1.19 from the axis (50 degrees): outside the outer cone.
    assert_eq!(out.image.get(2, 12)[0], 0.0);
}

#[test]
fn spot_texture_tints_the_light() {
    // A uniform 1x1 texture (128, 255, 64) scales the spot's irradiance per channel by
    // exactly its value / 255 inside the cone.
    let dir = std::env::temp_dir().join(format!("lightprop-reference-spot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    image::RgbaImage::from_pixel(1, 1, image::Rgba([128, 255, 64, 255]))
        .save(dir.join("tint.png"))
        .unwrap();
    let light = Vec3::new(0.0, 1.0, 0.0);
    let camera = top_down(3.0);
    let mut s = scene(
        camera.clone(),
        vec![Light::Spot {
            position: light,
            direction: Vec3::NEG_Y,
            intensity: Vec3::splat(2.0),
            outer_deg: 30.0,
            inner_deg: 25.0,
            falloff: true,
            texture: Some("tint.png".into()),
        }],
        vec![],
        vec![plane((4.0, 4.0), Vec3::ZERO, 0.5, 1.0)],
    );
    s.base_dir = dir.clone();
    let out = run(
        &s,
        &RenderSettings {
            width: W,
            height: W,
            mode: Mode::Single,
            spp: 16,
            ..RenderSettings::default()
        },
    );
    let plain = pixel_average(12, 12, 8, |px, py| {
        point_lit(ground_point(&camera, px, py, W, W), light, 2.0, 0.5)
    });
    for (c, tint) in [128.0 / 255.0, 1.0, 64.0 / 255.0].into_iter().enumerate() {
        let (got, se) = (
            out.image.get(12, 12)[c] as f64,
            out.std_error.get(12, 12)[c] as f64,
        );
        let expected = plain * tint;
        assert!(
            (got - expected).abs() <= 4.0 * se + 2e-3 * expected,
            "channel {c}: {got} vs {expected} (se {se})"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn disk_light_on_axis_irradiance_is_pi_l_r2_over_h2_plus_r2() {
    // A one-sided disk of radiance L and radius R at height h facing down gives
    // E = pi L R^2 / (h^2 + R^2) on its axis. Sampled over its area: noisy, 4 se.
    let (radiance, radius, h) = (3.0f64, 0.5f64, 1.0f64);
    let camera = top_down(0.1);
    let mut s = scene(
        camera,
        vec![Light::DiskArea {
            center: Vec3::new(0.0, h as f32, 0.0),
            direction: Vec3::NEG_Y,
            radius: radius as f32,
            radiance: Vec3::splat(radiance as f32),
        }],
        vec![],
        vec![plane((4.0, 4.0), Vec3::ZERO, 0.5, 1.0)],
    );
    let settings = RenderSettings {
        width: 4,
        height: 4,
        mode: Mode::Single,
        spp: 4096,
        ..RenderSettings::default()
    };
    let out = run(&s, &settings);
    // Off the axis at distance rho, E = pi L / 2 (1 - (h^2 + rho^2 - R^2) /
    // sqrt((h^2 + rho^2 + R^2)^2 - 4 R^2 rho^2)); average it over the 0.1 x 0.1 view.
    let e_at = |rho2: f64| {
        let (h2, r2) = (h * h, radius * radius);
        PI * radiance / 2.0
            * (1.0 - (h2 + rho2 - r2) / ((h2 + rho2 + r2).powi(2) - 4.0 * r2 * rho2).sqrt())
    };
    assert!(
        (e_at(0.0) - PI * radiance * radius * radius / (h * h + radius * radius)).abs() < 1e-12
    );
    let expected = pixel_average(0, 0, 32, |u, v| {
        let (x, z) = ((u as f64 - 0.5) * 0.1, (v as f64 - 0.5) * 0.1);
        0.5 / PI * e_at(x * x + z * z)
    });
    let mean = out.image.mean()[0];
    let se = out
        .std_error
        .data
        .iter()
        .map(|v| (v[0] as f64).powi(2))
        .sum::<f64>()
        .sqrt()
        / 16.0;
    assert!(se < 0.01 * expected);
    assert!(
        (mean - expected).abs() <= 4.0 * se + 2e-3 * expected,
        "{mean} vs {expected} (se {se})"
    );
    // The back of a one-sided emitter is dark.
    if let Light::DiskArea { direction, .. } = &mut s.lights[0] {
        *direction = Vec3::Y;
    }
    let out = run(
        &s,
        &RenderSettings {
            spp: 16,
            ..settings
        },
    );
    assert_eq!(out.image.mean()[0], 0.0);
}

#[test]
fn semi_transparent_occluder_passes_one_minus_opacity() {
    // Point light at (-2, 2, 0); a 0.5 x 0.5 occluder of opacity 0.4 at height 1 centred
    // over the origin casts its shadow around (2, 0, 0): there the ground gets 0.6 of the
    // light. Looking down at the origin the camera sees 0.4 of the occluder's shading plus
    // 0.6 of the (unshadowed) ground behind it. Single mode: no noise but the pixel jitter;
    // tolerance 4 se + 0.2%.
    let light = Vec3::new(-2.0, 2.0, 0.0);
    let (intensity, albedo, occ_albedo, opacity) = (4.0f64, 0.6f64, 0.9f64, 0.4f64);
    let w = 48u32;
    let camera = top_down(6.0);
    let s = scene(
        camera.clone(),
        vec![Light::Point {
            position: light,
            intensity: Vec3::splat(intensity as f32),
            falloff: true,
        }],
        vec![],
        vec![
            plane((8.0, 8.0), Vec3::ZERO, albedo as f32, 1.0),
            plane(
                (0.5, 0.5),
                Vec3::new(0.0, 1.0, 0.0),
                occ_albedo as f32,
                opacity as f32,
            ),
        ],
    );
    let settings = RenderSettings {
        width: w,
        height: w,
        mode: Mode::Single,
        spp: 64,
        ..RenderSettings::default()
    };
    let out = run(&s, &settings);
    // Pixel (40, 24) covers ground x in [2.0, 2.125]: in the shadow's middle.
    let shadowed = pixel_average(40, 24, 8, |px, py| {
        (1.0 - opacity)
            * point_lit(
                ground_point(&camera, px, py, w, w),
                light,
                intensity,
                albedo,
            )
    });
    let (got, se) = (
        out.image.get(40, 24)[0] as f64,
        out.std_error.get(40, 24)[0] as f64,
    );
    println!("shadow {got} vs {shadowed} (se {se})");
    assert!(
        (got - shadowed).abs() <= 4.0 * se + 2e-3 * shadowed,
        "shadow: {got} vs {shadowed} (se {se})"
    );
    // Pixel (24, 24) covers x, z in [0, 0.125]: inside the occluder's footprint.
    let seen_through = pixel_average(24, 24, 8, |px, py| {
        let g = ground_point(&camera, px, py, w, w);
        let top = g + Vec3::Y;
        let d = (light - top).as_dvec3();
        let occ = occ_albedo / PI * intensity * (d.y / d.length()) / d.length_squared();
        opacity * occ + (1.0 - opacity) * point_lit(g, light, intensity, albedo)
    });
    let (got, se) = (
        out.image.get(24, 24)[0] as f64,
        out.std_error.get(24, 24)[0] as f64,
    );
    println!("through {got} vs {seen_through} (se {se})");
    assert!(
        (got - seen_through).abs() <= 4.0 * se + 2e-3 * seen_through,
        "through: {got} vs {seen_through} (se {se})"
    );
}
