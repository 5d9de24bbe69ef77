use crate::error::SceneError;
use crate::grid::{BrickGrid, DensityGrid};
use crate::shading::Shading;
use crate::spec::{Aabb, Scene, VolumeData, VolumeSpec};
use crate::transfer::TransferFunction;
use crate::volume_file::LoadedVolume;
use glam::Vec3;
use std::sync::Arc;

/// Most volumes one scene may hold; they are rendered together as one medium.
pub const MAX_VOLUMES: usize = 4;

/// One volume with its grid loaded.
#[derive(Clone, Debug)]
pub struct VolumeInstance {
    pub bounds: Aabb,
    pub grid: Arc<DensityGrid>,
    pub bricks: Arc<BrickGrid>,
    /// Applied to the grid's normalized value; a file volume's normalization window is
    /// folded in ([`TransferFunction::windowed`]), so every renderer uses this as it is.
    pub transfer: TransferFunction,
    /// The normalization window `(lo, hi)` of the grid's values that `transfer` folds in
    /// (`(0, 1)` for procedural data): [`VolumeInstance::with_transfer`] folds a new function
    /// in the same way.
    pub window: (f32, f32),
    /// Gradient shading (GPU slicer only); its gain is per unit of the grid's normalized
    /// value, i.e. the scene's gain divided by the normalization window's width.
    pub shading: Option<Shading>,
    /// What loading changed about the data (type conversions, the `Auto` range), for the
    /// render summary.
    pub source_note: Option<String>,
}

/// The medium at a point: total extinction and the extinction-weighted albedo.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MediumSample {
    pub sigma_t: f32,
    pub albedo: Vec3,
}

/// All of a scene's volumes evaluated as one participating medium. Overlapping volumes add
/// their extinction; albedo is weighted by each volume's share of it. GPU shaders and the
/// reference both sample this exact model: trilinear density, then the transfer function.
#[derive(Clone, Debug, Default)]
pub struct Medium {
    pub volumes: Vec<VolumeInstance>,
}

impl VolumeInstance {
    /// Build from a grid already in memory.
    pub fn new(bounds: Aabb, grid: DensityGrid, transfer: TransferFunction) -> Self {
        let bricks = Arc::new(BrickGrid::new(&grid));
        VolumeInstance {
            bounds,
            grid: Arc::new(grid),
            bricks,
            transfer,
            window: (0.0, 1.0),
            shading: None,
            source_note: None,
        }
    }

    /// The same grid under the scene-level transfer function `tf` (as a scene file writes
    /// it), with this volume's normalization window folded in as loading folded it: an
    /// interactive transfer-function edit that reloads nothing. The brick ranges hold
    /// densities, so they stay valid.
    pub fn with_transfer(&self, tf: &TransferFunction) -> Self {
        let (lo, hi) = self.window;
        VolumeInstance {
            transfer: tf.windowed(lo, hi),
            ..self.clone()
        }
    }

    /// The same volume with gradient shading.
    pub fn with_shading(mut self, shading: Option<Shading>) -> Self {
        self.shading = shading;
        self
    }

    /// Place a volume read from a file: its box (the spec's, else the file's times
    /// `scale`), its normalization window folded into the transfer function and the
    /// shading gain.
    pub fn from_loaded(spec: &VolumeSpec, loaded: LoadedVolume) -> Self {
        let bounds = spec
            .bounds
            .unwrap_or_else(|| loaded.bounds(spec.data.scale()));
        let (lo, hi) = loaded.window;
        let mut v = VolumeInstance::new(bounds, loaded.grid, spec.transfer.windowed(lo, hi));
        v.window = (lo, hi);
        v.shading = spec.shading.map(|s| s.scaled_gain(1.0 / (hi - lo)));
        v.source_note = loaded.note;
        v
    }

    /// Normalized grid coordinates of world point `p`.
    pub fn uvw(&self, p: Vec3) -> Vec3 {
        (p - self.bounds.min) / self.bounds.size()
    }

    /// Extinction and albedo at `p` (zero outside the box).
    pub fn sample(&self, p: Vec3) -> MediumSample {
        if !self.bounds.contains(p) {
            return MediumSample {
                sigma_t: 0.0,
                albedo: Vec3::ZERO,
            };
        }
        let rho = self.grid.sample(self.uvw(p));
        MediumSample {
            sigma_t: self.transfer.sigma_t(rho),
            albedo: self.transfer.albedo(rho),
        }
    }

    /// An upper bound of extinction inside the world box `b` (from the brick ranges).
    pub fn max_sigma_t_in(&self, b: &Aabb) -> f32 {
        let lo = b.min.max(self.bounds.min);
        let hi = b.max.min(self.bounds.max);
        if lo.cmpgt(hi).any() {
            return 0.0;
        }
        let (blo, bhi) = self.bricks.bricks_in(self.uvw(lo), self.uvw(hi));
        let mut m = 0.0f32;
        for z in blo.z..bhi.z {
            for y in blo.y..bhi.y {
                for x in blo.x..bhi.x {
                    let (a, b) = self.bricks.range(x, y, z);
                    m = m.max(self.transfer.max_sigma_t(a, b));
                }
            }
        }
        m
    }

    /// World boxes of the bricks whose extinction can be non-zero, each extended by one
    /// voxel (trilinear filtering reaches half a voxel beyond the voxels a brick holds).
    pub fn occupied_bricks(&self) -> Vec<Aabb> {
        let br = &self.bricks;
        let voxel = self.voxel_size();
        let size = self.bounds.size();
        let mut out = Vec::new();
        for z in 0..br.bricks.z {
            for y in 0..br.bricks.y {
                for x in 0..br.bricks.x {
                    let (a, b) = br.range(x, y, z);
                    if self.transfer.max_sigma_t(a, b) <= 0.0 {
                        continue;
                    }
                    let (lo, hi) = br.brick_box(x, y, z);
                    out.push(Aabb {
                        min: (self.bounds.min + lo * size - voxel).max(self.bounds.min),
                        max: (self.bounds.min + hi * size + voxel).min(self.bounds.max),
                    });
                }
            }
        }
        out
    }

    /// World box of the bricks whose extinction can be non-zero, or `None` when empty.
    pub fn nonempty_bounds(&self) -> Option<Aabb> {
        self.occupied_bricks()
            .into_iter()
            .reduce(|a, b| a.union(&b))
    }

    /// World-space voxel edge lengths.
    pub fn voxel_size(&self) -> Vec3 {
        self.bounds.size() / self.grid.dims.as_vec3()
    }
}

impl Medium {
    /// Generate or read every volume of the scene.
    pub fn from_scene(scene: &Scene) -> Result<Medium, SceneError> {
        let volumes = scene
            .volumes
            .iter()
            .enumerate()
            .map(|(i, v)| {
                if let Some(loaded) = v.data.read(&scene.base_dir, &scene.source_name)? {
                    // The file's box times `scale` must stay where single precision works.
                    let b = v.bounds.unwrap_or_else(|| loaded.bounds(v.data.scale()));
                    if crate::spec::check_point(&b.min).is_err()
                        || crate::spec::check_point(&b.max).is_err()
                        || b.size().min_element() <= 0.0
                    {
                        return Err(SceneError::invalid(
                            &scene.source_name,
                            format!("volumes[{i}].data.scale"),
                            format!(
                                "the box the file gives, times scale {}, runs from {} to {}: \
                                 coordinates must be finite and within ±{:e} world units with \
                                 a positive size; lower scale or give bounds",
                                v.data.scale(),
                                b.min,
                                b.max,
                                crate::spec::MAX_WORLD_COORD
                            ),
                        ));
                    }
                    return Ok(VolumeInstance::from_loaded(v, loaded));
                }
                let VolumeData::Procedural(p) = &v.data else {
                    unreachable!("only procedural data is generated")
                };
                let bounds = v.bounds.ok_or_else(|| {
                    SceneError::invalid(
                        &scene.source_name,
                        format!("volumes[{i}].bounds"),
                        "missing: a procedural volume needs its world box",
                    )
                })?;
                Ok(
                    VolumeInstance::new(bounds, p.generate(), v.transfer.clone())
                        .with_shading(v.shading),
                )
            })
            .collect::<Result<Vec<_>, SceneError>>()?;
        Ok(Medium { volumes })
    }

    /// Extinction and albedo at `p`.
    pub fn sample(&self, p: Vec3) -> MediumSample {
        let mut sigma = 0.0f32;
        let mut weighted = Vec3::ZERO;
        for v in &self.volumes {
            let s = v.sample(p);
            sigma += s.sigma_t;
            weighted += s.albedo * s.sigma_t;
        }
        let albedo = if sigma > 0.0 {
            weighted / sigma
        } else {
            Vec3::ZERO
        };
        MediumSample {
            sigma_t: sigma,
            albedo,
        }
    }

    /// Union of the volumes' boxes, or `None` without volumes.
    pub fn bounds(&self) -> Option<Aabb> {
        self.volumes
            .iter()
            .map(|v| v.bounds)
            .reduce(|a, b| a.union(&b))
    }

    /// Union of the volumes' non-empty extents, or `None` if nothing can scatter or absorb.
    pub fn nonempty_bounds(&self) -> Option<Aabb> {
        self.volumes
            .iter()
            .filter_map(VolumeInstance::nonempty_bounds)
            .reduce(|a, b| a.union(&b))
    }

    /// An upper bound of extinction inside the world box `b`.
    pub fn max_sigma_t_in(&self, b: &Aabb) -> f32 {
        self.volumes.iter().map(|v| v.max_sigma_t_in(b)).sum()
    }

    /// Smallest voxel edge length over all volumes (the default slice spacing scale).
    pub fn min_voxel_size(&self) -> Option<Vec3> {
        self.volumes
            .iter()
            .map(VolumeInstance::voxel_size)
            .reduce(|a, b| a.min(b))
    }

    /// Optical depth along the segment a -> b, by midpoint quadrature with `steps` steps.
    pub fn optical_depth(&self, a: Vec3, b: Vec3, steps: u32) -> f32 {
        let d = b - a;
        let dt = d.length() / steps as f32;
        (0..steps)
            .map(|i| {
                self.sample(a + d * ((i as f32 + 0.5) / steps as f32))
                    .sigma_t
                    * dt
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::UVec3;

    #[test]
    fn homogeneous_optical_depth() {
        let grid = DensityGrid::from_fn(UVec3::splat(8), |_| 1.0);
        let v = VolumeInstance::new(
            Aabb {
                min: Vec3::ZERO,
                max: Vec3::ONE,
            },
            grid,
            TransferFunction::linear(2.0, Vec3::ONE),
        );
        let m = Medium { volumes: vec![v] };
        let tau = m.optical_depth(Vec3::new(0.5, 0.5, -1.0), Vec3::new(0.5, 0.5, 2.0), 3000);
        assert!((tau - 2.0).abs() < 1e-2, "{tau}");
        assert_eq!(
            m.max_sigma_t_in(&Aabb {
                min: Vec3::splat(0.2),
                max: Vec3::splat(0.4)
            }),
            2.0
        );
    }

    #[test]
    fn nonempty_bounds_shrink_to_content() {
        let grid = DensityGrid::from_fn(UVec3::splat(64), |p| if p.x < 0.25 { 1.0 } else { 0.0 });
        let v = VolumeInstance::new(
            Aabb {
                min: Vec3::ZERO,
                max: Vec3::ONE,
            },
            grid,
            TransferFunction::linear(1.0, Vec3::ONE),
        );
        let b = v.nonempty_bounds().unwrap();
        assert!(b.max.x < 0.4 && b.max.x >= 0.25, "{b:?}");
    }
}
