//! Next-event estimation samples for every light kind.
use crate::sampler::{Rng, sample_disk};
use glam::Vec3;
use lightprop_scene::{Light, SpotTexture};

/// One light sample seen from a point, before occlusion.
#[derive(Clone, Copy, Debug)]
pub struct LightSampleAt {
    /// Unit direction from the point toward the light sample.
    pub to_light: Vec3,
    /// Distance to the light sample (infinite for directional lights).
    pub distance: f32,
    /// Irradiance on a surface facing the sample, already divided by the sampling pdf:
    /// for area lights L * cos_emit / r^2 / pdf_area, else the light's `sample_at`.
    pub irradiance: Vec3,
}

/// Sample `light` as seen from `p`. Area lights are sampled uniformly over their area
/// (one-sided: nothing is emitted behind `direction`); the other kinds are deterministic.
/// `texture` is a spot light's projected texture. `None` when the sample carries no light.
pub fn sample_light(
    light: &Light,
    texture: Option<&SpotTexture>,
    p: Vec3,
    rng: &mut Rng,
) -> Option<LightSampleAt> {
    let (point, normal, radiance, area) = match light {
        Light::RectArea { radiance, .. } => {
            let (c, n, hu, hv) = light.rect_frame()?;
            let (a, b) = (rng.next_f32() * 2.0 - 1.0, rng.next_f32() * 2.0 - 1.0);
            (c + hu * a + hv * b, n, *radiance, light.area())
        }
        Light::DiskArea {
            center,
            direction,
            radius,
            radiance,
        } => {
            let n = direction.normalize();
            let (t, b) = n.any_orthonormal_pair();
            let (x, y) = sample_disk(rng);
            (
                *center + (t * x + b * y) * *radius,
                n,
                *radiance,
                light.area(),
            )
        }
        _ => {
            let lookup = |u: f32, v: f32| texture.map_or(Vec3::ONE, |t| t.sample(u, v));
            let s = light.sample_at(p, texture.map(|_| &lookup as &dyn Fn(f32, f32) -> Vec3));
            if s.irradiance.max_element() <= 0.0 {
                return None;
            }
            return Some(LightSampleAt {
                to_light: -s.propagation,
                distance: s.distance,
                irradiance: s.irradiance,
            });
        }
    };
    let v = point - p;
    let r2 = v.length_squared();
    if r2 <= 1e-12 {
        return None;
    }
    let r = r2.sqrt();
    let to_light = v / r;
    let cos_emit = normal.dot(-to_light);
    if cos_emit <= 0.0 || radiance.max_element() <= 0.0 {
        return None;
    }
    Some(LightSampleAt {
        to_light,
        distance: r,
        irradiance: radiance * (cos_emit * area / r2),
    })
}
