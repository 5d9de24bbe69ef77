use glam::Vec3;
use serde::{Deserialize, Serialize};

/// The eye: perspective or orthographic, looking from `eye` toward `target`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Camera {
    /// Pinhole camera with a vertical field of view in degrees.
    Perspective {
        eye: Vec3,
        target: Vec3,
        #[serde(default = "up_y")]
        up: Vec3,
        fov_y_deg: f32,
    },
    /// Parallel projection; `height` is the visible height in world units.
    Orthographic {
        eye: Vec3,
        target: Vec3,
        #[serde(default = "up_y")]
        up: Vec3,
        height: f32,
    },
}

fn up_y() -> Vec3 {
    Vec3::Y
}

/// One primary ray: origin and unit direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraRay {
    pub origin: Vec3,
    pub dir: Vec3,
}

impl Camera {
    /// Camera position.
    pub fn eye(&self) -> Vec3 {
        match self {
            Camera::Perspective { eye, .. } | Camera::Orthographic { eye, .. } => *eye,
        }
    }

    /// Orthonormal basis (right, up, forward); forward points into the scene.
    pub fn basis(&self) -> (Vec3, Vec3, Vec3) {
        let (eye, target, up) = match self {
            Camera::Perspective {
                eye, target, up, ..
            }
            | Camera::Orthographic {
                eye, target, up, ..
            } => (*eye, *target, *up),
        };
        let f = (target - eye).normalize();
        let r = f.cross(up).normalize();
        let u = r.cross(f);
        (r, u, f)
    }

    /// Half extents of the image plane at unit distance (perspective) or in world units
    /// (orthographic), for the given aspect ratio width/height.
    pub fn half_extent(&self, aspect: f32) -> (f32, f32) {
        match self {
            Camera::Perspective { fov_y_deg, .. } => {
                let t = (fov_y_deg.to_radians() * 0.5).tan();
                (t * aspect, t)
            }
            Camera::Orthographic { height, .. } => (0.5 * height * aspect, 0.5 * height),
        }
    }

    /// The ray through normalized device coordinates (x right, y up, both in [-1, 1]).
    /// The GPU shaders build rays with the same formula.
    pub fn ray_ndc(&self, ndc_x: f32, ndc_y: f32, aspect: f32) -> CameraRay {
        let (r, u, f) = self.basis();
        let (hx, hy) = self.half_extent(aspect);
        match self {
            Camera::Perspective { eye, .. } => CameraRay {
                origin: *eye,
                dir: (f + r * (ndc_x * hx) + u * (ndc_y * hy)).normalize(),
            },
            Camera::Orthographic { eye, .. } => CameraRay {
                origin: *eye + r * (ndc_x * hx) + u * (ndc_y * hy),
                dir: f,
            },
        }
    }

    /// The ray through a pixel position (x right, y down, in pixels; pixel centres at +0.5).
    pub fn ray_pixel(&self, px: f32, py: f32, width: u32, height: u32) -> CameraRay {
        let aspect = width as f32 / height as f32;
        let ndc_x = px / width as f32 * 2.0 - 1.0;
        let ndc_y = 1.0 - py / height as f32 * 2.0;
        self.ray_ndc(ndc_x, ndc_y, aspect)
    }

    /// Pixel position (x right, y down) of world point `p`, the inverse of
    /// [`Camera::ray_pixel`]; `None` when `p` is not in front of a perspective camera.
    pub fn project_pixel(&self, p: Vec3, width: u32, height: u32) -> Option<(f32, f32)> {
        let (r, u, f) = self.basis();
        let (hx, hy) = self.half_extent(width as f32 / height as f32);
        let d = p - self.eye();
        let (x, y) = match self {
            Camera::Perspective { .. } => {
                let z = d.dot(f);
                if z <= 1e-6 {
                    return None;
                }
                (d.dot(r) / (z * hx), d.dot(u) / (z * hy))
            }
            Camera::Orthographic { .. } => (d.dot(r) / hx, d.dot(u) / hy),
        };
        Some((
            (x + 1.0) * 0.5 * width as f32,
            (1.0 - y) * 0.5 * height as f32,
        ))
    }

    /// Whether this is an orthographic camera.
    pub fn is_orthographic(&self) -> bool {
        matches!(self, Camera::Orthographic { .. })
    }

    pub(crate) fn validate(&self) -> Result<(), (String, String)> {
        let (eye, target, up) = match self {
            Camera::Perspective {
                eye, target, up, ..
            }
            | Camera::Orthographic {
                eye, target, up, ..
            } => (*eye, *target, *up),
        };
        if !(eye.is_finite() && target.is_finite() && up.is_finite()) {
            return Err(("camera".into(), "eye, target and up must be finite".into()));
        }
        for (name, p) in [("eye", eye), ("target", target)] {
            crate::spec::check_point(&p).map_err(|m| (format!("camera.{name}"), m))?;
        }
        if up.length() < 1e-6 {
            return Err(("camera.up".into(), "up must be a non-zero vector".into()));
        }
        if (target - eye).length() < 1e-6 {
            return Err(("camera.target".into(), "target must differ from eye".into()));
        }
        if (target - eye)
            .normalize()
            .cross(up.normalize_or_zero())
            .length()
            < 1e-4
        {
            return Err((
                "camera.up".into(),
                "up must not be parallel to the view direction".into(),
            ));
        }
        match self {
            Camera::Perspective { fov_y_deg, .. } if !(*fov_y_deg > 0.0 && *fov_y_deg < 179.0) => {
                Err((
                    "camera.fov_y_deg".into(),
                    format!("{fov_y_deg} is outside (0, 179) degrees"),
                ))
            }
            Camera::Orthographic { height, .. } if !(*height > 0.0 && height.is_finite()) => Err((
                "camera.height".into(),
                format!("{height} must be a positive world size"),
            )),
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centre_ray_points_at_target() {
        let cam = Camera::Perspective {
            eye: Vec3::new(0.0, 0.0, 5.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_deg: 40.0,
        };
        let ray = cam.ray_pixel(50.0, 50.0, 100, 100);
        assert!((ray.dir - Vec3::new(0.0, 0.0, -1.0)).length() < 1e-5);
        let top = cam.ray_pixel(50.0, 0.0, 100, 100);
        assert!(top.dir.y > 0.0, "pixel row 0 is the top of the image");
        let ray = cam.ray_pixel(13.5, 71.25, 100, 100);
        let (x, y) = cam
            .project_pixel(ray.origin + ray.dir * 3.0, 100, 100)
            .unwrap();
        assert!(
            (x - 13.5).abs() < 1e-3 && (y - 71.25).abs() < 1e-3,
            "{x} {y}"
        );
    }
}
