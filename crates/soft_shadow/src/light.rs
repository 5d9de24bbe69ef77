//! The virtual light: an area light projected along the slice axis onto the plane through its
//! centre parallel to the slices (the paper's section 5).

use glam::{Vec2, Vec3};
use lightprop_scene::Light;

/// Shape of a projected light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// A point (or directional) light: hard shadows.
    Point,
    /// `a A + b B` for a, b in [-1, 1].
    Rectangle,
    /// `r (cos t A + sin t B)` for r in [0, 1].
    Disk,
}

/// An area light as the slices see it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VirtualLight {
    pub shape: Shape,
    /// Half axes in light-plane coordinates (along the slicing's e1, e2), world units.
    pub a: Vec2,
    pub b: Vec2,
    /// Angle between the emitter's normal and the slice axis (0: parallel to the slices).
    pub tilt: f32,
    /// Half of the extent the projection drops: the emitter's depth along the slice axis
    /// (world units). The approximation places all of it in the centre's plane.
    pub half_depth: f32,
}

impl VirtualLight {
    /// Project `light` for slices with axis `s` and in-plane basis (e1, e2).
    pub fn new(light: &Light, s: Vec3, e1: Vec3, e2: Vec3) -> VirtualLight {
        let plane = |v: Vec3| Vec2::new(e1.dot(v), e2.dot(v));
        let depth = |u: Vec3, v: Vec3| s.dot(u).abs() + s.dot(v).abs();
        let tilt = |n: Vec3| n.normalize().dot(s).abs().clamp(0.0, 1.0).acos();
        match light {
            Light::RectArea { .. } => {
                let (_, n, hu, hv) = light.rect_frame().expect("a rect light has a frame");
                VirtualLight {
                    shape: Shape::Rectangle,
                    a: plane(hu),
                    b: plane(hv),
                    tilt: tilt(n),
                    half_depth: depth(hu, hv),
                }
            }
            Light::DiskArea {
                direction, radius, ..
            } => {
                let n = direction.normalize();
                let t = n.any_orthonormal_vector();
                let b = n.cross(t);
                VirtualLight {
                    shape: Shape::Disk,
                    a: plane(t * *radius),
                    b: plane(b * *radius),
                    tilt: tilt(n),
                    half_depth: *radius * (1.0 - n.dot(s).powi(2)).max(0.0).sqrt(),
                }
            }
            _ => VirtualLight {
                shape: Shape::Point,
                a: Vec2::ZERO,
                b: Vec2::ZERO,
                tilt: 0.0,
                half_depth: 0.0,
            },
        }
    }

    /// Variance of the projected light's area along e1 and e2 (uniform emission).
    pub fn variance(&self) -> Vec2 {
        let sq = self.a * self.a + self.b * self.b;
        match self.shape {
            Shape::Point => Vec2::ZERO,
            // A uniform parallelogram a A + b B: Var = (A^2 + B^2) / 3 per axis.
            Shape::Rectangle => sq / 3.0,
            // A uniform ellipse with semi-axes A, B: Var = (A^2 + B^2) / 4 per axis.
            Shape::Disk => sq / 4.0,
        }
    }

    /// The shader's shape code (SoftUniforms::params.x).
    pub fn code(&self) -> f32 {
        match self.shape {
            Shape::Point => 0.0,
            Shape::Rectangle => 1.0,
            Shape::Disk => 2.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame() -> (Vec3, Vec3, Vec3) {
        (Vec3::NEG_Y, Vec3::X, Vec3::Z)
    }

    #[test]
    fn a_rectangle_parallel_to_the_slices_keeps_its_size() {
        let (s, e1, e2) = frame();
        let light = Light::RectArea {
            center: Vec3::new(0.0, 4.0, 0.0),
            direction: Vec3::NEG_Y,
            up: Vec3::Z,
            size: (2.0, 1.0),
            radiance: Vec3::ONE,
        };
        let v = VirtualLight::new(&light, s, e1, e2);
        assert_eq!(v.shape, Shape::Rectangle);
        assert!(v.tilt.abs() < 1e-5);
        assert!(v.half_depth.abs() < 1e-6);
        // Half axes 1 and 0.5: variances 1/3 and 0.25/3.
        let var = v.variance();
        assert!((var.x - 1.0 / 3.0).abs() < 1e-5, "{var}");
        assert!((var.y - 0.25 / 3.0).abs() < 1e-5, "{var}");
    }

    #[test]
    fn a_tilted_disk_projects_to_an_ellipse() {
        let (s, e1, e2) = frame();
        let n = Vec3::new(0.0, -1.0, 1.0).normalize();
        let light = Light::DiskArea {
            center: Vec3::new(0.0, 4.0, 0.0),
            direction: n,
            radius: 1.0,
            radiance: Vec3::ONE,
        };
        let v = VirtualLight::new(&light, s, e1, e2);
        assert_eq!(v.shape, Shape::Disk);
        assert!((v.tilt.to_degrees() - 45.0).abs() < 1e-3);
        // Along x the disk keeps its radius, along z it shrinks by cos 45.
        let var = v.variance();
        assert!((var.x - 0.25).abs() < 1e-4, "{var}");
        assert!((var.y - 0.125).abs() < 1e-4, "{var}");
        assert!((v.half_depth - 0.5f32.sqrt()).abs() < 1e-4);
    }

    #[test]
    fn point_lights_have_no_shape() {
        let (s, e1, e2) = frame();
        let light = Light::Point {
            position: Vec3::Y,
            intensity: Vec3::ONE,
            falloff: true,
        };
        let v = VirtualLight::new(&light, s, e1, e2);
        assert_eq!(v.shape, Shape::Point);
        assert_eq!(v.variance(), Vec2::ZERO);
    }
}
