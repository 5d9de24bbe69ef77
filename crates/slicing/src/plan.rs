use glam::{Vec2, Vec3};
use lightprop_scene::{Aabb, Camera, Light};

/// Most slices one frame may use.
pub use lightprop_kit::MAX_SLICES;

/// How far apart slices are.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize)]
pub enum SliceSpacing {
    /// A multiple of the voxel spacing along the slice axis.
    VoxelSpacing(f32),
    /// This many slices over the non-empty extent.
    Count(u32),
    /// This distance between slices, in world units.
    Spacing(f32),
}

/// Compositing order of the eye buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SliceOrder {
    /// v.l >= 0: the eye sees slice 0 first.
    FrontToBack,
    /// v.l < 0: the eye sees the last slice first.
    BackToFront,
}

/// Where slicing is not valid: some eye or light ray meets the slices out of order or
/// nearly parallel. Each carries the measured number behind it.
#[derive(Clone, Debug, PartialEq)]
pub enum SliceWarning {
    /// A light ray crossing the volume runs nearly parallel to the slices, or backwards.
    GrazingLight { min_cos: f32 },
    /// A point, spot or area light sits inside or near the slab range of the volume.
    LightInsideVolume { margin: f32 },
    /// An eye ray toward the volume runs nearly parallel to the slices, or backwards (wide
    /// field of view, grazing view).
    GrazingEye { min_cos: f32 },
    /// The camera sits inside the volume's slab range.
    EyeInsideVolume { margin: f32 },
}

impl std::fmt::Display for SliceWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SliceWarning::GrazingLight { min_cos } => write!(
                f,
                "light rays meet the slices at grazing angles or out of order (min |l.s| = {min_cos:.3}); move the light away from the volume"
            ),
            SliceWarning::LightInsideVolume { margin } => write!(
                f,
                "the light is inside or near the volume along the slice axis (margin {margin:.3}); light rays meet slices out of order"
            ),
            SliceWarning::GrazingEye { min_cos } => write!(
                f,
                "eye rays meet the slices at grazing angles or out of order (min d.s = {min_cos:.3}); narrow the field of view or move the camera back"
            ),
            SliceWarning::EyeInsideVolume { margin } => write!(
                f,
                "the camera is inside the volume's slab range (margin {margin:.3}); eye rays meet slices out of order"
            ),
        }
    }
}

/// Bad slicing input.
#[derive(Debug, thiserror::Error)]
pub enum SlicePlanError {
    #[error("slice spacing {0} must be positive and finite")]
    BadSpacing(f32),
    #[error("{count} slices requested; at most {MAX_SLICES} are supported (raise the spacing)")]
    TooManySlices { count: u64 },
    #[error("slicing is not valid for this view and light: {0}")]
    Strict(SliceWarning),
}

/// The light buffer's plane: parallel to the slices at `z_ref`, with in-plane basis (e1, e2)
/// and the rectangle [uv_min, uv_max] it covers. One texel is one light ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightBufferFrame {
    pub z_ref: f32,
    pub e1: Vec3,
    pub e2: Vec3,
    pub uv_min: Vec2,
    pub uv_max: Vec2,
    /// Light position for point-like lights; `None` for directional.
    pub position: Option<Vec3>,
    /// Propagation direction for directional lights.
    pub direction: Vec3,
}

/// What a plan is made from.
#[derive(Clone, Copy, Debug)]
pub struct PlanInputs<'a> {
    pub camera: &'a Camera,
    pub aspect: f32,
    pub light: &'a Light,
    /// Non-empty extent of the medium (slices cover only this).
    pub extent: Aabb,
    /// Voxel edge lengths (for `VoxelSpacing`).
    pub voxel: Vec3,
    pub spacing: SliceSpacing,
}

/// Everything the slice loop needs for one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct SlicePlan {
    /// Slice axis s (unit).
    pub axis: Vec3,
    /// View direction v and light propagation direction l used for the axis.
    pub view: Vec3,
    pub light_dir: Vec3,
    pub order: SliceOrder,
    /// Slab thickness D along s.
    pub spacing: f32,
    /// s.x of slice 0's plane (slab centre); slice k is at `z0 + k * spacing`.
    pub z0: f32,
    pub count: u32,
    pub light_frame: LightBufferFrame,
    pub warnings: Vec<SliceWarning>,
    /// The box the slices cover.
    pub extent: Aabb,
    /// Whether that box covers every mesh (`SlicePlanner(meshes: All)`), not only the
    /// semi-transparent ones: then no polygon lies in region 1 or 3 by design.
    pub all_meshes: bool,
}

/// The weight of front-to-back slicing in a flip blend of half-width `half_deg` degrees:
/// `smoothstep(-B, B, asin(v.l))` in degrees, so 1/2 at the flip (v.l = 0), 1 from B degrees on
/// the front-to-back side and 0 from B degrees on the other. Back to front gets `1 - w`.
pub fn flip_blend_weight(view: Vec3, light_dir: Vec3, half_deg: f32) -> f32 {
    let offset = view.dot(light_dir).clamp(-1.0, 1.0).asin().to_degrees();
    let t = ((offset + half_deg) / (2.0 * half_deg)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

impl Default for SliceSpacing {
    fn default() -> Self {
        SliceSpacing::VoxelSpacing(1.0)
    }
}

/// Grazing threshold: |cos| below this is reported.
const MIN_COS: f32 = 0.15;

impl SlicePlan {
    /// Plan the slices for a view, a light and a medium extent.
    pub fn new(inp: &PlanInputs<'_>) -> Result<SlicePlan, SlicePlanError> {
        Self::new_ordered(inp, None)
    }

    /// [`SlicePlan::new`] with the slice order given instead of chosen by the sign of v.l
    /// (the second render of a flip blend; valid only near v.l = 0, where both orders meet
    /// every ray in order).
    pub fn new_ordered(
        inp: &PlanInputs<'_>,
        order: Option<SliceOrder>,
    ) -> Result<SlicePlan, SlicePlanError> {
        let centre = inp.extent.center();
        let (_, _, fwd) = inp.camera.basis();
        let v = match inp.camera {
            Camera::Orthographic { .. } => fwd,
            Camera::Perspective { eye, .. } => (centre - *eye).normalize_or(fwd),
        };
        let l = inp.light.propagation_toward(centre);
        let front_to_back = match order {
            Some(o) => o == SliceOrder::FrontToBack,
            None => v.dot(l) >= 0.0,
        };
        let (axis, order) = if front_to_back {
            ((v + l).normalize(), SliceOrder::FrontToBack)
        } else {
            ((l - v).normalize(), SliceOrder::BackToFront)
        };
        let corners = inp.extent.corners();
        let zs: Vec<f32> = corners.iter().map(|c| c.dot(axis)).collect();
        let zmin = zs.iter().copied().fold(f32::INFINITY, f32::min);
        let zmax = zs.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let depth = (zmax - zmin).max(1e-6);
        let raw = match inp.spacing {
            SliceSpacing::VoxelSpacing(f) => {
                let inv = (axis / inp.voxel).length();
                f / inv
            }
            SliceSpacing::Count(n) => depth / n.max(1) as f32,
            SliceSpacing::Spacing(d) => d,
        };
        if !(raw > 0.0 && raw.is_finite()) {
            return Err(SlicePlanError::BadSpacing(raw));
        }
        let n = (depth / raw).ceil() as u64;
        if n > MAX_SLICES as u64 {
            return Err(SlicePlanError::TooManySlices { count: n });
        }
        let count = n.max(1) as u32;
        let spacing = depth / count as f32;
        let z0 = zmin + 0.5 * spacing;

        let mut warnings = Vec::new();
        let light_frame = light_frame(inp.light, axis, l, zmin, &corners, &mut warnings);
        eye_checks(
            inp.camera,
            axis,
            order,
            &inp.extent,
            zmin,
            zmax,
            &mut warnings,
        );
        Ok(SlicePlan {
            axis,
            view: v,
            light_dir: l,
            order,
            spacing,
            z0,
            count,
            light_frame,
            warnings,
            extent: inp.extent,
            all_meshes: false,
        })
    }

    /// Plane offset s.x of slice `k`.
    pub fn z(&self, k: u32) -> f32 {
        self.z0 + k as f32 * self.spacing
    }

    /// Corners of slice `k`'s polygon: its plane cut by the box `extent` (empty if the plane
    /// misses it).
    pub fn slice_polygon(&self, k: u32, extent: &Aabb) -> Vec<Vec3> {
        let z = self.z(k);
        let c = extent.corners();
        const EDGES: [(usize, usize); 12] = [
            (0, 1),
            (2, 3),
            (4, 5),
            (6, 7),
            (0, 2),
            (1, 3),
            (4, 6),
            (5, 7),
            (0, 4),
            (1, 5),
            (2, 6),
            (3, 7),
        ];
        EDGES
            .iter()
            .filter_map(|&(a, b)| {
                let (za, zb) = (self.axis.dot(c[a]), self.axis.dot(c[b]));
                if (za - z) * (zb - z) > 0.0 || za == zb {
                    return None;
                }
                Some(c[a] + (c[b] - c[a]) * ((z - za) / (zb - za)))
            })
            .collect()
    }

    /// Per slice, the pixel rectangle (x, y, width, height) of the image that slice `k`'s
    /// polygon covers, padded by a pixel; the whole image where a corner is behind the eye.
    /// The eye pass draws only there.
    pub fn eye_rects(&self, camera: &Camera, extent: &Aabb, image: (u32, u32)) -> Vec<[u32; 4]> {
        let full = [0, 0, image.0, image.1];
        (0..self.count)
            .map(|k| {
                let poly = self.slice_polygon(k, extent);
                if poly.is_empty() {
                    return [0, 0, 0, 0];
                }
                let mut lo = (f32::INFINITY, f32::INFINITY);
                let mut hi = (f32::NEG_INFINITY, f32::NEG_INFINITY);
                for p in &poly {
                    let Some((x, y)) = camera.project_pixel(*p, image.0, image.1) else {
                        return full;
                    };
                    lo = (lo.0.min(x), lo.1.min(y));
                    hi = (hi.0.max(x), hi.1.max(y));
                }
                let x0 = (lo.0.floor() - 1.0).clamp(0.0, image.0 as f32) as u32;
                let y0 = (lo.1.floor() - 1.0).clamp(0.0, image.1 as f32) as u32;
                let x1 = (hi.0.ceil() + 1.0).clamp(0.0, image.0 as f32) as u32;
                let y1 = (hi.1.ceil() + 1.0).clamp(0.0, image.1 as f32) as u32;
                [x0, y0, x1.saturating_sub(x0), y1.saturating_sub(y0)]
            })
            .collect()
    }

    /// Fail on the first warning (for `--strict`).
    pub fn strict(&self) -> Result<(), SlicePlanError> {
        match self.warnings.first() {
            Some(w) => Err(SlicePlanError::Strict(w.clone())),
            None => Ok(()),
        }
    }
}

impl LightBufferFrame {
    /// Light-buffer coordinates in [0,1]^2 of world point `x` (the same map as the shaders).
    pub fn uv_of(&self, axis: Vec3, x: Vec3) -> Vec2 {
        let y = match self.position {
            None => x - self.direction * ((axis.dot(x) - self.z_ref) / axis.dot(self.direction)),
            Some(p) => p + (x - p) * ((self.z_ref - axis.dot(p)) / axis.dot(x - p)),
        };
        let plane = Vec2::new(self.e1.dot(y), self.e2.dot(y));
        (plane - self.uv_min) / (self.uv_max - self.uv_min)
    }
}

fn basis(axis: Vec3) -> (Vec3, Vec3) {
    let e1 = axis.any_orthonormal_vector();
    (e1, axis.cross(e1))
}

fn light_frame(
    light: &Light,
    axis: Vec3,
    l: Vec3,
    zmin: f32,
    corners: &[Vec3; 8],
    warnings: &mut Vec<SliceWarning>,
) -> LightBufferFrame {
    let (e1, e2) = basis(axis);
    let position = light.position();
    let z_ref = zmin;
    let mut lo = Vec2::splat(f32::INFINITY);
    let mut hi = Vec2::splat(f32::NEG_INFINITY);
    let mut min_cos = f32::INFINITY;
    if let Some(p) = position {
        let margin = zmin - axis.dot(p);
        if margin <= 1e-3 * (1.0 + p.length()) {
            warnings.push(SliceWarning::LightInsideVolume { margin });
        }
    }
    for c in corners {
        let y = match position {
            None => *c - l * ((axis.dot(*c) - z_ref) / axis.dot(l)),
            Some(p) => {
                let d = *c - p;
                min_cos = min_cos.min(d.normalize_or_zero().dot(axis));
                p + d * ((z_ref - axis.dot(p)) / axis.dot(d).max(1e-6))
            }
        };
        let q = Vec2::new(e1.dot(y), e2.dot(y));
        lo = lo.min(q);
        hi = hi.max(q);
    }
    if position.is_some()
        && min_cos < MIN_COS
        && !warnings
            .iter()
            .any(|w| matches!(w, SliceWarning::LightInsideVolume { .. }))
    {
        warnings.push(SliceWarning::GrazingLight { min_cos });
    }
    // A small margin keeps bilinear lookups at the footprint's edge inside the buffer.
    let pad = (hi - lo).max(Vec2::splat(1e-4)) * 0.01;
    LightBufferFrame {
        z_ref,
        e1,
        e2,
        uv_min: lo - pad,
        uv_max: hi + pad,
        position,
        direction: l,
    }
}

fn eye_checks(
    camera: &Camera,
    axis: Vec3,
    order: SliceOrder,
    extent: &Aabb,
    zmin: f32,
    zmax: f32,
    warnings: &mut Vec<SliceWarning>,
) {
    let sign = if order == SliceOrder::FrontToBack {
        1.0
    } else {
        -1.0
    };
    match camera {
        Camera::Orthographic { .. } => {
            let (_, _, f) = camera.basis();
            let c = sign * f.dot(axis);
            if c < MIN_COS {
                warnings.push(SliceWarning::GrazingEye { min_cos: c });
            }
        }
        Camera::Perspective { eye, .. } => {
            let ez = axis.dot(*eye);
            let margin = if sign > 0.0 { zmin - ez } else { ez - zmax };
            if margin <= 0.0 {
                warnings.push(SliceWarning::EyeInsideVolume { margin });
                return;
            }
            let min_cos = extent
                .corners()
                .iter()
                .map(|c| sign * (*c - *eye).normalize_or_zero().dot(axis))
                .fold(f32::INFINITY, f32::min);
            if min_cos < MIN_COS {
                warnings.push(SliceWarning::GrazingEye { min_cos });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> Aabb {
        Aabb {
            min: Vec3::splat(-1.0),
            max: Vec3::splat(1.0),
        }
    }

    fn plan(camera: &Camera, light: &Light, spacing: SliceSpacing) -> SlicePlan {
        SlicePlan::new(&PlanInputs {
            camera,
            aspect: 1.0,
            light,
            extent: cube(),
            voxel: Vec3::splat(0.02),
            spacing,
        })
        .unwrap()
    }

    #[test]
    fn flip_blend_weight_is_a_smoothstep_across_the_flip() {
        let v = Vec3::new(0.0, 0.0, -1.0);
        let at = |deg: f32| {
            let a = deg.to_radians();
            Vec3::new(a.cos(), 0.0, 0.0) + v * a.sin()
        };
        // One half at the flip, symmetric about it, 0 and 1 from the half-width on.
        assert!((flip_blend_weight(v, at(0.0), 3.0) - 0.5).abs() < 1e-6);
        for d in [0.5f32, 1.0, 2.0, 2.9] {
            let (p, m) = (
                flip_blend_weight(v, at(d), 3.0),
                flip_blend_weight(v, at(-d), 3.0),
            );
            assert!((p + m - 1.0).abs() < 1e-5, "{d}: {p} + {m}");
            assert!(p > 0.5 && p < 1.0, "{d}: {p}");
        }
        assert_eq!(flip_blend_weight(v, at(3.0), 3.0), 1.0);
        assert_eq!(flip_blend_weight(v, at(10.0), 3.0), 1.0);
        assert_eq!(flip_blend_weight(v, at(-3.0), 3.0), 0.0);
        assert_eq!(flip_blend_weight(v, at(-45.0), 3.0), 0.0);
        // Monotonic, with zero slope at the ends (smoothstep).
        let mut last = 0.0;
        for i in -40..=40 {
            let w = flip_blend_weight(v, at(i as f32 * 0.1), 3.0);
            assert!(w >= last, "{i}");
            last = w;
        }
        let slope = flip_blend_weight(v, at(-2.95), 3.0) - flip_blend_weight(v, at(-3.0), 3.0);
        assert!(slope < 1e-3, "{slope}");
    }

    #[test]
    fn the_other_order_is_valid_near_the_flip() {
        let cam = Camera::Orthographic {
            eye: Vec3::new(0.0, 0.0, 5.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            height: 3.0,
        };
        // Light 1 degree on the front-to-back side of the flip.
        let a = 1f32.to_radians();
        let light = Light::Directional {
            direction: Vec3::new(-a.cos(), 0.0, -a.sin()),
            irradiance: Vec3::ONE,
        };
        let inputs = PlanInputs {
            camera: &cam,
            aspect: 1.0,
            light: &light,
            extent: cube(),
            voxel: Vec3::splat(0.02),
            spacing: SliceSpacing::Count(10),
        };
        let own = SlicePlan::new(&inputs).unwrap();
        assert_eq!(own.order, SliceOrder::FrontToBack);
        let other = SlicePlan::new_ordered(&inputs, Some(SliceOrder::BackToFront)).unwrap();
        assert_eq!(other.order, SliceOrder::BackToFront);
        // Light still travels along +s; the eye now looks against s (back to front).
        assert!(other.axis.dot(other.light_dir) > 0.5);
        assert!(other.axis.dot(other.view) < -0.5);
        assert!(own.axis.dot(own.view) > 0.5);
        assert_eq!(own.count, other.count);
    }

    #[test]
    fn half_angle_axis_both_cases() {
        let cam = Camera::Orthographic {
            eye: Vec3::new(0.0, 0.0, 5.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            height: 3.0,
        };
        let down = Light::Directional {
            direction: Vec3::NEG_Y,
            irradiance: Vec3::ONE,
        };
        let p = plan(&cam, &down, SliceSpacing::Count(10));
        // v = -z, l = -y, v.l = 0 -> s = normalize(v + l)
        assert_eq!(p.order, SliceOrder::FrontToBack);
        assert!((p.axis - Vec3::new(0.0, -1.0, -1.0).normalize()).length() < 1e-5);
        let toward_eye = Light::Directional {
            direction: Vec3::new(0.0, -0.2, 1.0),
            irradiance: Vec3::ONE,
        };
        let p = plan(&cam, &toward_eye, SliceSpacing::Count(10));
        assert_eq!(p.order, SliceOrder::BackToFront);
        let expected = (toward_eye.propagation_toward(Vec3::ZERO) - Vec3::NEG_Z).normalize();
        assert!((p.axis - expected).length() < 1e-5);
        assert!(
            p.axis.dot(p.light_dir) > 0.0,
            "light always travels along +s"
        );
        assert!(p.warnings.is_empty(), "{:?}", p.warnings);
    }

    #[test]
    fn slices_tile_the_extent() {
        let cam = Camera::Orthographic {
            eye: Vec3::new(0.0, 0.0, 5.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            height: 3.0,
        };
        let light = Light::Directional {
            direction: Vec3::NEG_Z,
            irradiance: Vec3::ONE,
        };
        let p = plan(&cam, &light, SliceSpacing::VoxelSpacing(1.0));
        assert_eq!(p.axis, Vec3::NEG_Z);
        assert_eq!(p.count, 100);
        assert!((p.z(0) - (-1.0 + 0.01)).abs() < 1e-5);
        assert!((p.z(p.count - 1) - (1.0 - 0.01)).abs() < 1e-4);
    }

    #[test]
    fn light_uv_maps_the_footprint_into_unit_square() {
        let cam = Camera::Perspective {
            eye: Vec3::new(0.5, 1.0, 6.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_deg: 30.0,
        };
        let light = Light::Point {
            position: Vec3::new(1.0, 6.0, 1.0),
            intensity: Vec3::ONE,
            falloff: true,
        };
        let p = plan(&cam, &light, SliceSpacing::Count(64));
        for c in cube().corners() {
            let uv = p.light_frame.uv_of(p.axis, c);
            assert!(
                uv.cmpge(Vec2::ZERO).all() && uv.cmple(Vec2::ONE).all(),
                "{uv}"
            );
        }
        // Points on one light ray share a texel.
        let a = Vec3::new(0.2, 0.3, -0.1);
        let b = light.position().unwrap() + (a - light.position().unwrap()) * 1.3;
        assert!((p.light_frame.uv_of(p.axis, a) - p.light_frame.uv_of(p.axis, b)).length() < 1e-5);
    }

    #[test]
    fn eye_rects_cover_the_slice_polygons() {
        let cam = Camera::Perspective {
            eye: Vec3::new(0.5, 1.0, 6.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_deg: 30.0,
        };
        let light = Light::Directional {
            direction: Vec3::new(0.2, -1.0, -0.4),
            irradiance: Vec3::ONE,
        };
        let p = plan(&cam, &light, SliceSpacing::Count(16));
        let rects = p.eye_rects(&cam, &cube(), (200, 100));
        assert_eq!(rects.len(), 16);
        for (k, r) in rects.iter().enumerate() {
            assert!(
                r[2] > 0 && r[3] > 0 && r[0] + r[2] <= 200 && r[1] + r[3] <= 100,
                "{r:?}"
            );
            for q in p.slice_polygon(k as u32, &cube()) {
                assert!((q.dot(p.axis) - p.z(k as u32)).abs() < 1e-4);
                let (x, y) = cam.project_pixel(q, 200, 100).unwrap();
                let inside = |v: f32, lo: u32, len: u32| v >= lo as f32 && v <= (lo + len) as f32;
                assert!(
                    inside(x.clamp(0.0, 200.0), r[0], r[2])
                        && inside(y.clamp(0.0, 100.0), r[1], r[3])
                );
            }
        }
    }

    #[test]
    fn light_inside_volume_is_reported() {
        let cam = Camera::Perspective {
            eye: Vec3::new(0.0, 0.0, 6.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_deg: 30.0,
        };
        let light = Light::Point {
            position: Vec3::new(0.3, 0.2, 0.0),
            intensity: Vec3::ONE,
            falloff: true,
        };
        let p = plan(&cam, &light, SliceSpacing::Count(64));
        assert!(
            p.warnings
                .iter()
                .any(|w| matches!(w, SliceWarning::LightInsideVolume { .. })),
            "{:?}",
            p.warnings
        );
        assert!(p.strict().is_err());
    }

    #[test]
    fn wide_fov_close_camera_is_reported() {
        let cam = Camera::Perspective {
            eye: Vec3::new(0.0, 0.0, 1.3),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_deg: 150.0,
        };
        let light = Light::Directional {
            direction: Vec3::new(1.0, 0.0, 0.0),
            irradiance: Vec3::ONE,
        };
        let p = plan(&cam, &light, SliceSpacing::Count(64));
        assert!(!p.warnings.is_empty());
    }
}
