//! The viewer's camera control: an orbit about a target (yaw and pitch around the scene's up
//! axis, a distance), panned in the view plane and zoomed along the view, turned back into the
//! scene's [`Camera`] for the renderer. Pure arithmetic, tested without a window.

use glam::Vec3;
use lightprop_scene::{Aabb, Camera};

/// Pitch stays this far (degrees) from straight up or down, where `up` and the view align.
const PITCH_LIMIT_DEG: f32 = 89.0;

/// An orbiting camera: the eye at `distance` from `target`, at `yaw` about `up` and `pitch`
/// above the plane normal to it. The projection (field of view or height) is the scene
/// camera's and stays as it was.
#[derive(Clone, Debug, PartialEq)]
pub struct Orbit {
    pub target: Vec3,
    pub distance: f32,
    /// Degrees about `up`, from the reference direction `forward0`.
    pub yaw: f32,
    /// Degrees above the plane normal to `up`.
    pub pitch: f32,
    up: Vec3,
    /// The horizontal reference direction yaw 0 points the eye along (from the target).
    forward0: Vec3,
    /// The scene camera, whose projection parameters the orbit keeps.
    base: Camera,
}

/// The views the keyboard presets give: along each world axis, and the scene's own camera.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
pub enum Preset {
    /// The scene file's camera.
    Scene,
    /// Looking along -Z (the eye on +Z).
    Front,
    Back,
    Left,
    Right,
    Top,
    Bottom,
}

fn parts(c: &Camera) -> (Vec3, Vec3, Vec3) {
    match c {
        Camera::Perspective {
            eye, target, up, ..
        }
        | Camera::Orthographic {
            eye, target, up, ..
        } => (*eye, *target, *up),
    }
}

/// A unit vector normal to `up` (the reference yaw direction when the eye gives none).
fn any_normal(up: Vec3) -> Vec3 {
    let a = if up.x.abs() < 0.9 { Vec3::X } else { Vec3::Z };
    up.cross(a).cross(up).normalize()
}

impl Orbit {
    /// The orbit that reproduces `camera` exactly (yaw 0 at its eye's direction).
    pub fn from_camera(camera: &Camera) -> Orbit {
        let (eye, target, up) = parts(camera);
        let up = up.normalize_or(Vec3::Y);
        let offset = eye - target;
        let distance = offset.length().max(1e-4);
        let dir = offset / distance;
        let horizontal = dir - up * dir.dot(up);
        let forward0 = horizontal.try_normalize().unwrap_or_else(|| any_normal(up));
        let pitch = dir.dot(up).clamp(-1.0, 1.0).asin().to_degrees();
        Orbit {
            target,
            distance,
            yaw: 0.0,
            pitch: pitch.clamp(-PITCH_LIMIT_DEG, PITCH_LIMIT_DEG),
            up,
            forward0,
            base: camera.clone(),
        }
    }

    /// The unit direction from the target to the eye.
    pub fn direction(&self) -> Vec3 {
        let (sy, cy) = self.yaw.to_radians().sin_cos();
        let (sp, cp) = self.pitch.to_radians().sin_cos();
        let side = self.up.cross(self.forward0);
        (self.forward0 * cy + side * sy) * cp + self.up * sp
    }

    /// The eye position.
    pub fn eye(&self) -> Vec3 {
        self.target + self.direction() * self.distance
    }

    /// The scene camera at this orbit (the base camera's projection).
    pub fn camera(&self) -> Camera {
        let eye = self.eye();
        match &self.base {
            Camera::Perspective { fov_y_deg, .. } => Camera::Perspective {
                eye,
                target: self.target,
                up: self.up,
                fov_y_deg: *fov_y_deg,
            },
            Camera::Orthographic { height, .. } => Camera::Orthographic {
                eye,
                target: self.target,
                up: self.up,
                height: *height * self.distance / self.base_distance(),
            },
        }
    }

    fn base_distance(&self) -> f32 {
        let (eye, target, _) = parts(&self.base);
        (eye - target).length().max(1e-4)
    }

    /// Turns the eye about the target: `yaw` degrees about up, `pitch` degrees towards it.
    pub fn rotate(&mut self, yaw: f32, pitch: f32) {
        if !(yaw.is_finite() && pitch.is_finite()) {
            return;
        }
        self.yaw = (self.yaw + yaw).rem_euclid(360.0);
        self.pitch = (self.pitch + pitch).clamp(-PITCH_LIMIT_DEG, PITCH_LIMIT_DEG);
    }

    /// Moves the target (and the eye with it) in the view plane by `(dx, dy)` in units of the
    /// view's half height at the target: dragging by the view's height moves the scene by it.
    pub fn pan(&mut self, dx: f32, dy: f32) {
        if !(dx.is_finite() && dy.is_finite()) {
            return;
        }
        let forward = -self.direction();
        let right = forward.cross(self.up).normalize_or(any_normal(self.up));
        let up = right.cross(forward);
        let half = self.half_height();
        self.target += (right * dx + up * dy) * half;
    }

    /// The view's half height at the target, world units.
    fn half_height(&self) -> f32 {
        match &self.base {
            Camera::Perspective { fov_y_deg, .. } => {
                self.distance * (fov_y_deg.to_radians() * 0.5).tan()
            }
            Camera::Orthographic { height, .. } => {
                0.5 * height * self.distance / self.base_distance()
            }
        }
    }

    /// Moves the eye towards the target by `factor` (0.5 halves the distance).
    pub fn zoom(&mut self, factor: f32) {
        if factor.is_finite() && factor > 0.0 {
            self.distance = (self.distance * factor).clamp(1e-3, 1e6);
        }
    }

    /// Centres `bounds` and moves the eye back until its bounding sphere fills the view.
    pub fn fit(&mut self, bounds: &Aabb) {
        let centre = (bounds.min + bounds.max) * 0.5;
        let radius = ((bounds.max - bounds.min).length() * 0.5).max(1e-3);
        self.target = centre;
        let half = match &self.base {
            Camera::Perspective { fov_y_deg, .. } => (fov_y_deg.to_radians() * 0.5).tan(),
            // An orthographic view scales its height with the distance (`camera`).
            Camera::Orthographic { height, .. } => 0.5 * height / self.base_distance(),
        };
        self.distance = radius / half.clamp(1e-3, 1e3) * 1.1;
    }

    /// One of the axis views (or the scene's own camera), at the current distance.
    pub fn preset(&mut self, preset: Preset) {
        let dir = match preset {
            Preset::Scene => {
                *self = Orbit::from_camera(&self.base);
                return;
            }
            Preset::Front => Vec3::Z,
            Preset::Back => -Vec3::Z,
            Preset::Left => -Vec3::X,
            Preset::Right => Vec3::X,
            Preset::Top => Vec3::Y,
            Preset::Bottom => -Vec3::Y,
        };
        let horizontal = dir - self.up * dir.dot(self.up);
        if let Some(h) = horizontal.try_normalize() {
            let side = self.up.cross(self.forward0);
            self.yaw = h.dot(side).atan2(h.dot(self.forward0)).to_degrees();
        }
        self.pitch = dir
            .dot(self.up)
            .clamp(-1.0, 1.0)
            .asin()
            .to_degrees()
            .clamp(-PITCH_LIMIT_DEG, PITCH_LIMIT_DEG);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn perspective(eye: Vec3, target: Vec3) -> Camera {
        Camera::Perspective {
            eye,
            target,
            up: Vec3::Y,
            fov_y_deg: 40.0,
        }
    }

    #[test]
    fn an_orbit_built_from_a_camera_gives_that_camera_back() {
        for eye in [
            Vec3::new(3.0, 1.0, -2.0),
            Vec3::new(0.1, -4.0, 0.3),
            Vec3::new(-1.0, 0.5, 6.0),
        ] {
            let c = perspective(eye, Vec3::new(0.2, 0.1, -0.3));
            let o = Orbit::from_camera(&c);
            assert!((o.eye() - eye).length() < 1e-4, "{:?} != {eye}", o.eye());
        }
    }

    #[test]
    fn rotating_keeps_the_distance_and_a_full_turn_comes_back() {
        let c = perspective(Vec3::new(2.0, 1.0, 3.0), Vec3::ZERO);
        let mut o = Orbit::from_camera(&c);
        let start = o.eye();
        o.rotate(90.0, 0.0);
        assert!((o.eye().length() - start.length()).abs() < 1e-4);
        assert!(o.eye().dot(start).abs() < start.length_squared() * 0.6);
        for _ in 0..3 {
            o.rotate(90.0, 0.0);
        }
        assert!((o.eye() - start).length() < 1e-3);
    }

    #[test]
    fn pitch_stops_short_of_the_pole_and_bad_input_changes_nothing() {
        let mut o = Orbit::from_camera(&perspective(Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO));
        o.rotate(0.0, 500.0);
        assert_eq!(o.pitch, PITCH_LIMIT_DEG);
        let before = o.clone();
        o.rotate(f32::NAN, 1.0);
        o.pan(f32::INFINITY, 0.0);
        o.zoom(-2.0);
        o.zoom(f32::NAN);
        assert_eq!(o, before);
    }

    #[test]
    fn panning_moves_eye_and_target_together_across_the_view() {
        let mut o = Orbit::from_camera(&perspective(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO));
        let eye = o.eye();
        o.pan(1.0, 0.0);
        let moved = o.target;
        assert!(moved.x > 0.0 && moved.y.abs() < 1e-5 && moved.z.abs() < 1e-5);
        assert!(((o.eye() - eye) - moved).length() < 1e-4);
        let half = 5.0 * (20.0f32).to_radians().tan();
        assert!((moved.x - half).abs() < 1e-4);
    }

    #[test]
    fn fit_puts_the_whole_box_inside_the_view() {
        let mut o = Orbit::from_camera(&perspective(Vec3::new(0.0, 0.0, 50.0), Vec3::ONE));
        let b = Aabb {
            min: Vec3::splat(-1.0),
            max: Vec3::new(1.0, 2.0, 1.0),
        };
        o.fit(&b);
        assert_eq!(o.target, Vec3::new(0.0, 0.5, 0.0));
        let radius = (b.max - b.min).length() * 0.5;
        // The bounding sphere subtends no more than the vertical field of view.
        let half_angle = (radius / o.distance).asin().to_degrees();
        assert!(half_angle <= 20.0, "{half_angle}");
        assert!(half_angle > 15.0, "{half_angle}: fit should fill the view");
    }

    #[test]
    fn presets_look_along_the_axes() {
        let mut o = Orbit::from_camera(&perspective(Vec3::new(1.0, 2.0, 3.0), Vec3::ZERO));
        o.preset(Preset::Right);
        assert!(
            (o.direction() - Vec3::X).length() < 1e-4,
            "{:?}",
            o.direction()
        );
        o.preset(Preset::Front);
        assert!((o.direction() - Vec3::Z).length() < 1e-4);
        o.preset(Preset::Top);
        assert!(o.direction().y > 0.99);
        o.preset(Preset::Scene);
        assert!((o.eye() - Vec3::new(1.0, 2.0, 3.0)).length() < 1e-4);
    }
}
