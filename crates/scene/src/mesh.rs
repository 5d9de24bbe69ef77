//! Meshes in the scene: where the triangles come from ([`MeshSource`]), their placement and
//! material, and the world-space triangles the renderers consume.
use crate::error::SceneError;
use crate::spec::Scene;
use crate::{composite_meshes, gltf_mesh, obj, ply, shapes};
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

/// Where a mesh's triangles come from. Procedural shapes are built in their local frame,
/// y up; solids are closed and wound counter-clockwise seen from outside. Every field of
/// the newer shapes has a default, so `Mushroom()` or `Torus(minor: 0.1)` is enough.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum MeshSource {
    /// A rectangle in the xz plane centred at the origin, facing +y (one-sided, open).
    Plane { size: (f32, f32) },
    /// An axis-aligned box centred at the origin.
    Box { size: Vec3 },
    /// A sphere centred at the origin: `segments` around y, half as many pole to pole.
    Sphere {
        radius: f32,
        #[serde(default = "segments")]
        segments: u32,
    },
    /// A capped cylinder around the y axis, centred at the origin.
    Cylinder {
        #[serde(default = "half")]
        radius: f32,
        #[serde(default = "one")]
        height: f32,
        #[serde(default = "segments")]
        segments: u32,
    },
    /// A cone around the y axis, centred at the origin: base at -height/2, apex at +height/2.
    Cone {
        #[serde(default = "half")]
        radius: f32,
        #[serde(default = "one")]
        height: f32,
        #[serde(default = "segments")]
        segments: u32,
    },
    /// A torus around the y axis, centred at the origin: tube radius `minor` around the
    /// circle of radius `major`; `segments` steps around y, `rings` around the tube.
    Torus {
        #[serde(default = "half")]
        major: f32,
        #[serde(default = "torus_minor")]
        minor: f32,
        #[serde(default = "torus_segments")]
        segments: u32,
        #[serde(default = "torus_rings")]
        rings: u32,
    },
    /// A disk in the xz plane centred at the origin, facing +y (one-sided, open).
    Disk {
        #[serde(default = "half")]
        radius: f32,
        #[serde(default = "segments")]
        segments: u32,
    },
    /// A mushroom revolved around the y axis, resting on y = 0, `height` tall.
    Mushroom {
        #[serde(default = "half")]
        cap_radius: f32,
        #[serde(default = "stem_radius")]
        stem_radius: f32,
        #[serde(default = "mushroom_height")]
        height: f32,
        #[serde(default = "segments")]
        segments: u32,
    },
    /// A dart pointing along +z, centred at the origin: body, point and `fins` flights.
    Dart {
        #[serde(default = "one")]
        length: f32,
        #[serde(default = "dart_fins")]
        fins: u32,
        #[serde(default = "dart_segments")]
        segments: u32,
    },
    /// An airliner, nose toward +z, centred at the origin, wings along x: fuselage, wings,
    /// engine pods, tail plane and fin.
    Airplane {
        #[serde(default = "airplane_span")]
        span: f32,
        #[serde(default = "airplane_length")]
        length: f32,
        #[serde(default = "airplane_segments")]
        segments: u32,
    },
    /// A desk resting on y = 0, centred in x and z, front toward +z; `size` = (width,
    /// depth, height). A top, four legs and optionally a drawer with a handle.
    Desk {
        #[serde(default = "desk_size")]
        size: (f32, f32, f32),
        #[serde(default = "yes")]
        drawer: bool,
    },
    /// A Wavefront OBJ file, relative to the scene file.
    Obj(String),
    /// A Stanford PLY file (ASCII or binary), relative to the scene file.
    Ply(String),
    /// A glTF 2.0 file (`.gltf` with external or embedded buffers, or `.glb`), relative to
    /// the scene file: every mesh of its default scene placed by its node transforms, each
    /// primitive with its material's base colour and alpha (times the scene's `material`).
    Gltf(String),
}

fn segments() -> u32 {
    32
}
fn half() -> f32 {
    0.5
}
fn torus_minor() -> f32 {
    0.15
}
fn torus_segments() -> u32 {
    48
}
fn torus_rings() -> u32 {
    24
}
fn stem_radius() -> f32 {
    0.14
}
fn mushroom_height() -> f32 {
    0.8
}
fn dart_fins() -> u32 {
    4
}
fn dart_segments() -> u32 {
    16
}
fn airplane_span() -> f32 {
    2.0
}
fn airplane_length() -> f32 {
    1.8
}
fn airplane_segments() -> u32 {
    24
}
fn desk_size() -> (f32, f32, f32) {
    (1.2, 0.6, 0.75)
}
fn yes() -> bool {
    true
}

impl MeshSource {
    /// The shape in its local frame; OBJ paths resolve against `base_dir`.
    pub fn local_mesh(&self, base_dir: &Path) -> Result<TriMesh, SceneError> {
        Ok(match self {
            MeshSource::Plane { size } => shapes::plane(*size),
            MeshSource::Box { size } => shapes::cuboid(Vec3::ZERO, *size),
            MeshSource::Sphere { radius, segments } => shapes::sphere(*radius, *segments),
            MeshSource::Cylinder {
                radius,
                height,
                segments,
            } => shapes::cylinder(*radius, *height, *segments),
            MeshSource::Cone {
                radius,
                height,
                segments,
            } => shapes::cone(*radius, *height, *segments),
            MeshSource::Torus {
                major,
                minor,
                segments,
                rings,
            } => shapes::torus(*major, *minor, *segments, *rings),
            MeshSource::Disk { radius, segments } => shapes::disk(*radius, *segments),
            MeshSource::Mushroom {
                cap_radius,
                stem_radius,
                height,
                segments,
            } => composite_meshes::mushroom(*cap_radius, *stem_radius, *height, *segments),
            MeshSource::Dart {
                length,
                fins,
                segments,
            } => composite_meshes::dart(*length, *fins, *segments),
            MeshSource::Airplane {
                span,
                length,
                segments,
            } => composite_meshes::airplane(*span, *length, *segments),
            MeshSource::Desk { size, drawer } => composite_meshes::desk(*size, *drawer),
            MeshSource::Obj(path) => obj::load_obj(&base_dir.join(path))?,
            MeshSource::Ply(path) => ply::load_ply(&base_dir.join(path))?,
            MeshSource::Gltf(path) => {
                let mut all = TriMesh::default();
                for part in gltf_mesh::load_gltf(&base_dir.join(path))? {
                    all.append(part.mesh);
                }
                all
            }
        })
    }

    /// The files this source reads, for content hashes (the reference cache): the OBJ or
    /// PLY file; a glTF file and the external buffer files it names (as far as its JSON
    /// parses; a file that does not parse fails to load anyway). Procedural shapes read none.
    pub fn files(&self, base_dir: &Path) -> Vec<std::path::PathBuf> {
        match self {
            MeshSource::Obj(p) | MeshSource::Ply(p) => vec![base_dir.join(p)],
            MeshSource::Gltf(p) => {
                let path = base_dir.join(p);
                let mut files = gltf_mesh::buffer_files(&path);
                files.insert(0, path);
                files
            }
            _ => Vec::new(),
        }
    }

    /// Check the shape's parameters; `field` names the source in messages.
    pub(crate) fn validate(&self, field: &str) -> Result<(), (String, String)> {
        let positive = |name: &str, v: f32| {
            if v.is_finite() && v > 0.0 && v <= crate::spec::MAX_WORLD_SIZE {
                Ok(())
            } else {
                Err((
                    format!("{field}.{name}"),
                    format!(
                        "{v} must be a positive finite size, at most {:e}",
                        crate::spec::MAX_WORLD_SIZE
                    ),
                ))
            }
        };
        let at_least = |name: &str, v: u32, min: u32, max: u32| {
            if (min..=max).contains(&v) {
                Ok(())
            } else {
                Err((
                    format!("{field}.{name}"),
                    format!("{v} must lie in {min}..={max}"),
                ))
            }
        };
        const MAX_SEGMENTS: u32 = 1024;
        match self {
            MeshSource::Plane { size } => {
                positive("size.0", size.0)?;
                positive("size.1", size.1)
            }
            MeshSource::Box { size } => {
                positive("size.x", size.x)?;
                positive("size.y", size.y)?;
                positive("size.z", size.z)
            }
            MeshSource::Sphere { radius, segments } | MeshSource::Disk { radius, segments } => {
                positive("radius", *radius)?;
                at_least("segments", *segments, 3, MAX_SEGMENTS)
            }
            MeshSource::Cylinder {
                radius,
                height,
                segments,
            }
            | MeshSource::Cone {
                radius,
                height,
                segments,
            } => {
                positive("radius", *radius)?;
                positive("height", *height)?;
                at_least("segments", *segments, 3, MAX_SEGMENTS)
            }
            MeshSource::Torus {
                major,
                minor,
                segments,
                rings,
            } => {
                positive("major", *major)?;
                positive("minor", *minor)?;
                if minor >= major {
                    return Err((
                        format!("{field}.minor"),
                        format!(
                            "{minor} must be smaller than major ({major}) so the hole stays open"
                        ),
                    ));
                }
                at_least("segments", *segments, 3, MAX_SEGMENTS)?;
                at_least("rings", *rings, 3, MAX_SEGMENTS)
            }
            MeshSource::Mushroom {
                cap_radius,
                stem_radius,
                height,
                segments,
            } => {
                positive("cap_radius", *cap_radius)?;
                positive("stem_radius", *stem_radius)?;
                positive("height", *height)?;
                if stem_radius >= cap_radius {
                    return Err((
                        format!("{field}.stem_radius"),
                        format!("{stem_radius} must be smaller than cap_radius ({cap_radius})"),
                    ));
                }
                at_least("segments", *segments, 3, MAX_SEGMENTS)
            }
            MeshSource::Dart {
                length,
                fins,
                segments,
            } => {
                positive("length", *length)?;
                at_least("fins", *fins, 0, 8)?;
                at_least("segments", *segments, 3, MAX_SEGMENTS)
            }
            MeshSource::Airplane {
                span,
                length,
                segments,
            } => {
                positive("span", *span)?;
                positive("length", *length)?;
                at_least("segments", *segments, 3, MAX_SEGMENTS)
            }
            MeshSource::Desk { size, .. } => {
                positive("size.0", size.0)?;
                positive("size.1", size.1)?;
                positive("size.2", size.2)
            }
            MeshSource::Obj(path) | MeshSource::Ply(path) | MeshSource::Gltf(path)
                if path.trim().is_empty() =>
            {
                Err((
                    field.to_string(),
                    "the mesh file's path is empty; give a file relative to the scene file".into(),
                ))
            }
            MeshSource::Obj(_) | MeshSource::Ply(_) | MeshSource::Gltf(_) => Ok(()),
        }
    }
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

/// Triangles with per-vertex unit normals, counter-clockwise seen from outside (in world
/// space once [`MeshSpec::triangulate`] has placed them).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub indices: Vec<[u32; 3]>,
}

impl TriMesh {
    /// Append a quad `corners` (counter-clockwise seen from where `n` points) as two
    /// triangles with the flat normal `n`.
    pub(crate) fn push_quad(&mut self, corners: [Vec3; 4], n: Vec3) {
        let base = self.positions.len() as u32;
        self.positions.extend(corners);
        self.normals.extend([n; 4]);
        self.indices.push([base, base + 1, base + 2]);
        self.indices.push([base, base + 2, base + 3]);
    }

    /// Append one triangle of (position, unit normal) corners.
    pub(crate) fn push_triangle(&mut self, corners: [(Vec3, Vec3); 3]) {
        let base = self.positions.len() as u32;
        for (p, n) in corners {
            self.positions.push(p);
            self.normals.push(n);
        }
        self.indices.push([base, base + 1, base + 2]);
    }

    /// Add another mesh's triangles (a part of a composite).
    pub fn append(&mut self, other: TriMesh) {
        let base = self.positions.len() as u32;
        self.positions.extend(other.positions);
        self.normals.extend(other.normals);
        self.indices
            .extend(other.indices.iter().map(|t| t.map(|i| i + base)));
    }

    /// Apply a model matrix to positions and normals. A mirroring matrix (negative
    /// determinant) also reverses the winding, so triangles stay counter-clockwise seen
    /// from outside.
    pub fn transformed(mut self, m: Mat4) -> TriMesh {
        if m.determinant() < 0.0 {
            for t in &mut self.indices {
                t.swap(1, 2);
            }
        }
        let nm = m.inverse().transpose();
        for p in &mut self.positions {
            *p = m.transform_point3(*p);
        }
        for n in &mut self.normals {
            *n = nm.transform_vector3(*n).normalize_or_zero();
        }
        self
    }

    /// Set every vertex normal to the area-weighted sum of its triangles' normals; a vertex
    /// touched only by zero-area triangles gets +y.
    pub(crate) fn area_weighted_normals(&mut self) {
        self.normals = vec![Vec3::ZERO; self.positions.len()];
        for tri in &self.indices {
            let [a, b, c] = tri.map(|i| self.positions[i as usize]);
            let n = (b - a).cross(c - a);
            for &i in tri {
                self.normals[i as usize] += n;
            }
        }
        for n in &mut self.normals {
            *n = n.try_normalize().unwrap_or(Vec3::Y);
        }
    }

    /// An error message when every triangle has zero area (the mesh would be invisible).
    pub(crate) fn reject_all_degenerate(&self) -> Result<(), String> {
        let degenerate = self
            .indices
            .iter()
            .filter(|t| {
                let [a, b, c] = t.map(|i| self.positions[i as usize]);
                (b - a).cross(c - a) == Vec3::ZERO
            })
            .count();
        if degenerate == self.indices.len() {
            return Err(format!(
                "all {degenerate} triangles have zero area (their corners are collinear or \
                 coincide); the mesh would be invisible"
            ));
        }
        Ok(())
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
        Ok(self
            .source
            .local_mesh(base_dir)?
            .transformed(self.transform.matrix()))
    }

    /// The world-space parts with their materials: one for most sources; for a glTF file one
    /// per primitive, its material the file's base colour and alpha times this one's.
    pub fn parts(&self, base_dir: &Path) -> Result<Vec<(TriMesh, Material)>, SceneError> {
        let MeshSource::Gltf(path) = &self.source else {
            return Ok(vec![(self.triangulate(base_dir)?, self.material.clone())]);
        };
        let m = self.transform.matrix();
        Ok(gltf_mesh::load_gltf(&base_dir.join(path))?
            .into_iter()
            .map(|part| {
                let material = Material {
                    albedo: self.material.albedo * part.base_color,
                    opacity: self.material.opacity * part.alpha,
                };
                (part.mesh.transformed(m), material)
            })
            .collect())
    }

    pub(crate) fn validate(&self, field: &str) -> Result<(), (String, String)> {
        self.source.validate(&format!("{field}.source"))?;
        let m = &self.material;
        if !(m.albedo.is_finite() && m.albedo.min_element() >= 0.0 && m.albedo.max_element() <= 1.0)
        {
            return Err((
                format!("{field}.material.albedo"),
                format!("{}: every channel must lie in [0, 1]", m.albedo),
            ));
        }
        if !(m.opacity > 0.0 && m.opacity <= 1.0) {
            return Err((
                format!("{field}.material.opacity"),
                "must lie in (0, 1]".into(),
            ));
        }
        let t = &self.transform;
        if !t.scale.is_finite()
            || t.scale.abs().min_element() < 1e-9
            || t.scale.abs().max_element() > crate::spec::MAX_WORLD_SIZE
        {
            return Err((
                format!("{field}.transform.scale"),
                format!(
                    "{}: must be finite and non-zero, at most {:e} in magnitude",
                    t.scale,
                    crate::spec::MAX_WORLD_SIZE
                ),
            ));
        }
        crate::spec::check_point(&t.translate)
            .map_err(|m| (format!("{field}.transform.translate"), m))?;
        if !(t.rotate_deg.is_finite() && t.rotate_deg.abs().max_element() <= 1e6) {
            return Err((
                format!("{field}.transform.rotate_deg"),
                format!(
                    "{}: angles must be finite (degrees, at most 1e6)",
                    t.rotate_deg
                ),
            ));
        }
        Ok(())
    }
}

impl Scene {
    /// Every mesh in world space with its material, in `meshes` order (a glTF source gives
    /// one entry per primitive, in the file's order). A mesh that cannot be built (a missing
    /// or malformed file) is reported as [`SceneError::Mesh`], naming the scene file and the
    /// field (`meshes[2].source`) around the mesh file's own located error.
    pub fn meshes_world(&self) -> Result<Vec<(TriMesh, Material)>, SceneError> {
        let mut out = Vec::new();
        for (i, m) in self.meshes.iter().enumerate() {
            let parts = m.parts(&self.base_dir).map_err(|error| SceneError::Mesh {
                file: self.source_name.clone(),
                field: format!("meshes[{i}].source"),
                error: Box::new(error),
            })?;
            out.extend(parts);
        }
        Ok(out)
    }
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
