//! Free-path sampling (delta tracking) and transmittance estimation (ratio tracking) in the
//! scene's medium, with majorants from a coarse max grid traversed cell by cell.
use crate::sampler::Rng;
use glam::{UVec3, Vec3};
use lightprop_scene::{Aabb, Medium, MediumSample};

/// Most majorant cells per axis.
const MAX_CELLS: u32 = 64;
/// Most tentative collisions one tracking walk may take before it is cut (counted as fully
/// absorbed). Only reachable with a wildly loose majorant; it stops hangs, not normal walks.
pub const MAX_TRACKING_STEPS: u32 = 1 << 20;
/// Ratio tracking stops and returns 0 once transmittance falls below this (a plain cut: the
/// bias is below 1e-6 of the light's contribution).
pub const TRANSMITTANCE_CUTOFF: f32 = 1e-6;

/// Upper bounds of extinction on a coarse grid over the medium's bounds.
#[derive(Clone, Debug)]
pub struct MajorantGrid {
    pub bounds: Aabb,
    pub dims: UVec3,
    cell: Vec3,
    majorants: Vec<f32>,
}

impl MajorantGrid {
    /// A grid of `dims` cells over `bounds`, each holding `medium.max_sigma_t_in(cell)`.
    pub fn new(medium: &Medium, bounds: Aabb, dims: UVec3) -> Self {
        let dims = dims.clamp(UVec3::ONE, UVec3::splat(MAX_CELLS));
        let cell = bounds.size() / dims.as_vec3();
        let mut majorants = Vec::with_capacity((dims.x * dims.y * dims.z) as usize);
        for z in 0..dims.z {
            for y in 0..dims.y {
                for x in 0..dims.x {
                    let lo = bounds.min + UVec3::new(x, y, z).as_vec3() * cell;
                    let b = Aabb {
                        min: lo,
                        max: lo + cell,
                    };
                    majorants.push(medium.max_sigma_t_in(&b));
                }
            }
        }
        MajorantGrid {
            bounds,
            dims,
            cell,
            majorants,
        }
    }

    /// Cells sized like the finest volume's bricks (8 voxels), at most 64 per axis.
    pub fn for_medium(medium: &Medium) -> Option<Self> {
        let bounds = medium.bounds()?;
        let brick = medium.min_voxel_size()? * lightprop_scene::BRICK_SIZE as f32;
        let dims = (bounds.size() / brick).ceil().as_uvec3();
        Some(MajorantGrid::new(medium, bounds, dims))
    }

    /// The majorant of cell (x, y, z).
    pub fn majorant(&self, c: UVec3) -> f32 {
        self.majorants[(c.x + self.dims.x * (c.y + self.dims.y * c.z)) as usize]
    }

    /// Walk the cells the ray o + t d crosses for t in [t_min, t_max], in order, calling
    /// `visit(t_enter, t_exit, majorant)` until it returns false.
    pub fn march(
        &self,
        o: Vec3,
        d: Vec3,
        t_min: f32,
        t_max: f32,
        mut visit: impl FnMut(f32, f32, f32) -> bool,
    ) {
        let Some((t0, t1)) = clip_to_box(&self.bounds, o, d, t_min, t_max) else {
            return;
        };
        let p = o + d * t0;
        let rel = (p - self.bounds.min) / self.cell;
        let mut idx = [0i64; 3];
        let mut step = [0i64; 3];
        let mut t_next = [f32::INFINITY; 3];
        let mut t_delta = [f32::INFINITY; 3];
        for a in 0..3 {
            let n = self.dims[a] as i64;
            idx[a] = (rel[a].floor() as i64).clamp(0, n - 1);
            if d[a] > 0.0 {
                step[a] = 1;
                t_next[a] = (self.bounds.min[a] + (idx[a] + 1) as f32 * self.cell[a] - o[a]) / d[a];
                t_delta[a] = self.cell[a] / d[a];
            } else if d[a] < 0.0 {
                step[a] = -1;
                t_next[a] = (self.bounds.min[a] + idx[a] as f32 * self.cell[a] - o[a]) / d[a];
                t_delta[a] = -self.cell[a] / d[a];
            }
        }
        let mut t = t0;
        let guard = (self.dims.x + self.dims.y + self.dims.z) as usize + 4;
        for _ in 0..guard {
            let axis = if t_next[0] <= t_next[1] && t_next[0] <= t_next[2] {
                0
            } else if t_next[1] <= t_next[2] {
                1
            } else {
                2
            };
            let t_exit = t_next[axis].max(t);
            let end = t_exit.min(t1);
            let c = UVec3::new(idx[0] as u32, idx[1] as u32, idx[2] as u32);
            if end > t && !visit(t, end, self.majorant(c)) {
                return;
            }
            if t_exit >= t1 {
                return;
            }
            t = t_exit;
            idx[axis] += step[axis];
            if idx[axis] < 0 || idx[axis] >= self.dims[axis] as i64 {
                return;
            }
            t_next[axis] += t_delta[axis];
        }
    }
}

/// The part of [t_min, t_max] where the ray is inside `b`, if any.
pub(crate) fn clip_to_box(
    b: &Aabb,
    o: Vec3,
    d: Vec3,
    t_min: f32,
    t_max: f32,
) -> Option<(f32, f32)> {
    let mut t0 = t_min;
    let mut t1 = t_max;
    for a in 0..3 {
        if d[a] == 0.0 {
            if o[a] < b.min[a] || o[a] > b.max[a] {
                return None;
            }
            continue;
        }
        let inv = 1.0 / d[a];
        let n = (b.min[a] - o[a]) * inv;
        let f = (b.max[a] - o[a]) * inv;
        t0 = t0.max(n.min(f));
        t1 = t1.min(n.max(f));
    }
    (t0 < t1).then_some((t0, t1))
}

/// The outcome of free-path sampling along a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FreePath {
    /// A real collision at distance `t` with the medium there.
    Collision { t: f32, medium: MediumSample },
    /// No collision before t_max.
    Passed,
    /// The walk hit [`MAX_TRACKING_STEPS`]; the path is treated as absorbed.
    Cut,
}

/// The scene's medium with its majorant grid: what the path tracer samples.
#[derive(Clone, Debug, Default)]
pub struct TrackedMedium {
    pub medium: Medium,
    pub majorants: Option<MajorantGrid>,
}

impl TrackedMedium {
    /// Build the majorant grid of `medium` (cells of one brick, 8 voxels).
    pub fn new(medium: &Medium) -> Self {
        TrackedMedium {
            medium: medium.clone(),
            majorants: MajorantGrid::for_medium(medium),
        }
    }

    /// Walk the tentative collisions of o + t d for t in (0, t_max), each drawn from its
    /// cell's majorant, calling `visit(t, medium there, majorant, rng)` until it returns false.
    /// Returns false when the walk hit [`MAX_TRACKING_STEPS`]. Shared by delta and ratio
    /// tracking, which differ only in what they do at a tentative collision.
    fn track(
        &self,
        grid: &MajorantGrid,
        o: Vec3,
        d: Vec3,
        t_max: f32,
        rng: &mut Rng,
        mut visit: impl FnMut(f32, MediumSample, f32, &mut Rng) -> bool,
    ) -> bool {
        let mut steps = 0u32;
        let mut within_cap = true;
        grid.march(o, d, 0.0, t_max, |ta, tb, m| {
            if m <= 0.0 {
                return true;
            }
            let mut t = ta;
            loop {
                t += rng.exponential(m);
                if t >= tb {
                    return true;
                }
                steps += 1;
                if steps > MAX_TRACKING_STEPS {
                    within_cap = false;
                    return false;
                }
                let s = self.medium.sample(o + d * t);
                if !visit(t, s, m, rng) {
                    return false;
                }
            }
        });
        within_cap
    }

    /// Delta tracking: sample the first real collision along o + t d, t in (0, t_max).
    pub fn sample_free_path(&self, o: Vec3, d: Vec3, t_max: f32, rng: &mut Rng) -> FreePath {
        let Some(grid) = &self.majorants else {
            return FreePath::Passed;
        };
        let mut out = FreePath::Passed;
        let within_cap = self.track(grid, o, d, t_max, rng, |t, s, m, rng| {
            if rng.next_f32() * m < s.sigma_t {
                out = FreePath::Collision { t, medium: s };
                return false;
            }
            true
        });
        if within_cap { out } else { FreePath::Cut }
    }

    /// Ratio tracking: an unbiased estimate (up to the 1e-6 cut) of exp(-optical depth)
    /// along o + t d for t in (0, t_max); `d` must be a unit vector.
    pub fn transmittance_along(&self, o: Vec3, d: Vec3, t_max: f32, rng: &mut Rng) -> f32 {
        let Some(grid) = &self.majorants else {
            return 1.0;
        };
        let mut tr = 1.0f32;
        let within_cap = self.track(grid, o, d, t_max, rng, |_, s, m, _| {
            tr *= (1.0 - s.sigma_t / m).max(0.0);
            if tr < TRANSMITTANCE_CUTOFF {
                tr = 0.0;
                return false;
            }
            true
        });
        if within_cap { tr } else { 0.0 }
    }
}

/// Ratio-tracking estimate of the transmittance between points `a` and `b`.
pub fn transmittance(medium: &TrackedMedium, a: Vec3, b: Vec3, rng: &mut Rng) -> f32 {
    let v = b - a;
    let len = v.length();
    if len <= 0.0 || !len.is_finite() {
        return 1.0;
    }
    medium.transmittance_along(a, v / len, len, rng)
}
