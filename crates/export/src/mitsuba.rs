//! A lightprop scene as a Mitsuba 3 scene folder: `scene.xml`, meshes as world-space OBJ
//! files, the medium baked to σt and albedo `.vol` grids, the spot textures as PNG, and a
//! `README.txt` that lists every parameter written and every feature that has no Mitsuba
//! equivalent.
use crate::error::ExportError;
use crate::vol::VolGrid;
use crate::xml::Xml;
use glam::{Mat4, UVec3, Vec3, Vec4};
use lightprop_scene::{Aabb, Camera, Light, Medium, Scene, SpotTexture, TriMesh, spot_frame};
use std::fmt;
use std::path::{Path, PathBuf};

/// Most voxels one baked grid may hold; a union grid finer than this is coarsened uniformly.
pub const MAX_BAKED_VOXELS: u64 = 1 << 26;

/// The scene file's name inside the folder.
pub const SCENE_XML: &str = "scene.xml";
/// The report's name inside the folder.
pub const README_TXT: &str = "README.txt";
/// One line, `r g b`: the radiance camera rays see where they leave the scene.
pub const BACKGROUND_TXT: &str = "background.txt";

/// How long `volpath`'s paths may be.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Depth {
    /// `max_depth = -1`: full multiple scattering (what `lightprop reference --mode multiple`
    /// computes).
    #[default]
    Unbounded,
    /// `max_depth = 2`: one scattering event (medium or surface) lit by every emitter.
    Single,
    /// `max_depth = n` (n >= 1) as Mitsuba counts it: 1 shows emitters only, 2 single
    /// scattering, n scatters n - 1 times.
    Max(u32),
}

impl Depth {
    /// The value written to `max_depth`.
    pub fn max_depth(self) -> i64 {
        match self {
            Depth::Unbounded => -1,
            Depth::Single => 2,
            Depth::Max(n) => n as i64,
        }
    }

    fn describe(self) -> String {
        match self {
            Depth::Unbounded => {
                "-1: unbounded multiple scattering, Russian roulette after depth 5 \
                                 (lightprop reference --mode multiple)"
                    .to_owned()
            }
            Depth::Single => {
                "2: one scattering event in the medium or on a surface, lit by next-event \
                              estimation and by emitters that the scattered ray hits (the ambient \
                              environment included, so ambient light is occluded; lightprop's \
                              --mode single adds ambient unoccluded at the vertex)"
                    .to_owned()
            }
            Depth::Max(n) => format!("{n}: at most {} scattering event(s)", n.saturating_sub(1)),
        }
    }
}

/// What to write besides the scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MitsubaOptions {
    /// Film width and height in pixels.
    pub size: (u32, u32),
    /// Samples per pixel.
    pub spp: u32,
    pub depth: Depth,
    /// Write into a folder that already holds files.
    pub force: bool,
}

impl Default for MitsubaOptions {
    fn default() -> Self {
        MitsubaOptions {
            size: (512, 512),
            spp: 64,
            depth: Depth::Unbounded,
            force: false,
        }
    }
}

/// What an export wrote: files, the parameters (section, name, value), what could not be
/// expressed and what is approximate.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ExportReport {
    pub dir: PathBuf,
    /// Scene the export came from.
    pub source: String,
    /// Paths relative to `dir`.
    pub files: Vec<PathBuf>,
    pub parameters: Vec<(String, String, String)>,
    /// Scene features Mitsuba cannot express; each says what was written instead.
    pub unsupported: Vec<String>,
    /// Places where Mitsuba computes the same quantity by another approximation.
    pub approximate: Vec<String>,
}

impl ExportReport {
    fn param(&mut self, section: &str, name: &str, value: impl fmt::Display) {
        self.parameters
            .push((section.to_owned(), name.to_owned(), value.to_string()));
    }
}

impl fmt::Display for ExportReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "lightprop export mitsuba")?;
        writeln!(f, "  scene     {}", self.source)?;
        writeln!(f, "  folder    {}", self.dir.display())?;
        writeln!(
            f,
            "  render    mitsuba -m scalar_rgb {SCENE_XML} (then add (1 - alpha) * the radiance \
             in {BACKGROUND_TXT}, as benches/peers/mitsuba_render.py does)"
        )?;
        writeln!(f, "\nFiles")?;
        for p in &self.files {
            writeln!(f, "  {}", p.display())?;
        }
        writeln!(f, "\nParameters written")?;
        let mut last = "";
        for (section, name, value) in &self.parameters {
            if section != last {
                writeln!(f, "  {section}")?;
                last = section;
            }
            writeln!(f, "    {name:<16} {value}")?;
        }
        writeln!(
            f,
            "\nNot expressible in Mitsuba 3 (what was written instead)"
        )?;
        if self.unsupported.is_empty() {
            writeln!(f, "  none")?;
        }
        for u in &self.unsupported {
            writeln!(f, "  - {u}")?;
        }
        writeln!(f, "\nExpressed, but computed differently")?;
        if self.approximate.is_empty() {
            writeln!(f, "  none")?;
        }
        for a in &self.approximate {
            writeln!(f, "  - {a}")?;
        }
        Ok(())
    }
}

/// A spot's projected texture: the `encoded` image written to `file` under `dir`, and named
/// in the emitter open in `x` (linear values, bilinear, clamped at the edges, as lightprop
/// samples it) and in the report.
fn spot_texture(
    x: &mut Xml,
    r: &mut ExportReport,
    dir: &Path,
    section: &str,
    file: &str,
    encoded: Result<Vec<u8>, lightprop_metrics::MetricsError>,
) -> Result<(), ExportError> {
    let bytes = encoded.map_err(|e| ExportError::Invalid {
        field: format!("{section}.texture"),
        message: format!("cannot encode the spot texture: {e}"),
    })?;
    let path = dir.join(file);
    lightprop_io::write_file(&path, &bytes, true).map_err(|e| ExportError::Invalid {
        field: path.display().to_string(),
        message: format!("cannot write the spot texture: {e}"),
    })?;
    r.files.push(file.into());
    x.open("texture", &[("type", "bitmap"), ("name", "texture")]);
    x.prop("string", "filename", file);
    x.prop("boolean", "raw", "true");
    x.prop("string", "filter_type", "bilinear");
    x.prop("string", "wrap_mode", "clamp");
    x.close();
    Ok(())
}

/// "x, y, z" as Mitsuba's vector and colour attributes take it (shortest round-trip floats).
fn v3(v: Vec3) -> String {
    format!("{}, {}, {}", v.x, v.y, v.z)
}

/// A 4x4 matrix row by row, as `<matrix value="..."/>` takes it.
fn matrix(m: Mat4) -> String {
    (0..4)
        .flat_map(|r| m.row(r).to_array())
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join(" ")
}

/// The matrix with columns x, y, z (axes) and t (translation).
fn frame(x: Vec3, y: Vec3, z: Vec3, t: Vec3) -> Mat4 {
    Mat4::from_cols(x.extend(0.0), y.extend(0.0), z.extend(0.0), t.extend(1.0))
}

/// Maps the unit cube [0, 1]^3 onto `b` (a grid volume's `to_world`).
pub fn unit_cube_to(b: &Aabb) -> Mat4 {
    let s = b.size();
    frame(Vec3::X * s.x, Vec3::Y * s.y, Vec3::Z * s.z, b.min)
}

/// Maps Mitsuba's `cube` shape, [-1, 1]^3, onto `b`.
pub fn cube_to(b: &Aabb) -> Mat4 {
    let h = b.size() * 0.5;
    frame(Vec3::X * h.x, Vec3::Y * h.y, Vec3::Z * h.z, b.center())
}

/// How far the null-BSDF boundary cube reaches beyond the grid's box: ten times Mitsuba's
/// ray offset, so a surface lying on a face of the box (a floor under a fog slab) is hit
/// before the boundary. Inside that margin the medium is empty: Mitsuba samples a
/// heterogeneous medium only inside its σt grid's box.
pub fn boundary_margin(b: &Aabb) -> f32 {
    1e-3 * (1.0 + b.min.abs().max(b.max.abs()).max_element())
}

fn padded(b: &Aabb) -> Aabb {
    let m = Vec3::splat(boundary_margin(b));
    Aabb {
        min: b.min - m,
        max: b.max + m,
    }
}

fn overlap(a: &Aabb, b: &Aabb) -> bool {
    a.min.cmplt(b.max).all() && b.min.cmplt(a.max).all()
}

/// The spot light's `to_world`: local +z along the axis, and local x and y chosen so that
/// Mitsuba's projective uv, (0.5 + 0.5 x / (z tan(cutoff)), 0.5 + 0.5 y / (z tan(cutoff))),
/// equals lightprop's (`right` to the right, `up` toward the top row of the texture).
pub fn spot_to_world(position: Vec3, direction: Vec3) -> Mat4 {
    let axis = direction.normalize();
    let (right, up) = spot_frame(axis);
    frame(right, -up, axis, position)
}

/// A rectangle light's `to_world`: Mitsuba's `rectangle` spans [-1, 1]^2 in local xy with its
/// normal (and the side an `area` emitter lights) along +z. Local x runs along the half-height
/// axis and y along the half-width axis, which keeps the frame right-handed (u x v = -n in
/// [`Light::rect_frame`]).
pub fn rect_to_world(light: &Light) -> Option<Mat4> {
    let (c, n, hu, hv) = light.rect_frame()?;
    Some(frame(hv, hu, n, c))
}

/// A disk light's `to_world`: Mitsuba's `disk` is the unit disk in local xy facing +z.
pub fn disk_to_world(center: Vec3, direction: Vec3, radius: f32) -> Mat4 {
    let n = direction.normalize();
    let t = n.any_orthonormal_vector();
    let b = n.cross(t);
    frame(t * radius, b * radius, n, center)
}

/// The orthographic sensor's scale: Mitsuba's film spans [-1, 1] across its width and
/// [-1/aspect, 1/aspect] up its height before `to_world`, so one uniform scale of
/// half the visible width gives lightprop's `height` and aspect.
pub fn orthographic_scale(height: f32, size: (u32, u32)) -> f32 {
    0.5 * height * size.0 as f32 / size.1 as f32
}

/// One medium region written as one heterogeneous medium inside one cube.
#[derive(Clone, Debug, PartialEq)]
pub struct MediumRegion {
    pub bounds: Aabb,
    pub dims: UVec3,
}

/// The grids to bake: one per volume, on the volume's own grid, when the volumes' boxes
/// (with the boundary margin) do not overlap; else one grid over their union at the finest
/// voxel size (at most [`MAX_BAKED_VOXELS`]). The bool says whether the union was taken.
pub fn medium_regions(medium: &Medium) -> (Vec<MediumRegion>, bool) {
    let vols = &medium.volumes;
    let disjoint = vols.iter().enumerate().all(|(i, a)| {
        vols[i + 1..]
            .iter()
            .all(|b| !overlap(&padded(&a.bounds), &padded(&b.bounds)))
    });
    if disjoint {
        let regions = vols
            .iter()
            .map(|v| MediumRegion {
                bounds: v.bounds,
                dims: v.grid.dims,
            })
            .collect();
        return (regions, false);
    }
    let (Some(bounds), Some(voxel)) = (medium.bounds(), medium.min_voxel_size()) else {
        return (Vec::new(), false);
    };
    let mut n = (bounds.size() / voxel).ceil().max(Vec3::ONE);
    let count = n.x as f64 * n.y as f64 * n.z as f64;
    if count > MAX_BAKED_VOXELS as f64 {
        let k = (MAX_BAKED_VOXELS as f64 / count).cbrt() as f32;
        n = (n * k).floor().max(Vec3::ONE);
    }
    (
        vec![MediumRegion {
            bounds,
            dims: n.as_uvec3(),
        }],
        true,
    )
}

/// σt (per world unit, from [`Medium::sample`]) and albedo at the voxel centres of `region`.
/// Where σt is zero the albedo does not matter to the medium, but Mitsuba interpolates the
/// albedo grid on its own: those voxels take the albedo of the nearest volume's transfer
/// function at that density, not the zero that `Medium::sample` reports, so the edges of
/// a cloud are not darkened by interpolation toward black.
pub fn bake(medium: &Medium, region: &MediumRegion) -> (VolGrid, VolGrid) {
    let n = region.dims;
    let count = (n.x * n.y * n.z) as usize;
    let mut sigma = VolGrid {
        dims: n,
        channels: 1,
        bounds: region.bounds,
        data: Vec::with_capacity(count),
    };
    let mut albedo = VolGrid {
        dims: n,
        channels: 3,
        bounds: region.bounds,
        data: Vec::with_capacity(3 * count),
    };
    for z in 0..n.z {
        for y in 0..n.y {
            for x in 0..n.x {
                let p = sigma.voxel_center(x, y, z);
                let s = medium.sample(p);
                let a = if s.sigma_t > 0.0 {
                    s.albedo
                } else {
                    nearest_albedo(medium, p)
                };
                sigma.data.push(s.sigma_t);
                albedo.data.extend(a.to_array());
            }
        }
    }
    (sigma, albedo)
}

fn nearest_albedo(medium: &Medium, p: Vec3) -> Vec3 {
    medium
        .volumes
        .iter()
        .map(|v| {
            let q = p.clamp(v.bounds.min, v.bounds.max);
            ((q - p).length_squared(), v.sample(q).albedo)
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map_or(Vec3::ZERO, |(_, a)| a)
}

/// Whether a piecewise-linear curve (clamped at its ends) is affine over densities [0, 1],
/// so that interpolating its values equals evaluating it at interpolated densities.
fn affine_on_unit<V>(points: &[(f32, V)]) -> bool {
    points.len() <= 1 || (points.len() == 2 && points[0].0 <= 0.0 && points[1].0 >= 1.0)
}

/// The files an export writes in each subfolder: (subfolder, name prefix, extension).
const OWN_FILES: [(&str, &str, &str); 3] = [
    ("meshes", "mesh_", "obj"),
    ("volumes", "medium_", "vol"),
    ("textures", "spot_", "png"),
];

/// Refuse a path that is not a folder, and a non-empty folder without `force`; touches
/// nothing.
fn check_dir(dir: &Path, force: bool) -> Result<(), ExportError> {
    if dir.exists() {
        if !dir.is_dir() {
            return Err(ExportError::NotAFolder {
                path: dir.to_path_buf(),
            });
        }
        let mut entries = std::fs::read_dir(dir).map_err(ExportError::io(dir))?;
        if entries.next().is_some() && !force {
            return Err(ExportError::NotEmpty {
                path: dir.to_path_buf(),
            });
        }
    }
    Ok(())
}

/// A fresh, empty staging folder beside `dir` (same filesystem, so its files can be renamed
/// into place), with the export's subfolders.
fn staging_dir(dir: &Path) -> Result<PathBuf, ExportError> {
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent).map_err(ExportError::io(&parent))?;
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "export".into());
    for n in 0u32.. {
        let staging = parent.join(format!(
            ".{name}.lightprop-export-{}-{n}",
            std::process::id()
        ));
        match std::fs::create_dir(&staging) {
            Ok(()) => {
                for (sub, _, _) in OWN_FILES {
                    let d = staging.join(sub);
                    std::fs::create_dir(&d).map_err(ExportError::io(&d))?;
                }
                return Ok(staging);
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && n < 1000 => continue,
            Err(e) => return Err(ExportError::io(&staging)(e)),
        }
    }
    unreachable!("the loop returns")
}

/// Moves a finished export from `staging` to `dir`. A missing or empty `dir` is replaced by
/// the staging folder in one rename. A non-empty one (with `force`) loses the files an
/// earlier export wrote there (only lightprop's own names, so no stale mesh or grid is left
/// behind) and gets the new ones by rename, which needs no space; other files stay.
fn install(staging: &Path, dir: &Path) -> Result<(), ExportError> {
    let empty = match std::fs::read_dir(dir) {
        Ok(mut entries) => entries.next().is_none(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return std::fs::rename(staging, dir).map_err(ExportError::io(dir));
        }
        Err(e) => return Err(ExportError::io(dir)(e)),
    };
    if empty {
        std::fs::remove_dir(dir).map_err(ExportError::io(dir))?;
        return std::fs::rename(staging, dir).map_err(ExportError::io(dir));
    }
    for (sub, prefix, ext) in OWN_FILES {
        let d = dir.join(sub);
        let Ok(list) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in list.flatten() {
            let p = e.path();
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with(prefix) && p.extension().is_some_and(|x| x == ext) {
                std::fs::remove_file(&p).map_err(ExportError::io(&p))?;
            }
        }
    }
    for sub in ["", "meshes", "volumes", "textures"] {
        let from = staging.join(sub);
        let to = dir.join(sub);
        std::fs::create_dir_all(&to).map_err(ExportError::io(&to))?;
        for e in std::fs::read_dir(&from)
            .map_err(ExportError::io(&from))?
            .flatten()
        {
            if e.file_type().is_ok_and(|t| t.is_file()) {
                let target = to.join(e.file_name());
                std::fs::rename(e.path(), &target).map_err(ExportError::io(&target))?;
            }
        }
    }
    let _ = std::fs::remove_dir_all(staging);
    Ok(())
}

/// Write `tri` as an OBJ file: positions, normals (when every one is a unit vector) and
/// one face per triangle.
pub fn write_obj(tri: &TriMesh, path: &Path) -> Result<bool, ExportError> {
    use std::fmt::Write;
    let normals = tri.normals.len() == tri.positions.len()
        && tri
            .normals
            .iter()
            .all(|n| n.is_finite() && (n.length() - 1.0).abs() < 1e-3);
    let mut s = String::with_capacity(64 * (tri.positions.len() + tri.indices.len()));
    let _ = writeln!(
        s,
        "# lightprop world-space mesh: {} triangles",
        tri.indices.len()
    );
    for p in &tri.positions {
        let _ = writeln!(s, "v {} {} {}", p.x, p.y, p.z);
    }
    if normals {
        for n in &tri.normals {
            let _ = writeln!(s, "vn {} {} {}", n.x, n.y, n.z);
        }
    }
    for t in &tri.indices {
        let [a, b, c] = t.map(|i| i + 1);
        if normals {
            let _ = writeln!(s, "f {a}//{a} {b}//{b} {c}//{c}");
        } else {
            let _ = writeln!(s, "f {a} {b} {c}");
        }
    }
    lightprop_io::write_file(path, s.as_bytes(), true)?;
    Ok(normals)
}

fn check_options(opts: &MitsubaOptions) -> Result<(), ExportError> {
    let invalid = |field: &str, message: String| {
        Err(ExportError::Invalid {
            field: field.to_owned(),
            message,
        })
    };
    if opts.spp == 0 {
        return invalid("--spp", "must be at least 1".into());
    }
    if opts.size.0 == 0 || opts.size.1 == 0 {
        return invalid(
            "--size",
            format!(
                "{}x{}: both sides must be positive",
                opts.size.0, opts.size.1
            ),
        );
    }
    if opts.depth == Depth::Max(0) {
        return invalid("--max-depth", "must be at least 1".into());
    }
    Ok(())
}

/// Write `scene` (with its evaluated `medium`) as a Mitsuba 3 scene into `dir`.
pub fn export_mitsuba(
    scene: &Scene,
    medium: &Medium,
    dir: &Path,
    opts: &MitsubaOptions,
) -> Result<ExportReport, ExportError> {
    check_options(opts)?;
    // Everything that reads scene files happens before the folder is touched.
    let meshes = scene.meshes_world()?;
    let textures: Vec<Option<SpotTexture>> = scene
        .lights
        .iter()
        .enumerate()
        .map(|(i, l)| match l {
            Light::Spot {
                texture: Some(path),
                ..
            } => SpotTexture::load(&scene.base_dir.join(path))
                .map(Some)
                .map_err(|e| ExportError::Invalid {
                    field: format!("{}: lights[{i}].texture", scene.source_name),
                    message: e.to_string(),
                }),
            _ => Ok(None),
        })
        .collect::<Result<_, _>>()?;
    check_dir(dir, opts.force)?;
    // Everything is written into a staging folder beside `dir` and moved there only when the
    // whole export succeeded: a failure (a full disk, say) leaves `dir` as it was.
    let staging = staging_dir(dir)?;
    let written = write_export(scene, medium, &staging, dir, opts, &meshes, &textures);
    let result = written.and_then(|r| {
        install(&staging, dir)?;
        Ok(r)
    });
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&staging);
    }
    result.map_err(|e| unstaged(e, &staging, dir))
}

/// `e` with paths inside the (removed) staging folder named as they would have been in `dir`,
/// the folder the user asked for.
fn unstaged(e: ExportError, staging: &Path, dir: &Path) -> ExportError {
    let rename = |p: PathBuf| match p.strip_prefix(staging) {
        Ok(rest) => dir.join(rest),
        Err(_) => p,
    };
    match e {
        ExportError::Output(lightprop_io::WriteError::Io { path, what, source }) => {
            ExportError::Output(lightprop_io::WriteError::Io {
                path: rename(path),
                what,
                source,
            })
        }
        ExportError::Io { path, source } => ExportError::Io {
            path: rename(path),
            source,
        },
        ExportError::Vol { path, message } => ExportError::Vol {
            path: rename(path),
            message,
        },
        other => other,
    }
}

/// The export itself, into the empty folder `dir` (the staging folder); its report (and
/// README.txt) names `target`, where it is moved.
fn write_export(
    scene: &Scene,
    medium: &Medium,
    dir: &Path,
    target: &Path,
    opts: &MitsubaOptions,
    meshes: &[(TriMesh, lightprop_scene::Material)],
    textures: &[Option<SpotTexture>],
) -> Result<ExportReport, ExportError> {
    let mut r = ExportReport {
        dir: target.to_path_buf(),
        source: scene.source_name.clone(),
        ..ExportReport::default()
    };
    let mut x = Xml::new();
    x.comment(&format!(
        "Exported by `lightprop export mitsuba` from {}. README.txt lists every parameter and \
         what Mitsuba cannot express. Render with `mitsuba -m scalar_rgb scene.xml` (-D spp=N, \
         -D resx=W -D resy=H, -D max_depth=D override the defaults below), then composite the \
         background of background.txt through the alpha channel.",
        scene.source_name
    ));
    x.open("scene", &[("version", "3.0.0")]);
    let (w, h) = opts.size;
    let max_depth = opts.depth.max_depth().to_string();
    for (name, value) in [
        ("spp", opts.spp.to_string()),
        ("resx", w.to_string()),
        ("resy", h.to_string()),
        ("max_depth", max_depth.clone()),
    ] {
        x.leaf("default", &[("name", name), ("value", &value)]);
    }

    // Integrator.
    x.open("integrator", &[("type", "volpath")]);
    x.prop("integer", "max_depth", "$max_depth");
    x.prop("boolean", "hide_emitters", "true");
    x.close();
    r.param("integrator", "type", "volpath");
    r.param("integrator", "max_depth", opts.depth.describe());
    r.param(
        "integrator",
        "hide_emitters",
        "true: camera rays do not see emitters directly (lightprop draws no area light, and the \
         background is composited from background.txt)",
    );

    // Media (before the sensor, which may start inside one).
    let (regions, union) = medium_regions(medium);
    let mut media = Vec::new();
    for (i, region) in regions.iter().enumerate() {
        let (sigma, albedo) = bake(medium, region);
        let id = format!("medium_{i}");
        let sigma_path = format!("volumes/{id}_sigma_t.vol");
        let albedo_path = format!("volumes/{id}_albedo.vol");
        sigma.write(&dir.join(&sigma_path))?;
        albedo.write(&dir.join(&albedo_path))?;
        r.files.push(sigma_path.clone().into());
        r.files.push(albedo_path.clone().into());
        media.push((id, region.clone(), sigma_path, albedo_path, sigma));
    }
    for (id, region, sigma_path, albedo_path, sigma) in &media {
        let b = region.bounds;
        x.open("medium", &[("type", "heterogeneous"), ("id", id)]);
        for (name, file) in [("sigma_t", sigma_path), ("albedo", albedo_path)] {
            x.open("volume", &[("type", "gridvolume"), ("name", name)]);
            x.prop("string", "filename", file);
            x.prop("string", "filter_type", "trilinear");
            x.open("transform", &[("name", "to_world")]);
            x.leaf("matrix", &[("value", &matrix(unit_cube_to(&b)))]);
            x.close();
            x.close();
        }
        x.prop("float", "scale", "1");
        x.open("phase", &[("type", "hg")]);
        x.prop("float", "g", &scene.phase_g.to_string());
        x.close();
        x.close();
        let cube = padded(&b);
        x.open(
            "shape",
            &[("type", "cube"), ("id", &format!("{id}_boundary"))],
        );
        x.open("transform", &[("name", "to_world")]);
        x.leaf("matrix", &[("value", &matrix(cube_to(&cube)))]);
        x.close();
        x.leaf("bsdf", &[("type", "null")]);
        x.leaf("ref", &[("name", "interior"), ("id", id)]);
        x.close();
        let section = format!("{id} (heterogeneous)");
        let max = sigma.data.iter().copied().fold(0.0f32, f32::max);
        r.param(
            &section,
            "bounds",
            format!("{} .. {}", v3(b.min), v3(b.max)),
        );
        r.param(
            &section,
            "grid",
            format!(
                "{}x{}x{} voxels, values at voxel centres (i + 0.5) / n, trilinear",
                region.dims.x, region.dims.y, region.dims.z
            ),
        );
        r.param(
            &section,
            "sigma_t",
            format!("{sigma_path}: per world unit, max {max}"),
        );
        r.param(&section, "albedo", format!("{albedo_path}: RGB"));
        r.param(&section, "scale", "1 (the grid holds σt in world units)");
        r.param(&section, "phase", format!("hg, g = {}", scene.phase_g));
        r.param(
            &section,
            "boundary",
            format!(
                "cube with a null BSDF, {} beyond the grid's box on every side (empty: Mitsuba \
                 samples the medium only inside its σt grid's box)",
                boundary_margin(&b)
            ),
        );
    }
    if union {
        r.approximate.push(format!(
            "The {} volumes' boxes overlap; Mitsuba renders one medium per region, so their sum \
             (Medium::sample) is baked into one grid over the union of the boxes at the finest \
             voxel size. Each volume is resampled.",
            medium.volumes.len()
        ));
    }
    if medium
        .volumes
        .iter()
        .any(|v| !affine_on_unit(&v.transfer.extinction) || v.transfer.albedo.len() > 1)
    {
        r.approximate.push(
            "A transfer function is not affine over the density range (or its albedo varies): \
             the baked σt and albedo are exact at voxel centres, but between them Mitsuba \
             interpolates σt and albedo while lightprop interpolates density and then applies \
             the curves."
                .to_owned(),
        );
    }
    if medium.volumes.iter().any(|v| v.shading.is_some()) {
        r.unsupported.push(
            "Gradient shading (VolumeSpec::shading, a Blinn-Phong term of the GPU slicer outside \
             the optical model): dropped."
                .to_owned(),
        );
    }

    // Sensor.
    let inside = media
        .iter()
        .find(|(_, region, ..)| padded(&region.bounds).contains(scene.camera.eye()))
        .map(|(id, ..)| id.clone());
    let (eye, target, up) = match &scene.camera {
        Camera::Perspective {
            eye, target, up, ..
        }
        | Camera::Orthographic {
            eye, target, up, ..
        } => (*eye, *target, *up),
    };
    let near = 1e-3 * (target - eye).length().max(1e-3);
    match &scene.camera {
        Camera::Perspective { fov_y_deg, .. } => {
            x.open("sensor", &[("type", "perspective")]);
            x.prop("float", "fov", &fov_y_deg.to_string());
            x.prop("string", "fov_axis", "y");
            r.param("sensor", "type", "perspective");
            r.param("sensor", "fov", format!("{fov_y_deg} degrees, fov_axis y"));
        }
        Camera::Orthographic { height, .. } => {
            x.open("sensor", &[("type", "orthographic")]);
            r.param("sensor", "type", "orthographic");
            r.param(
                "sensor",
                "scale",
                format!(
                    "{} in x and y (visible height {height})",
                    orthographic_scale(*height, opts.size)
                ),
            );
        }
    }
    x.prop("float", "near_clip", &near.to_string());
    x.prop("float", "far_clip", "100000");
    x.open("transform", &[("name", "to_world")]);
    if let Camera::Orthographic { height, .. } = &scene.camera {
        let s = orthographic_scale(*height, opts.size).to_string();
        x.leaf("scale", &[("x", &s), ("y", &s)]);
    }
    x.leaf(
        "lookat",
        &[
            ("origin", &v3(eye)),
            ("target", &v3(target)),
            ("up", &v3(up)),
        ],
    );
    x.close();
    x.open("sampler", &[("type", "independent")]);
    x.prop("integer", "sample_count", "$spp");
    x.close();
    x.open("film", &[("type", "hdrfilm")]);
    x.prop("integer", "width", "$resx");
    x.prop("integer", "height", "$resy");
    x.prop("string", "pixel_format", "rgba");
    x.prop("string", "component_format", "float32");
    x.leaf("rfilter", &[("type", "box")]);
    x.close();
    if let Some(id) = &inside {
        x.leaf("ref", &[("name", "medium"), ("id", id)]);
        r.param("sensor", "medium", format!("{id} (the eye is inside it)"));
    }
    x.close();
    r.param(
        "sensor",
        "to_world",
        format!(
            "lookat origin {} target {} up {}",
            v3(eye),
            v3(target),
            v3(up)
        ),
    );
    r.param("sensor", "clip", format!("near {near}, far 100000"));
    r.param(
        "sensor",
        "sampler",
        format!("independent, {} spp", opts.spp),
    );
    r.param(
        "sensor",
        "film",
        format!("hdrfilm {w}x{h}, RGBA float32, box filter (one jittered sample per pixel area)"),
    );

    // Lights.
    for (i, (light, texture)) in scene.lights.iter().zip(textures).enumerate() {
        let section = format!("lights[{i}]");
        match light {
            Light::Directional {
                direction,
                irradiance,
            } => {
                x.open("emitter", &[("type", "directional")]);
                x.leaf(
                    "vector",
                    &[("name", "direction"), ("value", &v3(*direction))],
                );
                x.leaf(
                    "rgb",
                    &[("name", "irradiance"), ("value", &v3(*irradiance))],
                );
                x.close();
                r.param(&section, "type", "directional");
                r.param(&section, "direction", v3(*direction));
                r.param(&section, "irradiance", v3(*irradiance));
            }
            Light::Point {
                position,
                intensity,
                falloff,
            } => {
                x.open("emitter", &[("type", "point")]);
                x.leaf("point", &[("name", "position"), ("value", &v3(*position))]);
                x.leaf("rgb", &[("name", "intensity"), ("value", &v3(*intensity))]);
                x.close();
                r.param(&section, "type", "point");
                r.param(&section, "position", v3(*position));
                r.param(&section, "intensity", v3(*intensity));
                if !falloff {
                    r.unsupported.push(format!(
                        "{section}: `falloff: false` (no inverse-square law) has no Mitsuba \
                         emitter; written as a physical point light of the same intensity."
                    ));
                }
            }
            Light::Spot {
                position,
                direction,
                intensity,
                outer_deg,
                inner_deg,
                falloff,
                ..
            } => {
                x.open("emitter", &[("type", "spot")]);
                x.open("transform", &[("name", "to_world")]);
                x.leaf(
                    "matrix",
                    &[("value", &matrix(spot_to_world(*position, *direction)))],
                );
                x.close();
                x.leaf("rgb", &[("name", "intensity"), ("value", &v3(*intensity))]);
                x.prop("float", "cutoff_angle", &outer_deg.to_string());
                // lightprop fades with a smoothstep in the cosine, Mitsuba linearly in the
                // angle: where the cone fades, the fade is baked into the texture and
                // Mitsuba's own is made a step at the cutoff (a transition 1e-4 of it wide).
                let bake = inner_deg < outer_deg;
                let beam = if bake {
                    outer_deg * (1.0 - 1e-4)
                } else {
                    *inner_deg
                };
                x.prop("float", "beam_width", &beam.to_string());
                r.param(&section, "type", "spot");
                r.param(&section, "position", v3(*position));
                r.param(&section, "direction", v3(*direction));
                r.param(&section, "intensity", v3(*intensity));
                r.param(&section, "cutoff_angle", format!("{outer_deg} degrees"));
                r.param(&section, "beam_width", format!("{beam} degrees"));
                if bake {
                    let file = format!("textures/spot_{i}.exr");
                    let n = texture
                        .as_ref()
                        .map_or(0, |t| t.width.max(t.height))
                        .clamp(256, 2048);
                    let mut img = lightprop_metrics::HdrImage::new(n, n);
                    for y in 0..n {
                        for xi in 0..n {
                            let (u, v) =
                                ((xi as f32 + 0.5) / n as f32, (y as f32 + 0.5) / n as f32);
                            let cone =
                                lightprop_scene::spot_cone_at_uv(u, v, *inner_deg, *outer_deg);
                            let gobo = texture.as_ref().map_or(Vec3::ONE, |t| t.sample(u, v));
                            img.data[(y * n + xi) as usize] = (gobo * cone).to_array();
                        }
                    }
                    spot_texture(&mut x, &mut r, dir, &section, &file, img.encode_exr())?;
                    r.param(
                        &section,
                        "texture",
                        format!(
                            "{file} ({n}x{n}, linear): lightprop's cone fade from {inner_deg} to \
                             {outer_deg} degrees (a smoothstep in the cosine){}, baked, since \
                             Mitsuba's spot fades linearly in the angle",
                            if texture.is_some() {
                                " times the spot's texture"
                            } else {
                                ""
                            }
                        ),
                    );
                } else if let Some(t) = texture {
                    let file = format!("textures/spot_{i}.png");
                    let rgb: Vec<u8> = t
                        .rgba
                        .chunks_exact(4)
                        .flat_map(|p| [p[0], p[1], p[2]])
                        .collect();
                    let img =
                        image::RgbImage::from_raw(t.width, t.height, rgb).ok_or_else(|| {
                            ExportError::Invalid {
                                field: format!("{section}.texture"),
                                message: "the decoded image has the wrong size".into(),
                            }
                        })?;
                    let png = lightprop_metrics::encode_png(&img);
                    spot_texture(&mut x, &mut r, dir, &section, &file, png)?;
                    r.param(
                        &section,
                        "texture",
                        format!(
                            "{file} ({}x{}, raw: values are linear as lightprop reads them; the \
                             frame matches lightprop's, the cutoff cone maps to the inscribed \
                             circle)",
                            t.width, t.height
                        ),
                    );
                }
                x.close();
                if !falloff {
                    r.unsupported.push(format!(
                        "{section}: `falloff: false` (no inverse-square law) has no Mitsuba \
                         emitter; written as a physical spot light of the same intensity."
                    ));
                }
            }
            Light::RectArea { radiance, size, .. } => {
                let m = rect_to_world(light).unwrap_or(Mat4::IDENTITY);
                area_shape(&mut x, "rectangle", m, *radiance);
                let (c, n, ..) = light.rect_frame().unwrap_or_default();
                r.param(
                    &section,
                    "type",
                    "rectangle shape, area emitter (one-sided)",
                );
                r.param(&section, "center", v3(c));
                r.param(&section, "normal", v3(n));
                r.param(&section, "size", format!("{} x {}", size.0, size.1));
                r.param(&section, "radiance", v3(*radiance));
                r.param(&section, "to_world", matrix(m));
            }
            Light::DiskArea {
                center,
                direction,
                radius,
                radiance,
            } => {
                let m = disk_to_world(*center, *direction, *radius);
                area_shape(&mut x, "disk", m, *radiance);
                r.param(&section, "type", "disk shape, area emitter (one-sided)");
                r.param(&section, "center", v3(*center));
                r.param(&section, "normal", v3(direction.normalize()));
                r.param(&section, "radius", radius);
                r.param(&section, "radiance", v3(*radiance));
                r.param(&section, "to_world", matrix(m));
            }
        }
    }
    if scene
        .lights
        .iter()
        .any(|l| matches!(l, Light::RectArea { .. } | Light::DiskArea { .. }))
    {
        r.approximate.push(
            "Area lights: the shapes have a null BSDF (they neither occlude nor reflect, as in \
             lightprop's reference) and hide_emitters keeps them out of camera rays. The GPU \
             slicer lights the medium from the light's centre with L A cos (its soft-shadow \
             passes sample the area); Mitsuba and the reference integrate the area."
                .to_owned(),
        );
    }

    // Environment.
    if scene.ambient.max_element() > 0.0 {
        x.open("emitter", &[("type", "constant")]);
        x.leaf(
            "rgb",
            &[("name", "radiance"), ("value", &v3(scene.ambient))],
        );
        x.close();
    }
    r.param(
        "environment",
        "constant",
        if scene.ambient.max_element() > 0.0 {
            format!("radiance {} (lightprop's ambient)", v3(scene.ambient))
        } else {
            "none (ambient is zero)".to_owned()
        },
    );
    r.param(
        "environment",
        "background",
        format!(
            "{} in {BACKGROUND_TXT}: add (1 - alpha) * background to the RGB image",
            v3(scene.background)
        ),
    );
    r.unsupported.push(format!(
        "Background and ambient as two radiances: lightprop shows `background` ({}) to camera \
         rays that leave the scene and lights with `ambient` ({}). Mitsuba has one environment. \
         It gets the ambient radiance as a `constant` emitter, hide_emitters hides it from camera \
         rays, and the background goes through alpha. Alpha is 1 where the camera path scattered \
         in the medium or hit a non-null surface. So rgb + (1 - alpha) * background is lightprop's \
         image in expectation. A plain `mitsuba scene.xml` render shows black there instead.",
        v3(scene.background),
        v3(scene.ambient)
    ));
    r.unsupported.push(
        "The slicer's ambient model: the GPU pipelines and `lightprop reference --mode single` add \
         albedo * ambient at every medium and surface vertex, unoccluded. Mitsuba's constant \
         emitter is occluded environment light, which is what `--mode multiple` computes."
            .to_owned(),
    );

    // Meshes.
    let mut semi = Vec::new();
    for (i, (tri, mat)) in meshes.iter().enumerate() {
        let section = format!("meshes[{i}]");
        if tri.indices.is_empty() {
            r.unsupported
                .push(format!("{section}: no triangles; left out."));
            continue;
        }
        let file = format!("meshes/mesh_{i}.obj");
        let normals = write_obj(tri, &dir.join(&file))?;
        r.files.push(file.clone().into());
        x.open("shape", &[("type", "obj"), ("id", &format!("mesh_{i}"))]);
        x.prop("string", "filename", &file);
        if mat.opacity < 1.0 {
            x.open("bsdf", &[("type", "mask")]);
            x.prop("float", "opacity", &mat.opacity.to_string());
            semi.push(i);
        }
        x.open("bsdf", &[("type", "twosided")]);
        x.open("bsdf", &[("type", "diffuse")]);
        x.leaf(
            "rgb",
            &[("name", "reflectance"), ("value", &v3(mat.albedo))],
        );
        x.close();
        x.close();
        if mat.opacity < 1.0 {
            x.close();
        }
        x.close();
        r.param(
            &section,
            "shape",
            format!(
                "{file}: {} triangles in world space{}",
                tri.indices.len(),
                if normals {
                    ", with vertex normals"
                } else {
                    " (normals left out: some were not unit vectors)"
                }
            ),
        );
        r.param(
            &section,
            "bsdf",
            format!(
                "twosided diffuse, reflectance {}{}",
                v3(mat.albedo),
                if mat.opacity < 1.0 {
                    format!(", inside mask with opacity {}", mat.opacity)
                } else {
                    String::new()
                }
            ),
        );
    }
    if !semi.is_empty() {
        r.unsupported.push(format!(
            "Semi-transparent polygons (meshes {semi:?}): lightprop's slicer composites them \
             as layers between slices, which has no Mitsuba equivalent. They are written as a \
             `mask` BSDF with the same opacity: a path passes straight through with probability \
             1 - opacity, and shadow rays are scaled by 1 - opacity. That is the model of \
             lightprop's reference (stochastic in --mode multiple, split deterministically in \
             --mode single)."
        ));
    }

    lightprop_io::write_file(
        &dir.join(BACKGROUND_TXT),
        format!(
            "{} {} {}\n",
            scene.background.x, scene.background.y, scene.background.z
        )
        .as_bytes(),
        true,
    )?;
    let xml_path = dir.join(SCENE_XML);
    lightprop_io::write_file(&xml_path, x.finish().as_bytes(), true)?;
    r.files.insert(0, SCENE_XML.into());
    r.files.insert(1, BACKGROUND_TXT.into());
    r.files.insert(2, README_TXT.into());
    let readme = dir.join(README_TXT);
    lightprop_io::write_file(&readme, r.to_string().as_bytes(), true)?;
    Ok(r)
}

/// A shape of `kind` with a null BSDF and a one-sided area emitter of `radiance`.
fn area_shape(x: &mut Xml, kind: &str, to_world: Mat4, radiance: Vec3) {
    x.open("shape", &[("type", kind)]);
    x.open("transform", &[("name", "to_world")]);
    x.leaf("matrix", &[("value", &matrix(to_world))]);
    x.close();
    x.leaf("bsdf", &[("type", "null")]);
    x.open("emitter", &[("type", "area")]);
    x.leaf("rgb", &[("name", "radiance"), ("value", &v3(radiance))]);
    x.close();
    x.close();
}

/// A point of `m`'s local space in world space (for checks).
pub fn apply(m: Mat4, p: Vec3) -> Vec3 {
    (m * Vec4::new(p.x, p.y, p.z, 1.0)).truncate()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_right_handed_and_match_lightprop() {
        let rect = Light::RectArea {
            center: Vec3::new(0.0, 2.0, 0.0),
            direction: Vec3::new(0.2, -1.0, 0.1),
            up: Vec3::Z,
            size: (0.6, 0.3),
            radiance: Vec3::ONE,
        };
        let m = rect_to_world(&rect).unwrap();
        assert!(m.determinant() > 0.0);
        let (c, n, hu, hv) = rect.rect_frame().unwrap();
        let z = m.col(2).truncate();
        assert!((z - n).length() < 1e-6);
        for (s, t) in [(1.0, 1.0), (-1.0, 1.0), (1.0, -1.0)] {
            let p = apply(m, Vec3::new(s, t, 0.0));
            assert!((p - (c + hv * s + hu * t)).length() < 1e-6);
        }
        let d = disk_to_world(Vec3::ZERO, Vec3::new(0.0, -1.0, 1.0), 0.5);
        assert!(d.determinant() > 0.0);
        let s = spot_to_world(Vec3::ONE, Vec3::new(1.0, -2.0, 0.5));
        assert!(s.determinant() > 0.0);
    }

    #[test]
    fn spot_uv_matches_lightprop() {
        // Mitsuba: uv = 0.5 + 0.5 * local.xy / (local.z * tan(cutoff)); lightprop: u right, v
        // toward the top row.
        let axis = Vec3::new(0.3, -1.0, 0.2).normalize();
        let m = spot_to_world(Vec3::ZERO, axis);
        let (right, up) = spot_frame(axis);
        let outer: f32 = 30.0;
        let t = outer.to_radians().tan();
        let w = (axis + right * 0.2 - up * 0.1).normalize();
        let local = m.inverse().transform_vector3(w);
        let mitsuba = (
            0.5 + 0.5 * local.x / (local.z * t),
            0.5 + 0.5 * local.y / (local.z * t),
        );
        let z = axis.dot(w);
        let lp = (
            0.5 + 0.5 * right.dot(w) / z / t,
            0.5 - 0.5 * up.dot(w) / z / t,
        );
        assert!((mitsuba.0 - lp.0).abs() < 1e-5 && (mitsuba.1 - lp.1).abs() < 1e-5);
    }
}
