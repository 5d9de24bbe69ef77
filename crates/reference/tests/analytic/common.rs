use glam::Vec3;
use lightprop_reference::{RenderOutput, RenderSettings, render};
use lightprop_scene::{
    Aabb, Camera, Light, Material, Medium, MeshSource, MeshSpec, ProceduralKind, ProceduralSpec,
    Scene, TransferFunction, Transform, VolumeData, VolumeSpec,
};
use std::path::PathBuf;

/// A validated scene from its parts.
pub fn scene(
    camera: Camera,
    lights: Vec<Light>,
    volumes: Vec<VolumeSpec>,
    meshes: Vec<MeshSpec>,
) -> Scene {
    let s = Scene {
        camera,
        lights,
        volumes,
        meshes,
        phase_g: 0.0,
        ambient: Vec3::ZERO,
        background: Vec3::ZERO,
        base_dir: PathBuf::from("."),
        source_name: "<test scene>".into(),
    };
    s.validate().expect("test scene is valid");
    s
}

/// A homogeneous box of extinction `sigma_t` and albedo `albedo`.
pub fn homogeneous(bounds: Aabb, sigma_t: f32, albedo: Vec3) -> VolumeSpec {
    VolumeSpec {
        bounds: Some(bounds),
        data: VolumeData::Procedural(ProceduralSpec {
            kind: ProceduralKind::Homogeneous,
            resolution: (4, 4, 4),
        }),
        transfer: TransferFunction::linear(sigma_t, albedo),
        shading: None,
    }
}

/// A plane (xz, facing +y) of `size`, translated.
pub fn plane(size: (f32, f32), at: Vec3, albedo: f32, opacity: f32) -> MeshSpec {
    MeshSpec {
        source: MeshSource::Plane { size },
        transform: Transform {
            translate: at,
            ..Transform::default()
        },
        material: Material {
            albedo: Vec3::splat(albedo),
            opacity,
        },
    }
}

/// Orthographic camera straight down the -y axis; image x = world +x, image y = world +z.
pub fn top_down(height: f32) -> Camera {
    Camera::Orthographic {
        eye: Vec3::new(0.0, 5.0, 0.0),
        target: Vec3::ZERO,
        up: Vec3::new(0.0, 0.0, -1.0),
        height,
    }
}

/// Render with the given settings.
pub fn run(scene: &Scene, settings: &RenderSettings) -> RenderOutput {
    let medium = Medium::from_scene(scene).expect("medium");
    let out = render(scene, &medium, settings, None).expect("render");
    assert_eq!(out.nonfinite_samples, 0);
    out
}

/// The green channel's image mean and its standard error, sqrt(sum se_i^2) / N from the
/// per-pixel standard errors: for images whose every pixel sees the same answer.
pub fn image_mean(out: &RenderOutput) -> (f64, f64) {
    let n = out.image.data.len() as f64;
    let se = out
        .std_error
        .data
        .iter()
        .map(|v| (v[1] as f64).powi(2))
        .sum::<f64>()
        .sqrt()
        / n;
    (out.image.mean()[1], se)
}

/// Where the ray through image position (px, py) meets the plane y = 0.
pub fn ground_point(camera: &Camera, px: f32, py: f32, w: u32, h: u32) -> Vec3 {
    let ray = camera.ray_pixel(px, py, w, h);
    ray.origin + ray.dir * (-ray.origin.y / ray.dir.y)
}

/// The mean of `f` over a `n` x `n` grid of points in pixel (x, y).
pub fn pixel_average(x: u32, y: u32, n: u32, mut f: impl FnMut(f32, f32) -> f64) -> f64 {
    let mut s = 0.0;
    for j in 0..n {
        for i in 0..n {
            s += f(
                x as f32 + (i as f32 + 0.5) / n as f32,
                y as f32 + (j as f32 + 0.5) / n as f32,
            );
        }
    }
    s / (n * n) as f64
}
