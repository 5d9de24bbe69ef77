//! White furnace: an albedo-1 medium under ambient = background = 1 renders exactly 1.
use crate::common::{run, scene};
use glam::Vec3;
use lightprop_reference::{Mode, RenderSettings};
use lightprop_scene::{
    Aabb, Camera, Light, ProceduralKind, ProceduralSpec, TransferFunction, VolumeData, VolumeSpec,
};

fn sphere_scene(ambient: f32, background: f32) -> lightprop_scene::Scene {
    // A ball of radius 0.9 and extinction 6 (optical radius 5.4), strongly forward
    // scattering: many bounces per path before it escapes.
    let ball = VolumeSpec {
        bounds: Some(Aabb {
            min: Vec3::splat(-1.0),
            max: Vec3::splat(1.0),
        }),
        data: VolumeData::Procedural(ProceduralSpec {
            kind: ProceduralKind::Sphere {
                center: Vec3::splat(0.5),
                radius: 0.45,
            },
            resolution: (32, 32, 32),
        }),
        transfer: TransferFunction::linear(6.0, Vec3::ONE),
        shading: None,
    };
    let mut s = scene(
        Camera::Perspective {
            eye: Vec3::new(0.0, 0.0, 4.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_deg: 35.0,
        },
        vec![Light::Directional {
            direction: Vec3::NEG_Y,
            irradiance: Vec3::ZERO,
        }],
        vec![ball],
        vec![],
    );
    s.phase_g = 0.6;
    s.ambient = Vec3::splat(ambient);
    s.background = Vec3::splat(background);
    s
}

#[test]
fn albedo_one_sphere_in_a_white_furnace_renders_one() {
    // Every path either escapes unscattered (background 1) or scatters and escapes (ambient
    // 1) with throughput 1; only Russian roulette on albedo rounding (1 - 6e-8 per bounce)
    // and the max-depth cut could move it. Tolerance: 1e-3 per pixel.
    let s = sphere_scene(1.0, 1.0);
    let settings = RenderSettings {
        width: 24,
        height: 24,
        mode: Mode::Multiple,
        spp: 16,
        ..RenderSettings::default()
    };
    let out = run(&s, &settings);
    for (i, p) in out.image.data.iter().enumerate() {
        assert!(p.iter().all(|v| (v - 1.0).abs() < 1e-3), "pixel {i}: {p:?}");
    }
}

#[test]
fn furnace_light_comes_from_scattering() {
    // Same ball, background 0: a pixel is the probability its ray scatters at least once,
    // 1 - exp(-tau). The centre ray crosses optical depth 10.8 -> 1 - 2e-5; a corner ray
    // misses the ball -> exactly 0. So the furnace above really exercises scattering.
    let s = sphere_scene(1.0, 0.0);
    let settings = RenderSettings {
        width: 24,
        height: 24,
        mode: Mode::Multiple,
        spp: 16,
        ..RenderSettings::default()
    };
    let out = run(&s, &settings);
    let centre = out.image.get(12, 12)[0];
    assert!(centre > 0.99, "{centre}");
    assert_eq!(out.image.get(0, 0), [0.0; 3]);
}
