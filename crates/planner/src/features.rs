//! What the planner reads from a scene: its meshes, its medium's occupancy, albedo, extinction
//! and homogeneity, its lights' kinds and angular sizes, and the slice count and screen coverage
//! half-angle slicing would have at voxel spacing.

use glam::Vec3;
use lightprop_regions::{ClusteredMeshes, RegionInputs, classify_frame, occupied_boxes};
use lightprop_scene::{Aabb, Light, Medium, Scene};
use lightprop_slicing::{PlanInputs, SlicePlan, SliceSpacing};
use serde::Serialize;

/// One light as the planner sees it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LightFeature {
    /// `directional`, `point`, `spot`, `rect area` or `disk area`.
    pub kind: &'static str,
    /// The emitter's angular size seen from the centre of the medium and meshes, in degrees
    /// (0 for lights without extent).
    pub angular_deg: f64,
}

/// The medium's statistics over its occupied voxels (extinction above zero).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MediumFeatures {
    /// Fraction of voxels with extinction above zero.
    pub occupancy: f64,
    /// Fraction of 8^3 bricks that can hold extinction (what the slicer skips by).
    pub brick_occupancy: f64,
    /// Mean extinction over occupied voxels (per world unit).
    pub mean_extinction: f64,
    /// Extinction-weighted mean single-scattering albedo (mean of r, g, b).
    pub mean_albedo: f64,
    /// Chord of the non-empty box along the key light through its centre (world units).
    pub depth: f64,
    /// `mean_albedo * mean_extinction * depth`: the scattering optical depth along the light.
    pub scattering_depth: f64,
    /// Coefficient of variation (std / mean) of extinction over occupied voxels.
    pub extinction_cv: f64,
}

/// Everything the planner reads from a scene.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Features {
    /// Meshes with opacity 1.
    pub opaque_meshes: usize,
    /// Meshes with opacity below 1.
    pub semi_transparent_meshes: usize,
    /// Each light.
    pub lights: Vec<LightFeature>,
    /// `None` when the scene has no volume with extinction.
    pub medium: Option<MediumFeatures>,
    /// Slices the slice planner plans at `VoxelSpacing(1.0)` for the key light (0 without
    /// medium).
    pub planned_slices: u32,
    /// Of those, the slices whose slab holds an occupied brick: the ones that run (the region
    /// classifier skips the others).
    pub slices_at_voxel: u32,
    /// Mean over the running slices of the fraction of the image their screen rectangles
    /// cover (`regions::classify_frame`'s eye rectangles): the part of the eye passes' pixels the
    /// scissors keep.
    pub coverage: f64,
}

impl Features {
    /// Whether the scene has meshes.
    pub fn has_meshes(&self) -> bool {
        self.opaque_meshes + self.semi_transparent_meshes > 0
    }

    /// The largest angular size of any light, in degrees.
    pub fn largest_light_deg(&self) -> f64 {
        self.lights
            .iter()
            .map(|l| l.angular_deg)
            .fold(0.0, f64::max)
    }

    /// The scattering optical depth (0 without medium).
    pub fn scattering_depth(&self) -> f64 {
        self.medium.as_ref().map_or(0.0, |m| m.scattering_depth)
    }

    /// Reads the features of `scene` whose medium is `medium`, for an image of `size`.
    pub fn of(scene: &Scene, medium: &Medium, size: (u32, u32)) -> Features {
        let opaque_meshes = scene
            .meshes
            .iter()
            .filter(|m| m.material.opacity >= 1.0)
            .count();
        let semi_transparent_meshes = scene.meshes.len() - opaque_meshes;
        let extent = medium.nonempty_bounds();
        let centre = extent
            .map(|b| b.center())
            .or_else(|| mesh_centre(scene))
            .unwrap_or(Vec3::ZERO);
        let lights = scene
            .lights
            .iter()
            .map(|l| light_feature(l, centre))
            .collect();
        let medium_features = extent.and_then(|b| medium_features(scene, medium, &b));
        let (planned_slices, slices_at_voxel, coverage) = match (extent, medium.min_voxel_size()) {
            (Some(b), Some(voxel)) if !scene.lights.is_empty() => SlicePlan::new(&PlanInputs {
                camera: &scene.camera,
                aspect: size.0 as f32 / size.1 as f32,
                light: scene.key_light(),
                extent: b,
                voxel,
                spacing: SliceSpacing::VoxelSpacing(1.0),
            })
            .map_or((0, 0, 0.0), |plan| running(&plan, scene, medium, &b, size)),
            _ => (0, 0, 0.0),
        };
        Features {
            opaque_meshes,
            semi_transparent_meshes,
            lights,
            medium: medium_features,
            planned_slices,
            slices_at_voxel,
            coverage,
        }
    }
}

fn mesh_centre(scene: &Scene) -> Option<Vec3> {
    let meshes = scene.meshes_world().ok()?;
    meshes
        .iter()
        .filter_map(|(m, _)| m.bounds())
        .reduce(|a, b| a.union(&b))
        .map(|b| b.center())
}

fn light_feature(light: &Light, centre: Vec3) -> LightFeature {
    let (kind, width, at) = match light {
        Light::Directional { .. } => ("directional", 0.0, None),
        Light::Point { position, .. } => ("point", 0.0, Some(*position)),
        Light::Spot { position, .. } => ("spot", 0.0, Some(*position)),
        Light::RectArea { center, size, .. } => (
            "rect area",
            (size.0 * size.1).max(0.0).sqrt(),
            Some(*center),
        ),
        Light::DiskArea { center, radius, .. } => ("disk area", 2.0 * radius, Some(*center)),
    };
    let angular_deg = match at {
        Some(p) if width > 0.0 => {
            let d = (p - centre).length().max(1e-6);
            f64::from(2.0 * (0.5 * width / d).atan()).to_degrees()
        }
        _ => 0.0,
    };
    LightFeature { kind, angular_deg }
}

fn medium_features(scene: &Scene, medium: &Medium, extent: &Aabb) -> Option<MediumFeatures> {
    let (mut n, mut occupied) = (0u64, 0u64);
    let (mut sum, mut sum2, mut albedo_weighted) = (0.0f64, 0.0f64, 0.0f64);
    let (mut bricks, mut bricks_occupied) = (0u64, 0u64);
    for v in &medium.volumes {
        let data = &v.grid.data;
        n += data.len() as u64;
        for i in 0..data.len() {
            let rho = data.value(i);
            let s = f64::from(v.transfer.sigma_t(rho));
            if s > 0.0 {
                occupied += 1;
                sum += s;
                sum2 += s * s;
                let a = v.transfer.albedo(rho);
                albedo_weighted += s * f64::from(a.x + a.y + a.z) / 3.0;
            }
        }
        bricks += v.bricks.ranges.len() as u64;
        bricks_occupied += v
            .bricks
            .ranges
            .iter()
            .filter(|&&(lo, hi)| v.transfer.max_sigma_t(lo, hi) > 0.0)
            .count() as u64;
    }
    if occupied == 0 {
        return None;
    }
    let mean = sum / occupied as f64;
    let var = (sum2 / occupied as f64 - mean * mean).max(0.0);
    let l = if scene.lights.is_empty() {
        Vec3::NEG_Y
    } else {
        scene.key_light().propagation_toward(extent.center())
    };
    let depth = f64::from(chord(extent, l));
    let mean_albedo = albedo_weighted / sum;
    Some(MediumFeatures {
        occupancy: occupied as f64 / n.max(1) as f64,
        brick_occupancy: bricks_occupied as f64 / bricks.max(1) as f64,
        mean_extinction: mean,
        mean_albedo,
        depth,
        scattering_depth: mean_albedo * mean * depth,
        extinction_cv: var.sqrt() / mean,
    })
}

/// Length of the line through the box's centre along `dir` inside the box.
fn chord(b: &Aabb, dir: Vec3) -> f32 {
    let size = b.size();
    let d = dir.normalize_or(Vec3::Y).abs();
    [size.x / d.x, size.y / d.y, size.z / d.z]
        .into_iter()
        .filter(|t| t.is_finite())
        .fold(f32::INFINITY, f32::min)
}

/// The planned count, the running count (the slices the region classifier runs for the medium
/// alone: slabs that hold an occupied brick) and the running slices' mean screen coverage
/// (their eye rectangles), both from `lightprop_regions::classify_frame`.
fn running(
    plan: &SlicePlan,
    scene: &Scene,
    medium: &Medium,
    extent: &Aabb,
    size: (u32, u32),
) -> (u32, u32, f64) {
    let regions = classify_frame(&RegionInputs {
        plan,
        camera: &scene.camera,
        image: size,
        occupied: &occupied_boxes(medium),
        volume_extent: Some(*extent),
        meshes: &ClusteredMeshes::default(),
        skip_empty: true,
    });
    let image = f64::from(size.0) * f64::from(size.1);
    let covered: f64 = regions
        .slices
        .iter()
        .map(|s| f64::from(s.eye_rect[2]) * f64::from(s.eye_rect[3]) / image)
        .sum();
    let count = regions.slices.len() as u32;
    (plan.count, count, covered / f64::from(count.max(1)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use lightprop_scene::{DensityGrid, TransferFunction, VolumeInstance};

    fn scene(text: &str) -> Scene {
        Scene::parse(text, "<test scene>", std::path::Path::new(".")).expect("test scene parses")
    }

    const HALF_BOX: &str = r#"Scene(
        camera: Perspective(eye: (0.0, 0.5, 3.0), target: (0.0, 0.5, 0.0), up: (0.0, 1.0, 0.0), fov_y_deg: 40.0),
        lights: [Directional(direction: (0.0, -1.0, 0.0), irradiance: (1.0, 1.0, 1.0))],
        volumes: [Volume(
            bounds: (min: (-0.5, 0.0, -0.5), max: (0.5, 1.0, 0.5)),
            data: Procedural((kind: Box(min: (0.0, 0.0, 0.0), max: (1.0, 0.5, 1.0)), resolution: (16, 16, 16))),
            transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, (0.5, 0.5, 0.5))], density_scale: 4.0),
        )],
    )"#;

    #[test]
    fn a_half_filled_box_has_half_occupancy_and_its_stated_depth() {
        let s = scene(HALF_BOX);
        let m = Medium::from_scene(&s).expect("medium");
        let f = Features::of(&s, &m, (64, 64));
        let med = f.medium.expect("the box has extinction");
        assert!(
            (med.occupancy - 0.5).abs() < 0.07,
            "occupancy {}",
            med.occupancy
        );
        assert!((med.mean_albedo - 0.5).abs() < 1e-6);
        // Lit from above through the occupied lower half (height 0.5, padded to whole bricks
        // at most).
        assert!(med.depth > 0.45 && med.depth <= 1.0, "depth {}", med.depth);
        let expected = med.mean_albedo * med.mean_extinction * med.depth;
        assert!((med.scattering_depth - expected).abs() < 1e-9);
        assert_eq!(f.opaque_meshes + f.semi_transparent_meshes, 0);
        assert_eq!(f.lights[0].kind, "directional");
        assert_eq!(f.lights[0].angular_deg, 0.0);
        assert!(f.slices_at_voxel > 0 && f.slices_at_voxel <= f.planned_slices);
        assert!(f.coverage > 0.0 && f.coverage <= 1.0);
    }

    #[test]
    fn a_constant_medium_is_homogeneous_and_a_two_valued_one_is_not() {
        let s = scene(HALF_BOX);
        let bounds = Aabb {
            min: Vec3::ZERO,
            max: Vec3::ONE,
        };
        let flat = Medium {
            volumes: vec![VolumeInstance::new(
                bounds,
                DensityGrid::from_fn(glam::UVec3::splat(8), |_| 1.0),
                TransferFunction::linear(2.0, Vec3::splat(0.9)),
            )],
        };
        let f = Features::of(&s, &flat, (32, 32)).medium.expect("medium");
        assert!(f.extinction_cv < 1e-6, "cv {}", f.extinction_cv);
        assert!((f.mean_extinction - 2.0).abs() < 1e-5);
        assert!((f.occupancy - 1.0).abs() < 1e-9);
        // Density 1 in one half, 3 in the other: mean 2, std 1, cv 0.5.
        let split = Medium {
            volumes: vec![VolumeInstance::new(
                bounds,
                DensityGrid::from_fn(glam::UVec3::splat(8), |p| {
                    if p.x < 0.5 { 1.0 / 3.0 } else { 1.0 }
                }),
                TransferFunction::linear(3.0, Vec3::splat(0.9)),
            )],
        };
        let f = Features::of(&s, &split, (32, 32)).medium.expect("medium");
        assert!(
            (f.extinction_cv - 0.5).abs() < 1e-3,
            "cv {}",
            f.extinction_cv
        );
    }

    #[test]
    fn an_area_light_has_the_angle_it_subtends_and_a_point_light_none() {
        let rect = Light::RectArea {
            center: Vec3::new(0.0, 2.0, 0.0),
            direction: Vec3::NEG_Y,
            up: Vec3::Z,
            size: (2.0, 2.0),
            radiance: Vec3::ONE,
        };
        // Width 2 at distance 2: 2 atan(1/2) = 53.13 degrees.
        let f = light_feature(&rect, Vec3::ZERO);
        assert!((f.angular_deg - 53.130).abs() < 0.01, "{}", f.angular_deg);
        let point = Light::Point {
            position: Vec3::new(0.0, 2.0, 0.0),
            intensity: Vec3::ONE,
            falloff: true,
        };
        assert_eq!(light_feature(&point, Vec3::ZERO).angular_deg, 0.0);
    }
}
