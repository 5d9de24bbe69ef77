//! The frame constants (lightprop_kit::gpu::FrameUniforms) of a slice plan.
use crate::plan::{SliceOrder, SlicePlan};
use glam::Vec3;
use lightprop_kit::gpu::{FrameUniforms, light_kind, v4};
use lightprop_scene::{Camera, Light, Scene};

/// The frame constants of `plan` for `scene`'s camera and key light, at image and
/// light-buffer sizes `image` and `light_size`.
pub fn frame_uniforms(
    scene: &Scene,
    plan: &SlicePlan,
    image: (u32, u32),
    light_size: (u32, u32),
) -> FrameUniforms {
    let cam = &scene.camera;
    let aspect = image.0 as f32 / image.1 as f32;
    let (r, u, f) = cam.basis();
    let (hx, hy) = cam.half_extent(aspect);
    let light = scene.key_light();
    let (pos, dir, color, falloff) = match light {
        // The plan's direction: the propagation the slicing was planned for.
        Light::Directional { irradiance, .. } => (Vec3::ZERO, plan.light_dir, *irradiance, 0.0),
        Light::Point {
            position,
            intensity,
            falloff,
        } => (
            *position,
            Vec3::ZERO,
            *intensity,
            if *falloff { 1.0 } else { 0.0 },
        ),
        Light::Spot {
            position,
            direction,
            intensity,
            falloff,
            ..
        } => (
            *position,
            direction.normalize(),
            *intensity,
            if *falloff { 1.0 } else { 0.0 },
        ),
        Light::RectArea {
            center,
            direction,
            radiance,
            ..
        }
        | Light::DiskArea {
            center,
            direction,
            radiance,
            ..
        } => (
            *center,
            direction.normalize(),
            *radiance * light.area(),
            1.0,
        ),
    };
    let mut spot = [0.0; 4];
    let (mut sr, mut su) = (Vec3::ZERO, Vec3::ZERO);
    if let Light::Spot {
        direction,
        outer_deg,
        inner_deg,
        texture,
        ..
    } = light
    {
        let axis = direction.normalize();
        (sr, su) = lightprop_scene::spot_frame(axis);
        spot = [
            outer_deg.to_radians().cos(),
            inner_deg.to_radians().cos(),
            outer_deg.to_radians().tan(),
            if texture.is_some() { 1.0 } else { 0.0 },
        ];
    }
    let lf = &plan.light_frame;
    let ext = lf.uv_max - lf.uv_min;
    let order = if plan.order == SliceOrder::FrontToBack {
        1.0
    } else {
        -1.0
    };
    FrameUniforms {
        cam_pos: v4(
            cam.eye(),
            if matches!(cam, Camera::Orthographic { .. }) {
                1.0
            } else {
                0.0
            },
        ),
        cam_right: v4(r * hx, 0.0),
        cam_up: v4(u * hy, 0.0),
        cam_fwd: v4(f, 0.0),
        axis: v4(plan.axis, plan.spacing),
        slices: [plan.z0, plan.count as f32, order, lf.z_ref],
        light_pos: v4(pos, light_kind(light) as f32),
        light_dir: v4(dir, falloff),
        light_color: v4(color, light.area()),
        spot,
        spot_right: v4(sr, 0.0),
        spot_up: v4(su, 0.0),
        light_e1: v4(lf.e1, 0.0),
        light_e2: v4(lf.e2, 0.0),
        light_rect: [lf.uv_min.x, lf.uv_min.y, 1.0 / ext.x, 1.0 / ext.y],
        light_size: [
            light_size.0 as f32,
            light_size.1 as f32,
            1.0 / light_size.0 as f32,
            1.0 / light_size.1 as f32,
        ],
        image: [
            image.0 as f32,
            image.1 as f32,
            1.0 / image.0 as f32,
            1.0 / image.1 as f32,
        ],
        background: v4(scene.background, 0.0),
        ambient: v4(scene.ambient, scene.phase_g),
    }
}
