//! Interreflection in an integrating sphere: a point light at the centre of a closed
//! Lambertian sphere of radius R and albedo a. In a sphere the form factor from any wall
//! element to any other is uniform, so every wall point gets the same indirect
//! irradiance pi L and L = a / pi (E_d + pi L), i.e. L = a E_d / (pi (1 - a)) with
//! E_d = I / R^2. Single mode sees only the first bounce, a E_d / pi. Multiple mode needs
//! many bounces (a^k), so Russian roulette and its reweighting count. Ambient A is set too:
//! single mode adds a A at the wall (unoccluded, per vertex), multiple mode treats it as
//! environment light, which cannot enter the closed sphere.
use crate::common::{run, scene};
use glam::Vec3;
use lightprop_reference::{Mode, RenderSettings};
use lightprop_scene::{Camera, Light, Material, MeshSource, MeshSpec, Transform};
use std::f64::consts::PI;

#[test]
fn integrating_sphere_radiance_is_a_e_over_pi_one_minus_a() {
    let (radius, intensity, albedo) = (1.0f64, 3.0f64, 0.6f64);
    let ambient = 0.5f64;
    let mut s = scene(
        Camera::Perspective {
            eye: Vec3::new(0.0, 0.0, 0.3),
            target: Vec3::new(0.0, 0.0, -1.0),
            up: Vec3::Y,
            fov_y_deg: 60.0,
        },
        vec![Light::Point {
            position: Vec3::ZERO,
            intensity: Vec3::splat(intensity as f32),
            falloff: true,
        }],
        vec![],
        vec![MeshSpec {
            source: MeshSource::Sphere {
                radius: radius as f32,
                segments: 128,
            },
            transform: Transform::default(),
            material: Material {
                albedo: Vec3::splat(albedo as f32),
                opacity: 1.0,
            },
        }],
    );
    s.ambient = Vec3::splat(ambient as f32);
    let e_d = intensity / (radius * radius);
    for (mode, spp, expected) in [
        (Mode::Single, 4, albedo * e_d / PI + albedo * ambient),
        (Mode::Multiple, 1024, albedo * e_d / (PI * (1.0 - albedo))),
    ] {
        let out = run(
            &s,
            &RenderSettings {
                width: 16,
                height: 16,
                mode,
                spp,
                ..RenderSettings::default()
            },
        );
        let n = out.image.data.len() as f64;
        let mean = out.image.mean()[0];
        let se = out
            .std_error
            .data
            .iter()
            .map(|v| (v[0] as f64).powi(2))
            .sum::<f64>()
            .sqrt()
            / n;
        println!("{mode}: {mean:.5} vs {expected:.5} (se {se:.1e})");
        // The 128-segment sphere's facets sit up to R (1 - cos(pi / 128)) = 3e-4 R inside
        // the ideal sphere: 0.3% covers that. Plus 4 standard errors.
        assert!(se < 0.005 * expected, "se {se}");
        assert!(
            (mean - expected).abs() <= 4.0 * se + 3e-3 * expected,
            "{mode}: {mean} vs {expected} (se {se})"
        );
    }
}
