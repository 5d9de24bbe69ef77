//! OpenVDB files (`.vdb`), read with the `vdb-rs` crate: a float grid (the one the scene's
//! `grid` names, else `density`, else the file's only float grid) made dense over its active voxels' bounding box,
//! leaf voxels and constant tiles alike, then normalized like any float volume file.
//!
//! vdb-rs panics on some input it does not support (other transform maps, old file
//! versions, a tree that names a missing child). Each read runs under `catch_unwind`, with
//! the panic message kept from stderr and turned into this file's error. The whole file must
//! fit the memory budget, and so must the dense grid, before either is allocated.

use super::{Data, Encoding, Endian, Field, Header, Normalize, ScalarType, finish};
use crate::error::SceneError;
use glam::{DVec3, I64Vec3, IVec3, UVec3};
use std::cell::Cell;
use std::io::Cursor;
use std::path::Path;
use std::sync::Once;

thread_local! {
    /// Set while this thread parses a VDB file: its panics are errors, not crashes.
    static PARSING: Cell<bool> = const { Cell::new(false) };
}

/// Keeps panics raised inside a VDB parse off stderr (they come back as errors); every other
/// panic goes to the hook that was installed before.
fn quiet_parse_panics() {
    static HOOK: Once = Once::new();
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !PARSING.with(Cell::get) {
                previous(info);
            }
        }));
    });
}

/// Runs `f` (a vdb-rs call) with its panics caught as `Err(message)`.
fn guarded<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    quiet_parse_panics();
    PARSING.with(|p| p.set(true));
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    PARSING.with(|p| p.set(false));
    r.map_err(|e| {
        e.downcast_ref::<String>()
            .cloned()
            .or_else(|| e.downcast_ref::<&str>().map(|s| (*s).to_owned()))
            .unwrap_or_else(|| "an unsupported structure".into())
    })
}

fn err(path: &Path, field: &str, message: impl Into<String>) -> SceneError {
    SceneError::volume_file(path, None, field, message)
}

/// Reads `path` as an OpenVDB file.
pub(crate) fn read(
    path: &Path,
    normalize: Option<Normalize>,
    grid: Option<&str>,
    referrer: &str,
) -> Result<super::LoadedVolume, SceneError> {
    let io = |source| SceneError::Io {
        file: referrer.to_string(),
        path: path.to_path_buf(),
        source,
    };
    let len = std::fs::metadata(path).map_err(io)?.len();
    // The file's bytes and the tree vdb-rs decodes from them (at most a few times larger
    // than a compressed file; checked again against the dense grid below).
    lightprop_io::check_budget(len.saturating_mul(4), &format!("{}, which", path.display()))
        .map_err(|m| err(path, "path", m))?;
    let bytes = std::fs::read(path).map_err(io)?;
    let unsupported = |what: &str, m: String| {
        err(
            path,
            "path",
            format!(
                "{what}: {m} (lightprop reads OpenVDB files of version 222 and later with \
                 float grids and linear transforms; re-save it with OpenVDB 10 or later)"
            ),
        )
    };
    // A size field that claims more than the file holds (crates/vdb-rs's checks) is damage,
    // not an unsupported feature: no advice to re-save it with a newer OpenVDB.
    let parse_error = |what: &str, e: vdb_rs::ParseError| match e {
        vdb_rs::ParseError::SizeBeyondFile { .. }
        | vdb_rs::ParseError::SizeMismatch { .. }
        | vdb_rs::ParseError::InvalidBloscData => err(
            path,
            "path",
            format!("{what}: {e}; it may be cut short or corrupted: write or copy it again"),
        ),
        // OpenVDB writes a node's metadata byte as 0 to 6 in every version that has one.
        vdb_rs::ParseError::InvalidNodeMetadata(v) => err(
            path,
            "path",
            format!(
                "{what}: a node's metadata byte is {v}, where OpenVDB writes 0 to 6: the file is \
                 damaged; it may be cut short or corrupted: write or copy it again"
            ),
        ),
        vdb_rs::ParseError::IoError(io) => err(
            path,
            "path",
            format!(
                "{what}: its structure runs past the file's end or breaks off ({io}); it may be \
                 cut short or corrupted: write or copy it again"
            ),
        ),
        e => unsupported(what, e.to_string()),
    };
    let mut reader = guarded(|| vdb_rs::VdbReader::new(Cursor::new(bytes.as_slice())))
        .map_err(|m| unsupported("not a readable OpenVDB file", m))?
        .map_err(|e| parse_error("not a readable OpenVDB file", e))?;
    let mut floats: Vec<(String, String)> = reader
        .grid_descriptors
        .values()
        .map(|d| (d.name.clone(), d.grid_type.clone()))
        .collect();
    floats.sort();
    let all: Vec<String> = floats.iter().map(|(n, t)| format!("`{n}` ({t})")).collect();
    floats.retain(|(_, t)| t.starts_with("Tree_float_5_4_3"));
    let chosen = match grid {
        Some(g) => Some(floats.iter().find(|(n, _)| n == g).ok_or_else(|| {
            err(
                path,
                "grid",
                format!(
                    "the file has no float grid named `{g}`; it has {}",
                    if all.is_empty() {
                        "no grid".to_owned()
                    } else {
                        all.join(", ")
                    }
                ),
            )
        })?),
        None => floats.iter().find(|(n, _)| n == "density"),
    };
    let name = match chosen {
        Some((n, _)) => n.clone(),
        None if floats.len() == 1 => floats[0].0.clone(),
        None => {
            return Err(err(
                path,
                "path",
                if floats.is_empty() {
                    format!(
                        "the file has no float grid to read as density (it has {}); write the \
                         density as a float grid",
                        if all.is_empty() {
                            "no grid".to_owned()
                        } else {
                            all.join(", ")
                        }
                    )
                } else {
                    format!(
                        "the file has {} float grids and none is named `density` ({}); pick \
                         one with the volume's `grid` field, e.g. `File(path: \"{}\", grid: \
                         \"{}\")`",
                        floats.len(),
                        all.join(", "),
                        path.file_name()
                            .map_or(String::new(), |n| n.to_string_lossy().into()),
                        floats[0].0
                    )
                },
            ));
        }
    };
    let grid = guarded(|| reader.read_grid::<f32>(&name))
        .map_err(|m| unsupported(&format!("grid `{name}`"), m))?
        .map_err(|e| parse_error(&format!("grid `{name}`"), e))?;
    // Leaf voxels and tiles, with the size of each in voxels.
    let mut cells: Vec<(IVec3, i32, f32)> = guarded(|| {
        grid.iter()
            .map(|(p, v, level)| {
                let p = p.round();
                (
                    IVec3::new(p.x as i32, p.y as i32, p.z as i32),
                    level.scale() as i32,
                    v,
                )
            })
            .collect()
    })
    .map_err(|m| unsupported(&format!("grid `{name}`"), m))?;
    // Active root tiles are blocks of 4096^3 voxels: they count in the grid's extent (and
    // so meet the memory budget) rather than being left out of the image.
    cells.extend(
        grid.tree
            .root_tiles
            .iter()
            .filter(|t| t.2)
            .map(|&(o, v, _)| (IVec3::new(o.x, o.y, o.z), 4096, v)),
    );
    let count = cells.len();
    if cells.is_empty() {
        return Err(err(
            path,
            "path",
            format!("grid `{name}` has no active voxel: there is nothing to render"),
        ));
    }
    // In i64: a damaged node origin near i32's ends must not wrap the box.
    let lo = cells
        .iter()
        .fold(I64Vec3::MAX, |m, c| m.min(c.0.as_i64vec3()));
    let hi = cells.iter().fold(I64Vec3::MIN, |m, c| {
        m.max(c.0.as_i64vec3() + I64Vec3::splat(i64::from(c.1) - 1))
    });
    let extent = hi - lo + 1;
    let voxels = (extent.x as u64)
        .saturating_mul(extent.y as u64)
        .saturating_mul(extent.z as u64);
    let what = format!(
        "grid `{name}`'s active voxels span {} x {} x {} voxels (from {lo} to {hi}), which",
        extent.x, extent.y, extent.z
    );
    // The dense values, their bytes and the stored grid are alive together.
    lightprop_io::check_budget(voxels.saturating_mul(12), &what)
        .map_err(|m| err(path, "path", m))?;
    if extent.max_element() > i64::from(u32::MAX) {
        return Err(err(path, "path", format!("{what} is too large")));
    }
    let dims = UVec3::new(extent.x as u32, extent.y as u32, extent.z as u32);
    // Every voxel of the active box holds what the tree stores for it, active or not
    // (OpenVDB's getValue, as its copyToDense gives): a leaf's voxel, a tile's value, else
    // the grid's background.
    let background = grid.tree.background;
    let mut dense = vec![background; voxels as usize];
    let index = |p: I64Vec3| {
        let q = p - lo;
        (q.x as usize) + dims.x as usize * (q.y as usize + dims.y as usize * q.z as usize)
    };
    // One box of `size` voxels from `p`, clipped to the active box (which inactive values do
    // not widen; active cells lie inside it).
    let mut fill = |p: I64Vec3, size: i64, v: f32| {
        let (a, b) = (p.max(lo), (p + I64Vec3::splat(size - 1)).min(hi));
        if a.cmpgt(b).any() {
            return;
        }
        for z in a.z..=b.z {
            for y in a.y..=b.y {
                let row = index(I64Vec3::new(a.x, y, z));
                dense[row..=row + (b.x - a.x) as usize].fill(v);
            }
        }
    };
    for_each_inactive_value(&grid.tree, &mut fill);
    for (p, size, v) in cells {
        fill(p.as_i64vec3(), i64::from(size), v);
    }
    let (spacing, translation) = match &grid.transform {
        vdb_rs::Map::UniformScaleMap { voxel_size, .. } => (*voxel_size, [0.0; 3]),
        vdb_rs::Map::ScaleTranslateMap {
            voxel_size,
            translation,
            ..
        } => (*voxel_size, translation.to_array()),
    };
    let spacing = DVec3::from_array(spacing.to_array());
    let origin = DVec3::from_array(translation) + lo.as_dvec3() * spacing;
    let mut bytes = Vec::with_capacity(dense.len() * 4);
    for v in dense {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    let field = |n: &str| Field::new(n, None);
    let header = Header {
        path: path.to_path_buf(),
        referrer: referrer.to_string(),
        dims,
        scalar: ScalarType::F32,
        endian: Endian::Little,
        spacing,
        origin,
        encoding: Encoding::Raw,
        skip_decoded: false,
        pieces: Vec::new(),
        sizes_field: field(&format!("grid `{name}`")),
        type_field: field("grid type"),
        encoding_field: field("compression"),
        skip_field: field("path"),
        origin_field: field("transform"),
        spacing_field: field("transform (voxel size)"),
        directions: None,
    };
    if !(spacing.is_finite() && spacing.min_element() > 0.0) {
        return Err(err(
            path,
            "transform",
            format!(
                "voxel size ({}, {}, {}): each must be finite and positive (a mirrored or \
                 degenerate transform is not supported)",
                spacing.x, spacing.y, spacing.z
            ),
        ));
    }
    header.check_declared()?;
    let mut volume = finish::<f32>(&header, Data::Bytes(bytes), normalize)?;
    let mut note = format!("OpenVDB grid `{name}`, {count} leaf voxels and tiles");
    if background != 0.0 {
        note.push_str(&format!(
            ", background {background} (its inactive voxels hold it)"
        ));
    }
    volume.note = Some(match volume.note {
        Some(n) => format!("{note}; {n}"),
        None => note,
    });
    Ok(volume)
}

/// Calls `f` with each of the tree's inactive tiles and leaf voxels that hold a value other
/// than the background: origin, size in voxels, value. Files before format 222 store internal
/// nodes' tile values for their tiles only; those are left out (their inactive tiles read as
/// the background).
fn for_each_inactive_value(tree: &vdb_rs::Tree<f32>, f: &mut impl FnMut(I64Vec3, i64, f32)) {
    use vdb_rs::{Index, Node};
    let bg = tree.background;
    // vdb-rs has its own glam: coordinates cross by component.
    let at = |c: vdb_rs::GlobalCoord| I64Vec3::new(c.0.x.into(), c.0.y.into(), c.0.z.into());
    for &(o, v, active) in &tree.root_tiles {
        if !active && v != bg {
            f(I64Vec3::new(o.x.into(), o.y.into(), o.z.into()), 4096, v);
        }
    }
    for n5 in &tree.root_nodes {
        if n5.data.len() == 1 << 15 {
            for i in n5.child_mask.iter_zeros().filter(|&i| !n5.value_mask[i]) {
                if n5.data[i] != bg {
                    f(
                        at(n5.offset_to_global_coord(Index(i as u32))),
                        128,
                        n5.data[i],
                    );
                }
            }
        }
        for n4 in n5.nodes.values() {
            if n4.data.len() == 1 << 12 {
                for i in n4.child_mask.iter_zeros().filter(|&i| !n4.value_mask[i]) {
                    if n4.data[i] != bg {
                        f(
                            at(n4.offset_to_global_coord(Index(i as u32))),
                            8,
                            n4.data[i],
                        );
                    }
                }
            }
            for n3 in n4.nodes.values().filter(|n| n.buffer.len() == 512) {
                for i in n3.value_mask.iter_zeros().filter(|&i| n3.buffer[i] != bg) {
                    f(
                        at(n3.offset_to_global_coord(Index(i as u32))),
                        1,
                        n3.buffer[i],
                    );
                }
            }
        }
    }
}
