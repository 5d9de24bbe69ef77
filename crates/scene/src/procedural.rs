//! Procedural volumes, deterministic from their parameters and seed. Shapes are defined in
//! the volume's unit cube [0,1]^3 and rasterized at `resolution`.
use crate::grid::DensityGrid;
use crate::noise::{Perlin, SplitMix};
use glam::{UVec3, Vec3};
use serde::{Deserialize, Serialize};

/// A procedural density grid: what to generate and at what voxel resolution.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProceduralSpec {
    pub kind: ProceduralKind,
    #[serde(default = "default_resolution")]
    pub resolution: (u32, u32, u32),
}

fn default_resolution() -> (u32, u32, u32) {
    (64, 64, 64)
}

/// Axis of a slab.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum SlabAxis {
    X,
    Y,
    Z,
}

/// The procedural shapes. Densities are in [0, 1]; the transfer function gives extinction.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum ProceduralKind {
    /// Cumulus-like clouds: a union of random ellipsoids whose density is disturbed by
    /// Perlin fBm.
    Clouds {
        seed: u64,
        #[serde(default = "default_ellipsoids")]
        ellipsoids: u32,
        #[serde(default = "default_octaves")]
        octaves: u32,
        /// How strongly the fBm erodes the ellipsoids' edges (0 = smooth blobs).
        #[serde(default = "default_disturbance")]
        disturbance: f32,
    },
    /// Rising smoke: a wavering plume modulated by Perlin turbulence.
    Smoke {
        seed: u64,
        #[serde(default = "default_octaves")]
        octaves: u32,
    },
    /// Density 1 everywhere in the box.
    Homogeneous,
    /// A ball of density 1 (unit-cube coordinates).
    Sphere { center: Vec3, radius: f32 },
    /// A box of density 1 (unit-cube coordinates).
    Box { min: Vec3, max: Vec3 },
    /// A slab of density 1 between `from` and `to` along `axis` (unit-cube coordinates).
    Slab { axis: SlabAxis, from: f32, to: f32 },
    /// A torus of density 1 around the y axis through `center`.
    Torus {
        center: Vec3,
        major: f32,
        minor: f32,
    },
    /// A small tree standing on the bottom face (a stand-in for the paper's bonsai CT
    /// scan): wood of density 1 (a tapering trunk and `branches` branches, each with a
    /// twig, as capsules) and foliage of density 0.5 (fBm-disturbed blobs at the branch
    /// tips), so a transfer function can give wood and leaves their own extinction and
    /// albedo.
    Tree {
        seed: u64,
        #[serde(default = "default_branches")]
        branches: u32,
        #[serde(default = "default_octaves")]
        octaves: u32,
    },
}

/// The most ellipsoids a cloud takes: generation visits every ellipsoid per voxel, so this
/// bounds the time (voxels x ellipsoids distance tests).
pub const MAX_ELLIPSOIDS: u32 = 256;

fn default_ellipsoids() -> u32 {
    10
}
fn default_octaves() -> u32 {
    5
}
fn default_disturbance() -> f32 {
    0.6
}
fn default_branches() -> u32 {
    7
}

/// Anti-aliased inside test: 1 inside, 0 outside, linear across one voxel of signed distance.
fn coverage(signed_distance: f32, voxel: f32) -> f32 {
    (0.5 - signed_distance / voxel).clamp(0.0, 1.0)
}

impl ProceduralSpec {
    /// Rasterize the shape into a grid.
    pub fn generate(&self) -> DensityGrid {
        let dims = UVec3::new(self.resolution.0, self.resolution.1, self.resolution.2);
        let voxel = 1.0 / dims.max_element() as f32;
        match &self.kind {
            ProceduralKind::Homogeneous => DensityGrid::from_fn(dims, |_| 1.0),
            ProceduralKind::Sphere { center, radius } => {
                DensityGrid::from_fn(dims, |p| coverage((p - *center).length() - radius, voxel))
            }
            ProceduralKind::Box { min, max } => DensityGrid::from_fn(dims, |p| {
                let d = (*min - p).max(p - *max);
                coverage(d.max_element(), voxel)
            }),
            ProceduralKind::Slab { axis, from, to } => DensityGrid::from_fn(dims, |p| {
                let x = match axis {
                    SlabAxis::X => p.x,
                    SlabAxis::Y => p.y,
                    SlabAxis::Z => p.z,
                };
                coverage((from - x).max(x - to), voxel)
            }),
            ProceduralKind::Torus {
                center,
                major,
                minor,
            } => DensityGrid::from_fn(dims, |p| {
                let q = p - *center;
                let ring = (Vec3::new(q.x, 0.0, q.z).length() - major).hypot(q.y);
                coverage(ring - minor, voxel)
            }),
            ProceduralKind::Clouds {
                seed,
                ellipsoids,
                octaves,
                disturbance,
            } => clouds(dims, *seed, *ellipsoids, *octaves, *disturbance),
            ProceduralKind::Smoke { seed, octaves } => smoke(dims, *seed, *octaves),
            ProceduralKind::Tree {
                seed,
                branches,
                octaves,
            } => tree(dims, *seed, *branches, *octaves),
        }
    }

    pub(crate) fn validate(&self, field: &str) -> Result<(), (String, String)> {
        let (x, y, z) = self.resolution;
        if x == 0 || y == 0 || z == 0 || x > 1024 || y > 1024 || z > 1024 {
            return Err((
                format!("{field}.resolution"),
                format!("({x}, {y}, {z}) must lie in 1..=1024 per axis"),
            ));
        }
        // The f32 grid and its copy for the GPU upload are alive together.
        let need = x as u64 * y as u64 * z as u64 * 8;
        lightprop_io::check_budget(need, &format!("resolution ({x}, {y}, {z}), which"))
            .map_err(|m| (format!("{field}.resolution"), m))?;
        match &self.kind {
            ProceduralKind::Clouds { ellipsoids, .. } if *ellipsoids > MAX_ELLIPSOIDS => Err((
                format!("{field}.kind.ellipsoids"),
                format!(
                    "{ellipsoids} ellipsoids: at most {MAX_ELLIPSOIDS} (each voxel visits every \
                     ellipsoid; the default is {})",
                    default_ellipsoids()
                ),
            )),
            ProceduralKind::Clouds {
                ellipsoids,
                octaves,
                ..
            } if *ellipsoids == 0 || *octaves > 12 => Err((
                format!("{field}.kind"),
                "clouds need at least one ellipsoid and at most 12 octaves".into(),
            )),
            ProceduralKind::Smoke { octaves, .. } if *octaves > 12 => {
                Err((format!("{field}.kind.octaves"), "at most 12 octaves".into()))
            }
            ProceduralKind::Tree {
                branches, octaves, ..
            } if *branches > 16 || *octaves > 12 => Err((
                format!("{field}.kind"),
                "a tree takes at most 16 branches and 12 octaves".into(),
            )),
            ProceduralKind::Clouds { disturbance, .. }
                if !(disturbance.is_finite() && (0.0..=10.0).contains(disturbance)) =>
            {
                Err((
                    format!("{field}.kind.disturbance"),
                    format!("{disturbance} must lie in [0, 10]"),
                ))
            }
            ProceduralKind::Sphere { center, .. } | ProceduralKind::Torus { center, .. }
                if !(center.is_finite() && center.abs().max_element() <= 1e3) =>
            {
                Err((
                    format!("{field}.kind.center"),
                    format!("{center}: must be finite (unit-cube coordinates, within ±1000)"),
                ))
            }
            ProceduralKind::Sphere { radius, .. } if !(*radius > 0.0 && *radius <= 1e3) => Err((
                format!("{field}.kind.radius"),
                format!("{radius} must be positive and finite (unit-cube units, at most 1000)"),
            )),
            ProceduralKind::Torus { major, minor, .. }
                if !(*major > 0.0 && *minor > 0.0 && *major <= 1e3 && *minor <= 1e3) =>
            {
                Err((
                    format!("{field}.kind"),
                    format!(
                        "major {major} and minor {minor}: radii must be positive and finite \
                         (unit-cube units, at most 1000)"
                    ),
                ))
            }
            ProceduralKind::Box { min, max }
                if !(min.is_finite()
                    && max.is_finite()
                    && min.abs().max_element() <= 1e3
                    && max.abs().max_element() <= 1e3) =>
            {
                Err((
                    format!("{field}.kind"),
                    format!(
                        "min {min} and max {max} must be finite (unit-cube coordinates, within \
                         ±1000)"
                    ),
                ))
            }
            ProceduralKind::Slab { from, to, .. }
                if !(from.is_finite()
                    && to.is_finite()
                    && from.abs() <= 1e3
                    && to.abs() <= 1e3) =>
            {
                Err((
                    format!("{field}.kind"),
                    format!(
                        "from {from} and to {to} must be finite (unit-cube coordinates, within \
                         ±1000)"
                    ),
                ))
            }
            _ => Ok(()),
        }
    }
}

/// Ellipsoid clouds (paper section 3): each ellipsoid contributes a smooth falloff from its
/// centre; fBm displaces the falloff so edges become billowy.
fn clouds(dims: UVec3, seed: u64, count: u32, octaves: u32, disturbance: f32) -> DensityGrid {
    let mut rng = SplitMix::new(seed);
    let blobs: Vec<(Vec3, Vec3)> = (0..count)
        .map(|_| {
            let radii = Vec3::new(
                rng.range(0.14, 0.26),
                rng.range(0.16, 0.3),
                rng.range(0.14, 0.26),
            );
            let c = Vec3::new(
                rng.range(0.1 + radii.x, 0.9 - radii.x),
                rng.range(0.12 + radii.y * 0.6, 0.62 - radii.y * 0.3)
                    .max(0.05 + radii.y),
                rng.range(0.1 + radii.z, 0.9 - radii.z),
            );
            (c, radii)
        })
        .collect();
    let noise = Perlin::new(seed.wrapping_add(1));
    let aspect = dims.as_vec3() / dims.max_element() as f32;
    DensityGrid::from_fn(dims, |p| {
        let mut field = 0.0f32;
        for (c, r) in &blobs {
            let q = (p - *c) / *r;
            field = field.max(1.0 - q.length());
        }
        if field < -disturbance {
            return 0.0;
        }
        let n = noise.fbm(p * aspect * 6.0, octaves);
        let d = field + disturbance * n * 0.5;
        // Fade to zero near the box so no cloud is cut flat by a face.
        let edge = p.min(Vec3::ONE - p).min_element();
        let fade = (edge / 0.15).clamp(0.0, 1.0);
        (d * 3.0).clamp(0.0, 1.0) * fade * fade * (3.0 - 2.0 * fade)
    })
}

/// A plume rising along +y, swaying with height, broken up by turbulence.
fn smoke(dims: UVec3, seed: u64, octaves: u32) -> DensityGrid {
    let noise = Perlin::new(seed);
    let sway = Perlin::new(seed.wrapping_add(17));
    DensityGrid::from_fn(dims, |p| {
        let h = p.y;
        let cx = 0.5 + 0.18 * sway.noise(Vec3::new(h * 2.5, 0.3, 0.7));
        let cz = 0.5 + 0.18 * sway.noise(Vec3::new(0.9, h * 2.5, 0.1));
        let radius = 0.08 + 0.3 * h;
        let r = Vec3::new(p.x - cx, 0.0, p.z - cz).length() / radius;
        let t = noise.turbulence(p * 5.0 + Vec3::new(0.0, -2.0 * h, 0.0), octaves);
        let plume = (1.0 - r).max(0.0) * (1.0 - h).powf(0.7) * (h * 10.0).min(1.0);
        (plume * (0.3 + 2.2 * t)).clamp(0.0, 1.0)
    })
}

/// A tapered capsule: the segment `a`-`b` with radius `ra` at `a` and `rb` at `b`.
struct Limb {
    a: Vec3,
    b: Vec3,
    ra: f32,
    rb: f32,
}

impl Limb {
    /// Approximate signed distance (exact for equal radii).
    fn distance(&self, p: Vec3) -> f32 {
        let ab = self.b - self.a;
        let t = ((p - self.a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
        (p - (self.a + ab * t)).length() - (self.ra + (self.rb - self.ra) * t)
    }
}

/// Trunk, branches with twigs, and foliage blobs at the tips, all from `seed`.
fn tree(dims: UVec3, seed: u64, branches: u32, octaves: u32) -> DensityGrid {
    let mut rng = SplitMix::new(seed);
    let base = Vec3::new(0.5, 0.0, 0.5);
    let top = base + Vec3::new(rng.range(-0.04, 0.04), 0.5, rng.range(-0.04, 0.04));
    let mut wood = vec![Limb {
        a: base,
        b: top,
        ra: 0.06,
        rb: 0.03,
    }];
    let mut blobs = vec![(top + Vec3::Y * 0.1, 0.17)];
    let keep_inside = |c: Vec3, r: f32| {
        let lo = Vec3::splat(r + 0.04);
        let hi = Vec3::splat(0.96 - r);
        c.clamp(lo, hi)
    };
    for k in 0..branches {
        let azimuth = std::f32::consts::TAU * (k as f32 + rng.range(-0.25, 0.25)) / branches as f32;
        let elevation = rng.range(0.5, 0.95);
        let dir = Vec3::new(
            azimuth.cos() * elevation.cos(),
            elevation.sin(),
            azimuth.sin() * elevation.cos(),
        );
        let start = base.lerp(top, rng.range(0.55, 0.95));
        let r = rng.range(0.1, 0.15);
        let end = keep_inside(start + dir * rng.range(0.22, 0.32), r);
        wood.push(Limb {
            a: start,
            b: end,
            ra: 0.025,
            rb: 0.012,
        });
        // A twig leaves the branch two thirds along, bending upward.
        let fork = start.lerp(end, 0.65);
        let twig_dir =
            (dir + Vec3::new(rng.range(-0.5, 0.5), 0.6, rng.range(-0.5, 0.5))).normalize();
        let twig_r = rng.range(0.08, 0.12);
        let twig_end = keep_inside(fork + twig_dir * rng.range(0.1, 0.15), twig_r);
        wood.push(Limb {
            a: fork,
            b: twig_end,
            ra: 0.013,
            rb: 0.008,
        });
        blobs.push((keep_inside(end, r), r));
        blobs.push((twig_end, twig_r));
    }
    let noise = Perlin::new(seed.wrapping_add(3));
    let voxel = 1.0 / dims.max_element() as f32;
    let aspect = dims.as_vec3() / dims.max_element() as f32;
    DensityGrid::from_fn(dims, |p| {
        let bark = wood
            .iter()
            .map(|l| coverage(l.distance(p), voxel))
            .fold(0.0f32, f32::max);
        if bark >= 1.0 {
            return 1.0;
        }
        let field = blobs
            .iter()
            .map(|(c, r)| 1.0 - (p - *c).length() / r)
            .fold(f32::NEG_INFINITY, f32::max);
        let leaves = if field > -0.6 {
            let n = noise.fbm(p * aspect * 9.0, octaves);
            ((field + 0.6 * n) * 4.0).clamp(0.0, 1.0) * 0.5
        } else {
            0.0
        };
        bark.max(leaves)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clouds_are_deterministic_and_nonempty() {
        let spec = ProceduralSpec {
            kind: ProceduralKind::Clouds {
                seed: 7,
                ellipsoids: 8,
                octaves: 4,
                disturbance: 0.6,
            },
            resolution: (32, 16, 32),
        };
        let a = spec.generate();
        let b = spec.generate();
        assert_eq!(a, b);
        let (lo, hi) = a.value_range();
        assert_eq!(lo, 0.0);
        assert!(hi > 0.9);
    }

    #[test]
    fn sphere_volume_fraction() {
        let spec = ProceduralSpec {
            kind: ProceduralKind::Sphere {
                center: Vec3::splat(0.5),
                radius: 0.4,
            },
            resolution: (48, 48, 48),
        };
        let g = spec.generate();
        let sum: f32 = (0..g.data.len()).map(|i| g.data.value(i)).sum();
        let frac = sum / g.data.len() as f32;
        let expected = 4.0 / 3.0 * std::f32::consts::PI * 0.4f32.powi(3);
        assert!(
            (frac - expected).abs() / expected < 0.02,
            "{frac} vs {expected}"
        );
    }

    #[test]
    fn tree_has_wood_and_leaves_and_is_deterministic() {
        let spec = ProceduralSpec {
            kind: ProceduralKind::Tree {
                seed: 4,
                branches: 6,
                octaves: 4,
            },
            resolution: (40, 40, 40),
        };
        let g = spec.generate();
        assert_eq!(g, spec.generate());
        let values: Vec<f32> = (0..g.data.len()).map(|i| g.data.value(i)).collect();
        let wood = values.iter().filter(|&&v| v > 0.99).count();
        let leaves = values.iter().filter(|&&v| (v - 0.5).abs() < 1e-3).count();
        assert!(wood > 50 && leaves > wood, "wood {wood}, leaves {leaves}");
        // The trunk stands on the bottom face's centre; the corners are empty.
        let at = |x: u32, y: u32, z: u32| values[((z * 40 + y) * 40 + x) as usize];
        assert_eq!(at(20, 0, 20), 1.0);
        assert_eq!(at(0, 0, 0), 0.0);
        assert_eq!(at(39, 39, 39), 0.0);
    }
}
