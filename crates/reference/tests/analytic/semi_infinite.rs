//! Multiple scattering of a lit medium against Chandrasekhar's exact solution: the diffuse
//! reflection of a semi-infinite, isotropically scattering medium of albedo w under a
//! collimated beam of irradiance E (normal to the beam), incident at mu0 = |l.n|, seen at
//! mu = |v.n|:
//!
//!   L(mu) = E w / (4 pi) * mu0 / (mu + mu0) * H(mu) H(mu0),
//!
//! with Chandrasekhar's H-function, solved here in the form
//! 1 / H(mu) = sqrt(1 - w) + (w/2) int_0^1 t H(t) / (mu + t) dt by fixed-point iteration on
//! 64-point Gauss-Legendre nodes (damped), and checked against his table and the moment identity
//! int_0^1 H = (2/w) (1 - sqrt(1 - w)). With H = 1 the formula is single scattering, so the test holds every
//! bounce the reference adds, all lit by next-event estimation. The camera and the light are
//! oblique and at different azimuths (for isotropic scattering the answer depends on mu and
//! mu0 only).
//!
//! "Semi-infinite" is a slab 30 mean free paths deep and 80 wide: at albedo 0.9 light
//! diffuses about 1.8 free paths before it is absorbed, so what the finite size removes is
//! far below the test's resolution.
use crate::common::{homogeneous, image_mean, run, scene};
use glam::Vec3;
use lightprop_reference::{Mode, RenderSettings};
use lightprop_scene::{Aabb, Camera, Light};

/// 64-point Gauss-Legendre nodes and weights on [0, 1] (Newton on the Legendre polynomial).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 0.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-15 {
                    break;
                }
            }
            let w = 2.0 / ((1.0 - x * x) * dp * dp);
            ((x + 1.0) / 2.0, w / 2.0)
        })
        .collect()
}

/// Chandrasekhar's H-function for isotropic scattering of albedo `w`.
fn h_function(w: f64, mu: f64) -> f64 {
    let nodes = gauss_legendre(64);
    let mut h: Vec<f64> = vec![1.0; nodes.len()];
    let at = |h: &[f64], m: f64| {
        let integral: f64 = nodes
            .iter()
            .zip(h)
            .map(|(&(t, wt), &ht)| wt * t * ht / (m + t))
            .sum();
        1.0 / ((1.0 - w).sqrt() + 0.5 * w * integral)
    };
    for _ in 0..10_000 {
        // Damped: the plain map x -> 1/x-like step oscillates at w = 1.
        let next: Vec<f64> = nodes
            .iter()
            .zip(&h)
            .map(|(&(t, _), &old)| 0.5 * (old + at(&h, t)))
            .collect();
        let change = next
            .iter()
            .zip(&h)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        h = next;
        if change < 1e-14 {
            break;
        }
    }
    at(&h, mu)
}

#[test]
fn the_h_function_matches_chandrasekhars_table_and_its_moment() {
    // Conservative isotropic scattering: H(1) = 2.9078 and H(0.5) = 2.0128 (Chandrasekhar,
    // Radiative Transfer, 1950, table XI, to the table's four decimals).
    for (mu, table) in [(1.0, 2.9078), (0.5, 2.0128)] {
        let h = h_function(1.0, mu);
        assert!((h - table).abs() < 2e-4, "H({mu}) = {h}, table {table}");
    }
    let nodes = gauss_legendre(64);
    for w in [0.5, 0.9, 1.0] {
        let moment: f64 = nodes.iter().map(|&(t, wt)| wt * h_function(w, t)).sum();
        let exact = 2.0 / w * (1.0 - (1.0 - w).sqrt());
        assert!(
            (moment - exact).abs() < 1e-6,
            "w {w}: int H = {moment}, exact {exact}"
        );
    }
}

#[test]
fn a_semi_infinite_medium_reflects_as_chandrasekhar_says() {
    let (sigma, albedo, e) = (10.0f32, 0.9f64, 2.0f64);
    let depth = 3.0f32; // 30 free paths
    let view = Vec3::new(0.42, 0.0, 1.0).normalize(); // towards the camera
    let light = Vec3::new(-0.35, -0.55, -1.0).normalize(); // direction the light travels
    let (mu, mu0) = (view.z as f64, -light.z as f64);
    let single = e * albedo / (4.0 * std::f64::consts::PI) * mu0 / (mu + mu0);
    let expected = single * h_function(albedo, mu) * h_function(albedo, mu0);
    println!("mu {mu:.3}, mu0 {mu0:.3}: single {single:.5}, full {expected:.5}");
    let top = Vec3::new(0.0, 0.0, depth);
    let s = scene(
        Camera::Orthographic {
            eye: top + 5.0 * view,
            target: top,
            up: Vec3::Y,
            height: 0.3,
        },
        vec![Light::Directional {
            direction: light,
            irradiance: Vec3::splat(e as f32),
        }],
        vec![homogeneous(
            Aabb {
                min: Vec3::new(-4.0, -4.0, 0.0),
                max: Vec3::new(4.0, 4.0, depth),
            },
            sigma,
            Vec3::splat(albedo as f32),
        )],
        vec![],
    );
    let settings = RenderSettings {
        width: 16,
        height: 16,
        mode: Mode::Multiple,
        spp: 256,
        ..RenderSettings::default()
    };
    let (mean, se) = image_mean(&run(&s, &settings));
    println!("reference {mean:.5} (se {se:.2e}) against {expected:.5}");
    assert!(se < 0.005 * expected, "the test must resolve 0.5%: se {se}");
    // 4 standard errors plus the H-function's error (below 1e-6, by its moment).
    assert!(
        (mean - expected).abs() <= 4.0 * se + 1e-6,
        "multiple scattering {mean} against Chandrasekhar's {expected} (se {se}); single scattering alone is {single}"
    );
}
