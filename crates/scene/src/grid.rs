use glam::{UVec3, Vec3};
use rayon::prelude::*;

/// Voxels per brick edge in a [`BrickGrid`].
pub const BRICK_SIZE: u32 = 8;

/// Voxel values in their native type. Values are normalized to [0, 1] when sampled:
/// u8 and u16 by their type's range, f32 as stored.
#[derive(Clone, Debug, PartialEq)]
pub enum GridData {
    U8(Vec<u8>),
    U16(Vec<u16>),
    F32(Vec<f32>),
}

impl GridData {
    /// Number of voxels.
    pub fn len(&self) -> usize {
        match self {
            GridData::U8(v) => v.len(),
            GridData::U16(v) => v.len(),
            GridData::F32(v) => v.len(),
        }
    }

    /// Whether the grid holds no voxels.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Normalized value of voxel `i`.
    #[inline]
    pub fn value(&self, i: usize) -> f32 {
        match self {
            GridData::U8(v) => v[i] as f32 / 255.0,
            GridData::U16(v) => v[i] as f32 / 65535.0,
            GridData::F32(v) => v[i],
        }
    }

    /// Bytes per voxel.
    pub fn bytes_per_voxel(&self) -> usize {
        match self {
            GridData::U8(_) => 1,
            GridData::U16(_) => 2,
            GridData::F32(_) => 4,
        }
    }
}

/// A 3D grid of densities, x fastest, then y, then z.
#[derive(Clone, Debug, PartialEq)]
pub struct DensityGrid {
    pub dims: UVec3,
    pub data: GridData,
}

impl DensityGrid {
    /// A grid whose voxels are `f(x, y, z)` evaluated at voxel centres in [0,1]^3.
    pub fn from_fn(dims: UVec3, f: impl Fn(Vec3) -> f32 + Sync) -> Self {
        let (nx, ny, nz) = (dims.x as usize, dims.y as usize, dims.z as usize);
        let mut data = vec![0.0f32; nx * ny * nz];
        let progress = Progress::new(nz);
        data.par_chunks_mut(nx * ny)
            .enumerate()
            .for_each(|(z, plane)| {
                progress.plane_done();
                for y in 0..ny {
                    for x in 0..nx {
                        let p = Vec3::new(
                            (x as f32 + 0.5) / nx as f32,
                            (y as f32 + 0.5) / ny as f32,
                            (z as f32 + 0.5) / nz as f32,
                        );
                        plane[y * nx + x] = f(p);
                    }
                }
            });
        DensityGrid {
            dims,
            data: GridData::F32(data),
        }
    }

    /// Linear index of voxel (x, y, z).
    #[inline]
    pub fn index(&self, x: u32, y: u32, z: u32) -> usize {
        (x as usize) + self.dims.x as usize * ((y as usize) + self.dims.y as usize * z as usize)
    }

    /// Normalized value of voxel (x, y, z).
    #[inline]
    pub fn voxel(&self, x: u32, y: u32, z: u32) -> f32 {
        self.data.value(self.index(x, y, z))
    }

    /// Trilinear sample at normalized coordinates `uvw` in [0,1]^3, with voxel centres at
    /// (i + 0.5) / n and clamp-to-edge: the same rule as a GPU linear sampler.
    pub fn sample(&self, uvw: Vec3) -> f32 {
        let d = self.dims;
        let t = uvw * d.as_vec3() - Vec3::splat(0.5);
        let f = t.floor();
        let w = t - f;
        let max = d.as_ivec3() - 1;
        let i0 = f.as_ivec3().clamp(glam::IVec3::ZERO, max).as_uvec3();
        let i1 = (f.as_ivec3() + 1).clamp(glam::IVec3::ZERO, max).as_uvec3();
        let v = |x: u32, y: u32, z: u32| self.voxel(x, y, z);
        let c00 = v(i0.x, i0.y, i0.z) * (1.0 - w.x) + v(i1.x, i0.y, i0.z) * w.x;
        let c10 = v(i0.x, i1.y, i0.z) * (1.0 - w.x) + v(i1.x, i1.y, i0.z) * w.x;
        let c01 = v(i0.x, i0.y, i1.z) * (1.0 - w.x) + v(i1.x, i0.y, i1.z) * w.x;
        let c11 = v(i0.x, i1.y, i1.z) * (1.0 - w.x) + v(i1.x, i1.y, i1.z) * w.x;
        let c0 = c00 * (1.0 - w.y) + c10 * w.y;
        let c1 = c01 * (1.0 - w.y) + c11 * w.y;
        c0 * (1.0 - w.z) + c1 * w.z
    }

    /// Minimum and maximum normalized value over the whole grid.
    pub fn value_range(&self) -> (f32, f32) {
        (0..self.data.len())
            .into_par_iter()
            .fold(
                || (f32::INFINITY, f32::NEG_INFINITY),
                |(lo, hi), i| {
                    let v = self.data.value(i);
                    (lo.min(v), hi.max(v))
                },
            )
            .reduce(
                || (f32::INFINITY, f32::NEG_INFINITY),
                |a, b| (a.0.min(b.0), a.1.max(b.1)),
            )
    }
}

/// Coarse min/max of a grid per brick of [`BRICK_SIZE`]^3 voxels. Each brick's range
/// includes a one-voxel apron, so it bounds every trilinear sample whose footprint
/// touches the brick: empty-space skipping and majorants can rely on it.
#[derive(Clone, Debug)]
pub struct BrickGrid {
    /// Bricks along each axis.
    pub bricks: UVec3,
    /// (min, max) normalized value per brick, x fastest.
    pub ranges: Vec<(f32, f32)>,
    /// Grid dimensions the bricks cover.
    pub dims: UVec3,
}

impl BrickGrid {
    /// Build the brick grid of `grid`.
    pub fn new(grid: &DensityGrid) -> Self {
        let dims = grid.dims;
        let bricks = (dims + UVec3::splat(BRICK_SIZE - 1)) / BRICK_SIZE;
        let n = (bricks.x * bricks.y * bricks.z) as usize;
        let ranges: Vec<(f32, f32)> = (0..n)
            .into_par_iter()
            .map(|b| {
                let b = b as u32;
                let bx = b % bricks.x;
                let by = (b / bricks.x) % bricks.y;
                let bz = b / (bricks.x * bricks.y);
                let lo = (UVec3::new(bx, by, bz) * BRICK_SIZE).saturating_sub(UVec3::ONE);
                let hi = ((UVec3::new(bx, by, bz) + 1) * BRICK_SIZE + 1).min(dims);
                let mut r = (f32::INFINITY, f32::NEG_INFINITY);
                for z in lo.z..hi.z {
                    for y in lo.y..hi.y {
                        for x in lo.x..hi.x {
                            let v = grid.voxel(x, y, z);
                            r = (r.0.min(v), r.1.max(v));
                        }
                    }
                }
                r
            })
            .collect();
        BrickGrid {
            bricks,
            ranges,
            dims,
        }
    }

    /// Value range of brick (x, y, z).
    pub fn range(&self, x: u32, y: u32, z: u32) -> (f32, f32) {
        self.ranges[(x + self.bricks.x * (y + self.bricks.y * z)) as usize]
    }

    /// The brick index range (inclusive lo, exclusive hi) overlapping normalized box [a, b].
    pub fn bricks_in(&self, a: Vec3, b: Vec3) -> (UVec3, UVec3) {
        let scale = self.dims.as_vec3() / BRICK_SIZE as f32;
        let lo = (a.clamp(Vec3::ZERO, Vec3::ONE) * scale)
            .floor()
            .as_uvec3()
            .min(self.bricks - 1);
        let hi =
            ((b.clamp(Vec3::ZERO, Vec3::ONE) * scale).ceil().as_uvec3()).clamp(lo + 1, self.bricks);
        (lo, hi)
    }

    /// Normalized [0,1]^3 box of brick (x, y, z).
    pub fn brick_box(&self, x: u32, y: u32, z: u32) -> (Vec3, Vec3) {
        let d = self.dims.as_vec3();
        let lo = (UVec3::new(x, y, z) * BRICK_SIZE).as_vec3() / d;
        let hi = ((UVec3::new(x, y, z) + 1) * BRICK_SIZE)
            .min(self.dims)
            .as_vec3()
            / d;
        (lo, hi)
    }
}

/// Generation progress on stderr, shown once a grid has taken two seconds: a line updated in
/// place on a terminal, else a line per quarter.
struct Progress {
    planes: usize,
    done: std::sync::atomic::AtomicUsize,
    start: std::time::Instant,
    shown: std::sync::atomic::AtomicUsize,
    terminal: bool,
}

impl Progress {
    fn new(planes: usize) -> Progress {
        use std::io::IsTerminal;
        Progress {
            planes: planes.max(1),
            done: Default::default(),
            start: std::time::Instant::now(),
            shown: Default::default(),
            terminal: std::io::stderr().is_terminal(),
        }
    }

    fn plane_done(&self) {
        use std::sync::atomic::Ordering;
        let done = self.done.fetch_add(1, Ordering::Relaxed);
        if self.start.elapsed().as_secs_f32() < 2.0 {
            return;
        }
        let percent = done * 100 / self.planes;
        let step = if self.terminal { 1 } else { 25 };
        let mark = percent / step + 1;
        if self.shown.fetch_max(mark, Ordering::Relaxed) < mark {
            if self.terminal {
                eprint!("\rgenerating volume: {percent}% of {} planes", self.planes);
            } else {
                eprintln!("generating volume: {percent}% of {} planes", self.planes);
            }
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        if self.terminal && self.shown.load(std::sync::atomic::Ordering::Relaxed) > 0 {
            eprintln!(
                "\rgenerating volume: done in {:.1} s",
                self.start.elapsed().as_secs_f32()
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trilinear_matches_voxel_centres_and_clamps() {
        let g = DensityGrid {
            dims: UVec3::new(2, 1, 1),
            data: GridData::F32(vec![0.0, 1.0]),
        };
        assert_eq!(g.sample(Vec3::new(0.25, 0.5, 0.5)), 0.0);
        assert_eq!(g.sample(Vec3::new(0.75, 0.5, 0.5)), 1.0);
        assert!((g.sample(Vec3::new(0.5, 0.5, 0.5)) - 0.5).abs() < 1e-6);
        assert_eq!(g.sample(Vec3::new(0.0, 0.5, 0.5)), 0.0);
        assert_eq!(g.sample(Vec3::new(1.0, 0.5, 0.5)), 1.0);
    }

    #[test]
    fn bricks_bound_samples() {
        let g = DensityGrid::from_fn(UVec3::new(20, 9, 5), |p| (p.x * 7.0).sin().abs() * p.y);
        let b = BrickGrid::new(&g);
        for i in 0..200 {
            let p = Vec3::new(
                (i as f32 * 0.37) % 1.0,
                (i as f32 * 0.61) % 1.0,
                (i as f32 * 0.13) % 1.0,
            );
            let v = g.sample(p);
            let (lo, hi) = b.bricks_in(p, p);
            let r = b.range(lo.x, lo.y, lo.z);
            assert!(
                v >= r.0 - 1e-6 && v <= r.1 + 1e-6,
                "{p}: {v} outside {r:?} ({hi})"
            );
        }
    }
}
