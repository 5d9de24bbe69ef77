//! Per-frame classification: which slices run, which polygon fragments each one composites,
//! the eye rectangle it touches, and the region of every cluster.
use crate::clusters::ClusteredMeshes;
use glam::Vec3;
use lightprop_scene::{Aabb, Camera, Medium};
use lightprop_slicing::SlicePlan;

/// Where a polygon cluster lies along the slice axis relative to the slices that run
/// (paper section 4.1, figure 6).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Region {
    /// Region 1: wholly before the first slice; shaded in one step with the shadow z-buffer,
    /// and its occlusion seeds the light buffer.
    Before,
    /// Region 2: overlapping the slices; composited slice by slice.
    Inside,
    /// Region 3: wholly after the last slice; shaded in one step with the final light buffer
    /// and the shadow z-buffer.
    After,
}

impl Region {
    /// The paper's region number.
    pub fn number(self) -> u32 {
        match self {
            Region::Before => 1,
            Region::Inside => 2,
            Region::After => 3,
        }
    }
}

/// The extent along the slice axis s of a box: (min, max) of s.x over its corners.
pub fn s_range(b: &Aabb, axis: Vec3) -> (f32, f32) {
    b.corners()
        .iter()
        .map(|c| axis.dot(*c))
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), z| {
            (lo.min(z), hi.max(z))
        })
}

/// The region of something spanning `range` along s, given the surface range
/// `(lo, hi)` the slices composite (`None` when no slice runs: everything is region 1).
/// Fragments at exactly `lo` are region 1 and at exactly `hi` region 2, matching the slices'
/// half-open intervals `(lo, hi]`.
pub fn classify(range: (f32, f32), slices: Option<(f32, f32)>) -> Region {
    match slices {
        None => Region::Before,
        Some((lo, _)) if range.1 <= lo => Region::Before,
        Some((_, hi)) if range.0 > hi => Region::After,
        Some(_) => Region::Inside,
    }
}

/// World boxes of the bricks of `medium` whose extinction can be non-zero (what slices must
/// cover), each widened by one voxel for trilinear reach.
pub fn occupied_boxes(medium: &Medium) -> Vec<Aabb> {
    medium
        .volumes
        .iter()
        .flat_map(|v| v.occupied_bricks())
        .collect()
}

/// What the classifier needs each frame.
#[derive(Clone, Copy, Debug)]
pub struct RegionInputs<'a> {
    pub plan: &'a SlicePlan,
    pub camera: &'a Camera,
    pub image: (u32, u32),
    /// Occupied medium boxes ([`occupied_boxes`]).
    pub occupied: &'a [Aabb],
    /// The medium's non-empty extent (for each slice's eye rectangle), if any.
    pub volume_extent: Option<Aabb>,
    pub meshes: &'a ClusteredMeshes,
    /// Skip slices that hold no medium and no semi-transparent polygon.
    pub skip_empty: bool,
}

/// One slice that runs.
#[derive(Clone, Debug, PartialEq)]
pub struct ActiveSlice {
    /// Index in the plan.
    pub k: u32,
    /// Plane offset s.x.
    pub z: f32,
    /// Polygon fragments with `lo < s.x <= hi` composite at this slice: its slab, widened
    /// back over skipped slices before it.
    pub lo: f32,
    pub hi: f32,
    /// Image rectangle (x, y, w, h) its volume polygon and polygon fragments can cover.
    pub eye_rect: [u32; 4],
    /// Vertex ranges (first, count) of semi-transparent clusters that reach its interval.
    pub transparent: Vec<(u32, u32)>,
}

/// Counts per region, for the render summary.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RegionCounts {
    pub clusters: [u32; 3],
    pub triangles: [u32; 3],
}

/// The classification of one frame.
#[derive(Clone, Debug, Default)]
pub struct RegionPlan {
    pub slices: Vec<ActiveSlice>,
    /// Region of each cluster, as [`ClusteredMeshes::clusters`].
    pub regions: Vec<Region>,
    pub counts: RegionCounts,
    /// Slices of the plan that do not run.
    pub skipped: u32,
    /// Clusters wholly behind the camera (they still cast shadows).
    pub behind_camera: u32,
}

impl RegionPlan {
    /// The s.x range the slices composite: surfaces at or before `.0` are region 1, after
    /// `.1` region 3; `None` when no slice runs.
    pub fn surface_range(&self) -> Option<(f32, f32)> {
        Some((self.slices.first()?.lo, self.slices.last()?.hi))
    }
}

/// Pixel rectangle (x0, y0, x1, y1) of `points`, or the whole image if one is behind the eye.
fn pixel_bounds(
    camera: &Camera,
    image: (u32, u32),
    points: impl IntoIterator<Item = Vec3>,
) -> Option<[f32; 4]> {
    let mut r: Option<[f32; 4]> = None;
    for p in points {
        let Some((x, y)) = camera.project_pixel(p, image.0, image.1) else {
            return Some([0.0, 0.0, image.0 as f32, image.1 as f32]);
        };
        r = Some(match r {
            None => [x, y, x, y],
            Some([a, b, c, d]) => [a.min(x), b.min(y), c.max(x), d.max(y)],
        });
    }
    r
}

fn union(a: Option<[f32; 4]>, b: Option<[f32; 4]>) -> Option<[f32; 4]> {
    match (a, b) {
        (Some(a), Some(b)) => Some([
            a[0].min(b[0]),
            a[1].min(b[1]),
            a[2].max(b[2]),
            a[3].max(b[3]),
        ]),
        (a, None) => a,
        (None, b) => b,
    }
}

fn to_rect(r: Option<[f32; 4]>, image: (u32, u32)) -> [u32; 4] {
    let Some([x0, y0, x1, y1]) = r else {
        return [0, 0, 0, 0];
    };
    let (w, h) = (image.0 as f32, image.1 as f32);
    let x0 = (x0.floor() - 1.0).clamp(0.0, w) as u32;
    let y0 = (y0.floor() - 1.0).clamp(0.0, h) as u32;
    let x1 = (x1.ceil() + 1.0).clamp(0.0, w) as u32;
    let y1 = (y1.ceil() + 1.0).clamp(0.0, h) as u32;
    [x0, y0, x1.saturating_sub(x0), y1.saturating_sub(y0)]
}

/// Whether every corner of `b` is behind the camera's image plane.
fn behind(camera: &Camera, b: &Aabb) -> bool {
    let (_, _, fwd) = camera.basis();
    let eye = camera.eye();
    b.corners().iter().all(|c| (*c - eye).dot(fwd) <= 0.0)
}

/// Classify one frame.
pub fn classify_frame(inp: &RegionInputs<'_>) -> RegionPlan {
    let plan = inp.plan;
    let axis = plan.axis;
    let d = plan.spacing;
    let zmin = plan.z0 - 0.5 * d;
    let n = plan.count;
    let slab_of = |z: f32| ((z - zmin) / d).floor();
    let mut active = vec![!inp.skip_empty; n as usize];
    let mut mark = |(a, b): (f32, f32)| {
        if n == 0 || b < zmin || a > zmin + d * n as f32 {
            return;
        }
        // Slabs are [zmin + kD, zmin + (k+1)D]; a range ending exactly on a boundary does not
        // reach the next slab.
        let k0 = slab_of(a).clamp(0.0, (n - 1) as f32) as usize;
        let k1 = (((b - zmin) / d).ceil() - 1.0).clamp(0.0, (n - 1) as f32) as usize;
        let k1 = k1.max(k0);
        for flag in &mut active[k0..=k1] {
            *flag = true;
        }
    };
    for b in inp.occupied {
        mark(s_range(b, axis));
    }
    let clusters = &inp.meshes.clusters;
    let ranges: Vec<(f32, f32)> = clusters.iter().map(|c| s_range(&c.bounds, axis)).collect();
    for (c, r) in clusters.iter().zip(&ranges) {
        if c.transparent {
            mark(*r);
        }
    }
    let hidden: Vec<bool> = clusters
        .iter()
        .map(|c| behind(inp.camera, &c.bounds))
        .collect();
    let cluster_rects: Vec<Option<[f32; 4]>> = clusters
        .iter()
        .zip(&hidden)
        .map(|(c, &h)| {
            if h {
                None
            } else {
                pixel_bounds(inp.camera, inp.image, c.bounds.corners())
            }
        })
        .collect();

    let mut slices: Vec<ActiveSlice> = Vec::new();
    for k in (0..n).filter(|&k| active[k as usize]) {
        let z = plan.z(k);
        let hi = z + 0.5 * d;
        let lo = slices.last().map_or(z - 0.5 * d, |s| s.hi);
        let mut rect = inp.volume_extent.and_then(|e| {
            let poly = plan.slice_polygon(k, &e);
            pixel_bounds(inp.camera, inp.image, poly)
        });
        let mut transparent: Vec<(u32, u32)> = Vec::new();
        for (i, c) in clusters.iter().enumerate() {
            let (a, b) = ranges[i];
            if b <= lo || a > hi {
                continue;
            }
            rect = union(rect, cluster_rects[i]);
            if c.transparent {
                match transparent.last_mut() {
                    Some(last) if last.0 + last.1 == c.first_vertex => last.1 += c.vertex_count,
                    _ => transparent.push((c.first_vertex, c.vertex_count)),
                }
            }
        }
        slices.push(ActiveSlice {
            k,
            z,
            lo,
            hi,
            eye_rect: to_rect(rect, inp.image),
            transparent,
        });
    }
    let surface = slices.first().zip(slices.last()).map(|(f, l)| (f.lo, l.hi));
    let mut counts = RegionCounts::default();
    let regions: Vec<Region> = clusters
        .iter()
        .zip(&ranges)
        .map(|(c, r)| {
            let region = classify(*r, surface);
            let i = region.number() as usize - 1;
            counts.clusters[i] += 1;
            counts.triangles[i] += c.vertex_count / 3;
            region
        })
        .collect();
    RegionPlan {
        skipped: n - slices.len() as u32,
        slices,
        regions,
        counts,
        behind_camera: hidden.iter().filter(|&&h| h).count() as u32,
    }
}
