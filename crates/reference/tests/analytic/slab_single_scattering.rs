//! Single scattering of a thin homogeneous slab against its closed form.
//!
//! Slab z in [0, D], extinction sigma, albedo a, HG phase g; orthographic camera looking
//! down -z from above; directional light of irradiance E with |l.z| = mu. A camera ray
//! reaches depth s below the top face with transmittance exp(-sigma s).
//! - Light from the camera side (l.z < 0): the light travels s / mu to depth s, so
//!   L = a p(l.z) E int_0^D sigma e^{-sigma s (1 + 1/mu)} ds = a p E (1 - e^{-sigma D k}) / k
//!   with k = 1 + 1/mu.
//! - Light from behind (l.z > 0): it travels (D - s) / mu, so
//!   L = a p E e^{-sigma D / mu} (1 - e^{-sigma D c}) / c with c = 1 - 1/mu.
//!
//! In single mode the vertex also adds a * ambient, and unscattered rays see the
//! background: + a A (1 - e^{-sigma D}) + B e^{-sigma D}.
use crate::common::{homogeneous, image_mean, run, scene};
use glam::Vec3;
use lightprop_reference::{Mode, RenderSettings};
use lightprop_scene::{Aabb, Camera, Light, henyey_greenstein};

#[test]
fn thin_slab_matches_the_closed_form() {
    let (sigma, depth, albedo, e, g) = (1.0f64, 0.5f64, 0.8f64, 3.0f64, 0.5f32);
    let (ambient, background) = (0.2f64, 0.3f64);
    for l in [
        Vec3::new(0.3, 0.2, -1.0).normalize(),
        Vec3::new(0.3, 0.2, 1.0).normalize(),
    ] {
        let mu = l.z.abs() as f64;
        let p = henyey_greenstein(g, l.z) as f64;
        let single = if l.z < 0.0 {
            let k = 1.0 + 1.0 / mu;
            albedo * p * e * (1.0 - (-sigma * depth * k).exp()) / k
        } else {
            let c = 1.0 - 1.0 / mu;
            albedo * p * e * (-sigma * depth / mu).exp() * (1.0 - (-sigma * depth * c).exp()) / c
        };
        let t_eye = (-sigma * depth).exp();
        let expected = single + albedo * ambient * (1.0 - t_eye) + background * t_eye;

        let bounds = Aabb {
            min: Vec3::new(-2.0, -2.0, 0.0),
            max: Vec3::new(2.0, 2.0, depth as f32),
        };
        let mut s = scene(
            Camera::Orthographic {
                eye: Vec3::new(0.0, 0.0, 5.0),
                target: Vec3::ZERO,
                up: Vec3::Y,
                height: 0.4,
            },
            vec![Light::Directional {
                direction: l,
                irradiance: Vec3::splat(e as f32),
            }],
            vec![homogeneous(
                bounds,
                sigma as f32,
                Vec3::splat(albedo as f32),
            )],
            vec![],
        );
        s.phase_g = g;
        s.ambient = Vec3::splat(ambient as f32);
        s.background = Vec3::splat(background as f32);
        let settings = RenderSettings {
            width: 32,
            height: 32,
            mode: Mode::Single,
            spp: 64,
            ..RenderSettings::default()
        };
        check(&s, &settings, expected, &format!("single, l {l}"));
        // Multiple mode cut at one scattering event is the same estimator without the
        // per-vertex ambient (its ambient is environment light reached after a bounce).
        let depth_one = RenderSettings {
            mode: Mode::Multiple,
            max_depth: 1,
            ..settings
        };
        check(
            &s,
            &depth_one,
            expected - albedo * ambient * (1.0 - t_eye),
            &format!("multiple depth 1, l {l}"),
        );
    }
}

/// All pixels see the same slab: compare the image mean, whose standard error is
/// sqrt(sum se_i^2) / N from the per-pixel standard errors. Tolerance 4 se.
fn check(s: &lightprop_scene::Scene, settings: &RenderSettings, expected: f64, what: &str) {
    let (mean, se) = image_mean(&run(s, settings));
    println!("{what}: {mean:.5} vs {expected:.5} (se {se:.2e})");
    assert!(se < 0.01 * expected, "the test must resolve 1%: se {se}");
    assert!(
        (mean - expected).abs() <= 4.0 * se,
        "{what}: {mean} vs {expected} (se {se})"
    );
}
