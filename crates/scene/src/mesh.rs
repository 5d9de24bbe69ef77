use crate::error::SceneError;
use glam::{EulerRot, Mat4, Quat, Vec3};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Surface material: Lambertian albedo and opacity (below 1, a fraction of light passes).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    pub albedo: Vec3,
    #[serde(default = "one")]
    pub opacity: f32,
}

fn one() -> f32 {
    1.0
}

/// Placement of a mesh: scale, then rotation (XYZ Euler degrees), then translation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Transform {
    #[serde(default)]
    pub translate: Vec3,
    #[serde(default)]
    pub rotate_deg: Vec3,
    #[serde(default = "unit")]
    pub scale: Vec3,
}

fn unit() -> Vec3 {
    Vec3::ONE
}

impl Default for Transform {
    fn default() -> Self {
        Transform {
            translate: Vec3::ZERO,
            rotate_deg: Vec3::ZERO,
            scale: Vec3::ONE,
        }
    }
}

impl Transform {
    /// The model matrix.
    pub fn matrix(&self) -> Mat4 {
        let r = self.rotate_deg;
        let q = Quat::from_euler(
            EulerRot::XYZ,
            r.x.to_radians(),
            r.y.to_radians(),
            r.z.to_radians(),
        );
        Mat4::from_scale_rotation_translation(self.scale, q, self.translate)
    }
}

/// Where a mesh's triangles come from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum MeshSource {
    /// A square in the xz plane centred at the origin, facing +y.
    Plane { size: (f32, f32) },
    /// An axis-aligned box centred at the origin.
    Box { size: Vec3 },
    /// A UV sphere centred at the origin.
    Sphere {
        radius: f32,
        #[serde(default = "segments")]
        segments: u32,
    },
    /// A Wavefront OBJ file, relative to the scene file.
    Obj(String),
}

fn segments() -> u32 {
    32
}

/// A mesh in the scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Mesh")]
pub struct MeshSpec {
    pub source: MeshSource,
    #[serde(default)]
    pub transform: Transform,
    pub material: Material,
}

/// Triangles in world space with per-vertex normals.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub indices: Vec<[u32; 3]>,
}

impl TriMesh {
    fn push_quad(&mut self, corners: [Vec3; 4], n: Vec3) {
        let base = self.positions.len() as u32;
        self.positions.extend(corners);
        self.normals.extend([n; 4]);
        self.indices.push([base, base + 1, base + 2]);
        self.indices.push([base, base + 2, base + 3]);
    }

    /// Apply a model matrix to positions and normals.
    pub fn transformed(mut self, m: Mat4) -> TriMesh {
        let nm = m.inverse().transpose();
        for p in &mut self.positions {
            *p = m.transform_point3(*p);
        }
        for n in &mut self.normals {
            *n = nm.transform_vector3(*n).normalize_or_zero();
        }
        self
    }

    /// The smallest box around the vertices.
    pub fn bounds(&self) -> Option<crate::Aabb> {
        let first = *self.positions.first()?;
        let (min, max) = self
            .positions
            .iter()
            .fold((first, first), |(a, b), p| (a.min(*p), b.max(*p)));
        Some(crate::Aabb { min, max })
    }
}

impl MeshSpec {
    /// Build the world-space triangles; OBJ paths resolve against `base_dir`.
    pub fn triangulate(&self, base_dir: &Path) -> Result<TriMesh, SceneError> {
        let local = match &self.source {
            MeshSource::Plane { size } => {
                let (hx, hz) = (size.0 * 0.5, size.1 * 0.5);
                let mut m = TriMesh::default();
                m.push_quad(
                    [
                        Vec3::new(-hx, 0.0, -hz),
                        Vec3::new(-hx, 0.0, hz),
                        Vec3::new(hx, 0.0, hz),
                        Vec3::new(hx, 0.0, -hz),
                    ],
                    Vec3::Y,
                );
                m
            }
            MeshSource::Box { size } => {
                let h = *size * 0.5;
                let mut m = TriMesh::default();
                for axis in 0..3 {
                    for sign in [-1.0f32, 1.0] {
                        let mut n = Vec3::ZERO;
                        n[axis] = sign;
                        let a = (axis + 1) % 3;
                        let b = (axis + 2) % 3;
                        let mut c = [Vec3::ZERO; 4];
                        for (k, (su, sv)) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                            .iter()
                            .enumerate()
                        {
                            let mut p = Vec3::ZERO;
                            p[axis] = sign * h[axis];
                            p[a] = su * h[a];
                            p[b] = sv * h[b] * sign;
                            c[k] = p;
                        }
                        m.push_quad(c, n);
                    }
                }
                m
            }
            MeshSource::Sphere { radius, segments } => uv_sphere(*radius, (*segments).max(3)),
            MeshSource::Obj(path) => load_obj(&base_dir.join(path))?,
        };
        Ok(local.transformed(self.transform.matrix()))
    }

    pub(crate) fn validate(&self, field: &str) -> Result<(), (String, String)> {
        let m = &self.material;
        if !(m.albedo.min_element() >= 0.0 && m.albedo.max_element() <= 1.0) {
            return Err((
                format!("{field}.material.albedo"),
                "must lie in [0, 1]".into(),
            ));
        }
        if !(m.opacity > 0.0 && m.opacity <= 1.0) {
            return Err((
                format!("{field}.material.opacity"),
                "must lie in (0, 1]".into(),
            ));
        }
        if !self.transform.scale.is_finite() || self.transform.scale.abs().min_element() < 1e-9 {
            return Err((
                format!("{field}.transform.scale"),
                "must be finite and non-zero".into(),
            ));
        }
        Ok(())
    }
}

fn uv_sphere(radius: f32, seg: u32) -> TriMesh {
    let mut m = TriMesh::default();
    let rings = seg / 2;
    for r in 0..=rings {
        let theta = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..=seg {
            let phi = std::f32::consts::TAU * s as f32 / seg as f32;
            let n = Vec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            );
            m.positions.push(n * radius);
            m.normals.push(n);
        }
    }
    let row = seg + 1;
    for r in 0..rings {
        for s in 0..seg {
            let a = r * row + s;
            let b = a + row;
            m.indices.push([a, a + 1, b]);
            m.indices.push([a + 1, b + 1, b]);
        }
    }
    m
}

fn load_obj(path: &Path) -> Result<TriMesh, SceneError> {
    let asset = |message: String| SceneError::Asset {
        path: path.to_path_buf(),
        message,
    };
    let (models, _) = tobj::load_obj(
        path,
        &tobj::LoadOptions {
            triangulate: true,
            single_index: true,
            ..Default::default()
        },
    )
    .map_err(|e| asset(format!("cannot load OBJ: {e}")))?;
    let mut out = TriMesh::default();
    for model in models {
        let mesh = model.mesh;
        let base = out.positions.len() as u32;
        let nverts = mesh.positions.len() / 3;
        for (i, p) in mesh.positions.chunks_exact(3).enumerate() {
            let v = Vec3::new(p[0], p[1], p[2]);
            if !v.is_finite() {
                return Err(asset(format!(
                    "vertex {} of object `{}` is not finite: {v}",
                    i + 1,
                    model.name
                )));
            }
            out.positions.push(v);
        }
        for (t, tri) in mesh.indices.chunks_exact(3).enumerate() {
            if let Some(bad) = tri.iter().find(|&&i| i as usize >= nverts) {
                return Err(asset(format!(
                    "face {} of object `{}` uses vertex {} but the object has {nverts}",
                    t + 1,
                    model.name,
                    bad + 1
                )));
            }
            out.indices
                .push([base + tri[0], base + tri[1], base + tri[2]]);
        }
        out.normals.resize(out.positions.len(), Vec3::ZERO);
        if mesh.normals.len() == mesh.positions.len() {
            for (i, n) in mesh.normals.chunks_exact(3).enumerate() {
                out.normals[base as usize + i] = Vec3::new(n[0], n[1], n[2]).normalize_or_zero();
            }
        } else {
            for tri in &out.indices[out.indices.len() - mesh.indices.len() / 3..] {
                let [a, b, c] = tri.map(|i| out.positions[i as usize]);
                let n = (b - a).cross(c - a);
                for &i in tri {
                    out.normals[i as usize] += n;
                }
            }
            for n in &mut out.normals[base as usize..] {
                *n = n.normalize_or_zero();
            }
        }
    }
    if out.indices.is_empty() {
        return Err(asset(
            "the OBJ has no faces; give a mesh with at least one triangle".into(),
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_is_closed_with_outward_normals() {
        let spec = MeshSpec {
            source: MeshSource::Box {
                size: Vec3::new(2.0, 1.0, 3.0),
            },
            transform: Transform::default(),
            material: Material {
                albedo: Vec3::ONE,
                opacity: 1.0,
            },
        };
        let m = spec.triangulate(Path::new(".")).unwrap();
        assert_eq!(m.indices.len(), 12);
        for tri in &m.indices {
            let [a, b, c] = tri.map(|i| m.positions[i as usize]);
            let face_n = (b - a).cross(c - a).normalize();
            let centre = (a + b + c) / 3.0;
            assert!(face_n.dot(centre) > 0.0, "winding points outward");
            assert!((face_n - m.normals[tri[0] as usize]).length() < 1e-5);
        }
    }
}
