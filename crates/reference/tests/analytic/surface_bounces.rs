//! `surface_bounces`: the limit on surface bounces in multiple mode. `Some(0)` is full medium
//! multiple scattering with surfaces lit by direct light only; it must lie between single
//! scattering and full transport, equal full transport where there are no surfaces, and give
//! a surface's closed-form direct light where a neighbour would add interreflection.
use crate::common::{homogeneous, image_mean, plane, run, scene, top_down};
use glam::Vec3;
use lightprop_reference::{Mode, RenderSettings};
use lightprop_scene::{Aabb, Camera, Light, Material, MeshSource, MeshSpec, Transform};
use std::f64::consts::PI;

const W: u32 = 24;

fn settings(mode: Mode, surface_bounces: Option<u32>, spp: u32) -> RenderSettings {
    RenderSettings {
        width: W,
        height: W,
        mode,
        spp,
        seed: 7,
        surface_bounces,
        ..RenderSettings::default()
    }
}

/// A fog slab (optical depth 2, albedo 0.9) lying on a bright floor, lit obliquely, seen
/// from 45 degrees: light reflected off the floor lights the slab from below.
fn slab_on_a_floor() -> lightprop_scene::Scene {
    scene(
        Camera::Perspective {
            eye: Vec3::new(0.0, 2.2, 2.2),
            target: Vec3::new(0.0, 0.1, 0.0),
            up: Vec3::Y,
            fov_y_deg: 40.0,
        },
        vec![Light::Directional {
            direction: Vec3::new(0.3, -1.0, -0.2),
            irradiance: Vec3::splat(3.0),
        }],
        vec![homogeneous(
            Aabb {
                min: Vec3::new(-1.0, 0.0, -1.0),
                max: Vec3::new(1.0, 0.5, 1.0),
            },
            4.0,
            Vec3::splat(0.9),
        )],
        vec![plane((6.0, 6.0), Vec3::ZERO, 0.8, 1.0)],
    )
}

#[test]
fn direct_lit_surfaces_lie_between_single_scattering_and_full_transport() {
    // With the same seed a cut path draws the same numbers as the full one up to the cut, so
    // surface_bounces 0 can never exceed full transport in any pixel (up to f32 rounding of
    // the running means, 1e-5 relative). The means must differ by more than 4 standard
    // errors of their difference (the errors are added, not assumed correlated).
    let s = slab_on_a_floor();
    let single = run(&s, &settings(Mode::Single, None, 64));
    let direct = run(&s, &settings(Mode::Multiple, Some(0), 64));
    let one = run(&s, &settings(Mode::Multiple, Some(1), 64));
    let full = run(&s, &settings(Mode::Multiple, None, 64));
    for (i, ((d, o), f)) in direct
        .image
        .data
        .iter()
        .zip(&one.image.data)
        .zip(&full.image.data)
        .enumerate()
    {
        for c in 0..3 {
            assert!(
                d[c] <= o[c] * (1.0 + 1e-5) + 1e-7 && o[c] <= f[c] * (1.0 + 1e-5) + 1e-7,
                "pixel {i} channel {c}: surface bounces 0 {}, 1 {}, full {}",
                d[c],
                o[c],
                f[c]
            );
        }
    }
    let (ms, ss) = image_mean(&single);
    let (md, sd) = image_mean(&direct);
    let (mf, sf) = image_mean(&full);
    println!(
        "single {ms:.5} ± {ss:.5}, surface bounces 0 {md:.5} ± {sd:.5}, full {mf:.5} ± {sf:.5}"
    );
    assert!(
        md - ms > 4.0 * (sd + ss),
        "medium multiple scattering adds nothing: single {ms}, surface bounces 0 {md}"
    );
    assert!(
        mf - md > 4.0 * (sf + sd),
        "the floor's interreflection adds nothing: surface bounces 0 {md}, full {mf}"
    );
}

#[test]
fn without_surfaces_the_limit_changes_nothing() {
    // No surface, so no path is ever cut: the same seed gives the same image, bit for bit.
    let mut s = slab_on_a_floor();
    s.meshes.clear();
    let direct = run(&s, &settings(Mode::Multiple, Some(0), 16));
    let full = run(&s, &settings(Mode::Multiple, None, 16));
    assert_eq!(direct.image.data, full.image.data);
    assert!(full.image.mean()[1] > 0.0);
}

#[test]
fn a_floor_beside_a_lit_wall_gets_only_its_direct_light() {
    // A floor (albedo 0.6) and a wall standing on it, lit at 45 degrees across the wall's lit
    // face; seen from above. With surface_bounces 0 a floor pixel is albedo / pi * E cos 45
    // exactly (a directional light and an opaque shadow ray draw no random numbers), and 0
    // in the wall's shadow; full transport adds the wall's reflected light (measured: about
    // 20% next to the wall), which must exceed 4 standard errors.
    let (e, albedo) = (2.0f64, 0.6f64);
    let wall = MeshSpec {
        source: MeshSource::Box {
            size: Vec3::new(0.05, 1.0, 2.0),
        },
        transform: Transform {
            translate: Vec3::new(0.5, 0.5, 0.0),
            ..Transform::default()
        },
        material: Material {
            albedo: Vec3::splat(0.9),
            opacity: 1.0,
        },
    };
    let s = scene(
        top_down(3.0),
        vec![Light::Directional {
            direction: Vec3::new(-1.0, -1.0, 0.0),
            irradiance: Vec3::splat(e as f32),
        }],
        vec![],
        vec![plane((4.0, 4.0), Vec3::ZERO, albedo as f32, 1.0), wall],
    );
    let direct = run(&s, &settings(Mode::Multiple, Some(0), 16));
    let full = run(&s, &settings(Mode::Multiple, None, 64));
    let expected = albedo / PI * e * std::f64::consts::FRAC_1_SQRT_2;
    // Columns 17..=20 cover x in [0.625, 1.0]: lit floor beside the wall (its top is at
    // x 0.475..0.525). The wall shadows x in [-0.525, 0.475]; columns 9..=14 cover
    // x in [-0.375, 0.375]. Rows 6..18 stay within the wall's length.
    for y in 6..18 {
        for x in 17..=20 {
            let got = direct.image.get(x, y)[1] as f64;
            assert!(
                (got - expected).abs() <= 1e-5 * expected,
                "lit floor pixel ({x}, {y}): {got}, closed form {expected}"
            );
            let f = full.image.get(x, y)[1] as f64;
            let se = full.std_error.get(x, y)[1] as f64;
            if x == 17 {
                assert!(
                    f - expected > 4.0 * se,
                    "pixel ({x}, {y}) next to the wall: full transport {f} adds nothing to the direct {expected} (se {se})"
                );
            }
        }
        for x in 9..=14 {
            assert_eq!(
                direct.image.get(x, y)[1],
                0.0,
                "shadowed floor pixel ({x}, {y})"
            );
        }
    }
}

#[test]
fn single_mode_refuses_a_surface_bounce_limit() {
    let err = settings(Mode::Single, Some(0), 1)
        .validate()
        .unwrap_err()
        .to_string();
    assert!(err.contains("surface_bounces"), "{err}");
}
