//! OpenVDB files: a float grid of leaf voxels and a constant tile, read dense over its active
//! box, must hold exactly the values and world box OpenVDB itself reports (the dense copy and
//! origin `tests/data/vdb/make_vdb.py` wrote with OpenVDB 10); half floats read as the same
//! grid to half precision; every file that cannot be read says why, names the file and never panics.
use glam::{UVec3, Vec3};
use lightprop_scene::{
    GridData, Normalize, RawLayout, ScalarType, read_raw_volume, read_volume_file,
};
use std::path::{Path, PathBuf};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data/vdb")
        .join(name)
}

/// The dense copy's dims and first voxel centre, from cloud.txt.
fn dense_layout() -> (UVec3, Vec3) {
    let text = std::fs::read_to_string(data("cloud.txt")).unwrap();
    let mut dims = UVec3::ZERO;
    let mut origin = Vec3::ZERO;
    for line in text.lines() {
        let parts: Vec<&str> = line.split_whitespace().collect();
        match parts[0] {
            "dims" => {
                dims = UVec3::new(
                    parts[1].parse().unwrap(),
                    parts[2].parse().unwrap(),
                    parts[3].parse().unwrap(),
                )
            }
            "origin" => {
                origin = Vec3::new(
                    parts[1].parse().unwrap(),
                    parts[2].parse().unwrap(),
                    parts[3].parse().unwrap(),
                )
            }
            _ => {}
        }
    }
    (dims, origin)
}

fn floats(g: &GridData) -> &[f32] {
    match g {
        GridData::F32(v) => v,
        other => panic!("expected f32 data, got {other:?}"),
    }
}

#[test]
fn a_vdb_grid_reads_as_the_dense_values_openvdb_gives() {
    let v = read_volume_file(&data("cloud.vdb"), Some(Normalize::TypeRange)).unwrap();
    let (dims, origin) = dense_layout();
    let dense = read_raw_volume(
        &data("cloud.raw"),
        &RawLayout {
            dims,
            scalar: ScalarType::F32,
            endian: lightprop_scene::Endian::Little,
            spacing: Vec3::splat(0.05),
            origin,
            header_bytes: 0,
        },
        Some(Normalize::TypeRange),
    )
    .unwrap();
    assert_eq!(v.grid.dims, dims);
    assert_eq!(floats(&v.grid.data), floats(&dense.grid.data));
    // The tile's constant block and the ball's leaf voxels are both there.
    let values = floats(&v.grid.data);
    assert_eq!(values.iter().filter(|x| **x == 0.5).count(), 512);
    assert!(values.iter().any(|x| *x > 0.9));
    assert!((v.spacing - Vec3::splat(0.05)).abs().max_element() < 1e-6);
    assert!(
        (v.origin - origin).abs().max_element() < 1e-5,
        "{} vs {origin}",
        v.origin
    );
    let b = v.bounds(1.0);
    assert!((b.min - (origin - 0.025)).abs().max_element() < 1e-5);
    assert!(
        v.note.as_deref().unwrap().contains("`density`"),
        "{:?}",
        v.note
    );
}

/// The same grid written with zip (zlib) and with no compression (recompress_vdb.py rewrites
/// cloud.vdb's blosc blocks; OpenVDB 10 reads both back as the same grid): both read as the
/// blosc file does, value for value, on the same dims and world box. The zip file holds
/// blocks zlib shrank and blocks stored raw (a negative byte count), as OpenVDB writes them.
#[test]
fn zip_and_uncompressed_grids_read_as_the_blosc_grid() {
    let blosc = read_volume_file(&data("cloud.vdb"), Some(Normalize::TypeRange)).unwrap();
    for file in ["cloud_zip.vdb", "cloud_none.vdb"] {
        let v = read_volume_file(&data(file), Some(Normalize::TypeRange))
            .unwrap_or_else(|e| panic!("{file}: {e}"));
        assert_eq!(v.grid.dims, blosc.grid.dims, "{file}");
        assert_eq!(v.origin, blosc.origin, "{file}");
        assert_eq!(v.spacing, blosc.spacing, "{file}");
        assert_eq!(floats(&v.grid.data), floats(&blosc.grid.data), "{file}");
    }
}

/// A grid saved as half floats (`saveFloatAsHalf`, Houdini's 16-bit VDB output) reads as
/// the same grid saved as 32-bit floats, to half precision: each value within its half
/// rounding (2^-11 relative, 2^-25 absolute below half's normal range), on the same dims and
/// world box.
#[test]
fn a_half_float_grid_reads_as_the_float_grid_to_half_precision() {
    let full = read_volume_file(&data("cloud.vdb"), Some(Normalize::TypeRange)).unwrap();
    let half = read_volume_file(&data("half.vdb"), Some(Normalize::TypeRange)).unwrap();
    assert_eq!(half.grid.dims, full.grid.dims);
    assert!((half.origin - full.origin).abs().max_element() < 1e-6);
    assert!((half.spacing - full.spacing).abs().max_element() < 1e-7);
    let (f, h) = (floats(&full.grid.data), floats(&half.grid.data));
    let mut worst = 0.0f32;
    for (a, b) in f.iter().zip(h) {
        let bound = a.abs() * 2f32.powi(-11) + 2f32.powi(-25);
        assert!((a - b).abs() <= bound, "{b} read where {a} was saved");
        worst = worst.max((a - b).abs() / a.abs().max(1e-6));
    }
    assert_eq!(
        h.iter().filter(|x| **x == 0.5).count(),
        512,
        "the constant tile"
    );
    println!("{} values, worst relative difference {worst:.2e}", f.len());
}

/// A grid whose background is 0.25: the voxels of its active box that no leaf stores as
/// active hold the background, as OpenVDB's own dense copy (background.raw,
/// make_background_vdb.py) does, and the note says so.
#[test]
fn inactive_voxels_hold_the_grid_background() {
    let v = read_volume_file(&data("background.vdb"), Some(Normalize::TypeRange)).unwrap();
    let dims = UVec3::splat(12);
    let dense = read_raw_volume(
        &data("background.raw"),
        &RawLayout {
            dims,
            scalar: ScalarType::F32,
            endian: lightprop_scene::Endian::Little,
            spacing: Vec3::splat(0.1),
            origin: Vec3::new(-0.2, 0.1, 0.4),
            header_bytes: 0,
        },
        Some(Normalize::TypeRange),
    )
    .unwrap();
    assert_eq!(v.grid.dims, dims);
    assert_eq!(floats(&v.grid.data), floats(&dense.grid.data));
    let inactive = floats(&v.grid.data).iter().filter(|x| **x == 0.25).count();
    assert!(inactive > 100, "{inactive} voxels hold the background");
    assert!((v.origin - Vec3::new(-0.2, 0.1, 0.4)).abs().max_element() < 1e-6);
    let note = v.note.unwrap();
    assert!(note.contains("background 0.25"), "{note}");
}

/// An active root-level tile (a constant 4096^3 block) counts in the grid's extent: the
/// dense grid it needs is refused against the memory budget, naming the extent, where
/// vdb-rs 0.6 read past such tiles and the grid read as its one leaf voxel.
/// Inactive values other than the background inside the active box (inactive leaf voxels of
/// 0.3, an inactive 8^3 tile of 0.6; make_inactive_vdb.py) read as OpenVDB's own dense copy
/// gives them (getValue), not as the background.
#[test]
fn inactive_values_read_as_openvdb_gives_them() {
    let v = read_volume_file(&data("inactive.vdb"), Some(Normalize::TypeRange)).unwrap();
    let dims = UVec3::splat(20);
    let dense = read_raw_volume(
        &data("inactive.raw"),
        &RawLayout {
            dims,
            scalar: ScalarType::F32,
            endian: lightprop_scene::Endian::Little,
            spacing: Vec3::splat(0.1),
            origin: Vec3::ZERO,
            header_bytes: 0,
        },
        Some(Normalize::TypeRange),
    )
    .unwrap();
    assert_eq!(v.grid.dims, dims);
    let values = floats(&v.grid.data);
    assert_eq!(values, floats(&dense.grid.data));
    assert_eq!(
        values.iter().filter(|x| **x == 0.3).count(),
        530,
        "inactive voxels"
    );
    assert_eq!(
        values.iter().filter(|x| **x == 0.6).count(),
        64,
        "the inactive tile's part"
    );
}

#[test]
fn an_active_root_tile_counts_in_the_grid() {
    let e = error(&data("roottile.vdb"));
    assert!(
        e.contains("5001 x 4096 x 4096") && e.contains("memory budget"),
        "{e}"
    );
}

/// cloud.vdb with five bytes changed (an input the fuzzer found): a blosc block whose header
/// claims more compressed bytes than the block holds, which made blosc read past the block
/// (AddressSanitizer: a heap over-read). The block is refused as damaged instead.
#[test]
fn a_blosc_header_that_overstates_its_block_is_refused() {
    let mut bytes = std::fs::read(data("cloud.vdb")).unwrap();
    // (offset, byte): `cmp -l` of cloud.vdb and the fuzzer's input, offsets from 0.
    for (at, b) in [
        (8986, 0o62),
        (21700, 0o63),
        (21831, 0o51),
        (24616, 0o263),
        (31695, 0o57),
    ] {
        bytes[at] = b;
    }
    let dir = std::env::temp_dir().join(format!("lightprop-vdb-blosc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("v.vdb");
    std::fs::write(&p, &bytes).unwrap();
    let e = read_volume_file(&p, None)
        .map(|_| ())
        .unwrap_err()
        .to_string();
    let _ = std::fs::remove_dir_all(&dir);
    assert!(e.contains(&p.display().to_string()), "{e}");
    assert!(e.contains("Blosc") && !e.contains("re-save"), "{e}");
}

/// An input the fuzzer wrote (tests/data/vdb/fuzz_blosc_remainder.vdb): a blosc block whose
/// header gives a decompressed size that is not a whole number of values. blosc wrote that
/// many bytes into a buffer of the whole values, here none (a write to address 4: SIGSEGV).
/// The block is refused as damaged.
#[test]
fn a_blosc_block_of_partial_values_is_refused() {
    let p = data("fuzz_blosc_remainder.vdb");
    let e = read_volume_file(&p, None)
        .map(|_| ())
        .unwrap_err()
        .to_string();
    assert!(e.contains(&p.display().to_string()), "{e}");
    assert!(e.contains("damaged"), "{e}");
    println!("{e}");
}

#[test]
fn float_data_normalizes_to_its_own_range_by_default() {
    let v = read_volume_file(&data("cloud.vdb"), None).unwrap();
    let note = v.note.unwrap();
    assert!(note.contains("Auto range [0, "), "{note}");
}

fn error(path: &Path) -> String {
    let e = read_volume_file(path, None).unwrap_err().to_string();
    assert!(
        e.contains(&path.display().to_string()),
        "names the file: {e}"
    );
    e
}

#[test]
fn files_it_cannot_read_say_why() {
    // Several float grids, none named density: say which there are.
    let e = error(&data("two_grids.vdb"));
    assert!(
        e.contains("`smoke`") && e.contains("`temperature`") && e.contains("density"),
        "{e}"
    );
    // Only a vector grid.
    let e = error(&data("vector.vdb"));
    assert!(
        e.contains("no float grid") && e.contains("`velocity`"),
        "{e}"
    );

    let dir = std::env::temp_dir().join(format!("lightprop-vdb-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = std::fs::read(data("cloud.vdb")).unwrap();
    // Not a VDB file at all, an empty one, and the real file cut at many lengths: errors,
    // never a panic. (Damaged size fields: damaged_size_fields_give_errors_not_aborts.)
    let mut cases: Vec<(String, Vec<u8>)> = vec![
        ("text.vdb".into(), b"Scene(camera: ...)".to_vec()),
        ("empty.vdb".into(), Vec::new()),
    ];
    for cut in [
        4,
        8,
        12,
        16,
        17,
        40,
        53,
        60,
        100,
        200,
        400,
        1000,
        4000,
        good.len() - 10,
    ] {
        cases.push((format!("cut{cut}.vdb"), good[..cut].to_vec()));
    }
    let mut read = 0;
    for (name, bytes) in cases {
        let p = dir.join(&name);
        std::fs::write(&p, &bytes).unwrap();
        match read_volume_file(&p, None) {
            Err(e) => {
                let e = e.to_string();
                assert!(e.contains(&p.display().to_string()), "{name}: {e}");
            }
            Ok(_) => read += 1,
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(read, 0, "{read} damaged files read as if whole");
}

fn scene_with(data: &str) -> Result<lightprop_scene::Medium, String> {
    let text = format!(
        "Scene(camera: Perspective(eye: (0, 0, 5), target: (0, 0, 0), fov_y_deg: 30),
               lights: [Directional(direction: (0, -1, 0), irradiance: (1, 1, 1))],
               volumes: [Volume(data: {data})])"
    );
    let dir = data_dir();
    let scene = lightprop_scene::Scene::parse(&text, "s.ron", &dir).map_err(|e| e.to_string())?;
    lightprop_scene::Medium::from_scene(&scene).map_err(|e| e.to_string())
}

fn data_dir() -> PathBuf {
    data("cloud.vdb").parent().unwrap().to_path_buf()
}

#[test]
fn the_scene_picks_a_grid_by_name() {
    let m = scene_with("File(path: \"two_grids.vdb\", grid: \"temperature\")").unwrap();
    assert_eq!(m.volumes.len(), 1);
    let e = scene_with("File(path: \"two_grids.vdb\", grid: \"pressure\")").unwrap_err();
    assert!(
        e.contains("no float grid named `pressure`") && e.contains("`smoke`"),
        "{e}"
    );
    let e = scene_with("File(path: \"two_grids.vdb\")").unwrap_err();
    assert!(e.contains("grid: \"smoke\""), "{e}");
    let e = scene_with("File(path: \"cloud.nhdr\", grid: \"density\")").unwrap_err();
    assert!(
        e.contains("volumes[0].data.grid") && e.contains("not an OpenVDB file"),
        "{e}"
    );
}

/// Every field of cloud.vdb that reads as a plausible size (an i64 byte count of a block, a
/// u32 length of a name, string or metadata value) set to a huge value: an error that names
/// the file, never an abort (vdb-rs 0.6 allocated what such a field claimed; the patched copy
/// in crates/vdb-rs checks it against the bytes left).
#[test]
fn damaged_size_fields_give_errors_not_aborts() {
    for file in ["cloud.vdb", "cloud_zip.vdb", "cloud_none.vdb"] {
        damaged_size_fields_of(file);
    }
}

/// Every size-like field of `file` (an i64 that could be a byte count, a u32 that could be a
/// string length or count) damaged in turn: each read ends in a value or a clear error.
fn damaged_size_fields_of(file: &str) {
    let good = std::fs::read(data(file)).unwrap();
    let len = good.len() as i64;
    let dir = std::env::temp_dir().join(format!("lightprop-vdb-sizes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("v.vdb");
    let (mut tried, mut refused, mut damaged) = (0, 0, 0);
    let mut damage = |at: usize, bytes: &[u8]| {
        let mut b = good.clone();
        b[at..at + bytes.len()].copy_from_slice(bytes);
        std::fs::write(&p, &b).unwrap();
        tried += 1;
        if let Err(e) = read_volume_file(&p, None) {
            let e = e.to_string();
            assert!(e.contains(&p.display().to_string()), "byte {at}: {e}");
            assert!(
                !(e.contains("damaged") && e.contains("re-save")),
                "byte {at}: damage is not an unsupported feature: {e}"
            );
            // Nothing the reader asserted or panicked on reaches the message.
            assert!(
                !e.contains("assertion") && !e.contains("panicked"),
                "{file}, byte {at}: {e}"
            );
            refused += 1;
            damaged += usize::from(e.contains("the file is damaged"));
        }
    };
    for at in 0..good.len() - 8 {
        let v = i64::from_le_bytes(good[at..at + 8].try_into().unwrap());
        if (16..len).contains(&v) || (-len..-16).contains(&v) {
            let huge: i64 = if v > 0 { 1 << 40 } else { -(1 << 40) };
            damage(at, &huge.to_le_bytes());
            damage(at, &i64::MIN.to_le_bytes());
        }
        let w = u32::from_le_bytes(good[at..at + 4].try_into().unwrap());
        if (1..64).contains(&w) {
            damage(at, &0xffff_fff0u32.to_le_bytes());
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    println!("{file}: {tried} damaged size fields, {refused} refused, {damaged} as damage");
    assert!(tried > 50, "{file}: only {tried} candidate fields found");
    assert!(
        damaged > 50,
        "{file}: only {damaged} refusals say the file is damaged"
    );
}
