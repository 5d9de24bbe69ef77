use crate::camera::Camera;
use crate::error::SceneError;
use crate::light::Light;
use crate::medium::MAX_VOLUMES;
use crate::mesh::MeshSpec;
use crate::procedural::ProceduralSpec;
use crate::transfer::TransferFunction;
use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The scene compiled into the binary: backlit clouds whose self-shadowing is plain to see.
pub const DEFAULT_SCENE_RON: &str = include_str!("../../../scenes/clouds_backlit.ron");
/// Name used for the embedded scene in messages.
pub const DEFAULT_SCENE_NAME: &str = "<embedded scenes/clouds_backlit.ron>";

/// An axis-aligned box in world units.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Aabb {
    /// Box centre.
    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }
    /// Edge lengths.
    pub fn size(&self) -> Vec3 {
        self.max - self.min
    }
    /// The smallest box holding both.
    pub fn union(&self, o: &Aabb) -> Aabb {
        Aabb {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }
    /// The eight corners.
    pub fn corners(&self) -> [Vec3; 8] {
        let (a, b) = (self.min, self.max);
        [
            Vec3::new(a.x, a.y, a.z),
            Vec3::new(b.x, a.y, a.z),
            Vec3::new(a.x, b.y, a.z),
            Vec3::new(b.x, b.y, a.z),
            Vec3::new(a.x, a.y, b.z),
            Vec3::new(b.x, a.y, b.z),
            Vec3::new(a.x, b.y, b.z),
            Vec3::new(b.x, b.y, b.z),
        ]
    }
    /// Whether `p` lies inside or on the box.
    pub fn contains(&self, p: Vec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }
    /// Ray/box overlap as (t_enter, t_exit), if any with t_exit > max(t_enter, 0).
    pub fn intersect(&self, origin: Vec3, dir: Vec3) -> Option<(f32, f32)> {
        let inv = dir.recip();
        let t0 = (self.min - origin) * inv;
        let t1 = (self.max - origin) * inv;
        let tmin = t0.min(t1);
        let tmax = t0.max(t1);
        let enter = tmin.x.max(tmin.y).max(tmin.z).max(0.0);
        let exit = tmax.x.min(tmax.y).min(tmax.z);
        (exit > enter).then_some((enter, exit))
    }
}

/// Where a volume's densities come from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum VolumeData {
    /// Generated deterministically at load time.
    Procedural(ProceduralSpec),
}

/// A density grid placed in an axis-aligned world box, with its transfer function.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Volume")]
pub struct VolumeSpec {
    pub bounds: Aabb,
    pub data: VolumeData,
    #[serde(default)]
    pub transfer: TransferFunction,
}

/// A whole scene as written in a RON scene file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    pub camera: Camera,
    pub lights: Vec<Light>,
    #[serde(default)]
    pub volumes: Vec<VolumeSpec>,
    #[serde(default)]
    pub meshes: Vec<MeshSpec>,
    /// Henyey-Greenstein asymmetry shared by all media (paper 4.1 renders several volumes
    /// as one).
    #[serde(default)]
    pub phase_g: f32,
    /// Ambient radiance added to every scattering medium and surface.
    #[serde(default)]
    pub ambient: Vec3,
    /// Radiance seen where eye rays leave the scene.
    #[serde(default)]
    pub background: Vec3,
    /// Folder that relative paths in the scene are resolved against (not part of the file).
    #[serde(skip)]
    pub base_dir: PathBuf,
    /// Name of the file the scene came from, for messages (not part of the file).
    #[serde(skip)]
    pub source_name: String,
}

impl Scene {
    /// Read and validate a scene file.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            file: name.clone(),
            path: path.to_path_buf(),
            source,
        })?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Scene::parse(&text, &name, &base)
    }

    /// The embedded default scene.
    pub fn default_scene() -> Scene {
        Scene::parse(DEFAULT_SCENE_RON, DEFAULT_SCENE_NAME, Path::new("."))
            .unwrap_or_else(|e| unreachable!("the embedded default scene is tested to parse: {e}"))
    }

    /// Parse and validate scene text; `name` appears in messages, `base_dir` resolves
    /// relative paths.
    pub fn parse(text: &str, name: &str, base_dir: &Path) -> Result<Scene, SceneError> {
        let mut scene: Scene = ron::Options::default()
            .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
            .from_str(text)
            .map_err(|e| SceneError::Parse {
                file: name.to_string(),
                line: e.span.start.line,
                col: e.span.start.col,
                message: e.code.to_string(),
            })?;
        scene.base_dir = base_dir.to_path_buf();
        scene.source_name = name.to_string();
        scene.validate()?;
        Ok(scene)
    }

    /// Check every value that parsed but cannot be rendered.
    pub fn validate(&self) -> Result<(), SceneError> {
        let file = self.source_name.as_str();
        let wrap =
            |r: Result<(), (String, String)>| r.map_err(|(f, m)| SceneError::invalid(file, f, m));
        wrap(self.camera.validate())?;
        if self.lights.is_empty() {
            return Err(SceneError::invalid(
                file,
                "lights",
                "the scene needs at least one light",
            ));
        }
        for (i, l) in self.lights.iter().enumerate() {
            wrap(l.validate(&format!("lights[{i}]")))?;
        }
        if self.volumes.len() > MAX_VOLUMES {
            return Err(SceneError::invalid(
                file,
                "volumes",
                format!(
                    "{} volumes given; at most {MAX_VOLUMES} can be rendered together",
                    self.volumes.len()
                ),
            ));
        }
        for (i, v) in self.volumes.iter().enumerate() {
            let f = format!("volumes[{i}]");
            let b = v.bounds;
            if !(b.min.is_finite() && b.max.is_finite()) || b.size().min_element() <= 0.0 {
                return Err(SceneError::invalid(
                    file,
                    format!("{f}.bounds"),
                    "max must exceed min on every axis",
                ));
            }
            wrap(v.transfer.validate(&format!("{f}.transfer")))?;
            match &v.data {
                VolumeData::Procedural(p) => wrap(p.validate(&format!("{f}.data")))?,
            }
        }
        for (i, m) in self.meshes.iter().enumerate() {
            wrap(m.validate(&format!("meshes[{i}]")))?;
        }
        if !(self.phase_g > -1.0 && self.phase_g < 1.0) {
            return Err(SceneError::invalid(
                file,
                "phase_g",
                format!("{} must lie in (-1, 1)", self.phase_g),
            ));
        }
        for (name, c) in [("ambient", self.ambient), ("background", self.background)] {
            if !c.is_finite() || c.min_element() < 0.0 {
                return Err(SceneError::invalid(
                    file,
                    name,
                    "must be finite and non-negative",
                ));
            }
        }
        Ok(())
    }

    /// The main light: lights[0] drives slicing.
    pub fn key_light(&self) -> &Light {
        &self.lights[0]
    }

    /// The key light's projected texture, if it is a spot light with one (paths resolve
    /// against the scene file's folder).
    pub fn spot_texture(&self) -> Result<Option<crate::SpotTexture>, SceneError> {
        match self.key_light() {
            Light::Spot {
                texture: Some(path),
                ..
            } => crate::SpotTexture::load(&self.base_dir.join(path)).map(Some),
            _ => Ok(None),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_scene_parses() {
        let s = Scene::default_scene();
        assert!(!s.volumes.is_empty());
    }

    #[test]
    fn typo_names_line_and_column() {
        let text = "Scene(\n  camera: Perspective(eye: (0,0,5), target: (0,0,0), fov_y_deg: 30),\n  lights: [],\n  ambiant: (0,0,0),\n)";
        let err = Scene::parse(text, "t.ron", Path::new("."))
            .unwrap_err()
            .to_string();
        assert!(err.starts_with("t.ron:4:"), "{err}");
        assert!(err.contains("ambiant"), "{err}");
    }

    #[test]
    fn empty_lights_is_an_error() {
        let text =
            "Scene(camera: Perspective(eye: (0,0,5), target: (0,0,0), fov_y_deg: 30), lights: [])";
        let err = Scene::parse(text, "t.ron", Path::new("."))
            .unwrap_err()
            .to_string();
        assert!(err.contains("lights"), "{err}");
    }

    #[test]
    fn ray_box() {
        let b = Aabb {
            min: Vec3::splat(-1.0),
            max: Vec3::splat(1.0),
        };
        let (t0, t1) = b.intersect(Vec3::new(0.0, 0.0, -5.0), Vec3::Z).unwrap();
        assert!((t0 - 4.0).abs() < 1e-6 && (t1 - 6.0).abs() < 1e-6);
        assert!(b.intersect(Vec3::new(0.0, 3.0, -5.0), Vec3::Z).is_none());
    }
}
