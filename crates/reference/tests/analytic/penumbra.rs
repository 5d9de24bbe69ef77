//! The penumbra of a square occluder under a rectangular area light against numeric
//! integration over the light's unoccluded part.
//!
//! Light: 1 x 1 rectangle at height 2 centred at x = -3, facing down, radiance L.
//! Occluder: opaque 1 x 1 square at height 1 over x in [-2.5, -1.5], z in [-0.5, 0.5].
//! Receiver: the plane y = 0. A ground point sees light point q unless the segment's
//! midpoint (it crosses height 1 halfway) lies on the occluder, so along z = 0 the shadow
//! of the occluder's right edge is a penumbra over x in [-0.5, 0.5] (umbra left of it).
//! The camera looks straight down at x in [-1, 1], which the occluder does not cover.
use crate::common::{ground_point, pixel_average, plane, run, scene, top_down};
use glam::{DVec3, Vec3};
use lightprop_reference::{Mode, RenderSettings};
use lightprop_scene::Light;
use std::f64::consts::PI;

const RADIANCE: f64 = 5.0;
const ALBEDO: f64 = 0.5;

/// Irradiance at ground point g: L * sum of cos_e cos_r / r^2 dA over the visible light,
/// midpoint rule with 400 x 40 cells (the visibility edge is a line of constant u, so the
/// fine u spacing bounds the edge error to 1/800 of the light width).
fn irradiance(g: DVec3) -> f64 {
    let (nu, nv) = (400, 40);
    let da = 1.0 / (nu * nv) as f64;
    let mut e = 0.0;
    for i in 0..nu {
        let u = -3.5 + (i as f64 + 0.5) / nu as f64;
        for j in 0..nv {
            let v = -0.5 + (j as f64 + 0.5) / nv as f64;
            let q = DVec3::new(u, 2.0, v);
            let mid = (q + g) * 0.5;
            if (-2.5..=-1.5).contains(&mid.x) && (-0.5..=0.5).contains(&mid.z) {
                continue;
            }
            let d = q - g;
            let r2 = d.length_squared();
            let cos = d.y / r2.sqrt();
            e += cos * cos / r2 * da;
        }
    }
    RADIANCE * e
}

#[test]
fn square_occluder_penumbra_matches_integration_over_the_light() {
    let (w, h) = (64u32, 4u32);
    let camera = top_down(0.125);
    let s = scene(
        camera.clone(),
        vec![Light::RectArea {
            center: Vec3::new(-3.0, 2.0, 0.0),
            direction: Vec3::NEG_Y,
            up: Vec3::Z,
            size: (1.0, 1.0),
            radiance: Vec3::splat(RADIANCE as f32),
        }],
        vec![],
        vec![
            plane((8.0, 8.0), Vec3::ZERO, ALBEDO as f32, 1.0),
            plane((1.0, 1.0), Vec3::new(-2.0, 1.0, 0.0), 0.0, 1.0),
        ],
    );
    let settings = RenderSettings {
        width: w,
        height: h,
        mode: Mode::Single,
        spp: 4096,
        ..RenderSettings::default()
    };
    let out = run(&s, &settings);
    let full = ALBEDO / PI * irradiance(DVec3::new(1.0, 0.0, 0.0));
    let mut last = -1.0;
    // Column centres at x = -0.86 (umbra), -0.42, -0.23, 0.02, 0.20, 0.39 (penumbra), 0.83 (lit).
    for x in [4u32, 18, 24, 32, 38, 44, 58] {
        let (mut got, mut var, mut expected) = (0.0, 0.0, 0.0);
        for y in 0..h {
            got += out.image.get(x, y)[0] as f64 / h as f64;
            var += (out.std_error.get(x, y)[0] as f64 / h as f64).powi(2);
            expected += pixel_average(x, y, 4, |px, py| {
                ALBEDO / PI * irradiance(ground_point(&camera, px, py, w, h).as_dvec3())
            }) / h as f64;
        }
        let se = var.sqrt();
        let gx = ground_point(&camera, x as f32 + 0.5, 2.0, w, h).x;
        println!("x {gx:+.3}: {got:.5} vs {expected:.5} (se {se:.1e})");
        // 4 standard errors plus the quadrature error (0.2% of the unshadowed value).
        assert!(
            (got - expected).abs() <= 4.0 * se + 2e-3 * full,
            "x {gx}: {got} vs {expected} (se {se})"
        );
        if gx < 0.1 {
            assert!(got >= last, "the profile rises across the penumbra");
            last = got;
        }
    }
    assert_eq!(out.image.get(4, 1)[0], 0.0, "umbra is black");
}
