use crate::camera::Camera;
use crate::error::SceneError;
use crate::gltf_scene::GltfImport;
use crate::light::Light;
use crate::medium::MAX_VOLUMES;
use crate::mesh::MeshSpec;
use crate::procedural::ProceduralSpec;
use crate::shading::Shading;
use crate::transfer::TransferFunction;
use crate::volume_file::{
    EXTENSIONS, Endian, LoadedVolume, Normalize, RawLayout, ScalarType, VolumeFormat,
    read_raw_volume_for, read_volume_file_for, volume_file_parts,
};
use glam::{UVec3, Vec3};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The scene compiled into the binary: a mixed scene with shadows both ways (a cloud shadowing
/// a polygon floor, a polygon torus shadowing a fog slab).
pub const DEFAULT_SCENE_RON: &str = include_str!("../../../scenes/mixed_default.ron");
/// Name used for the embedded scene in messages.
pub const DEFAULT_SCENE_NAME: &str = "<embedded scenes/mixed_default.ron>";

/// The largest size (a radius, an extent, a scale) a scene may give, in world units: past it
/// areas and squared distances leave single precision.
pub const MAX_WORLD_SIZE: f32 = 1e6;

/// The farthest a point (an eye, a light, a translation, a box corner) may lie from the
/// origin on any axis, in world units.
pub const MAX_WORLD_COORD: f32 = 1e15;

/// Checks a point: finite and within [`MAX_WORLD_COORD`] on every axis; the message says so.
pub(crate) fn check_point(p: &Vec3) -> Result<(), String> {
    if p.is_finite() && p.abs().max_element() <= MAX_WORLD_COORD {
        Ok(())
    } else {
        Err(format!(
            "{p}: coordinates must be finite and within ±{MAX_WORLD_COORD:e} world units"
        ))
    }
}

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
#[serde(deny_unknown_fields)]
pub enum VolumeData {
    /// Generated deterministically at load time.
    Procedural(ProceduralSpec),
    /// A NRRD (`.nrrd`, `.nhdr`), MetaImage (`.mha`, `.mhd`), NIfTI-1 (`.nii`, `.nii.gz`)
    /// or OpenVDB (`.vdb`) file, chosen by extension; a relative path resolves against the
    /// scene file's folder.
    File {
        path: PathBuf,
        /// The OpenVDB grid to read (default: `density`, or the file's only float grid).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        grid: Option<String>,
        /// How values map onto density; default: the type range for integer data, `Auto`
        /// for float data.
        #[serde(default)]
        normalize: Option<Normalize>,
        /// World units per file unit, for the box derived from spacing and origin.
        #[serde(default = "unit_scale")]
        scale: f32,
    },
    /// A headerless grid (x fastest) with the layout given here.
    Raw {
        path: PathBuf,
        dims: (u32, u32, u32),
        r#type: ScalarType,
        #[serde(default)]
        endian: Endian,
        /// Voxel spacing, file units.
        #[serde(default = "unit_spacing")]
        spacing: Vec3,
        /// Centre of the first voxel, file units.
        #[serde(default)]
        origin: Vec3,
        /// Bytes before the voxels.
        #[serde(default)]
        header_bytes: u64,
        #[serde(default)]
        normalize: Option<Normalize>,
        #[serde(default = "unit_scale")]
        scale: f32,
    },
}

fn unit_scale() -> f32 {
    1.0
}

fn unit_spacing() -> Vec3 {
    Vec3::ONE
}

impl VolumeData {
    /// The files the data is read from (header and data files), for content hashing;
    /// empty for procedural data.
    pub fn files(&self, base_dir: &Path, scene: &str) -> Result<Vec<PathBuf>, SceneError> {
        match self {
            VolumeData::Procedural(_) => Ok(Vec::new()),
            VolumeData::File { path, .. } => volume_file_parts(&base_dir.join(path), scene),
            VolumeData::Raw { path, .. } => Ok(vec![base_dir.join(path)]),
        }
    }

    /// Read file or raw data (`None` for procedural data).
    pub fn read(&self, base_dir: &Path, scene: &str) -> Result<Option<LoadedVolume>, SceneError> {
        Ok(Some(match self {
            VolumeData::Procedural(_) => return Ok(None),
            VolumeData::File {
                path,
                normalize,
                grid,
                ..
            } => read_volume_file_for(&base_dir.join(path), *normalize, grid.as_deref(), scene)?,
            VolumeData::Raw {
                path,
                dims,
                r#type,
                endian,
                spacing,
                origin,
                header_bytes,
                normalize,
                ..
            } => {
                let layout = RawLayout {
                    dims: UVec3::new(dims.0, dims.1, dims.2),
                    scalar: *r#type,
                    endian: *endian,
                    spacing: *spacing,
                    origin: *origin,
                    header_bytes: *header_bytes,
                };
                read_raw_volume_for(&base_dir.join(path), &layout, *normalize, scene)?
            }
        }))
    }

    /// World units per file unit (1 for procedural data).
    pub fn scale(&self) -> f32 {
        match self {
            VolumeData::Procedural(_) => 1.0,
            VolumeData::File { scale, .. } | VolumeData::Raw { scale, .. } => *scale,
        }
    }

    fn validate(&self, field: &str) -> Result<(), (String, String)> {
        let (normalize, scale) = match self {
            VolumeData::Procedural(p) => return p.validate(field),
            VolumeData::File {
                path,
                normalize,
                scale,
                grid,
            } => {
                if grid.is_some() && VolumeFormat::of(path) != Some(VolumeFormat::OpenVdb) {
                    return Err((
                        format!("{field}.grid"),
                        format!(
                            "`{}` is not an OpenVDB file: only .vdb files hold named grids; \
                             remove `grid`",
                            path.display()
                        ),
                    ));
                }
                if VolumeFormat::of(path).is_none() {
                    return Err((
                        format!("{field}.path"),
                        format!(
                            "`{}`: unknown volume file extension; expected {EXTENSIONS}, or \
                             describe a headerless file with Raw(...)",
                            path.display()
                        ),
                    ));
                }
                (normalize, scale)
            }
            VolumeData::Raw {
                dims,
                spacing,
                normalize,
                scale,
                ..
            } => {
                if dims.0 == 0 || dims.1 == 0 || dims.2 == 0 {
                    return Err((
                        format!("{field}.dims"),
                        format!("{dims:?}: every size must be positive"),
                    ));
                }
                if !(spacing.is_finite() && spacing.min_element() > 0.0) {
                    return Err((
                        format!("{field}.spacing"),
                        format!("{spacing}: spacings must be finite and positive"),
                    ));
                }
                (normalize, scale)
            }
        };
        if let Some(n) = normalize {
            n.validate()
                .map_err(|m| (format!("{field}.normalize"), m))?;
        }
        if !(scale.is_finite() && *scale > 0.0) {
            return Err((
                format!("{field}.scale"),
                format!("{scale}: must be finite and positive"),
            ));
        }
        Ok(())
    }
}

/// A density grid placed in an axis-aligned world box, with its transfer function.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Volume")]
pub struct VolumeSpec {
    /// World box. Procedural data needs one; file data defaults to the box its spacing and
    /// origin give (times `scale`), and a box given here wins over the file's.
    #[serde(default)]
    pub bounds: Option<Aabb>,
    pub data: VolumeData,
    #[serde(default)]
    pub transfer: TransferFunction,
    /// Optional gradient shading (GPU slicer only; off by default).
    #[serde(default)]
    pub shading: Option<Shading>,
}

/// A scene file as written: a [`Scene`] whose camera may be left out and whose lights may be
/// few when `gltf` brings them. Parsing resolves it into a `Scene`, which holds the camera and
/// every light itself (so that its text, written back, renders alone).
#[derive(Deserialize)]
#[serde(deny_unknown_fields, rename = "Scene")]
struct SceneFile {
    #[serde(default)]
    camera: Option<Camera>,
    #[serde(default)]
    lights: Vec<Light>,
    #[serde(default)]
    volumes: Vec<VolumeSpec>,
    #[serde(default)]
    meshes: Vec<MeshSpec>,
    #[serde(default)]
    phase_g: f32,
    #[serde(default)]
    ambient: Vec3,
    #[serde(default)]
    background: Vec3,
    /// A glTF file's camera and lights ([`GltfImport`]).
    #[serde(default)]
    gltf: Option<GltfImport>,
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
        let text = lightprop_io::read_text(path, "a scene file").map_err(|e| match e {
            lightprop_io::TextError::Io(source) => SceneError::Io {
                file: name.clone(),
                path: path.to_path_buf(),
                source,
            },
            lightprop_io::TextError::NotUtf8 { line, col, .. } => SceneError::Parse {
                file: name.clone(),
                line,
                col,
                message: e
                    .to_string()
                    .splitn(3, ':')
                    .nth(2)
                    .unwrap_or("")
                    .trim()
                    .to_string(),
            },
        })?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Scene::parse(&text, &name, &base)
    }

    /// The scene with every relative path it names (volume files, meshes, a spot light's
    /// texture) made absolute against its folder, so its RON text reads the same files from
    /// anywhere (the viewer's saved states, Python's scene text).
    pub fn with_absolute_paths(&self) -> Scene {
        let mut s = self.clone();
        let base = if s.base_dir.is_absolute() {
            s.base_dir.clone()
        } else {
            std::env::current_dir()
                .unwrap_or_default()
                .join(&s.base_dir)
        };
        let join = |p: &Path| -> PathBuf { base.join(p) };
        for v in &mut s.volumes {
            match &mut v.data {
                VolumeData::Procedural(_) => {}
                VolumeData::File { path, .. } | VolumeData::Raw { path, .. } => *path = join(path),
            }
        }
        for m in &mut s.meshes {
            if let crate::MeshSource::Obj(p)
            | crate::MeshSource::Ply(p)
            | crate::MeshSource::Gltf(p) = &mut m.source
            {
                *p = join(Path::new(p)).display().to_string();
            }
        }
        for l in &mut s.lights {
            if let Light::Spot {
                texture: Some(t), ..
            } = l
            {
                *t = join(Path::new(t)).display().to_string();
            }
        }
        s.base_dir = base;
        s
    }

    /// The embedded default scene.
    pub fn default_scene() -> Scene {
        Scene::parse(DEFAULT_SCENE_RON, DEFAULT_SCENE_NAME, Path::new("."))
            .unwrap_or_else(|e| unreachable!("the embedded default scene is tested to parse: {e}"))
    }

    /// Parse and validate scene text; `name` appears in messages, `base_dir` resolves
    /// relative paths.
    pub fn parse(text: &str, name: &str, base_dir: &Path) -> Result<Scene, SceneError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let file: SceneFile = ron::Options::default()
            .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
            .from_str(text)
            .map_err(|e| SceneError::Parse {
                file: name.to_string(),
                line: e.span.start.line,
                col: e.span.start.col,
                message: e.code.to_string(),
            })?;
        let mut lights = file.lights;
        let mut camera = file.camera;
        if let Some(g) = &file.gltf {
            if !(g.light_scale.is_finite() && g.light_scale >= 0.0) {
                return Err(SceneError::invalid(
                    name,
                    "gltf.light_scale",
                    format!("{}: must be finite and not negative", g.light_scale),
                ));
            }
            let path = base_dir.join(&g.path);
            if camera.is_none()
                && let Some(i) = g.camera
            {
                camera = Some(crate::gltf_scene::camera(&path, i)?);
            }
            if g.lights {
                lights.extend(crate::gltf_scene::lights(&path, g.light_scale)?);
            }
        }
        let camera = camera.ok_or_else(|| {
            SceneError::invalid(
                name,
                "camera",
                "missing: give a camera, e.g. `camera: Perspective(eye: (0, 1, 4), target: (0, 0, \
                 0), fov_y_deg: 40)`, or take one from a glTF file with `gltf: (path: \
                 \"scene.glb\")`",
            )
        })?;
        let scene = Scene {
            camera,
            lights,
            volumes: file.volumes,
            meshes: file.meshes,
            phase_g: file.phase_g,
            ambient: file.ambient,
            background: file.background,
            base_dir: base_dir.to_path_buf(),
            source_name: name.to_string(),
        };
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
            match v.bounds {
                Some(b) if check_point(&b.min).is_err() || check_point(&b.max).is_err() => {
                    return Err(SceneError::invalid(
                        file,
                        format!("{f}.bounds"),
                        format!(
                            "min {} and max {}: coordinates must be finite and within \
                             ±{MAX_WORLD_COORD:e} world units",
                            b.min, b.max
                        ),
                    ));
                }
                Some(b) if b.size().min_element() <= 0.0 => {
                    return Err(SceneError::invalid(
                        file,
                        format!("{f}.bounds"),
                        "max must exceed min on every axis",
                    ));
                }
                None if matches!(v.data, VolumeData::Procedural(_)) => {
                    return Err(SceneError::invalid(
                        file,
                        format!("{f}.bounds"),
                        "missing: a procedural volume needs its world box, e.g. \
                         `bounds: (min: (-1, -1, -1), max: (1, 1, 1))`",
                    ));
                }
                _ => {}
            }
            wrap(v.transfer.validate(&format!("{f}.transfer")))?;
            wrap(v.data.validate(&format!("{f}.data")))?;
            if let Some(s) = &v.shading {
                wrap(s.validate(&format!("{f}.shading")))?;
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
        assert!(!s.volumes.is_empty() && !s.meshes.is_empty(), "mixed");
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
