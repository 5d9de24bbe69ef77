//! Volumes stored in bricks: a sparse atlas for grids past the adapter's 3D texture limit.
//!
//! A bricked grid is cut into cubes of `brick` voxels a side. A brick whose voxels, and the
//! one-voxel apron on its upper sides (the first voxel of the next brick), all hold one value
//! is not stored: its table entry holds the value. Every other brick is copied, apron
//! included, into a slot of one 3D texture, the atlas, laid out so that no side passes the
//! limit. `sample_bricked` in shaders/kit/frame.wgsl finds a sample's brick in the table
//! and filters inside its slot; the apron makes the trilinear filter across a brick face
//! read the same voxels as the dense texture's, so the two agree up to the sampler's
//! rounding (`tests/integration/bricks.rs`).
//!
//! Why one atlas read through a table, and not one texture per brick drawn brick by brick:
//! every pass that reads the medium (eye, light, scattering, soft shadows, surface bounce)
//! samples it through `sample_volume`, so the table lookup there serves all of them, one draw
//! per slice as before, and the memory a grid needs falls with its empty (or uniform) bricks.

use thiserror::Error;

/// The brick side the renderer uses when a grid must be bricked and no size was asked for.
pub const DEFAULT_BRICK: u32 = 32;

/// A table entry of a brick that is not stored: the first word, the second being the bits
/// of its value.
pub const UNIFORM_BRICK: u32 = u32::MAX;

/// Which grids the renderer stores in bricks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Bricking {
    /// Only grids past the adapter's 3D texture limit, in bricks of [`DEFAULT_BRICK`].
    #[default]
    Auto,
    /// Every grid, in bricks of this many voxels a side (`render --volume-bricks N`).
    Always(u32),
}

/// Where a grid's bricks went.
#[derive(Clone, Debug, PartialEq)]
pub struct BrickLayout {
    /// Voxels of the grid per axis.
    pub dims: [u32; 3],
    /// Voxels a brick has per axis: the side asked for, or the grid's size along an axis
    /// shorter than that (its slot has one more: the apron).
    pub brick: [u32; 3],
    /// Bricks per axis.
    pub bricks: [u32; 3],
    /// Slots of the atlas per axis.
    pub slots: [u32; 3],
    /// One entry per brick, x fastest: its slot's coordinates `[x | y << 16, z]` for a stored
    /// brick (no division finds them on the GPU), or `[UNIFORM_BRICK, value.to_bits()]`.
    pub table: Vec<[u32; 2]>,
    /// How many bricks are stored.
    pub stored: u32,
}

impl BrickLayout {
    /// The atlas texture's size in voxels.
    pub fn atlas_dims(&self) -> [u32; 3] {
        std::array::from_fn(|a| self.slots[a] * (self.brick[a] + 1))
    }

    /// Bricks in all.
    pub fn count(&self) -> usize {
        self.table.len()
    }
}

/// A grid that cannot be bricked within the adapter's limit.
#[derive(Debug, Error, PartialEq)]
pub enum BrickError {
    #[error("a brick of {brick} voxels (plus its apron) does not fit the 3D texture limit of {limit}; use bricks of at most {} voxels", limit.saturating_sub(1))]
    BrickTooLarge { brick: u32, limit: u32 },
    #[error("a brick side of {brick} voxels is too small; use at least 2")]
    BrickTooSmall { brick: u32 },
    #[error(
        "{stored} of its {total} bricks of {brick} voxels hold more than one value, more than the \
         {capacity} slots one atlas within the 3D texture limit of {limit} holds; downsample the grid"
    )]
    AtlasFull {
        stored: u32,
        total: usize,
        brick: u32,
        capacity: u64,
        limit: u32,
    },
}

/// Bricks `data` (a grid of `dims` voxels, x fastest) into bricks of `brick` voxels a side (or
/// the grid's size, along a shorter axis) in an atlas whose sides stay within `limit`. `value` is what the sampler returns for a texel (a u8 texel's value over 255, say),
/// stored in the table for uniform bricks. Returns the layout and the atlas's texels.
pub fn brick<T: Copy + PartialEq + Default>(
    data: &[T],
    dims: [u32; 3],
    brick: u32,
    limit: u32,
    value: impl Fn(T) -> f32,
) -> Result<(BrickLayout, Vec<T>), BrickError> {
    if brick < 2 {
        return Err(BrickError::BrickTooSmall { brick });
    }
    let size = dims.map(|d| brick.min(d.max(1)));
    let span = size.map(|b| b + 1);
    if span.iter().any(|&s| s > limit) {
        return Err(BrickError::BrickTooLarge { brick, limit });
    }
    debug_assert_eq!(
        data.len() as u64,
        dims.iter().map(|&d| d as u64).product::<u64>()
    );
    let bricks: [u32; 3] = std::array::from_fn(|a| dims[a].div_ceil(size[a]).max(1));
    let [dx, dy, _] = dims.map(|d| d as usize);
    let at = |x: u32, y: u32, z: u32| -> T {
        // Clamped to the grid, as the dense texture's ClampToEdge sampler reads it.
        let x = x.min(dims[0] - 1) as usize;
        let y = y.min(dims[1] - 1) as usize;
        let z = z.min(dims[2] - 1) as usize;
        data[x + dx * (y + dy * z)]
    };
    // The voxels a brick's slot holds: one more than the brick per axis, from its origin.
    let voxels = move |b: [u32; 3]| {
        let o = [b[0] * size[0], b[1] * size[1], b[2] * size[2]];
        (0..span[2]).flat_map(move |k| {
            (0..span[1])
                .flat_map(move |j| (0..span[0]).map(move |i| (o[0] + i, o[1] + j, o[2] + k)))
        })
    };
    let total = bricks.iter().map(|&n| n as usize).product::<usize>();
    let mut table = Vec::with_capacity(total);
    let mut stored_bricks = Vec::new();
    for bz in 0..bricks[2] {
        for by in 0..bricks[1] {
            for bx in 0..bricks[0] {
                let b = [bx, by, bz];
                let first = at(b[0] * size[0], b[1] * size[1], b[2] * size[2]);
                if voxels(b).all(|(x, y, z)| at(x, y, z) == first) {
                    table.push([UNIFORM_BRICK, value(first).to_bits()]);
                } else {
                    table.push([stored_bricks.len() as u32, 0]);
                    stored_bricks.push(b);
                }
            }
        }
    }
    let stored = stored_bricks.len() as u32;
    let per_axis = span.map(|s| limit / s);
    let capacity = per_axis.iter().map(|&n| n as u64).product::<u64>();
    if stored as u64 > capacity {
        return Err(BrickError::AtlasFull {
            stored,
            total,
            brick,
            capacity,
            limit,
        });
    }
    let [sx, sy, sz] = slot_grid(stored.max(1), per_axis);
    // Slots per axis are at most limit / 2, so a slot's x and y pack into 16 bits each.
    let slot_of = |s: u32| [s % sx, s / sx % sy, s / (sx * sy)];
    for entry in &mut table {
        if entry[0] != UNIFORM_BRICK {
            let [x, y, z] = slot_of(entry[0]);
            *entry = [x | y << 16, z];
        }
    }
    let layout = BrickLayout {
        dims,
        brick: size,
        bricks,
        slots: [sx, sy, sz],
        table,
        stored,
    };
    let [ax, ay, az] = layout.atlas_dims().map(|d| d as usize);
    let mut atlas = vec![T::default(); ax * ay * az];
    for (slot, &b) in stored_bricks.iter().enumerate() {
        let s = slot_of(slot as u32);
        let origin: [usize; 3] = std::array::from_fn(|a| (s[a] * span[a]) as usize);
        for (n, (x, y, z)) in voxels(b).enumerate() {
            let n = n as u32;
            let (i, j, k) = (n % span[0], n / span[0] % span[1], n / (span[0] * span[1]));
            let index = origin[0]
                + i as usize
                + ax * (origin[1] + j as usize + ay * (origin[2] + k as usize));
            atlas[index] = at(x, y, z);
        }
    }
    Ok((layout, atlas))
}

/// The fewest slots, `x * y * z` within `caps` per axis, that hold `n` bricks (of the layouts
/// with that many, the one with the shortest longest side): the atlas wastes only the slots
/// its last row leaves empty. At least one slot, so the texture is never empty.
fn slot_grid(n: u32, caps: [u32; 3]) -> [u32; 3] {
    let mut best: Option<(u64, u32, [u32; 3])> = None;
    for sx in 1..=caps[0].min(n) {
        for sy in 1..=caps[1].min(n.div_ceil(sx)) {
            let sz = n.div_ceil(sx * sy);
            if sz > caps[2] {
                continue;
            }
            let key = (sx as u64 * sy as u64 * sz as u64, sx.max(sy).max(sz));
            if best.is_none_or(|(slots, side, _)| key < (slots, side)) {
                best = Some((key.0, key.1, [sx, sy, sz]));
            }
        }
    }
    // `brick` checked that n fits the caps' product, so some layout holds it.
    best.map_or([1, 1, 1], |b| b.2)
}

/// The trilinear sample of a bricked grid at texture coordinate `uvw`, as `sample_bricked`
/// computes it on the GPU, with `atlas_at` reading one atlas texel's value: for tests of the
/// layout against the dense grid's own trilinear sample.
pub fn sample(layout: &BrickLayout, atlas_at: impl Fn([u32; 3]) -> f32, uvw: [f32; 3]) -> f32 {
    let b = layout.brick.map(|b| b as f32);
    let q: [f32; 3] = std::array::from_fn(|a| {
        (uvw[a] * layout.dims[a] as f32 - 0.5).clamp(0.0, (layout.dims[a] - 1) as f32)
    });
    let cell: [u32; 3] = std::array::from_fn(|a| ((q[a] / b[a]) as u32).min(layout.bricks[a] - 1));
    let index = cell[0] + layout.bricks[0] * (cell[1] + layout.bricks[1] * cell[2]);
    let entry = layout.table[index as usize];
    if entry[0] == UNIFORM_BRICK {
        return f32::from_bits(entry[1]);
    }
    let slot = [entry[0] & 0xffff, entry[0] >> 16, entry[1]];
    let p: [f32; 3] = std::array::from_fn(|a| {
        (slot[a] * (layout.brick[a] + 1)) as f32 + q[a] - cell[a] as f32 * b[a]
    });
    trilinear(p, atlas_at)
}

/// The trilinear filter at voxel-space position `p` (voxel centres at integers), reading
/// voxels with `at`; corners of zero weight are not read.
fn trilinear(p: [f32; 3], at: impl Fn([u32; 3]) -> f32) -> f32 {
    let i0 = p.map(|v| v.floor() as u32);
    let f: [f32; 3] = std::array::from_fn(|a| p[a] - i0[a] as f32);
    let mut sum = 0.0;
    for corner in 0..8u32 {
        let o = [corner & 1, corner >> 1 & 1, corner >> 2 & 1];
        let w: f32 = (0..3)
            .map(|a| if o[a] == 1 { f[a] } else { 1.0 - f[a] })
            .product();
        if w > 0.0 {
            sum += w * at(std::array::from_fn(|a| i0[a] + o[a]));
        }
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Trilinear sample of the dense grid with clamping at its edges (the ClampToEdge
    /// sampler).
    fn dense(data: &[f32], dims: [u32; 3], uvw: [f32; 3]) -> f32 {
        let q: [f32; 3] = std::array::from_fn(|a| {
            (uvw[a] * dims[a] as f32 - 0.5).clamp(0.0, (dims[a] - 1) as f32)
        });
        trilinear(q, |i| {
            let i: [usize; 3] = std::array::from_fn(|a| i[a].min(dims[a] - 1) as usize);
            data[i[0] + dims[0] as usize * (i[1] + dims[1] as usize * i[2])]
        })
    }

    /// A grid with empty space, a uniform block and varying voxels, sizes not a multiple of
    /// the brick.
    fn grid(dims: [u32; 3]) -> Vec<f32> {
        let mut v = Vec::new();
        for z in 0..dims[2] {
            for y in 0..dims[1] {
                for x in 0..dims[0] {
                    let r = ((x as f32 - 13.0).powi(2) + (y as f32 - 9.0).powi(2)).sqrt();
                    v.push(if x >= 30 {
                        0.75
                    } else if r < 7.0 {
                        (x * 7 + y * 3 + z * 11) as f32 % 5.0 / 5.0
                    } else {
                        0.0
                    });
                }
            }
        }
        v
    }

    #[test]
    fn bricked_samples_equal_the_dense_grid_everywhere() {
        let dims = [37, 21, 11];
        let data = grid(dims);
        let (layout, atlas) = brick(&data, dims, 8, 2048, |v| v).unwrap();
        assert_eq!(layout.bricks, [5, 3, 2]);
        assert_eq!(layout.brick, [8, 8, 8]);
        assert!(layout.stored > 0 && (layout.stored as usize) < layout.count());
        let [ax, ay, _] = layout.atlas_dims();
        let atlas_at = |i: [u32; 3]| atlas[(i[0] + ax * (i[1] + ay * i[2])) as usize];
        let mut worst = 0.0f32;
        // A lattice off the voxel centres, through brick faces and past the grid's edges.
        for k in 0..29 {
            for j in 0..53 {
                for i in 0..97 {
                    let uvw = [
                        -0.02 + i as f32 / 93.0,
                        -0.02 + j as f32 / 50.0,
                        -0.03 + k as f32 / 26.0,
                    ];
                    let d = dense(&data, dims, uvw);
                    let b = sample(&layout, atlas_at, uvw);
                    worst = worst.max((d - b).abs());
                }
            }
        }
        assert!(worst < 1e-5, "bricked against dense: {worst}");
    }

    #[test]
    fn uniform_bricks_are_not_stored_and_keep_their_value() {
        let dims = [64, 8, 8];
        let data: Vec<u8> = (0..64 * 8 * 8)
            .map(|i| if i % 64 < 32 { 0 } else { 200 })
            .collect();
        let (layout, atlas) = brick(&data, dims, 8, 2048, |v| v as f32 / 255.0).unwrap();
        // The bricks at x 24..32 end on an apron at x = 32 (200): stored. The rest are
        // uniform.
        assert_eq!(layout.count(), 8);
        assert_eq!(layout.stored, 1);
        assert_eq!(atlas.len(), 9 * 9 * 9);
        assert_eq!(layout.table[0], [UNIFORM_BRICK, 0f32.to_bits()]);
        assert_eq!(layout.table[3], [0, 0], "the first slot");
        assert_eq!(
            layout.table[7],
            [UNIFORM_BRICK, (200.0f32 / 255.0).to_bits()]
        );
    }

    #[test]
    fn an_axis_shorter_than_a_brick_is_one_brick_of_its_size() {
        let dims = [100, 3, 1];
        let data: Vec<f32> = (0..300).map(|i| (i % 100) as f32 * 0.01).collect();
        let (layout, atlas) = brick(&data, dims, 32, 2048, |v| v).unwrap();
        assert_eq!(layout.brick, [32, 3, 1]);
        assert_eq!(layout.bricks, [4, 1, 1]);
        assert_eq!(layout.slots.iter().product::<u32>(), 4);
        let [ax, ay, _] = layout.atlas_dims();
        let atlas_at = |i: [u32; 3]| atlas[(i[0] + ax * (i[1] + ay * i[2])) as usize];
        for i in 0..203 {
            let uvw = [i as f32 / 200.0, 0.37, 0.5];
            let (d, b) = (dense(&data, dims, uvw), sample(&layout, atlas_at, uvw));
            assert!((d - b).abs() < 1e-5, "at {uvw:?}: {b} against {d}");
        }
    }

    #[test]
    fn slots_are_as_few_as_the_caps_allow() {
        // 130 = 10 x 13: no slot wasted, no side longer than 13.
        assert_eq!(slot_grid(130, [124, 455, 455]), [1, 10, 13]);
        assert_eq!(slot_grid(1, [9, 9, 9]), [1, 1, 1]);
        assert_eq!(slot_grid(1000, [10, 10, 10]), [10, 10, 10]);
        // 7 bricks: 7 slots in a row where a row of 7 fits, else 2 x 2 x 2.
        assert_eq!(slot_grid(7, [2, 2, 9]), [1, 1, 7]);
        assert_eq!(slot_grid(7, [2, 2, 2]), [2, 2, 2]);
    }

    #[test]
    fn the_atlas_stays_within_the_limit_and_a_full_one_is_refused() {
        let dims = [40, 40, 40];
        let data: Vec<f32> = (0..40 * 40 * 40).map(|i| (i % 7) as f32).collect();
        // 1000 bricks of 4 voxels, every one stored; slots of 5 voxels, 10 a side in 50.
        let (layout, _) = brick(&data, dims, 4, 50, |v| v).unwrap();
        assert_eq!(layout.stored, 1000);
        assert_eq!(layout.atlas_dims(), [50, 50, 50]);
        let e = brick(&data, dims, 4, 49, |v| v).unwrap_err();
        assert!(
            matches!(
                e,
                BrickError::AtlasFull {
                    stored: 1000,
                    capacity: 729,
                    ..
                }
            ),
            "{e}"
        );
        assert!(matches!(
            brick(&data, dims, 16, 16, |v| v),
            Err(BrickError::BrickTooLarge { .. })
        ));
    }
}
