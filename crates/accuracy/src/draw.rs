//! The seeded scene generator: from a seed and an index, one valid scene nobody tuned to.
//!
//! Every quantity is drawn from a stream that depends only on (seed, index), so a draw is the
//! same on every machine. What every scene of a draw covers is stratified by index (the
//! medium kind and the key light's kind each run through every kind once every five scenes,
//! in an order drawn from the seed; object placements cycle through the three regions), so
//! that even a small draw meets every kind.
use anyhow::{Context, Result, bail};
use glam::Vec3;
use lightprop_scene::{
    Aabb, Camera, Light, Material, Medium, MeshSource, MeshSpec, Normalize, ProceduralKind,
    ProceduralSpec, Scene, TransferFunction, Transform, VolumeData, VolumeSpec,
};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The files a draw uses, relative to the assets folder.
pub const BUNNY: &str = "bunny.obj";
pub const MRI_HEAD: &str = "mri_head_128x128x16.nrrd";

/// Ranges the generator draws from (the issue's: cameras, lights, media, meshes).
pub const ELEVATION_DEG: (f32, f32) = (-30.0, 80.0);
/// With a floor, the camera stays above it.
pub const FLOOR_ELEVATION_DEG: (f32, f32) = (5.0, 80.0);
pub const FOV_DEG: (f32, f32) = (20.0, 70.0);
pub const AREA_SIZE: (f32, f32) = (0.1, 2.0);
pub const AREA_TILT_DEG: (f32, f32) = (0.0, 70.0);
pub const ALBEDO: (f32, f32) = (0.3, 0.99);
pub const PHASE_G: (f32, f32) = (-0.3, 0.9);
pub const OPTICAL_DEPTH: (f32, f32) = (0.3, 30.0);

/// splitmix64: a small, fast, well-mixed stream; stable across platforms and Rust versions.
#[derive(Clone, Debug)]
pub struct Stream(u64);

impl Stream {
    pub fn new(seed: u64) -> Self {
        Stream(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, (lo, hi): (f32, f32)) -> f32 {
        lo + (hi - lo) * self.unit()
    }
    /// Log-uniform in [lo, hi) (both positive).
    pub fn log_range(&mut self, (lo, hi): (f32, f32)) -> f32 {
        (lo.ln() + (hi.ln() - lo.ln()) * self.unit()).exp()
    }
    /// Uniform integer in lo..=hi.
    pub fn int(&mut self, lo: u32, hi: u32) -> u32 {
        lo + (self.next_u64() % u64::from(hi - lo + 1)) as u32
    }
    /// True with probability p.
    pub fn chance(&mut self, p: f32) -> bool {
        self.unit() < p
    }
    /// A uniformly drawn permutation of 0..n.
    pub fn permutation(&mut self, n: usize) -> Vec<usize> {
        let mut v: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            let j = (self.next_u64() % (i as u64 + 1)) as usize;
            v.swap(i, j);
        }
        v
    }
}

/// The stream of scene `index` of the draw `seed`.
fn scene_stream(seed: u64, index: u32) -> Stream {
    let mut s = Stream::new(seed ^ 0x6c69_6768_7470_726f);
    for _ in 0..=index % 7 {
        s.next_u64();
    }
    Stream::new(
        s.next_u64()
            ^ (u64::from(index) << 32 | u64::from(index)).wrapping_mul(0x2545_f491_4f6c_dd1d),
    )
}

/// Media the generator draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum MediumKind {
    /// Cumulus-like procedural clouds (fBm-eroded ellipsoids).
    Clouds,
    /// A rising procedural smoke plume.
    Smoke,
    /// Smooth blobs (clouds without erosion).
    Blobs,
    /// A fog slab with soft faces.
    Slab,
    /// The MRI head of `assets/` as a file volume.
    FileVolume,
}

pub const MEDIUM_KINDS: [MediumKind; 5] = [
    MediumKind::Clouds,
    MediumKind::Smoke,
    MediumKind::Blobs,
    MediumKind::Slab,
    MediumKind::FileVolume,
];

/// Light kinds the scene format has.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum LightKind {
    Directional,
    Point,
    Spot,
    Rect,
    Disk,
}

pub const LIGHT_KINDS: [LightKind; 5] = [
    LightKind::Directional,
    LightKind::Point,
    LightKind::Spot,
    LightKind::Rect,
    LightKind::Disk,
];

impl LightKind {
    pub fn is_area(self) -> bool {
        matches!(self, LightKind::Rect | LightKind::Disk)
    }
}

/// Where an object lies along the key light's slice axis (the half-angle of the view and
/// the key light, as `SlicePlan::new` computes it) relative to what the slices cover (the
/// medium's non-empty extent and the semi-transparent objects): the paper's regions 1, 2 and 3
/// as `lightprop_regions::classify` gives them for the key light's sweep, from the object's
/// box (so every cluster of a `Before` object is region 1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Placement {
    Before,
    Inside,
    After,
}

/// One drawn object.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectFacts {
    pub shape: String,
    pub placement: Placement,
    pub opacity: f32,
}

/// What was drawn, for the report and for grouping results.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DrawFacts {
    pub medium: MediumKind,
    pub albedo: f32,
    pub phase_g: f32,
    /// The largest optical depth along the key light through the medium (what the density
    /// was scaled to).
    pub optical_depth: f32,
    pub lights: Vec<LightKind>,
    /// Area lights' sizes (largest edge or diameter) and tilts, degrees.
    pub area_sizes: Vec<f32>,
    pub area_tilts_deg: Vec<f32>,
    /// `perspective` or `orthographic`.
    pub camera: String,
    pub fov_deg: Option<f32>,
    pub elevation_deg: f32,
    /// Whether the scene has a floor (and so meshes).
    pub floor: bool,
    pub objects: Vec<ObjectFacts>,
}

impl DrawFacts {
    pub fn has_area_light(&self) -> bool {
        self.lights.iter().any(|l| l.is_area())
    }
    pub fn has_meshes(&self) -> bool {
        self.floor || !self.objects.is_empty()
    }
}

/// One drawn scene: its id (`s<seed>-<index>`), the scene, and what was drawn.
#[derive(Clone, Debug)]
pub struct DrawnScene {
    pub id: String,
    pub index: u32,
    pub scene: Scene,
    pub facts: DrawFacts,
}

/// The id of scene `index` of draw `seed`.
pub fn scene_id(seed: u64, index: u32) -> String {
    format!("s{seed}-{index:02}")
}

/// The assets folder: `assets/` under the current folder, else the repository's (where this
/// crate was built from).
pub fn default_assets_dir() -> PathBuf {
    let here = PathBuf::from("assets");
    if here.join(BUNNY).is_file() && here.join(MRI_HEAD).is_file() {
        return here;
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets")
}

fn check_assets(assets: &Path) -> Result<PathBuf> {
    for f in [BUNNY, MRI_HEAD] {
        let p = assets.join(f);
        if !p.is_file() {
            bail!(
                "{}: missing; the draw uses the repository's assets/{BUNNY} and assets/{MRI_HEAD} \
                 (run from the repository, or give the assets folder)",
                p.display()
            );
        }
    }
    assets
        .canonicalize()
        .with_context(|| format!("resolving the assets folder {}", assets.display()))
}

/// Draws `count` scenes from `seed` (scenes `first..first + count`).
pub fn draw(seed: u64, first: u32, count: u32, assets: &Path) -> Result<Vec<DrawnScene>> {
    let assets = check_assets(assets)?;
    let mut strata = Stream::new(seed ^ 0x5354_5241_5441);
    let medium_order = strata.permutation(MEDIUM_KINDS.len());
    let light_order = strata.permutation(LIGHT_KINDS.len());
    let bunny = MeshSpec {
        source: MeshSource::Obj(assets.join(BUNNY).to_string_lossy().into_owned()),
        transform: Transform::default(),
        material: Material {
            albedo: Vec3::ONE,
            opacity: 1.0,
        },
    }
    .triangulate(&assets)
    .with_context(|| format!("reading {}", assets.join(BUNNY).display()))?
    .bounds()
    .context("assets/bunny.obj has no triangles")?;
    (first..first + count)
        .map(|i| {
            let medium = MEDIUM_KINDS[medium_order[i as usize % MEDIUM_KINDS.len()]];
            // The light runs through its kinds on a different cycle than the medium's, so the
            // pairs vary: index i takes kind (2i + i/5) mod 5.
            let light =
                LIGHT_KINDS[light_order[(2 * i as usize + i as usize / 5) % LIGHT_KINDS.len()]];
            draw_one(seed, i, medium, light, &assets, &bunny)
                .with_context(|| format!("drawing scene {}", scene_id(seed, i)))
        })
        .collect()
}

/// A unit vector at `elevation` above the horizon and `azimuth` around y (degrees).
fn direction(elevation_deg: f32, azimuth_deg: f32) -> Vec3 {
    let (e, a) = (elevation_deg.to_radians(), azimuth_deg.to_radians());
    Vec3::new(e.cos() * a.cos(), e.sin(), e.cos() * a.sin())
}

/// `v` turned by `angle_deg` about a random axis perpendicular to it.
fn tilt(v: Vec3, angle_deg: f32, r: &mut Stream) -> Vec3 {
    let (a, b) = v.any_orthonormal_pair();
    let phi = r.range((0.0, std::f32::consts::TAU));
    let axis = a * phi.cos() + b * phi.sin();
    glam::Quat::from_axis_angle(axis, angle_deg.to_radians()) * v
}

fn grey(r: &mut Stream, range: (f32, f32)) -> Vec3 {
    let base = r.range(range);
    Vec3::new(
        base * r.range((0.85, 1.0)),
        base * r.range((0.85, 1.0)),
        base * r.range((0.85, 1.0)),
    )
}

fn draw_one(
    seed: u64,
    index: u32,
    medium: MediumKind,
    key: LightKind,
    assets: &Path,
    bunny: &Aabb,
) -> Result<DrawnScene> {
    let r = &mut scene_stream(seed, index);
    // Volume-only scenes one time in three (index-stratified so a small draw has both).
    let floor = index % 3 != 2;
    let albedo = 1.0 - Stream::log_range(r, (1.0 - ALBEDO.1, 1.0 - ALBEDO.0));
    let phase_g = r.range(PHASE_G);
    let optical_depth = r.log_range(OPTICAL_DEPTH);
    // The medium's box.
    let size = match medium {
        MediumKind::Slab => Vec3::new(
            r.range((1.4, 2.0)),
            r.range((0.3, 0.6)),
            r.range((1.4, 2.0)),
        ),
        MediumKind::Smoke => Vec3::new(
            r.range((0.7, 1.1)),
            r.range((1.1, 1.6)),
            r.range((0.7, 1.1)),
        ),
        MediumKind::FileVolume => {
            let s = r.range((1.2, 1.7));
            Vec3::new(s, s, s * 0.22)
        }
        _ => Vec3::new(
            r.range((1.1, 1.8)),
            r.range((0.5, 0.9)),
            r.range((0.9, 1.5)),
        ),
    };
    let centre = Vec3::new(
        r.range((-0.3, 0.3)),
        size.y * 0.5 + if floor { r.range((0.05, 0.5)) } else { 0.0 },
        r.range((-0.3, 0.3)),
    );
    let bounds = Aabb {
        min: centre - size * 0.5,
        max: centre + size * 0.5,
    };
    let (data, extinction) = match medium {
        MediumKind::Clouds => (
            VolumeData::Procedural(ProceduralSpec {
                kind: ProceduralKind::Clouds {
                    seed: r.next_u64() % 1_000_000,
                    ellipsoids: r.int(6, 12),
                    octaves: 4,
                    disturbance: r.range((0.3, 0.7)),
                },
                resolution: (48, 32, 40),
            }),
            vec![(0.0, 0.0), (1.0, 1.0)],
        ),
        MediumKind::Blobs => (
            VolumeData::Procedural(ProceduralSpec {
                kind: ProceduralKind::Clouds {
                    seed: r.next_u64() % 1_000_000,
                    ellipsoids: r.int(3, 6),
                    octaves: 1,
                    disturbance: 0.0,
                },
                resolution: (40, 32, 32),
            }),
            vec![(0.0, 0.0), (1.0, 1.0)],
        ),
        MediumKind::Smoke => (
            VolumeData::Procedural(ProceduralSpec {
                kind: ProceduralKind::Smoke {
                    seed: r.next_u64() % 1_000_000,
                    octaves: 4,
                },
                resolution: (32, 48, 32),
            }),
            vec![(0.0, 0.0), (1.0, 1.0)],
        ),
        MediumKind::Slab => (
            VolumeData::Procedural(ProceduralSpec {
                // One-voxel soft faces, as in the default scene.
                kind: ProceduralKind::Box {
                    min: Vec3::new(0.03, 0.0, 0.03),
                    max: Vec3::new(0.97, 0.92, 0.97),
                },
                resolution: (40, 12, 40),
            }),
            vec![(0.0, 0.0), (1.0, 1.0)],
        ),
        MediumKind::FileVolume => (
            VolumeData::File {
                path: assets.join(MRI_HEAD),
                grid: None,
                normalize: Some(Normalize::Window(0.0, 40000.0)),
                scale: 1.0,
            },
            // scenes/mri_head.ron's tissue classes.
            vec![
                (0.0, 0.0),
                (0.15, 0.0),
                (0.2, 0.8),
                (0.27, 0.3),
                (0.4, 0.1),
                (0.45, 1.6),
                (0.56, 1.6),
                (0.6, 0.5),
                (1.0, 0.5),
            ],
        ),
    };
    let volume = VolumeSpec {
        bounds: Some(bounds),
        data,
        transfer: TransferFunction {
            extinction,
            albedo: vec![(0.0, Vec3::splat(albedo))],
            density_scale: 1.0,
        },
        shading: None,
    };

    // The medium's non-empty extent: what the slices cover (`SlicePlanner`), so what the
    // slice axis and the regions are measured against, and where the camera looks.
    let probe = Medium::from_scene(&Scene {
        camera: Camera::Orthographic {
            eye: Vec3::Z,
            target: Vec3::ZERO,
            up: Vec3::Y,
            height: 1.0,
        },
        lights: Vec::new(),
        volumes: vec![volume.clone()],
        meshes: Vec::new(),
        phase_g,
        ambient: Vec3::ZERO,
        background: Vec3::ZERO,
        base_dir: assets.to_path_buf(),
        source_name: "<accuracy probe>".to_owned(),
    })?;
    let extent = probe
        .nonempty_bounds()
        .context("the drawn medium is empty")?;
    let mid = extent.center();

    // Lights: the key light first (it drives the slicing), then 0..2 more.
    let n_lights = r.int(1, 3);
    let mut kinds = vec![key];
    for _ in 1..n_lights {
        kinds.push(LIGHT_KINDS[r.int(0, 4) as usize]);
    }
    let mut lights = Vec::new();
    let (mut area_sizes, mut area_tilts) = (Vec::new(), Vec::new());
    for (k, kind) in kinds.iter().enumerate() {
        let to_light = direction(r.range((20.0, 80.0)), r.range((0.0, 360.0)));
        // Far enough that objects before the medium fit between it and the light.
        let distance = r.range((3.0, 5.0));
        let position = mid + to_light * distance;
        // Irradiance at the medium's centre: the key light's 2..5, the others' less.
        let e = r.range((2.0, 5.0)) * if k == 0 { 1.0 } else { r.range((0.25, 0.7)) };
        let colour = Vec3::new(
            e * r.range((0.9, 1.0)),
            e * r.range((0.9, 1.0)),
            e * r.range((0.9, 1.0)),
        );
        let toward = -to_light;
        lights.push(match kind {
            LightKind::Directional => Light::Directional {
                direction: toward,
                irradiance: colour,
            },
            LightKind::Point => Light::Point {
                position,
                intensity: colour * distance * distance,
                falloff: true,
            },
            LightKind::Spot => {
                let outer = r.range((25.0, 50.0));
                Light::Spot {
                    position,
                    direction: tilt(toward, r.range((0.0, 8.0)), r),
                    intensity: colour * distance * distance,
                    outer_deg: outer,
                    inner_deg: outer * r.range((0.3, 0.8)),
                    falloff: true,
                    texture: None,
                }
            }
            LightKind::Rect => {
                let (w, h) = (r.range(AREA_SIZE), r.range(AREA_SIZE));
                let t = r.range(AREA_TILT_DEG);
                let n = tilt(toward, t, r);
                let up = if n.dot(Vec3::Y).abs() > 0.95 {
                    Vec3::X
                } else {
                    Vec3::Y
                };
                area_sizes.push(w.max(h));
                area_tilts.push(t);
                Light::RectArea {
                    center: position,
                    direction: n,
                    up,
                    size: (w, h),
                    radiance: colour * distance * distance / (w * h),
                }
            }
            LightKind::Disk => {
                let d = r.range(AREA_SIZE);
                let t = r.range(AREA_TILT_DEG);
                area_sizes.push(d);
                area_tilts.push(t);
                let radius = d * 0.5;
                Light::DiskArea {
                    center: position,
                    direction: tilt(toward, t, r),
                    radius,
                    radiance: colour * distance * distance
                        / (std::f32::consts::PI * radius * radius),
                }
            }
        });
    }
    let light_positions: Vec<Vec3> = lights.iter().filter_map(Light::position).collect();

    // The camera's direction comes first: objects are placed along the slice axis it gives
    // (its distance follows from the content). It looks at the medium's centre, so the view
    // direction the slicer uses is -view for both projections. With a floor it stays above
    // the floor (from below, the floor's unlit underside would hide the scene).
    let elevation = r.range(if floor {
        FLOOR_ELEVATION_DEG
    } else {
        ELEVATION_DEG
    });
    let view = direction(elevation, r.range((0.0, 360.0)));
    let ortho = r.chance(0.25);
    let fov = (!ortho).then(|| r.range(FOV_DEG));
    let axis = slice_axis(-view, lights[0].propagation_toward(mid));

    // Meshes: a floor and 0..4 objects, cycling through the three placements. Objects before
    // and after the medium are opaque (a semi-transparent polygon is composited slice by
    // slice, so the slices reach over it and it is region 2 wherever it is); inside, half of
    // them are semi-transparent.
    let mut meshes = Vec::new();
    let mut objects = Vec::new();
    let mut boxes = Vec::new();
    if floor {
        meshes.push(MeshSpec {
            source: MeshSource::Plane { size: (5.0, 5.0) },
            transform: Transform::default(),
            material: Material {
                albedo: grey(r, (0.35, 0.8)),
                opacity: 1.0,
            },
        });
        let n = r.int(0, 4);
        let offset = r.int(0, 2);
        for j in 0..n {
            let wanted = [Placement::Before, Placement::Inside, Placement::After]
                [((j + offset) % 3) as usize];
            let s = r.range((0.2, 0.6));
            let rotate = Vec3::new(
                r.range((0.0, 90.0)),
                r.range((0.0, 360.0)),
                r.range((0.0, 90.0)),
            );
            let turned = |translate: Vec3, scale: Vec3| Transform {
                translate,
                rotate_deg: rotate,
                scale,
            };
            // Each shape about its own origin; the placement moves it.
            let (source, transform, shape) = match r.int(0, 5) {
                0 => (
                    MeshSource::Box {
                        size: Vec3::new(s, s * r.range((0.5, 1.5)), s * r.range((0.5, 1.5))),
                    },
                    turned(Vec3::ZERO, Vec3::ONE),
                    "box",
                ),
                1 => (
                    MeshSource::Sphere {
                        radius: s * 0.5,
                        segments: 24,
                    },
                    Transform::default(),
                    "sphere",
                ),
                2 => (
                    MeshSource::Cylinder {
                        radius: s * 0.35,
                        height: s,
                        segments: 24,
                    },
                    turned(Vec3::ZERO, Vec3::ONE),
                    "cylinder",
                ),
                3 => (
                    MeshSource::Cone {
                        radius: s * 0.45,
                        height: s,
                        segments: 24,
                    },
                    turned(Vec3::ZERO, Vec3::ONE),
                    "cone",
                ),
                4 => (
                    MeshSource::Torus {
                        major: s * 0.35,
                        minor: s * 0.12,
                        segments: 32,
                        rings: 12,
                    },
                    turned(Vec3::ZERO, Vec3::ONE),
                    "torus",
                ),
                _ => (
                    // assets/bunny.obj: 9.65 units tall, its base at y = 0; upright.
                    MeshSource::Obj(assets.join(BUNNY).to_string_lossy().into_owned()),
                    Transform {
                        translate: -Vec3::Y * s * 0.5,
                        rotate_deg: Vec3::new(0.0, rotate.y, 0.0),
                        scale: Vec3::splat(s / 9.65),
                    },
                    OBJ_SHAPE,
                ),
            };
            let local = local_box(&source, &transform, bunny)?;
            let (at, placement) = match place(wanted, &local, &extent, axis, &light_positions, r) {
                Some(at) => (at, wanted),
                None => (
                    place(
                        Placement::Inside,
                        &local,
                        &extent,
                        axis,
                        &light_positions,
                        r,
                    )
                    .context("an object fits nowhere")?,
                    Placement::Inside,
                ),
            };
            let opacity = if placement == Placement::Inside && r.chance(0.5) {
                r.range((0.3, 0.8))
            } else {
                1.0
            };
            boxes.push((
                Aabb {
                    min: local.min + at,
                    max: local.max + at,
                },
                opacity < 1.0,
            ));
            meshes.push(MeshSpec {
                source,
                transform: Transform {
                    translate: transform.translate + at,
                    ..transform
                },
                material: Material {
                    albedo: Vec3::new(
                        r.range((0.3, 0.9)),
                        r.range((0.3, 0.9)),
                        r.range((0.3, 0.9)),
                    ),
                    opacity,
                },
            });
            objects.push(ObjectFacts {
                shape: shape.to_owned(),
                placement,
                opacity,
            });
        }
    }

    // The camera: on a sphere around the medium's centre that holds the medium's box and
    // every object.
    let radius = boxes
        .iter()
        .map(|(b, _)| *b)
        .chain([bounds])
        .flat_map(|b| b.corners())
        .map(|c| c.distance(mid))
        .fold(0.0f32, f32::max);
    let camera = match fov {
        None => Camera::Orthographic {
            eye: mid + view * (radius * 3.0),
            target: mid,
            up: Vec3::Y,
            height: 2.0 * radius * 1.05,
        },
        Some(fov) => Camera::Perspective {
            eye: mid + view * (radius / (fov.to_radians() * 0.5).sin() * 1.05),
            target: mid,
            up: Vec3::Y,
            fov_y_deg: fov,
        },
    };
    let background = Vec3::new(
        r.range((0.01, 0.12)),
        r.range((0.01, 0.14)),
        r.range((0.02, 0.2)),
    );

    // The regions as the slicer will see them: the slices cover the medium's extent and the
    // semi-transparent objects; the axis is the half-angle of the final view and key light.
    let sliced = boxes
        .iter()
        .filter(|(_, transparent)| *transparent)
        .fold(extent, |a, (b, _)| a.union(b));
    let v = match &camera {
        Camera::Orthographic { .. } => -view,
        Camera::Perspective { eye, .. } => (sliced.center() - *eye).normalize(),
    };
    let final_axis = slice_axis(v, lights[0].propagation_toward(sliced.center()));
    let slices = s_range(&sliced, final_axis);
    for (o, (b, _)) in objects.iter_mut().zip(&boxes) {
        o.placement = classify(s_range(b, final_axis), slices);
    }

    let id = scene_id(seed, index);
    let mut scene = Scene {
        camera,
        lights,
        volumes: vec![volume],
        meshes,
        phase_g,
        ambient: Vec3::ZERO,
        background,
        base_dir: assets.to_path_buf(),
        source_name: format!("<accuracy scene {id}>"),
    };
    let key_dir = scene.lights[0].propagation_toward(mid);
    let depth_at_unit_scale = optical_depth_along(&scene, key_dir)?;
    if depth_at_unit_scale.is_nan() || depth_at_unit_scale <= 1e-6 {
        bail!("the drawn medium is empty along the key light");
    }
    scene.volumes[0].transfer.density_scale = optical_depth / depth_at_unit_scale;
    scene
        .validate()
        .with_context(|| format!("the drawn scene {id} does not validate"))?;
    Ok(DrawnScene {
        id,
        index,
        scene,
        facts: DrawFacts {
            medium,
            albedo,
            phase_g,
            optical_depth,
            lights: kinds,
            area_sizes,
            area_tilts_deg: area_tilts,
            camera: if ortho { "orthographic" } else { "perspective" }.to_owned(),
            fov_deg: fov,
            elevation_deg: elevation,
            floor,
            objects,
        },
    })
}

/// The slice axis of `SlicePlan::new` (crates/slicing) for view direction `v` and light
/// propagation direction `l`: the half-angle `v + l` when they agree (front to back), else
/// `l - v` (back to front).
pub fn slice_axis(v: Vec3, l: Vec3) -> Vec3 {
    if v.dot(l) >= 0.0 {
        (v + l).normalize()
    } else {
        (l - v).normalize()
    }
}

/// The extent of a box along `axis`, as the region classifier takes it.
pub use lightprop_regions::s_range;

/// The region of something spanning `range` along the axis, given the slices' `(lo, hi)`
/// (as `lightprop_regions::classify`: at or before `lo` region 1, after `hi` region 3).
pub fn classify(range: (f32, f32), slices: (f32, f32)) -> Placement {
    if range.1 <= slices.0 {
        Placement::Before
    } else if range.0 > slices.1 {
        Placement::After
    } else {
        Placement::Inside
    }
}

/// The shape name of the OBJ mesh in [`ObjectFacts::shape`].
pub const OBJ_SHAPE: &str = "bunny (OBJ)";

/// Largest distance from the medium's centre at which an object before or after it is placed.
const MAX_REACH: f32 = 3.0;
/// Gap along the slice axis between the medium's extent and an object before or after it.
const MARGIN: f32 = 0.05;

/// The box of a shape with `transform` (no translation beyond the shape's own offset):
/// primitives triangulated, the OBJ through its box `bunny` at unit transform (conservative:
/// the box's corners transformed).
fn local_box(source: &MeshSource, transform: &Transform, bunny: &Aabb) -> Result<Aabb> {
    if matches!(source, MeshSource::Obj(_)) {
        let m = transform.matrix();
        let corners = bunny.corners().map(|c| m.transform_point3(c));
        return Ok(bounds_of(&corners));
    }
    let mesh = MeshSpec {
        source: source.clone(),
        transform: transform.clone(),
        material: Material {
            albedo: Vec3::ONE,
            opacity: 1.0,
        },
    }
    .triangulate(Path::new("."))?;
    mesh.bounds().context("a drawn shape has no triangles")
}

fn bounds_of(points: &[Vec3]) -> Aabb {
    let first = points[0];
    let (min, max) = points
        .iter()
        .fold((first, first), |(a, b), p| (a.min(*p), b.max(*p)));
    Aabb { min, max }
}

/// Where to put an object whose box about its origin is `local`: `Inside`, somewhere in the
/// medium's extent; `Before` (`After`), wholly before (after) the extent along `axis` with a
/// margin, off to a side, above the floor and clear of the lights. `None` when no such place
/// lies within [`MAX_REACH`] of the medium's centre. Directions from `-axis` (`axis`) bent
/// upward in steps are tried in turn, for when the axis points into the floor.
fn place(
    placement: Placement,
    local: &Aabb,
    extent: &Aabb,
    axis: Vec3,
    lights: &[Vec3],
    r: &mut Stream,
) -> Option<Vec3> {
    let c = extent.center();
    let above_floor = |at: Vec3| at.y + local.min.y >= 0.01;
    if placement == Placement::Inside {
        let half = (extent.size() - local.size()).max(Vec3::ZERO) * 0.5;
        let mut at = c - local.center()
            + Vec3::new(
                r.range((-1.0, 1.0)) * half.x,
                r.range((-1.0, 1.0)) * half.y,
                r.range((-1.0, 1.0)) * half.z,
            );
        at.y = at.y.max(0.01 - local.min.y);
        return Some(at);
    }
    let (lo, hi) = s_range(extent, axis);
    let (olo, ohi) = s_range(local, axis);
    let (a, b) = axis.any_orthonormal_pair();
    // Off to a side, across the axis (which leaves the object's range along it as it is).
    let side = (a * r.range((-0.5, 0.5)) + b * r.range((-0.5, 0.5))) * extent.size().min_element();
    let slack = r.range((1.0, 1.3));
    let (sign, need) = match placement {
        Placement::Before => (-1.0, c.dot(axis) + ohi - lo + MARGIN),
        _ => (1.0, hi + MARGIN - c.dot(axis) - olo),
    };
    let d = axis * sign;
    for bend in [0.0, 0.35, 0.7, 1.2, 2.0, 3.5] {
        let u = (d + Vec3::Y * bend).normalize();
        let along = u.dot(d);
        if along < 0.2 {
            break;
        }
        let distance = need.max(0.0) / along * slack;
        let at = c + side + u * distance;
        let clear = lights
            .iter()
            .all(|p| p.distance(at) > local.size().length() * 0.5 + 0.4);
        if distance <= MAX_REACH && above_floor(at) && clear {
            return Some(at);
        }
    }
    None
}

/// The largest optical depth along `dir` through the scene's medium: a 16 x 16 grid of rays
/// across the medium's box, each integrated in 192 steps.
pub fn optical_depth_along(scene: &Scene, dir: Vec3) -> Result<f32> {
    let medium = Medium::from_scene(scene)?;
    let Some(b) = medium.bounds() else {
        return Ok(0.0);
    };
    let d = dir.normalize();
    let (u, v) = d.any_orthonormal_pair();
    let half = b.size().length() * 0.5;
    let (n, steps) = (16, 192);
    let dt = 2.0 * half / steps as f32;
    let mut most = 0.0f32;
    for j in 0..n {
        for i in 0..n {
            let a = ((i as f32 + 0.5) / n as f32 * 2.0 - 1.0) * half;
            let c = ((j as f32 + 0.5) / n as f32 * 2.0 - 1.0) * half;
            let o = b.center() + u * a + v * c - d * half;
            let tau: f32 = (0..steps)
                .map(|k| medium.sample(o + d * ((k as f32 + 0.5) * dt)).sigma_t * dt)
                .sum();
            most = most.max(tau);
        }
    }
    Ok(most)
}

/// Scene RON a user can render: asset paths relative to `dir` where they can be, else
/// absolute.
pub fn scene_ron(scene: &Scene, dir: &Path) -> Result<String> {
    let mut s = scene.clone();
    let dir = dir
        .canonicalize()
        .with_context(|| format!("resolving {}", dir.display()))?;
    for m in &mut s.meshes {
        if let MeshSource::Obj(p) = &mut m.source {
            *p = relative(Path::new(p), &dir).to_string_lossy().into_owned();
        }
    }
    for v in &mut s.volumes {
        if let VolumeData::File { path, .. } = &mut v.data {
            *path = relative(path, &dir);
        }
    }
    let body = ron::ser::to_string_pretty(&s, ron::ser::PrettyConfig::default())
        .context("writing the scene as RON")?;
    Ok(format!(
        "// {}: drawn by `lightprop accuracy` (crates/accuracy); render it with\n// `lightprop render` or `lightprop reference`.\n{body}\n",
        scene.source_name
    ))
}

/// `path` (absolute) relative to `dir` (absolute), through `..` where needed.
fn relative(path: &Path, dir: &Path) -> PathBuf {
    let p: Vec<_> = path.components().collect();
    let d: Vec<_> = dir.components().collect();
    let common = p.iter().zip(&d).take_while(|(a, b)| a == b).count();
    if common == 0 {
        return path.to_path_buf();
    }
    let mut out = PathBuf::new();
    for _ in common..d.len() {
        out.push("..");
    }
    for c in &p[common..] {
        out.push(c.as_os_str());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assets() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets")
    }

    #[test]
    fn a_draw_is_the_same_every_time_and_differs_by_seed() {
        let a = draw(3, 0, 6, &assets()).unwrap();
        let b = draw(3, 0, 6, &assets()).unwrap();
        let c = draw(4, 0, 6, &assets()).unwrap();
        for ((x, y), z) in a.iter().zip(&b).zip(&c) {
            assert_eq!(x.scene, y.scene);
            assert_ne!(x.scene, z.scene);
        }
        // A later part of a draw is the same scenes as the whole draw's.
        let tail = draw(3, 4, 2, &assets()).unwrap();
        assert_eq!(tail[0].scene, a[4].scene);
        assert_eq!(tail[1].id, "s3-05");
    }

    #[test]
    fn every_scene_hits_its_drawn_optical_depth_and_stays_in_range() {
        for s in draw(11, 0, 10, &assets()).unwrap() {
            let f = &s.facts;
            // Along the key light toward the medium's non-empty centre, as drawn.
            let mid = Medium::from_scene(&s.scene)
                .unwrap()
                .nonempty_bounds()
                .unwrap()
                .center();
            let key = s.scene.lights[0].propagation_toward(mid);
            let depth = optical_depth_along(&s.scene, key).unwrap();
            assert!(
                (depth / f.optical_depth - 1.0).abs() < 1e-3,
                "{}: optical depth {depth}, drawn {}",
                s.id,
                f.optical_depth
            );
            assert!((OPTICAL_DEPTH.0..OPTICAL_DEPTH.1).contains(&f.optical_depth));
            assert!((ALBEDO.0..=ALBEDO.1).contains(&f.albedo), "{}", f.albedo);
            assert!((PHASE_G.0..PHASE_G.1).contains(&f.phase_g));
            assert!((ELEVATION_DEG.0..ELEVATION_DEG.1).contains(&f.elevation_deg));
            assert!((1..=3).contains(&f.lights.len()) && f.objects.len() <= 4);
            for (size, t) in f.area_sizes.iter().zip(&f.area_tilts_deg) {
                assert!((AREA_SIZE.0..AREA_SIZE.1).contains(size));
                assert!((AREA_TILT_DEG.0..AREA_TILT_DEG.1).contains(t));
            }
        }
    }

    #[test]
    fn ten_scenes_cover_every_kind_and_placement() {
        let scenes = draw(1, 0, 10, &assets()).unwrap();
        for m in MEDIUM_KINDS {
            assert!(scenes.iter().any(|s| s.facts.medium == m), "{m:?}");
        }
        for l in LIGHT_KINDS {
            assert!(scenes.iter().any(|s| s.facts.lights[0] == l), "{l:?}");
        }
        assert!(scenes.iter().any(|s| !s.facts.floor));
        assert!(scenes.iter().any(|s| s.facts.camera == "orthographic"));
    }

    /// Issue 23's ranges and kinds, each met near both ends by a large draw (drawn only, no
    /// render), and the same seed gives the same scenes.
    #[test]
    fn a_large_draw_covers_every_range_and_kind() {
        let scenes = draw(7, 0, 200, &assets()).unwrap();
        for (a, b) in scenes.iter().zip(&draw(7, 0, 200, &assets()).unwrap()) {
            assert_eq!(a.scene, b.scene, "{}", a.id);
            assert_eq!(a.facts, b.facts, "{}", a.id);
        }
        let facts: Vec<&DrawFacts> = scenes.iter().map(|s| &s.facts).collect();
        // Every value in the range, and some within a tenth of its width of either end (of
        // its logarithm's, for a log-uniform one).
        let covers = |name: &str, (lo, hi): (f32, f32), values: &[f32], log: bool| {
            assert!(!values.is_empty(), "{name}: nothing drawn");
            for v in values {
                assert!((lo..=hi).contains(v), "{name}: {v} outside {lo}..{hi}");
            }
            let f = |v: f32| if log { v.ln() } else { v };
            let w = f(hi) - f(lo);
            let (min, max) = values
                .iter()
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), v| {
                    (a.min(*v), b.max(*v))
                });
            assert!(
                f(min) < f(lo) + 0.1 * w,
                "{name}: the least is {min}, not near {lo}"
            );
            assert!(
                f(max) > f(hi) - 0.1 * w,
                "{name}: the largest is {max}, not near {hi}"
            );
        };
        let all = |g: &dyn Fn(&DrawFacts) -> Vec<f32>| -> Vec<f32> {
            facts.iter().flat_map(|f| g(f)).collect()
        };
        covers(
            "elevation",
            ELEVATION_DEG,
            &all(&|f| vec![f.elevation_deg]),
            false,
        );
        let above = all(&|f| {
            if f.floor {
                vec![f.elevation_deg]
            } else {
                vec![]
            }
        });
        covers("elevation over a floor", FLOOR_ELEVATION_DEG, &above, false);
        covers(
            "field of view",
            FOV_DEG,
            &all(&|f| f.fov_deg.into_iter().collect()),
            false,
        );
        covers(
            "area light size",
            AREA_SIZE,
            &all(&|f| f.area_sizes.clone()),
            false,
        );
        covers(
            "area light tilt",
            AREA_TILT_DEG,
            &all(&|f| f.area_tilts_deg.clone()),
            false,
        );
        covers("albedo", ALBEDO, &all(&|f| vec![f.albedo]), false);
        covers("g", PHASE_G, &all(&|f| vec![f.phase_g]), false);
        covers(
            "optical depth",
            OPTICAL_DEPTH,
            &all(&|f| vec![f.optical_depth]),
            true,
        );
        assert!(
            facts
                .iter()
                .any(|f| f.camera == "orthographic" && f.fov_deg.is_none())
        );
        assert!(
            facts
                .iter()
                .any(|f| f.camera == "perspective" && f.fov_deg.is_some())
        );
        for n in 1..=3 {
            assert!(facts.iter().any(|f| f.lights.len() == n), "{n} lights");
        }
        for l in LIGHT_KINDS {
            assert!(
                facts.iter().any(|f| f.lights[0] == l),
                "{l:?} as the key light"
            );
            assert!(
                facts.iter().any(|f| f.lights[1..].contains(&l)),
                "{l:?} as another"
            );
        }
        for m in MEDIUM_KINDS {
            assert!(facts.iter().any(|f| f.medium == m), "{m:?}");
        }
        // The file volume is the MRI head of assets/.
        for s in &scenes {
            let file = matches!(&s.scene.volumes[0].data,
                VolumeData::File { path, .. } if path.ends_with(MRI_HEAD));
            assert_eq!(file, s.facts.medium == MediumKind::FileVolume, "{}", s.id);
        }
        // A floor and 0 to 4 objects of every shape, opaque ones in all three regions and
        // semi-transparent ones (inside: elsewhere they would be sliced, so region 2 anyway).
        assert!(facts.iter().any(|f| !f.floor && f.objects.is_empty()));
        for n in 0..=4 {
            assert!(
                facts.iter().any(|f| f.floor && f.objects.len() == n),
                "{n} objects"
            );
        }
        let objects: Vec<&ObjectFacts> = facts.iter().flat_map(|f| &f.objects).collect();
        for shape in ["box", "sphere", "cylinder", "cone", "torus", OBJ_SHAPE] {
            assert!(objects.iter().any(|o| o.shape == shape), "{shape}");
        }
        for p in [Placement::Before, Placement::Inside, Placement::After] {
            let n = objects
                .iter()
                .filter(|o| o.placement == p && o.opacity == 1.0)
                .count();
            println!("{n} opaque objects {p:?} of {}", objects.len());
            assert!(n >= 10, "{n} opaque objects {p:?} the slices");
        }
        let transparent: Vec<&&ObjectFacts> = objects.iter().filter(|o| o.opacity < 1.0).collect();
        assert!(
            transparent.len() >= 10,
            "{} semi-transparent objects",
            transparent.len()
        );
        assert!(transparent.iter().all(|o| o.placement == Placement::Inside));
        // Every scene's facts agree with its scene.
        for s in &scenes {
            assert_eq!(s.scene.lights.len(), s.facts.lights.len(), "{}", s.id);
            let n_meshes = s.facts.objects.len() + usize::from(s.facts.floor);
            assert_eq!(s.scene.meshes.len(), n_meshes, "{}", s.id);
            let ortho = matches!(s.scene.camera, Camera::Orthographic { .. });
            assert_eq!(ortho, s.facts.camera == "orthographic", "{}", s.id);
        }
    }

    #[test]
    fn written_scenes_parse_back_to_the_drawn_scene() {
        let dir = tempfile::tempdir().unwrap();
        for s in draw(5, 0, 5, &assets()).unwrap() {
            let text = scene_ron(&s.scene, dir.path()).unwrap();
            let back = Scene::parse(&text, "back.ron", dir.path()).unwrap();
            assert_eq!(back.lights, s.scene.lights, "{}", s.id);
            assert_eq!(back.volumes.len(), 1);
            // The same files, through relative paths.
            let medium = Medium::from_scene(&back).unwrap();
            assert!(medium.bounds().is_some());
            assert!(back.meshes_world().unwrap().len() >= s.scene.meshes.len());
        }
    }

    #[test]
    fn relative_paths_climb_out_of_the_folder() {
        assert_eq!(
            relative(Path::new("/a/b/assets/x.obj"), Path::new("/a/c/d")),
            PathBuf::from("../../b/assets/x.obj")
        );
    }
}
