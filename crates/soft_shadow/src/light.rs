//! The virtual light: an area light projected onto the plane through its centre parallel to
//! the slices (the paper's section 5), along the light's propagation direction.
//!
//! Why along the light: a light point `y` a distance `delta` off that plane (along the slice
//! axis s) shadows the receiver through an occluder `o` exactly as the point where the line
//! from `y` through `o` meets the plane does. That line runs along the light's propagation
//! direction d (up to the light's angular size seen from the occluder), so the point is
//! `y - d delta / (s.d)`. Projecting along s instead is exact only when s = d: with half-angle
//! slicing s lies up to 45 degrees off d, and a light facing along d then came out
//! `cos^2` of its true size along the tilt (half at 45 degrees).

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
    /// (world units). The per-slice blur places all of it in the centre's plane.
    pub half_depth: f32,
    /// The true emitter's offset along s per unit of each half axis: the light point
    /// `a A + b B` lies `a depth.x + b depth.y` off the plane.
    pub depth: Vec2,
    /// The propagation direction's in-plane lean per unit of s, `(e1.d, e2.d) / (s.d)`: the
    /// true light point sits at in-plane offset `a A + b B + lean * (its depth)`.
    pub lean: Vec2,
}

impl VirtualLight {
    /// Project `light` for slices with axis `s` and in-plane basis (e1, e2), along the light's
    /// propagation direction `d` toward the content (the slice planner's `light_dir`; with
    /// half-angle slicing `s.d >= cos 45`).
    pub fn new(light: &Light, s: Vec3, d: Vec3, e1: Vec3, e2: Vec3) -> VirtualLight {
        let sd = s.dot(d);
        let d = if sd.abs() > 1e-3 { d / sd } else { s };
        let plane = |v: Vec3| {
            let v = v - d * s.dot(v);
            Vec2::new(e1.dot(v), e2.dot(v))
        };
        let lean = Vec2::new(e1.dot(d), e2.dot(d));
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
                    depth: Vec2::new(s.dot(hu), s.dot(hv)),
                    lean,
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
                    depth: Vec2::new(s.dot(t), s.dot(b)) * *radius,
                    lean,
                }
            }
            _ => VirtualLight {
                shape: Shape::Point,
                a: Vec2::ZERO,
                b: Vec2::ZERO,
                tilt: 0.0,
                half_depth: 0.0,
                depth: Vec2::ZERO,
                lean: Vec2::ZERO,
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
        let v = VirtualLight::new(&light, s, s, e1, e2);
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
        let v = VirtualLight::new(&light, s, s, e1, e2);
        assert_eq!(v.shape, Shape::Disk);
        assert!((v.tilt.to_degrees() - 45.0).abs() < 1e-3);
        // Along x the disk keeps its radius, along z it shrinks by cos 45.
        let var = v.variance();
        assert!((var.x - 0.25).abs() < 1e-4, "{var}");
        assert!((var.y - 0.125).abs() < 1e-4, "{var}");
        assert!((v.half_depth - 0.5f32.sqrt()).abs() < 1e-4);
    }

    #[test]
    fn a_light_facing_along_its_direction_projects_along_it() {
        // A square light facing straight down (d = -y), slices tilted 30 degrees about z: on
        // the plane through the centre perpendicular to s, the square's x half axis projected
        // along d is 1 / cos 30 long (along s it would be cos 30).
        let d = Vec3::NEG_Y;
        let t = 30f32.to_radians();
        let s = Vec3::new(t.sin(), -t.cos(), 0.0);
        let e1 = Vec3::new(t.cos(), t.sin(), 0.0);
        let e2 = Vec3::Z;
        let light = Light::RectArea {
            center: Vec3::new(0.0, 4.0, 0.0),
            direction: d,
            up: Vec3::Z,
            size: (2.0, 2.0),
            radiance: Vec3::ONE,
        };
        let v = VirtualLight::new(&light, s, d, e1, e2);
        let half = |h: Vec2| h.length();
        let (ax, az) = if v.a.x.abs() > v.b.x.abs() {
            (v.a, v.b)
        } else {
            (v.b, v.a)
        };
        assert!((half(ax) - 1.0 / t.cos()).abs() < 1e-4, "{v:?}");
        assert!((half(az) - 1.0).abs() < 1e-5, "{v:?}");
        // The same light under untilted slices keeps its size.
        let flat = VirtualLight::new(&light, d, d, Vec3::X, Vec3::Z);
        assert!(
            (flat.variance() - Vec2::splat(1.0 / 3.0))
                .abs()
                .max_element()
                < 1e-5
        );
        // Each projected point lies on the line through the light point along d, and the
        // depth and lean give the light point back from it.
        for (fa, fb) in [(1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (-0.5, 0.25)] {
            let (_, _, hu, hv) = light.rect_frame().unwrap();
            let h = hu * fa + hv * fb;
            let p = h - d * (s.dot(h) / s.dot(d));
            assert!(s.dot(p).abs() < 1e-5);
            assert!((p - h).cross(d).length() < 1e-5);
            let q = v.a * fa + v.b * fb;
            assert!(
                (q - Vec2::new(e1.dot(p), e2.dot(p))).length() < 1e-5,
                "{q} {p}"
            );
            let depth = v.depth.x * fa + v.depth.y * fb;
            assert!((depth - s.dot(h)).abs() < 1e-5);
            let back = q + v.lean * depth;
            assert!(
                (back - Vec2::new(e1.dot(h), e2.dot(h))).length() < 1e-5,
                "{back} {h}"
            );
        }
    }

    #[test]
    fn point_lights_have_no_shape() {
        let (s, e1, e2) = frame();
        let light = Light::Point {
            position: Vec3::Y,
            intensity: Vec3::ONE,
            falloff: true,
        };
        let v = VirtualLight::new(&light, s, s, e1, e2);
        assert_eq!(v.shape, Shape::Point);
        assert_eq!(v.variance(), Vec2::ZERO);
    }
}
