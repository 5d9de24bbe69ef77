//! Triangle clusters: each mesh's triangles, spatially sorted and cut into groups whose
//! bounding boxes the classifier projects onto the slice axis every frame.
use glam::Vec3;
use lightprop_kit::gpu::MeshVertex;
use lightprop_scene::{Aabb, Material, TriMesh};

/// A run of consecutive triangles of one mesh in [`ClusteredMeshes::vertices`].
#[derive(Clone, Debug, PartialEq)]
pub struct Cluster {
    /// Index of the mesh in the scene.
    pub mesh: u32,
    /// First vertex (three per triangle).
    pub first_vertex: u32,
    /// Vertex count (three per triangle).
    pub vertex_count: u32,
    /// World box of the cluster's triangles.
    pub bounds: Aabb,
    /// Whether the mesh's opacity is below 1: such clusters are drawn slice by slice.
    pub transparent: bool,
}

/// Every mesh of a scene as GPU vertices grouped into clusters: opaque clusters first, then
/// semi-transparent ones, so each kind is one contiguous vertex range.
#[derive(Clone, Debug, Default)]
pub struct ClusteredMeshes {
    /// Three vertices per triangle.
    pub vertices: Vec<MeshVertex>,
    /// Per mesh: albedo rgb, opacity.
    pub materials: Vec<[f32; 4]>,
    pub clusters: Vec<Cluster>,
    /// Vertices of opaque triangles (they come first).
    pub opaque_vertices: u32,
    /// Triangles dropped because they have no area (or non-finite corners).
    pub degenerate: u32,
}

/// Whether a triangle has no area to rasterize: its doubled area is below a millionth of
/// its longest edge squared, or a corner is not finite.
pub fn is_degenerate(a: Vec3, b: Vec3, c: Vec3) -> bool {
    if !(a.is_finite() && b.is_finite() && c.is_finite()) {
        return true;
    }
    let longest = (b - a)
        .length_squared()
        .max((c - b).length_squared())
        .max((a - c).length_squared());
    let area2 = (b - a).cross(c - a).length();
    longest == 0.0 || area2 <= 1e-6 * longest
}

/// Spread the low 10 bits of `v` to every third bit.
fn spread(v: u32) -> u32 {
    let mut x = v & 0x3ff;
    x = (x | (x << 16)) & 0x0300_00ff;
    x = (x | (x << 8)) & 0x0300_f00f;
    x = (x | (x << 4)) & 0x030c_30c3;
    x = (x | (x << 2)) & 0x0924_9249;
    x
}

/// Morton code of `p` inside `b` (10 bits per axis).
fn morton(p: Vec3, b: &Aabb) -> u32 {
    let q = ((p - b.min) / b.size().max(Vec3::splat(1e-12)) * 1023.0)
        .clamp(Vec3::ZERO, Vec3::splat(1023.0));
    spread(q.x as u32) | (spread(q.y as u32) << 1) | (spread(q.z as u32) << 2)
}

impl ClusteredMeshes {
    /// Cluster `meshes` (world-space triangles and their materials) into groups of at most
    /// `cluster_triangles` spatially sorted triangles.
    pub fn new(meshes: &[(TriMesh, Material)], cluster_triangles: u32) -> Self {
        let per = cluster_triangles.max(1) as usize;
        let mut out = ClusteredMeshes {
            materials: meshes
                .iter()
                .map(|(_, m)| [m.albedo.x, m.albedo.y, m.albedo.z, m.opacity])
                .collect(),
            ..Default::default()
        };
        for pass_transparent in [false, true] {
            for (mi, (mesh, material)) in meshes.iter().enumerate() {
                if (material.opacity < 1.0) != pass_transparent {
                    continue;
                }
                out.push_mesh(mi as u32, mesh, pass_transparent, per);
            }
            if !pass_transparent {
                out.opaque_vertices = out.vertices.len() as u32;
            }
        }
        out
    }

    fn push_mesh(&mut self, mesh_index: u32, mesh: &TriMesh, transparent: bool, per: usize) {
        let mut tris: Vec<[u32; 3]> = Vec::with_capacity(mesh.indices.len());
        for tri in &mesh.indices {
            let [a, b, c] = tri.map(|i| mesh.positions[i as usize]);
            if is_degenerate(a, b, c) {
                self.degenerate += 1;
            } else {
                tris.push(*tri);
            }
        }
        let Some(bounds) = bounds_of(
            tris.iter()
                .flat_map(|t| t.map(|i| mesh.positions[i as usize])),
        ) else {
            return;
        };
        let centroid =
            |t: &[u32; 3]| t.map(|i| mesh.positions[i as usize]).iter().sum::<Vec3>() / 3.0;
        tris.sort_by_key(|t| morton(centroid(t), &bounds));
        for chunk in tris.chunks(per) {
            let first = self.vertices.len() as u32;
            for tri in chunk {
                for &i in tri {
                    let p = mesh.positions[i as usize];
                    let n = mesh.normals.get(i as usize).copied().unwrap_or(Vec3::ZERO);
                    self.vertices.push(MeshVertex {
                        position: [p.x, p.y, p.z, mesh_index as f32],
                        normal: [n.x, n.y, n.z, 0.0],
                    });
                }
            }
            let cluster_bounds = bounds_of(
                chunk
                    .iter()
                    .flat_map(|t| t.map(|i| mesh.positions[i as usize])),
            )
            .unwrap_or(bounds);
            self.clusters.push(Cluster {
                mesh: mesh_index,
                first_vertex: first,
                vertex_count: self.vertices.len() as u32 - first,
                bounds: cluster_bounds,
                transparent,
            });
        }
    }

    /// The same triangles (in the same order, so the same vertex buffer) cut into clusters of
    /// at most `cluster_triangles`: every cluster of `self` split into consecutive chunks,
    /// which is what [`ClusteredMeshes::new`] makes of the Morton-sorted triangles with that
    /// size. The renderer uploads one clustering; the classifier re-cuts it for its own size.
    pub fn rechunk(&self, cluster_triangles: u32) -> ClusteredMeshes {
        let per = cluster_triangles.max(1) as usize * 3;
        let mut clusters = Vec::with_capacity(self.clusters.len());
        for c in &self.clusters {
            let range = c.first_vertex as usize..(c.first_vertex + c.vertex_count) as usize;
            let mut first = c.first_vertex;
            for chunk in self.vertices[range].chunks(per) {
                let bounds = bounds_of(chunk.iter().map(|v| Vec3::from_slice(&v.position[..3])))
                    .unwrap_or(c.bounds);
                clusters.push(Cluster {
                    first_vertex: first,
                    vertex_count: chunk.len() as u32,
                    bounds,
                    ..*c
                });
                first += chunk.len() as u32;
            }
        }
        ClusteredMeshes {
            vertices: self.vertices.clone(),
            materials: self.materials.clone(),
            clusters,
            opaque_vertices: self.opaque_vertices,
            degenerate: self.degenerate,
        }
    }

    /// Number of triangles kept.
    pub fn triangles(&self) -> u32 {
        self.vertices.len() as u32 / 3
    }

    /// Box around every kept triangle.
    pub fn bounds(&self) -> Option<Aabb> {
        self.clusters
            .iter()
            .map(|c| c.bounds)
            .reduce(|a, b| a.union(&b))
    }

    /// Box around the semi-transparent triangles.
    pub fn transparent_bounds(&self) -> Option<Aabb> {
        self.clusters
            .iter()
            .filter(|c| c.transparent)
            .map(|c| c.bounds)
            .reduce(|a, b| a.union(&b))
    }

    /// Whether any mesh is semi-transparent.
    pub fn has_transparent(&self) -> bool {
        self.clusters.iter().any(|c| c.transparent)
    }
}

/// Box around `points`, or `None` when there are none.
pub fn bounds_of(points: impl IntoIterator<Item = Vec3>) -> Option<Aabb> {
    points.into_iter().fold(None, |acc, p| {
        Some(match acc {
            None => Aabb { min: p, max: p },
            Some(b) => Aabb {
                min: b.min.min(p),
                max: b.max.max(p),
            },
        })
    })
}
