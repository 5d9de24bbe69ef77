//! A binned-SAH bounding volume hierarchy over every triangle of the scene.
use glam::Vec3;
use lightprop_scene::TriMesh;

/// One triangle ready for ray tests, with its shading normals and material.
#[derive(Clone, Debug)]
struct Triangle {
    v0: Vec3,
    e1: Vec3,
    e2: Vec3,
    normals: [Vec3; 3],
    material: u32,
}

/// A BVH node: a leaf holds `count > 0` triangles from `first`; an inner node's children
/// are `first` and `first + 1`.
#[derive(Clone, Copy, Debug)]
struct Node {
    min: Vec3,
    max: Vec3,
    first: u32,
    count: u32,
}

/// The closest surface along a ray.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceHit {
    pub t: f32,
    /// Unit geometric normal (winding order), not yet facing the ray.
    pub geometric_normal: Vec3,
    /// Unit interpolated shading normal, not yet facing the ray.
    pub shading_normal: Vec3,
    pub material: u32,
}

/// Triangles of all meshes in one hierarchy.
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    nodes: Vec<Node>,
    tris: Vec<Triangle>,
}

const BINS: usize = 12;
const MAX_LEAF: usize = 4;
const STACK: usize = 64;

#[derive(Clone, Copy)]
struct Bounds {
    min: Vec3,
    max: Vec3,
}

impl Bounds {
    const EMPTY: Bounds = Bounds {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };
    fn grow(&mut self, p: Vec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }
    fn join(&mut self, o: &Bounds) {
        self.min = self.min.min(o.min);
        self.max = self.max.max(o.max);
    }
    fn area(&self) -> f32 {
        let d = self.max - self.min;
        if d.min_element() < 0.0 {
            0.0
        } else {
            2.0 * (d.x * d.y + d.y * d.z + d.z * d.x)
        }
    }
}

/// Slab test of a ray (origin, 1/dir) against a box, within (0, t_max).
#[inline]
fn hits_box(min: Vec3, max: Vec3, o: Vec3, inv: Vec3, t_max: f32) -> Option<f32> {
    let mut t0 = 0.0f32;
    let mut t1 = t_max;
    for a in 0..3 {
        let n = (min[a] - o[a]) * inv[a];
        let f = (max[a] - o[a]) * inv[a];
        // f32::min/max ignore NaN (0 * inf on a box face), which keeps the test conservative.
        t0 = t0.max(n.min(f));
        t1 = t1.min(n.max(f));
    }
    (t0 <= t1).then_some(t0)
}

impl Bvh {
    /// Build over the given meshes; `materials[i]` is the material index of `meshes[i]`.
    pub fn build(meshes: &[(TriMesh, u32)]) -> Bvh {
        let mut tris = Vec::new();
        for (mesh, material) in meshes {
            for idx in &mesh.indices {
                let [a, b, c] = idx.map(|i| mesh.positions[i as usize]);
                let normals =
                    idx.map(|i| mesh.normals.get(i as usize).copied().unwrap_or(Vec3::ZERO));
                let (e1, e2) = (b - a, c - a);
                if e1.cross(e2).length_squared() <= 0.0
                    || !(a.is_finite() && b.is_finite() && c.is_finite())
                {
                    continue;
                }
                tris.push(Triangle {
                    v0: a,
                    e1,
                    e2,
                    normals,
                    material: *material,
                });
            }
        }
        let mut bvh = Bvh {
            nodes: Vec::with_capacity(2 * tris.len().max(1)),
            tris,
        };
        if bvh.tris.is_empty() {
            return bvh;
        }
        let bounds: Vec<Bounds> = bvh.tris.iter().map(tri_bounds).collect();
        let centroids: Vec<Vec3> = bounds.iter().map(|b| (b.min + b.max) * 0.5).collect();
        let mut order: Vec<u32> = (0..bvh.tris.len() as u32).collect();
        bvh.nodes.push(Node {
            min: Vec3::ZERO,
            max: Vec3::ZERO,
            first: 0,
            count: 0,
        });
        let mut work = vec![(0usize, 0usize, order.len())];
        while let Some((node, start, end)) = work.pop() {
            let mut nb = Bounds::EMPTY;
            let mut cb = Bounds::EMPTY;
            for &i in &order[start..end] {
                nb.join(&bounds[i as usize]);
                cb.grow(centroids[i as usize]);
            }
            bvh.nodes[node].min = nb.min;
            bvh.nodes[node].max = nb.max;
            let count = end - start;
            let split = if count <= MAX_LEAF {
                None
            } else {
                sah_split(&order[start..end], &bounds, &centroids, &cb, &nb)
            };
            match split {
                Some((axis, pos)) => {
                    let slice = &mut order[start..end];
                    let mut mid = partition_in_place(slice, |&i| centroids[i as usize][axis] < pos);
                    if mid == 0 || mid == count {
                        mid = count / 2;
                        slice.select_nth_unstable_by(mid, |&a, &b| {
                            centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis])
                        });
                    }
                    let left = bvh.nodes.len();
                    bvh.nodes.push(Node {
                        min: Vec3::ZERO,
                        max: Vec3::ZERO,
                        first: 0,
                        count: 0,
                    });
                    bvh.nodes.push(Node {
                        min: Vec3::ZERO,
                        max: Vec3::ZERO,
                        first: 0,
                        count: 0,
                    });
                    bvh.nodes[node].first = left as u32;
                    work.push((left, start, start + mid));
                    work.push((left + 1, start + mid, end));
                }
                None => {
                    bvh.nodes[node].first = start as u32;
                    bvh.nodes[node].count = count as u32;
                }
            }
        }
        bvh.tris = order
            .iter()
            .map(|&i| bvh.tris[i as usize].clone())
            .collect();
        bvh
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.tris.len()
    }

    /// Whether there are no triangles.
    pub fn is_empty(&self) -> bool {
        self.tris.is_empty()
    }

    /// The closest hit with t in (0, t_max).
    pub fn closest(&self, o: Vec3, d: Vec3, t_max: f32) -> Option<SurfaceHit> {
        if self.tris.is_empty() {
            return None;
        }
        let inv = d.recip();
        let mut best: Option<(f32, u32, f32, f32)> = None;
        let mut t_best = t_max;
        let mut stack = [0u32; STACK];
        let mut sp = 0usize;
        let mut node = 0u32;
        loop {
            let n = &self.nodes[node as usize];
            if n.count > 0 {
                for i in n.first..n.first + n.count {
                    if let Some((t, u, v)) = intersect(&self.tris[i as usize], o, d, t_best) {
                        t_best = t;
                        best = Some((t, i, u, v));
                    }
                }
            } else {
                let (a, b) = (n.first, n.first + 1);
                let na = &self.nodes[a as usize];
                let nb = &self.nodes[b as usize];
                let ta = hits_box(na.min, na.max, o, inv, t_best);
                let tb = hits_box(nb.min, nb.max, o, inv, t_best);
                match (ta, tb) {
                    (Some(x), Some(y)) => {
                        let (near, far) = if x <= y { (a, b) } else { (b, a) };
                        if sp < STACK {
                            stack[sp] = far;
                            sp += 1;
                        }
                        node = near;
                        continue;
                    }
                    (Some(_), None) => {
                        node = a;
                        continue;
                    }
                    (None, Some(_)) => {
                        node = b;
                        continue;
                    }
                    (None, None) => {}
                }
            }
            if sp == 0 {
                break;
            }
            sp -= 1;
            node = stack[sp];
        }
        best.map(|(t, i, u, v)| {
            let tri = &self.tris[i as usize];
            let ng = tri.e1.cross(tri.e2).normalize();
            let ns = tri.normals[0] * (1.0 - u - v) + tri.normals[1] * u + tri.normals[2] * v;
            let shading_normal = ns.try_normalize().unwrap_or(ng);
            SurfaceHit {
                t,
                geometric_normal: ng,
                shading_normal,
                material: tri.material,
            }
        })
    }

    /// Calls `visit(material)` for every triangle crossing the segment (0, t_max) until it
    /// returns false (used for shadow rays through semi-transparent surfaces).
    pub fn for_each_hit(&self, o: Vec3, d: Vec3, t_max: f32, mut visit: impl FnMut(u32) -> bool) {
        if self.tris.is_empty() {
            return;
        }
        let inv = d.recip();
        let mut stack = [0u32; STACK];
        let mut sp = 1usize;
        while sp > 0 {
            sp -= 1;
            let n = &self.nodes[stack[sp] as usize];
            if hits_box(n.min, n.max, o, inv, t_max).is_none() {
                continue;
            }
            if n.count > 0 {
                for i in n.first..n.first + n.count {
                    let tri = &self.tris[i as usize];
                    if intersect(tri, o, d, t_max).is_some() && !visit(tri.material) {
                        return;
                    }
                }
            } else if sp + 2 <= STACK {
                stack[sp] = n.first;
                stack[sp + 1] = n.first + 1;
                sp += 2;
            }
        }
    }
}

fn tri_bounds(t: &Triangle) -> Bounds {
    let mut b = Bounds::EMPTY;
    b.grow(t.v0);
    b.grow(t.v0 + t.e1);
    b.grow(t.v0 + t.e2);
    b
}

/// In-place partition; returns how many elements satisfy `pred` (they come first).
fn partition_in_place(v: &mut [u32], pred: impl Fn(&u32) -> bool) -> usize {
    let mut i = 0;
    for j in 0..v.len() {
        if pred(&v[j]) {
            v.swap(i, j);
            i += 1;
        }
    }
    i
}

/// The best binned SAH split (axis, centroid position), or `None` if a leaf is cheaper.
fn sah_split(
    items: &[u32],
    bounds: &[Bounds],
    centroids: &[Vec3],
    cb: &Bounds,
    nb: &Bounds,
) -> Option<(usize, f32)> {
    let mut best: Option<(f32, usize, f32)> = None;
    for (axis, (lo, hi)) in cb
        .min
        .to_array()
        .into_iter()
        .zip(cb.max.to_array())
        .enumerate()
    {
        if hi - lo <= 1e-12 * (1.0 + hi.abs()) {
            continue;
        }
        let scale = BINS as f32 / (hi - lo);
        let mut bin_b = [Bounds::EMPTY; BINS];
        let mut bin_n = [0u32; BINS];
        for &i in items {
            let k = (((centroids[i as usize][axis] - lo) * scale) as usize).min(BINS - 1);
            bin_b[k].join(&bounds[i as usize]);
            bin_n[k] += 1;
        }
        let mut right_area = [0.0f32; BINS];
        let mut right_n = [0u32; BINS];
        let (mut acc, mut n) = (Bounds::EMPTY, 0);
        for k in (1..BINS).rev() {
            acc.join(&bin_b[k]);
            n += bin_n[k];
            right_area[k] = acc.area();
            right_n[k] = n;
        }
        let (mut acc, mut n) = (Bounds::EMPTY, 0);
        for k in 0..BINS - 1 {
            acc.join(&bin_b[k]);
            n += bin_n[k];
            if n == 0 || right_n[k + 1] == 0 {
                continue;
            }
            let cost = acc.area() * n as f32 + right_area[k + 1] * right_n[k + 1] as f32;
            if best.is_none_or(|b| cost < b.0) {
                best = Some((cost, axis, lo + (k + 1) as f32 / scale));
            }
        }
    }
    let (cost, axis, pos) = best?;
    // Leaf cost n * area against traversal cost 1 + split cost / area (intersection = 1).
    let leaf = items.len() as f32 * nb.area();
    (cost + nb.area() < leaf || items.len() > 4 * MAX_LEAF).then_some((axis, pos))
}

/// Möller-Trumbore, two-sided; (t, u, v) with t in (0, t_max).
#[inline]
fn intersect(tri: &Triangle, o: Vec3, d: Vec3, t_max: f32) -> Option<(f32, f32, f32)> {
    let p = d.cross(tri.e2);
    let det = tri.e1.dot(p);
    if det.abs() < 1e-20 {
        return None;
    }
    let inv = 1.0 / det;
    let s = o - tri.v0;
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(tri.e1);
    let v = d.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = tri.e2.dot(q) * inv;
    (t > 0.0 && t < t_max).then_some((t, u, v))
}

#[cfg(test)]
mod tests {
    use super::*;
    use lightprop_scene::{Material, MeshSource, MeshSpec, Transform};
    use std::path::Path;

    fn sphere(center: Vec3, r: f32) -> TriMesh {
        MeshSpec {
            source: MeshSource::Sphere {
                radius: r,
                segments: 24,
            },
            transform: Transform {
                translate: center,
                ..Transform::default()
            },
            material: Material {
                albedo: Vec3::ONE,
                opacity: 1.0,
            },
        }
        .triangulate(Path::new("."))
        .unwrap()
    }

    #[test]
    fn matches_brute_force() {
        let meshes: Vec<(TriMesh, u32)> = (0..6)
            .map(|i| {
                (
                    sphere(
                        Vec3::new(i as f32 * 0.7 - 2.0, (i % 3) as f32 * 0.5, 0.0),
                        0.4,
                    ),
                    i,
                )
            })
            .collect();
        let bvh = Bvh::build(&meshes);
        assert!(bvh.nodes.len() > 10);
        let mut rng = crate::sampler::Rng::new(3);
        for _ in 0..2000 {
            let o = Vec3::new(rng.next_f32() * 6.0 - 3.0, rng.next_f32() * 4.0 - 2.0, 4.0);
            let d = (Vec3::new(rng.next_f32() * 4.0 - 2.0, rng.next_f32() * 2.0 - 1.0, 0.0) - o)
                .normalize();
            let brute = bvh
                .tris
                .iter()
                .filter_map(|t| intersect(t, o, d, f32::INFINITY))
                .map(|h| h.0)
                .fold(f32::INFINITY, f32::min);
            let got = bvh
                .closest(o, d, f32::INFINITY)
                .map_or(f32::INFINITY, |h| h.t);
            assert_eq!(got, brute);
            let mut n = 0;
            bvh.for_each_hit(o, d, f32::INFINITY, |_| {
                n += 1;
                true
            });
            let brute_n = bvh
                .tris
                .iter()
                .filter(|t| intersect(t, o, d, f32::INFINITY).is_some())
                .count();
            assert_eq!(n, brute_n);
        }
    }
}
