use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::f32::consts::PI;

/// A light source. Quantities are physical: directional lights give irradiance, point and
/// spot lights intensity (W/sr), area lights radiance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Light {
    /// Parallel light travelling along `direction`.
    Directional { direction: Vec3, irradiance: Vec3 },
    /// Isotropic point light; `falloff` (default true) applies the inverse-square law.
    Point {
        position: Vec3,
        intensity: Vec3,
        #[serde(default = "yes")]
        falloff: bool,
    },
    /// Spot light pointing along `direction`, full intensity inside `inner_deg`, fading to zero
    /// at `outer_deg` (half-angles). `texture` is an image projected through the cone
    /// (a projective textured light), relative to the scene file.
    Spot {
        position: Vec3,
        direction: Vec3,
        intensity: Vec3,
        outer_deg: f32,
        #[serde(default)]
        inner_deg: f32,
        #[serde(default = "yes")]
        falloff: bool,
        #[serde(default)]
        texture: Option<String>,
    },
    /// One-sided rectangular emitter facing `direction`, `size` = (width, height) along
    /// axes built from `up`.
    RectArea {
        center: Vec3,
        direction: Vec3,
        #[serde(default = "up_y")]
        up: Vec3,
        size: (f32, f32),
        radiance: Vec3,
    },
    /// One-sided disk emitter facing `direction`.
    DiskArea {
        center: Vec3,
        direction: Vec3,
        radius: f32,
        radiance: Vec3,
    },
}

fn yes() -> bool {
    true
}

fn up_y() -> Vec3 {
    Vec3::Y
}

/// Unoccluded light arriving at a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSample {
    /// Unit direction the light travels at the point (from the light toward the point).
    pub propagation: Vec3,
    /// Distance to the light (infinite for directional lights).
    pub distance: f32,
    /// Irradiance on a surface facing the light, before any occlusion (W/m^2 per channel).
    pub irradiance: Vec3,
}

impl Light {
    /// Light position, or `None` for directional lights.
    pub fn position(&self) -> Option<Vec3> {
        match self {
            Light::Directional { .. } => None,
            Light::Point { position, .. } | Light::Spot { position, .. } => Some(*position),
            Light::RectArea { center, .. } | Light::DiskArea { center, .. } => Some(*center),
        }
    }

    /// The propagation direction used to choose the slice axis: the light's direction, or
    /// from its position toward `target` (the volume centre).
    pub fn propagation_toward(&self, target: Vec3) -> Vec3 {
        match self {
            Light::Directional { direction, .. } => direction.normalize(),
            _ => (target - self.position().unwrap_or(Vec3::ZERO)).normalize_or(Vec3::NEG_Y),
        }
    }

    /// The light's power term: irradiance, intensity or radiance, by kind.
    pub fn color(&self) -> Vec3 {
        match self {
            Light::Directional { irradiance, .. } => *irradiance,
            Light::Point { intensity, .. } | Light::Spot { intensity, .. } => *intensity,
            Light::RectArea { radiance, .. } | Light::DiskArea { radiance, .. } => *radiance,
        }
    }

    /// The same light with power term `c`.
    pub fn with_color(&self, c: Vec3) -> Light {
        let mut l = self.clone();
        match &mut l {
            Light::Directional { irradiance, .. } => *irradiance = c,
            Light::Point { intensity, .. } | Light::Spot { intensity, .. } => *intensity = c,
            Light::RectArea { radiance, .. } | Light::DiskArea { radiance, .. } => *radiance = c,
        }
        l
    }

    /// Whether `other` emits from the same place, in the same directions and with the same
    /// shape (only the power may differ): then the two add exactly into one light.
    pub fn same_emitter(&self, other: &Light) -> bool {
        let (a, b) = (self.with_color(Vec3::ZERO), other.with_color(Vec3::ZERO));
        match (&a, &b) {
            (
                Light::Directional { direction: d1, .. },
                Light::Directional { direction: d2, .. },
            ) => d1.normalize().dot(d2.normalize()) > 1.0 - 1e-7,
            _ => a == b,
        }
    }

    /// Area of an area light's emitting surface (zero for other lights).
    pub fn area(&self) -> f32 {
        match self {
            Light::RectArea { size, .. } => size.0 * size.1,
            Light::DiskArea { radius, .. } => PI * radius * radius,
            _ => 0.0,
        }
    }

    /// Rectangle light frame: (centre, normal, half-width axis, half-height axis).
    pub fn rect_frame(&self) -> Option<(Vec3, Vec3, Vec3, Vec3)> {
        match self {
            Light::RectArea {
                center,
                direction,
                up,
                size,
                ..
            } => {
                let n = direction.normalize();
                let u = n.cross(*up).normalize_or(n.any_orthonormal_vector());
                let v = u.cross(n);
                Some((*center, n, u * (0.5 * size.0), v * (0.5 * size.1)))
            }
            _ => None,
        }
    }

    /// Light arriving at `p`, unoccluded. Area lights are treated as a point at their centre
    /// with intensity L * A * cos(emission angle), times r^2 / (r^2 + A / pi) (exact on the
    /// axis of a disk of the same area); the reference samples their area instead.
    /// `texture` is the projected texture for spot lights (value in [0,1] per channel at
    /// uv), if one is loaded.
    pub fn sample_at(&self, p: Vec3, texture: Option<&dyn Fn(f32, f32) -> Vec3>) -> LightSample {
        match self {
            Light::Directional {
                direction,
                irradiance,
            } => LightSample {
                propagation: direction.normalize(),
                distance: f32::INFINITY,
                irradiance: *irradiance,
            },
            Light::Point {
                position,
                intensity,
                falloff,
            } => {
                let d = p - *position;
                let r2 = d.length_squared().max(1e-12);
                let scale = if *falloff { 1.0 / r2 } else { 1.0 };
                LightSample {
                    propagation: d / r2.sqrt(),
                    distance: r2.sqrt(),
                    irradiance: *intensity * scale,
                }
            }
            Light::Spot {
                position,
                direction,
                intensity,
                outer_deg,
                inner_deg,
                falloff,
                ..
            } => {
                let d = p - *position;
                let r2 = d.length_squared().max(1e-12);
                let w = d / r2.sqrt();
                let scale = if *falloff { 1.0 / r2 } else { 1.0 };
                let cone = spot_cone(direction.normalize(), w, *inner_deg, *outer_deg);
                let tex = match texture {
                    Some(f) if cone > 0.0 => {
                        let (u, v) = spot_uv(direction.normalize(), w, *outer_deg);
                        f(u, v)
                    }
                    _ => Vec3::ONE,
                };
                LightSample {
                    propagation: w,
                    distance: r2.sqrt(),
                    irradiance: *intensity * (scale * cone) * tex,
                }
            }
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
            } => {
                let d = p - *center;
                let r2 = d.length_squared().max(1e-12);
                let w = d / r2.sqrt();
                let cos_e = direction.normalize().dot(w).max(0.0);
                // r^2 / (r^2 + A / pi): the exact on-axis factor of a disk of the same area.
                let a = self.area();
                LightSample {
                    propagation: w,
                    distance: r2.sqrt(),
                    irradiance: *radiance * (a * cos_e / (r2 + a / PI)),
                }
            }
        }
    }

    pub(crate) fn validate(&self, field: &str) -> Result<(), (String, String)> {
        let bad_dir = |d: &Vec3| !d.is_finite() || d.length() < 1e-6;
        let far = |f: &str, p: &Vec3| -> Result<(), (String, String)> {
            crate::spec::check_point(p).map_err(|m| (format!("{field}.{f}"), m))
        };
        let max = crate::spec::MAX_WORLD_SIZE;
        let bad_col = |c: &Vec3| !c.is_finite() || c.min_element() < 0.0;
        let err = |f: &str, m: &str| Err((format!("{field}.{f}"), m.to_string()));
        match self {
            Light::Directional {
                direction,
                irradiance,
            } => {
                if bad_dir(direction) {
                    return err("direction", "must be a finite, non-zero vector");
                }
                if bad_col(irradiance) {
                    return err("irradiance", "must be finite and non-negative");
                }
            }
            Light::Point {
                position,
                intensity,
                ..
            } => {
                far("position", position)?;
                if bad_col(intensity) {
                    return err("intensity", "must be finite and non-negative");
                }
            }
            Light::Spot {
                position,
                direction,
                intensity,
                outer_deg,
                inner_deg,
                ..
            } => {
                far("position", position)?;
                if bad_dir(direction) {
                    return err("direction", "must be a finite, non-zero vector");
                }
                if bad_col(intensity) {
                    return err("intensity", "must be finite and non-negative");
                }
                if !(*outer_deg > 0.0 && *outer_deg < 89.0) {
                    return err("outer_deg", "must be in (0, 89) degrees");
                }
                if !(*inner_deg >= 0.0 && inner_deg <= outer_deg) {
                    return err("inner_deg", "must be in [0, outer_deg]");
                }
            }
            Light::RectArea {
                center,
                direction,
                up,
                size,
                radiance,
            } => {
                far("center", center)?;
                if bad_dir(direction) {
                    return err("direction", "must be a finite, non-zero vector");
                }
                if !(size.0 > 0.0 && size.1 > 0.0 && size.0 <= max && size.1 <= max) {
                    return Err((
                        format!("{field}.size"),
                        format!(
                            "({}, {}): width and height must be positive, at most {max:e}",
                            size.0, size.1
                        ),
                    ));
                }
                if bad_dir(up) || direction.normalize().cross(up.normalize()).length() < 1e-3 {
                    return Err((
                        format!("{field}.up"),
                        format!(
                            "{up} must be a finite vector not parallel to direction {direction} \
                             (it orients the rectangle's height); e.g. (0, 0, 1) for a light \
                             facing down"
                        ),
                    ));
                }
                if bad_col(radiance) {
                    return err("radiance", "must be finite and non-negative");
                }
            }
            Light::DiskArea {
                center,
                direction,
                radius,
                radiance,
            } => {
                far("center", center)?;
                if bad_dir(direction) {
                    return err("direction", "must be a finite, non-zero vector");
                }
                if !(*radius > 0.0 && *radius <= max) {
                    return Err((
                        format!("{field}.radius"),
                        format!("{radius} must be positive, at most {max:e} world units"),
                    ));
                }
                if bad_col(radiance) {
                    return err("radiance", "must be finite and non-negative");
                }
            }
        }
        Ok(())
    }
}

/// Smooth spot cone factor in [0, 1] for a unit direction `w` from the light.
pub(crate) fn spot_cone(axis: Vec3, w: Vec3, inner_deg: f32, outer_deg: f32) -> f32 {
    let c = axis.dot(w);
    let co = outer_deg.to_radians().cos();
    let ci = inner_deg.to_radians().cos();
    if c <= co {
        0.0
    } else if c >= ci || (ci - co) < 1e-6 {
        1.0
    } else {
        let t = (c - co) / (ci - co);
        t * t * (3.0 - 2.0 * t)
    }
}

/// The spot texture's frame around a unit `axis`: (right, up), both perpendicular to it.
/// The GPU uniforms carry the same frame.
pub fn spot_frame(axis: Vec3) -> (Vec3, Vec3) {
    let right = axis
        .cross(if axis.y.abs() < 0.99 {
            Vec3::Y
        } else {
            Vec3::X
        })
        .normalize();
    (right, right.cross(axis))
}

/// The cone factor (`spot_cone`) of the direction whose projective texture coordinates
/// (`spot_uv`) are (u, v): what a texture over the cone must hold to carry the spot's fade
/// (the Mitsuba export bakes it, since Mitsuba fades linearly in the angle).
pub fn spot_cone_at_uv(u: f32, v: f32, inner_deg: f32, outer_deg: f32) -> f32 {
    let t = outer_deg.to_radians().tan();
    let (a, b) = ((2.0 * u - 1.0) * t, (1.0 - 2.0 * v) * t);
    let w = Vec3::new(a, b, 1.0).normalize();
    spot_cone(Vec3::Z, w, inner_deg, outer_deg)
}

/// Projective texture coordinates of direction `w` inside a spot cone: the cone's
/// outer angle maps to the texture's inscribed circle.
pub(crate) fn spot_uv(axis: Vec3, w: Vec3, outer_deg: f32) -> (f32, f32) {
    let (right, up) = spot_frame(axis);
    let z = axis.dot(w).max(1e-6);
    let t = outer_deg.to_radians().tan();
    (
        0.5 + 0.5 * right.dot(w) / z / t,
        0.5 - 0.5 * up.dot(w) / z / t,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_light_inverse_square() {
        let l = Light::Point {
            position: Vec3::ZERO,
            intensity: Vec3::splat(4.0),
            falloff: true,
        };
        let s = l.sample_at(Vec3::new(0.0, -2.0, 0.0), None);
        assert!((s.irradiance.x - 1.0).abs() < 1e-6);
        assert!((s.propagation - Vec3::NEG_Y).length() < 1e-6);
    }

    #[test]
    fn the_cone_at_a_texture_point_is_the_cone_of_its_direction() {
        let axis = Vec3::new(0.3, -1.0, 0.2).normalize();
        let (right, up) = spot_frame(axis);
        for (a, b) in [(0.0, 0.0), (0.2, -0.1), (-0.35, 0.3), (0.5, 0.5)] {
            let w = (axis + right * a + up * b).normalize();
            let (u, v) = spot_uv(axis, w, 40.0);
            let want = spot_cone(axis, w, 12.0, 40.0);
            let got = spot_cone_at_uv(u, v, 12.0, 40.0);
            assert!(
                (got - want).abs() < 1e-5,
                "({a}, {b}): {got} against {want}"
            );
        }
    }

    #[test]
    fn spot_cone_edges() {
        assert_eq!(spot_cone(Vec3::Z, Vec3::Z, 10.0, 20.0), 1.0);
        assert_eq!(spot_cone(Vec3::Z, Vec3::X, 10.0, 20.0), 0.0);
    }
}

/// An image projected through a spot light's cone, RGBA8, rows top first.
#[derive(Clone, Debug, PartialEq)]
pub struct SpotTexture {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
}

impl SpotTexture {
    /// Load a PNG (or any format the `image` crate reads).
    pub fn load(path: &std::path::Path) -> Result<SpotTexture, crate::SceneError> {
        let img = image::open(path)
            .map_err(|e| crate::SceneError::Asset {
                path: path.to_path_buf(),
                message: format!("cannot load the spot texture: {e}"),
            })?
            .to_rgba8();
        Ok(SpotTexture {
            width: img.width(),
            height: img.height(),
            rgba: img.into_raw(),
        })
    }

    /// Bilinear sample at uv in [0,1]^2 with clamp-to-edge, linear 0..1 per channel (as the
    /// GPU's Rgba8Unorm sampler).
    pub fn sample(&self, u: f32, v: f32) -> Vec3 {
        let (w, h) = (self.width as i64, self.height as i64);
        let x = u * w as f32 - 0.5;
        let y = v * h as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let texel = |xi: i64, yi: i64| {
            let i = 4 * (yi.clamp(0, h - 1) * w + xi.clamp(0, w - 1)) as usize;
            Vec3::new(
                self.rgba[i] as f32,
                self.rgba[i + 1] as f32,
                self.rgba[i + 2] as f32,
            ) / 255.0
        };
        let (x0, y0) = (x0 as i64, y0 as i64);
        let top = texel(x0, y0).lerp(texel(x0 + 1, y0), fx);
        let bottom = texel(x0, y0 + 1).lerp(texel(x0 + 1, y0 + 1), fx);
        top.lerp(bottom, fy)
    }
}
