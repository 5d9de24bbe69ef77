//! The light-plane rectangle and depth range of the light-depth map: it must cover every
//! mesh (any of them may cast or receive a polygon shadow), not only the sliced extent.
use crate::plan::s_range;
use glam::Vec2;
use lightprop_scene::Aabb;
use lightprop_slicing::SlicePlan;

/// Where the light-depth map lies on the slicing's light plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightDepthFrame {
    /// Light-plane coordinates (along e1, e2) of the map's corners.
    pub rect_min: Vec2,
    pub rect_max: Vec2,
    /// s.x range the depth attachment maps onto [0, 1].
    pub z_lo: f32,
    pub z_hi: f32,
}

impl LightDepthFrame {
    /// `depth_rect` of the frame uniforms: uv_min.xy, 1 / extent.xy.
    pub fn rect_uniform(&self) -> [f32; 4] {
        let e = (self.rect_max - self.rect_min).max(Vec2::splat(1e-12));
        [self.rect_min.x, self.rect_min.y, 1.0 / e.x, 1.0 / e.y]
    }

    /// World size of one texel of a `size` map on the light plane (the larger side).
    pub fn texel_size(&self, size: (u32, u32)) -> f32 {
        let e = self.rect_max - self.rect_min;
        (e.x / size.0 as f32).max(e.y / size.1 as f32)
    }
}

/// The frame covering `bounds` (meshes and medium). For a point-like light, corners at or
/// behind the light's plane parallel to the slices cannot be projected and are left out; the
/// rasterizer clips what lies there.
pub fn light_depth_frame(plan: &SlicePlan, bounds: &Aabb) -> LightDepthFrame {
    let lf = &plan.light_frame;
    let axis = plan.axis;
    let mut lo = Vec2::splat(f32::INFINITY);
    let mut hi = Vec2::splat(f32::NEG_INFINITY);
    for c in bounds.corners() {
        if let Some(p) = lf.position
            && axis.dot(c - p) <= 1e-4 * (1.0 + (c - p).length())
        {
            continue;
        }
        let uv = lf.uv_of(axis, c);
        let q = lf.uv_min + uv * (lf.uv_max - lf.uv_min);
        lo = lo.min(q);
        hi = hi.max(q);
    }
    if !(lo.is_finite() && hi.is_finite()) {
        lo = lf.uv_min;
        hi = lf.uv_max;
    }
    let pad = (hi - lo).max(Vec2::splat(1e-4)) * 0.01;
    let (za, zb) = s_range(bounds, axis);
    let zpad = (zb - za).max(1e-4) * 0.01;
    LightDepthFrame {
        rect_min: lo - pad,
        rect_max: hi + pad,
        z_lo: za - zpad,
        z_hi: zb + zpad,
    }
}
