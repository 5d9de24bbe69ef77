//! Volume file readers: round trips through every format, type and byte order; compressed
//! and detached data; the MRI head; and one test per kind of bad input, each checking that
//! the message names the file and the field and says what was expected.
use flate2::Compression;
use flate2::write::{GzEncoder, ZlibEncoder};
use glam::{UVec3, Vec3};
use lightprop_scene::{
    Endian, GridData, Medium, Normalize, RawLayout, ScalarType, Scene, SceneError,
    TransferFunction, read_raw_volume, read_volume_file,
};
use std::io::Write;
use std::path::{Path, PathBuf};

const TYPES: [ScalarType; 8] = [
    ScalarType::U8,
    ScalarType::I8,
    ScalarType::U16,
    ScalarType::I16,
    ScalarType::U32,
    ScalarType::I32,
    ScalarType::F32,
    ScalarType::F64,
];
const ENDIANS: [Endian; 2] = [Endian::Little, Endian::Big];
/// Odd sizes so a swapped axis or stride shows.
const DIMS: UVec3 = UVec3::new(5, 3, 2);

/// A fresh folder under the system temp folder, unique to this process and test.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "lightprop-volume-files-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create temp dir");
    dir
}

fn nrrd_type(t: ScalarType) -> &'static str {
    match t {
        ScalarType::U8 => "uint8",
        ScalarType::I8 => "signed char",
        ScalarType::U16 => "unsigned short",
        ScalarType::I16 => "int16",
        ScalarType::U32 => "uint",
        ScalarType::I32 => "int32",
        ScalarType::F32 => "float",
        ScalarType::F64 => "double",
    }
}

fn met_type(t: ScalarType) -> &'static str {
    match t {
        ScalarType::U8 => "MET_UCHAR",
        ScalarType::I8 => "MET_CHAR",
        ScalarType::U16 => "MET_USHORT",
        ScalarType::I16 => "MET_SHORT",
        ScalarType::U32 => "MET_UINT",
        ScalarType::I32 => "MET_INT",
        ScalarType::F32 => "MET_FLOAT",
        ScalarType::F64 => "MET_DOUBLE",
    }
}

fn endian_word(e: Endian) -> &'static str {
    match e {
        Endian::Little => "little",
        Endian::Big => "big",
    }
}

/// `n` values of type `t` in scrambled order; integers include the type's minimum and maximum.
fn sample_values(t: ScalarType, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| (i * 7) % n)
        .map(|i| match t {
            ScalarType::F32 => ((i as f32 * 0.731).sin() * 3.5) as f64,
            ScalarType::F64 => (i as f64 * 0.731).sin() * 3.5 + 1e-12 * i as f64,
            _ => {
                let (lo, hi) = t.type_range();
                (lo + (hi - lo) * i as f64 / (n - 1) as f64).round()
            }
        })
        .collect()
}

fn encode(t: ScalarType, values: &[f64], e: Endian) -> Vec<u8> {
    macro_rules! bytes {
        ($v:expr) => {
            match e {
                Endian::Little => $v.to_le_bytes().to_vec(),
                Endian::Big => $v.to_be_bytes().to_vec(),
            }
        };
    }
    values
        .iter()
        .flat_map(|&v| match t {
            ScalarType::U8 => bytes!(v as u8),
            ScalarType::I8 => bytes!(v as i8),
            ScalarType::U16 => bytes!(v as u16),
            ScalarType::I16 => bytes!(v as i16),
            ScalarType::U32 => bytes!(v as u32),
            ScalarType::I32 => bytes!(v as i32),
            ScalarType::F32 => bytes!(v as f32),
            ScalarType::F64 => bytes!(v),
        })
        .collect()
}

fn ascii(values: &[f64]) -> String {
    let words: Vec<String> = values.iter().map(|v| format!("{v}")).collect();
    words.join(" ") + "\n"
}

/// What the type range maps `values` to: exact shifts for 8- and 16-bit types, f32
/// `(v - min) / (max - min)` otherwise (float data as stored).
fn expected(t: ScalarType, values: &[f64]) -> GridData {
    match t {
        ScalarType::U8 => GridData::U8(values.iter().map(|&v| v as u8).collect()),
        ScalarType::I8 => GridData::U8(values.iter().map(|&v| (v + 128.0) as u8).collect()),
        ScalarType::U16 => GridData::U16(values.iter().map(|&v| v as u16).collect()),
        ScalarType::I16 => GridData::U16(values.iter().map(|&v| (v + 32768.0) as u16).collect()),
        _ => {
            let (lo, hi) = t.type_range();
            let inv = 1.0 / (hi - lo);
            GridData::F32(values.iter().map(|&v| ((v - lo) * inv) as f32).collect())
        }
    }
}

fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut e = GzEncoder::new(Vec::new(), Compression::default());
    e.write_all(bytes).unwrap();
    e.finish().unwrap()
}

fn zlib(bytes: &[u8]) -> Vec<u8> {
    let mut e = ZlibEncoder::new(Vec::new(), Compression::default());
    e.write_all(bytes).unwrap();
    e.finish().unwrap()
}

fn write(path: &Path, parts: &[&[u8]]) {
    std::fs::write(path, parts.concat()).expect("write test file");
}

fn nrrd_header(t: ScalarType, e: Endian, encoding: &str, extra: &str) -> String {
    format!(
        "NRRD0004\n# written by a lightprop test\ntype: {}\ndimension: 3\nsizes: {} {} {}\nendian: {}\nencoding: {encoding}\n{extra}",
        nrrd_type(t),
        DIMS.x,
        DIMS.y,
        DIMS.z,
        endian_word(e)
    )
}

fn met_header(t: ScalarType, e: Endian, extra: &str, data: &str) -> String {
    format!(
        "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = {}\nDimSize = {} {} {}\nElementType = {}\n{extra}ElementDataFile = {data}\n",
        if e == Endian::Big { "True" } else { "False" },
        DIMS.x,
        DIMS.y,
        DIMS.z,
        met_type(t)
    )
}

fn load(path: &Path) -> lightprop_scene::LoadedVolume {
    read_volume_file(path, Some(Normalize::TypeRange))
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn check(path: &Path, t: ScalarType, values: &[f64]) {
    let v = load(path);
    assert_eq!(v.grid.dims, DIMS, "{}", path.display());
    assert_eq!(v.scalar, t, "{}", path.display());
    assert_eq!(v.grid.data, expected(t, values), "{}", path.display());
}

#[test]
fn round_trip_every_format_type_and_endian() {
    let dir = temp_dir("round-trip");
    let n = (DIMS.x * DIMS.y * DIMS.z) as usize;
    let mut files = 0;
    for t in TYPES {
        let values = sample_values(t, n);
        for e in ENDIANS {
            let data = encode(t, &values, e);
            let tag = format!("{}-{}", t.name(), endian_word(e));

            let p = dir.join(format!("{tag}.nrrd"));
            write(&p, &[nrrd_header(t, e, "raw", "\n").as_bytes(), &data]);
            check(&p, t, &values);

            let p = dir.join(format!("{tag}-gz.nrrd"));
            write(
                &p,
                &[nrrd_header(t, e, "gzip", "\n").as_bytes(), &gzip(&data)],
            );
            check(&p, t, &values);

            let raw = dir.join(format!("{tag}.raw"));
            write(&raw, &[&data]);
            let p = dir.join(format!("{tag}.nhdr"));
            let extra = format!("data file: {tag}.raw\n");
            write(&p, &[nrrd_header(t, e, "raw", &extra).as_bytes()]);
            check(&p, t, &values);

            let p = dir.join(format!("{tag}.mha"));
            write(&p, &[met_header(t, e, "", "LOCAL").as_bytes(), &data]);
            check(&p, t, &values);

            let p = dir.join(format!("{tag}.mhd"));
            write(
                &p,
                &[met_header(t, e, "", &format!("{tag}.raw")).as_bytes()],
            );
            check(&p, t, &values);

            let z = zlib(&data);
            let p = dir.join(format!("{tag}-z.mha"));
            let extra = format!("CompressedData = True\nCompressedDataSize = {}\n", z.len());
            write(&p, &[met_header(t, e, &extra, "LOCAL").as_bytes(), &z]);
            check(&p, t, &values);

            let layout = RawLayout {
                dims: DIMS,
                scalar: t,
                endian: e,
                spacing: Vec3::ONE,
                origin: Vec3::ZERO,
                header_bytes: 0,
            };
            let v = read_raw_volume(&raw, &layout, Some(Normalize::TypeRange)).unwrap();
            assert_eq!(v.grid.data, expected(t, &values), "{}", raw.display());
            files += 7;
        }
        let p = dir.join(format!("{}-ascii.nrrd", t.name()));
        let header = nrrd_header(t, Endian::Little, "ascii", "\n");
        write(&p, &[header.as_bytes(), ascii(&values).as_bytes()]);
        check(&p, t, &values);
        files += 1;
    }
    assert_eq!(files, 8 * (2 * 7 + 1));
}

#[test]
fn signed_type_range_maps_exactly_onto_unit_interval() {
    let dir = temp_dir("signed-range");
    let data = encode(ScalarType::I16, &[-32768.0, 32767.0, 0.0], Endian::Little);
    let p = dir.join("s.nrrd");
    let h = "NRRD0005\ntype: short\ndimension: 3\nsizes: 3 1 1\nendian: little\nencoding: raw\n\n";
    write(&p, &[h.as_bytes(), &data]);
    let v = read_volume_file(&p, None).unwrap();
    assert_eq!(v.window, (0.0, 1.0));
    assert_eq!(v.grid.data.value(0), 0.0);
    assert_eq!(v.grid.data.value(1), 1.0);
    assert_eq!(v.grid.data.value(2), 32768.0 / 65535.0);
    assert!(v.note.as_deref().unwrap().contains("int16 stored as u16"));
}

#[test]
fn gzip_nrrd_with_byte_skip_in_the_decompressed_data() {
    let dir = temp_dir("gzip");
    let values = sample_values(ScalarType::U16, 30);
    let data = encode(ScalarType::U16, &values, Endian::Big);
    let padded = [&[7u8; 11][..], &data].concat();
    let p = dir.join("skip.nhdr");
    write(&dir.join("skip.raw.gz"), &[&gzip(&padded)]);
    let extra = "byte skip: 11\ndata file: skip.raw.gz\n";
    write(
        &p,
        &[nrrd_header(ScalarType::U16, Endian::Big, "gz", extra).as_bytes()],
    );
    check(&p, ScalarType::U16, &values);
}

#[test]
fn detached_headers_name_data_in_another_folder() {
    let root = temp_dir("detached");
    for sub in ["headers", "data", "scenes"] {
        std::fs::create_dir_all(root.join(sub)).unwrap();
    }
    let t = ScalarType::I16;
    let values = sample_values(t, 30);
    let data = encode(t, &values, Endian::Little);
    write(
        &root.join("data/grid.raw"),
        &[b"LINE ONE\nLINE TWO\n", &data],
    );
    let extra = "line skip: 2\ndata file: ../data/grid.raw\n";
    let nhdr = root.join("headers/grid.nhdr");
    write(
        &nhdr,
        &[nrrd_header(t, Endian::Little, "raw", extra).as_bytes()],
    );
    check(&nhdr, t, &values);
    let v = load(&nhdr);
    assert_eq!(
        v.files,
        vec![nhdr.clone(), root.join("headers/../data/grid.raw")]
    );

    write(&root.join("data/grid2.raw"), &[&[0u8; 16], &data]);
    let mhd = root.join("headers/grid.mhd");
    let header = met_header(t, Endian::Little, "HeaderSize = 16\n", "../data/grid2.raw");
    write(&mhd, &[header.as_bytes()]);
    check(&mhd, t, &values);

    // Through a scene: the path is relative to the scene file's folder.
    let scene_file = root.join("scenes/s.ron");
    std::fs::write(
        &scene_file,
        "Scene(camera: Perspective(eye: (0, 0, 20), target: (0, 0, 0), fov_y_deg: 30),
               lights: [Directional(direction: (0, -1, 0), irradiance: (1, 1, 1))],
               volumes: [Volume(data: File(path: \"../headers/grid.nhdr\", normalize: TypeRange))])",
    )
    .unwrap();
    let scene = Scene::load(&scene_file).unwrap();
    let m = Medium::from_scene(&scene).unwrap();
    assert_eq!(*m.volumes[0].grid, v.grid);
    // What content hashes (the reference cache) read: the header and its data file.
    let files = scene.volumes[0]
        .data
        .files(&scene.base_dir, "s.ron")
        .unwrap();
    assert_eq!(files.len(), 2);
    assert!(files[0].ends_with("headers/grid.nhdr") && files[1].ends_with("data/grid.raw"));
}

#[test]
fn spacing_origin_and_scale_give_the_box_and_bounds_win() {
    let dir = temp_dir("box");
    let data = vec![0u8; 30];
    let p = dir.join("b.nrrd");
    let extra = "space: left-posterior-superior\nspace directions: (2,0,0) (0,0.5,0) (0,0,-3)\nspace origin: (10,20,30)\n\n";
    write(
        &p,
        &[
            nrrd_header(ScalarType::U8, Endian::Little, "raw", extra).as_bytes(),
            &data,
        ],
    );
    let v = load(&p);
    assert_eq!(v.spacing, Vec3::new(2.0, 0.5, 3.0));
    // z runs backwards from 30: its lowest voxel centre is 30 - 3.
    assert_eq!(v.origin, Vec3::new(10.0, 20.0, 27.0));
    let b = v.bounds(1.0);
    assert_eq!(b.min, Vec3::new(9.0, 19.75, 25.5));
    assert_eq!(b.max, Vec3::new(19.0, 21.25, 31.5));

    let scene = |volume: &str| {
        Scene::parse(
            &format!(
                "Scene(camera: Perspective(eye: (0, 0, 20), target: (0, 0, 0), fov_y_deg: 30),
                       lights: [Directional(direction: (0, -1, 0), irradiance: (1, 1, 1))],
                       volumes: [{volume}])"
            ),
            "box.ron",
            &dir,
        )
        .unwrap()
    };
    let m = Medium::from_scene(&scene("Volume(data: File(path: \"b.nrrd\", scale: 0.5))")).unwrap();
    assert_eq!(m.volumes[0].bounds.min, b.min * 0.5);
    assert_eq!(m.volumes[0].bounds.max, b.max * 0.5);
    let m = Medium::from_scene(&scene(
        "Volume(bounds: (min: (-1, -1, -1), max: (1, 1, 1)), data: File(path: \"b.nrrd\", scale: 0.5))",
    ))
    .unwrap();
    assert_eq!(m.volumes[0].bounds.min, Vec3::splat(-1.0));

    // MetaImage: ElementSpacing and Offset.
    let p = dir.join("b.mha");
    let extra = "ElementSpacing = 1 2 4\nOffset = -1 -2 -4\n";
    write(
        &p,
        &[
            met_header(ScalarType::U8, Endian::Little, extra, "LOCAL").as_bytes(),
            &data,
        ],
    );
    let v = load(&p);
    assert_eq!(v.spacing, Vec3::new(1.0, 2.0, 4.0));
    assert_eq!(v.bounds(1.0).min, Vec3::new(-1.5, -3.0, -6.0));
}

#[test]
fn flipped_axes_and_a_leading_unit_axis() {
    let dir = temp_dir("flip");
    let values: Vec<f64> = (0..30).map(f64::from).collect();
    let data = encode(ScalarType::U8, &values, Endian::Little);
    let p = dir.join("f.nrrd");
    let extra = "space directions: (-1,0,0) (0,1,0) (0,0,1)\n\n";
    write(
        &p,
        &[
            nrrd_header(ScalarType::U8, Endian::Little, "raw", extra).as_bytes(),
            &data,
        ],
    );
    let v = load(&p);
    // x reversed: voxel (0, y, z) is the file's (4, y, z).
    assert_eq!(v.grid.voxel(0, 1, 1), (4 + 5 + 15) as f32 / 255.0);
    assert_eq!(v.grid.voxel(4, 0, 0), 0.0);

    let p = dir.join("four.nrrd");
    let h = "NRRD0004\ntype: uchar\ndimension: 4\nsizes: 1 5 3 2\nspacings: nan 1 1 2\nencoding: raw\n\n";
    write(&p, &[h.as_bytes(), &data]);
    let v = load(&p);
    assert_eq!(v.grid.dims, DIMS);
    assert_eq!(v.spacing, Vec3::new(1.0, 1.0, 2.0));
}

#[test]
fn window_and_auto_normalize_through_the_transfer_function() {
    let dir = temp_dir("window");
    let raw = [500.0, 1000.0, 2000.0, 3000.0, 4000.0];
    let data = encode(ScalarType::U16, &raw, Endian::Little);
    write(&dir.join("w.raw"), &[&data]);
    let tf = "(extinction: [(0.0, 0.0), (0.25, 1.0), (1.0, 3.0)], albedo: [(0.0, (0.2, 0.2, 0.2)), (1.0, (0.8, 0.8, 0.8))], density_scale: 2.0)";
    let user = TransferFunction {
        extinction: vec![(0.0, 0.0), (0.25, 1.0), (1.0, 3.0)],
        albedo: vec![(0.0, Vec3::splat(0.2)), (1.0, Vec3::splat(0.8))],
        density_scale: 2.0,
    };
    for (normalize, lo, hi) in [
        ("Window(1000, 3000)", 1000.0, 3000.0),
        ("Auto", 500.0, 4000.0),
    ] {
        let scene = Scene::parse(
            &format!(
                "Scene(camera: Perspective(eye: (0, 0, 20), target: (0, 0, 0), fov_y_deg: 30),
                       lights: [Directional(direction: (0, -1, 0), irradiance: (1, 1, 1))],
                       volumes: [Volume(data: Raw(path: \"w.raw\", dims: (5, 1, 1), type: U16, normalize: {normalize}), transfer: {tf})])"
            ),
            "w.ron",
            &dir,
        )
        .unwrap();
        let m = Medium::from_scene(&scene).unwrap();
        let v = &m.volumes[0];
        for (i, &r) in raw.iter().enumerate() {
            let p = v.bounds.min + Vec3::new(i as f32 + 0.5, 0.5, 0.5) * v.voxel_size();
            let s = v.sample(p);
            let u = ((r - lo) / (hi - lo)).clamp(0.0, 1.0) as f32;
            let want = user.sigma_t(u);
            assert!(
                (s.sigma_t - want).abs() <= 1e-5 * want.max(1.0),
                "{normalize} voxel {i}: sigma_t {} vs {want}",
                s.sigma_t
            );
            assert!((s.albedo - user.albedo(u)).abs().max_element() < 1e-5);
        }
    }
}

#[test]
fn windowed_transfer_function_equals_clamp_then_lookup() {
    let mut state = 0x1234_5678_9abc_def0u64;
    let mut rand = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    for _ in 0..200 {
        let n = 1 + (rand() * 6.0) as usize;
        let mut keys: Vec<f32> = (0..n).map(|_| rand() * 1.6 - 0.3).collect();
        keys.sort_by(f32::total_cmp);
        let tf = TransferFunction {
            extinction: keys.iter().map(|&k| (k, rand() * 4.0)).collect(),
            albedo: keys.iter().map(|&k| (k, Vec3::splat(rand()))).collect(),
            density_scale: 0.5 + rand() * 3.0,
        };
        let lo = rand() * 0.6 - 0.1;
        let hi = lo + 0.01 + rand() * 0.8;
        let w = tf.windowed(lo, hi);
        assert!(w.extinction.len() <= tf.extinction.len());
        for _ in 0..50 {
            let v = rand() * 1.4 - 0.2;
            let u = ((v - lo) / (hi - lo)).clamp(0.0, 1.0);
            let (a, b) = (w.sigma_t(v), tf.sigma_t(u));
            assert!(
                (a - b).abs() <= 1e-4 * b.abs().max(1.0),
                "{tf:?} [{lo}, {hi}] v={v}: {a} vs {b}"
            );
            let (a, b) = (w.albedo(v), tf.albedo(u));
            assert!((a - b).abs().max_element() <= 1e-4, "{a} vs {b}");
        }
    }
    // The identity window leaves a curve inside [0, 1] as it is.
    let tf = TransferFunction::default();
    assert_eq!(tf.windowed(0.0, 1.0), tf);
}

fn mri_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/mri_head_128x128x16.nrrd")
}

#[test]
fn mri_head_loads_with_its_dims_spacing_and_histogram() {
    let v = read_volume_file(&mri_path(), None).unwrap();
    assert_eq!(v.grid.dims, UVec3::new(128, 128, 16));
    assert_eq!(v.scalar, ScalarType::U16);
    assert_eq!(v.spacing, Vec3::new(1.773153, 1.773153, 2.066667));
    assert_eq!(v.window, (0.0, 1.0));
    assert_eq!(v.note, None, "u16 is kept as it is");
    // The histogram of the file's own bytes, read here without the loader: big-endian u16
    // after the blank line that ends the header.
    let bytes = std::fs::read(mri_path()).unwrap();
    let start = bytes.windows(2).position(|w| w == b"\n\n").unwrap() + 2;
    let mut want = vec![0u32; 256];
    for c in bytes[start..].chunks_exact(2) {
        want[(u16::from_be_bytes([c[0], c[1]]) >> 8) as usize] += 1;
    }
    let GridData::U16(values) = &v.grid.data else {
        panic!("the MRI head is u16")
    };
    let mut got = vec![0u32; 256];
    for &x in values {
        got[(x >> 8) as usize] += 1;
    }
    assert_eq!(got, want);
    assert_eq!(got.iter().sum::<u32>(), 128 * 128 * 16);
}

#[test]
fn mri_head_scene_loads() {
    let scene =
        Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/mri_head.ron"))
            .unwrap();
    let m = Medium::from_scene(&scene).unwrap();
    assert_eq!(m.volumes[0].grid.dims, UVec3::new(128, 128, 16));
    assert!(
        m.volumes[0].shading.is_none(),
        "gradient shading is off in the shipped scene"
    );
    assert!(m.nonempty_bounds().is_some());
}

// ---- bad input ------------------------------------------------------------------------

/// The error's message, after checking it names `file` and the field `field`, and says
/// each of `says`.
fn message(err: SceneError, file: &Path, field: &str, says: &[&str]) -> String {
    let m = err.to_string();
    let name = file.file_name().unwrap().to_string_lossy();
    assert!(m.contains(&*name), "`{m}` does not name {name}");
    assert!(
        m.contains(&format!("`{field}`")),
        "`{m}` does not name field `{field}`"
    );
    for s in says {
        assert!(m.contains(s), "`{m}` does not say `{s}`");
    }
    m
}

fn nrrd_without(dir: &Path, drop: &str) -> PathBuf {
    let header = nrrd_header(ScalarType::U16, Endian::Little, "raw", "\n");
    let kept: Vec<&str> = header
        .split_inclusive('\n')
        .filter(|l| !l.starts_with(drop))
        .collect();
    let p = dir.join(format!("without-{}.nrrd", drop.trim_end_matches(':')));
    write(&p, &[kept.concat().as_bytes(), &[0u8; 60]]);
    p
}

#[test]
fn missing_header_fields() {
    let dir = temp_dir("missing");
    for field in ["type", "dimension", "sizes", "encoding", "endian"] {
        let p = nrrd_without(&dir, &format!("{field}:"));
        let err = read_volume_file(&p, None).unwrap_err();
        message(err, &p, field, &["missing; expected"]);
    }
    let p = dir.join("no-data.nhdr");
    write(
        &p,
        &[nrrd_header(ScalarType::U8, Endian::Little, "raw", "").as_bytes()],
    );
    message(
        read_volume_file(&p, None).unwrap_err(),
        &p,
        "data file",
        &["missing", "data file: <name>"],
    );

    for field in ["NDims", "DimSize", "ElementType", "ElementDataFile"] {
        let header = met_header(ScalarType::U8, Endian::Little, "", "LOCAL");
        let kept: Vec<&str> = header
            .split_inclusive('\n')
            .filter(|l| !l.starts_with(field))
            .collect();
        let p = dir.join(format!("without-{field}.mha"));
        write(&p, &[kept.concat().as_bytes(), &[0u8; 30]]);
        let err = read_volume_file(&p, None).unwrap_err();
        message(err, &p, field, &["missing; expected"]);
    }
}

#[test]
fn data_shorter_or_longer_than_the_header_says() {
    let dir = temp_dir("size");
    let t = ScalarType::U16;
    for (len, what) in [(58usize, "too short"), (62, "too long")] {
        let p = dir.join(format!("{len}.nrrd"));
        write(
            &p,
            &[
                nrrd_header(t, Endian::Little, "raw", "\n").as_bytes(),
                &vec![0u8; len],
            ],
        );
        let m = message(
            read_volume_file(&p, None).unwrap_err(),
            &p,
            "sizes",
            &[what, "need 60 bytes"],
        );
        assert!(m.contains(&format!("holds {len} bytes")), "{m}");

        let raw = dir.join(format!("{len}.raw"));
        write(&raw, &[&vec![0u8; len]]);
        let p = dir.join(format!("{len}.nhdr"));
        write(
            &p,
            &[
                nrrd_header(t, Endian::Little, "raw", &format!("data file: {len}.raw\n"))
                    .as_bytes(),
            ],
        );
        let m = message(
            read_volume_file(&p, None).unwrap_err(),
            &raw,
            "sizes",
            &[what],
        );
        assert!(
            m.contains(&format!("{}", p.display())),
            "names the header too: {m}"
        );

        let p = dir.join(format!("{len}-gz.nrrd"));
        let h = nrrd_header(t, Endian::Little, "gzip", "\n");
        write(&p, &[h.as_bytes(), &gzip(&vec![0u8; len])]);
        message(
            read_volume_file(&p, None).unwrap_err(),
            &p,
            "sizes",
            &[what],
        );

        let p = dir.join(format!("{len}.mhd"));
        write(
            &p,
            &[met_header(t, Endian::Little, "", &format!("{len}.raw")).as_bytes()],
        );
        message(
            read_volume_file(&p, None).unwrap_err(),
            &raw,
            "DimSize",
            &[what],
        );

        let layout = RawLayout {
            dims: DIMS,
            scalar: t,
            endian: Endian::Little,
            spacing: Vec3::ONE,
            origin: Vec3::ZERO,
            header_bytes: 0,
        };
        let err = read_raw_volume(&raw, &layout, None).unwrap_err();
        message(err, &raw, "dims", &[what]);
    }
    let p = dir.join("trailing.mha");
    let z = [zlib(&[0u8; 60]), vec![1, 2, 3]].concat();
    write(
        &p,
        &[
            met_header(t, Endian::Little, "CompressedData = True\n", "LOCAL").as_bytes(),
            &z,
        ],
    );
    message(
        read_volume_file(&p, None).unwrap_err(),
        &p,
        "CompressedData",
        &["3 bytes follow", "too long"],
    );
}

#[test]
fn unknown_type_and_unsupported_encoding() {
    let dir = temp_dir("type");
    let p = dir.join("q.nrrd");
    let h = nrrd_header(ScalarType::U8, Endian::Little, "raw", "\n").replace("uint8", "quaternion");
    write(&p, &[h.as_bytes(), &[0u8; 30]]);
    let m = message(
        read_volume_file(&p, None).unwrap_err(),
        &p,
        "type",
        &["unknown type `quaternion`", "expected one of"],
    );
    assert!(
        m.contains(&format!("{}:3:", p.display())),
        "gives the header line: {m}"
    );

    let p = dir.join("i64.nrrd");
    let h = nrrd_header(ScalarType::U8, Endian::Little, "raw", "\n").replace("uint8", "int64");
    write(&p, &[h.as_bytes(), &[0u8; 240]]);
    message(
        read_volume_file(&p, None).unwrap_err(),
        &p,
        "type",
        &["not supported", "32-bit integers"],
    );

    let p = dir.join("long.mha");
    let h = met_header(ScalarType::U8, Endian::Little, "", "LOCAL")
        .replace("MET_UCHAR", "MET_LONG_LONG");
    write(&p, &[h.as_bytes(), &[0u8; 240]]);
    message(
        read_volume_file(&p, None).unwrap_err(),
        &p,
        "ElementType",
        &["MET_LONG_LONG", "expected MET_UCHAR"],
    );

    for encoding in ["bzip2", "hex"] {
        let p = dir.join(format!("{encoding}.nrrd"));
        write(
            &p,
            &[
                nrrd_header(ScalarType::U8, Endian::Little, encoding, "\n").as_bytes(),
                &[0u8; 30],
            ],
        );
        message(
            read_volume_file(&p, None).unwrap_err(),
            &p,
            "encoding",
            &[
                &format!("`{encoding}` is not supported"),
                "expected raw, gzip",
            ],
        );
    }

    let p = dir.join("bad.nrrd");
    write(
        &p,
        &[
            nrrd_header(ScalarType::U8, Endian::Little, "gzip", "\n").as_bytes(),
            &[0u8; 30],
        ],
    );
    message(
        read_volume_file(&p, None).unwrap_err(),
        &p,
        "encoding",
        &["does not decompress"],
    );

    let p = dir.join("magic.nrrd");
    write(&p, &[b"NRRD0009\n"]);
    message(
        read_volume_file(&p, None).unwrap_err(),
        &p,
        "magic",
        &["NRRD0001"],
    );
}

#[test]
fn zero_or_negative_sizes() {
    let dir = temp_dir("sizes");
    for (sizes, shown) in [("5 0 2", "size 0"), ("5 3 -2", "size -2")] {
        let p = dir.join(format!("{}.nrrd", sizes.replace(' ', "_")));
        let h = nrrd_header(ScalarType::U8, Endian::Little, "raw", "\n").replace("5 3 2", sizes);
        write(&p, &[h.as_bytes()]);
        message(
            read_volume_file(&p, None).unwrap_err(),
            &p,
            "sizes",
            &[shown, "must be positive"],
        );
        let p = dir.join(format!("{}.mha", sizes.replace(' ', "_")));
        let h = met_header(ScalarType::U8, Endian::Little, "", "LOCAL").replace("5 3 2", sizes);
        write(&p, &[h.as_bytes()]);
        message(
            read_volume_file(&p, None).unwrap_err(),
            &p,
            "DimSize",
            &[shown, "must be positive"],
        );
    }
    let p = dir.join("spacing.nrrd");
    let h = nrrd_header(ScalarType::U8, Endian::Little, "raw", "spacings: 1 0 1\n\n");
    write(&p, &[h.as_bytes(), &[0u8; 30]]);
    message(
        read_volume_file(&p, None).unwrap_err(),
        &p,
        "spacings",
        &["finite and positive"],
    );
}

#[test]
fn nan_and_inf_are_rejected_with_the_voxel() {
    let dir = temp_dir("nan");
    for (bad, t) in [
        (f64::NAN, ScalarType::F32),
        (f64::INFINITY, ScalarType::F64),
    ] {
        let mut values = vec![0.5; 30];
        values[2 + 5] = bad;
        let p = dir.join(format!("{}.nrrd", t.name()));
        let data = encode(t, &values, Endian::Little);
        write(
            &p,
            &[
                nrrd_header(t, Endian::Little, "raw", "\n").as_bytes(),
                &data,
            ],
        );
        message(
            read_volume_file(&p, None).unwrap_err(),
            &p,
            "data",
            &["voxel (2, 1, 0)", "must be finite"],
        );
    }
}

/// The values of a grid read with `TypeRange` from u8 storage, as bytes again.
fn u8_values(v: &lightprop_scene::LoadedVolume) -> Vec<f32> {
    match &v.grid.data {
        GridData::U8(b) => b.iter().map(|&x| f32::from(x)).collect(),
        GridData::F32(f) => f.iter().map(|&x| (x * 255.0).round()).collect(),
        GridData::U16(_) => panic!("u8 data"),
    }
}

#[test]
fn rotated_and_permuted_grids_are_resampled_onto_axis_aligned_ones() {
    let dir = temp_dir("aligned");
    let bytes: Vec<u8> = (0..30u8).collect();
    // x and y swapped: the resampled grid is the file's transposed, voxel for voxel (its
    // centres fall on the file's).
    let p = dir.join("swap.mha");
    let extra = "TransformMatrix = 0 1 0 1 0 0 0 0 1\n";
    write(
        &p,
        &[
            met_header(ScalarType::U8, Endian::Little, extra, "LOCAL").as_bytes(),
            &bytes,
        ],
    );
    let v = read_volume_file(&p, Some(Normalize::TypeRange)).unwrap();
    assert_eq!(v.grid.dims, UVec3::new(DIMS.y, DIMS.x, DIMS.z));
    let got = u8_values(&v);
    for z in 0..DIMS.z {
        for y in 0..DIMS.x {
            for x in 0..DIMS.y {
                let want = bytes[(y + DIMS.x * (x + DIMS.y * z)) as usize];
                let i = (x + DIMS.y * (y + DIMS.x * z)) as usize;
                assert_eq!(got[i], f32::from(want), "({x}, {y}, {z})");
            }
        }
    }
    assert!(v.note.unwrap().contains("resampled"));

    // Turned 45 degrees about z: the box grows to hold the turned cells, and each voxel is the
    // trilinear value of the file's grid at its centre (exact for these linear values away
    // from the edges), density 0 outside.
    let p = dir.join("rot.nrrd");
    let (c, s) = (
        std::f64::consts::FRAC_1_SQRT_2,
        std::f64::consts::FRAC_1_SQRT_2,
    );
    let extra = format!(
        "space directions: ({c},{s},0) ({},{c},0) (0,0,1)\nspace origin: (1,2,3)\n\n",
        -s
    );
    write(
        &p,
        &[
            nrrd_header(ScalarType::U8, Endian::Little, "raw", &extra).as_bytes(),
            &bytes,
        ],
    );
    let v = read_volume_file(&p, Some(Normalize::TypeRange)).unwrap();
    let got = u8_values(&v);
    let (mut inside, mut outside) = (0, 0);
    for z in 0..v.grid.dims.z {
        for y in 0..v.grid.dims.y {
            for x in 0..v.grid.dims.x {
                let w = v.origin.as_dvec3() + glam::DVec3::new(x as f64, y as f64, z as f64);
                let d = w - glam::DVec3::new(1.0, 2.0, 3.0);
                // Back into the file's index space (the rotation's inverse).
                let q = glam::DVec3::new(c * d.x + s * d.y, -s * d.x + c * d.y, d.z);
                let i = (x + v.grid.dims.x * (y + v.grid.dims.y * z)) as usize;
                let interior = q.x >= 0.0
                    && q.y >= 0.0
                    && q.z >= 0.0
                    && q.x <= f64::from(DIMS.x - 1)
                    && q.y <= f64::from(DIMS.y - 1)
                    && q.z <= f64::from(DIMS.z - 1);
                if interior {
                    let want = q.x + f64::from(DIMS.x) * (q.y + f64::from(DIMS.y) * q.z);
                    assert!(
                        (f64::from(got[i]) - want).abs() < 0.6,
                        "({x}, {y}, {z}): {} vs {want}",
                        got[i]
                    );
                    inside += 1;
                } else if q.x < -0.5
                    || q.y < -0.5
                    || q.x > f64::from(DIMS.x) - 0.5
                    || q.y > f64::from(DIMS.y) - 0.5
                {
                    assert_eq!(got[i], 0.0, "outside the turned grid at ({x}, {y}, {z})");
                    outside += 1;
                }
            }
        }
    }
    assert!(
        inside >= 8 && outside >= 8,
        "{inside} inside, {outside} outside"
    );

    // Axis vectors that do not span a volume, and a turned grid so thin along one axis that
    // resampling at its spacing would multiply the voxels: errors that say so.
    let p = dir.join("flat.nrrd");
    write(
        &p,
        &[
            nrrd_header(
                ScalarType::U8,
                Endian::Little,
                "raw",
                "space directions: (1,1,0) (2,2,0) (0,0,1)\n\n",
            )
            .as_bytes(),
            &bytes,
        ],
    );
    message(
        read_volume_file(&p, None).unwrap_err(),
        &p,
        "space directions",
        &["independent"],
    );
    let p = dir.join("thin.nrrd");
    write(
        &p,
        &[
            nrrd_header(
                ScalarType::U8,
                Endian::Little,
                "raw",
                "space directions: (10,10,0) (-0.01,0.01,0) (0,0,1)\n\n",
            )
            .as_bytes(),
            &bytes,
        ],
    );
    message(
        read_volume_file(&p, None).unwrap_err(),
        &p,
        "space directions",
        &["times as many voxels"],
    );
}

#[test]
fn non_3d_grids() {
    let dir = temp_dir("non3d");
    let p = dir.join("2d.nrrd");
    let h = "NRRD0004\ntype: uchar\ndimension: 2\nsizes: 5 3\nencoding: raw\n\n";
    write(&p, &[h.as_bytes(), &[0u8; 15]]);
    message(
        read_volume_file(&p, None).unwrap_err(),
        &p,
        "dimension",
        &["expected `dimension: 3`"],
    );

    let p = dir.join("4d.nrrd");
    let h = "NRRD0004\ntype: uchar\ndimension: 4\nsizes: 2 5 3 2\nencoding: raw\n\n";
    write(&p, &[h.as_bytes(), &[0u8; 60]]);
    message(
        read_volume_file(&p, None).unwrap_err(),
        &p,
        "dimension",
        &["leading axis of size 1"],
    );

    let p = dir.join("typo.nrrd");
    let h = nrrd_header(ScalarType::U8, Endian::Little, "raw", "spacngs: 1 1 1\n\n");
    write(&p, &[h.as_bytes(), &[0u8; 30]]);
    message(
        read_volume_file(&p, None).unwrap_err(),
        &p,
        "spacngs",
        &["unknown NRRD field"],
    );
}

#[test]
fn scene_level_mistakes() {
    let dir = temp_dir("scene");
    let parse = |volume: &str| {
        Scene::parse(
            &format!(
                "Scene(camera: Perspective(eye: (0, 0, 20), target: (0, 0, 0), fov_y_deg: 30),
                       lights: [Directional(direction: (0, -1, 0), irradiance: (1, 1, 1))],
                       volumes: [{volume}])"
            ),
            "bad.ron",
            &dir,
        )
    };
    let e = parse("Volume(data: File(path: \"head.vtk\"))")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bad.ron") && e.contains("volumes[0].data.path") && e.contains("expected .nrrd"),
        "{e}"
    );
    let e = parse("Volume(data: File(path: \"a.nrrd\", normalize: Window(3, 3)))")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("volumes[0].data.normalize") && e.contains("min < max"),
        "{e}"
    );
    let e = parse("Volume(data: Raw(path: \"a.raw\", dims: (4, 0, 4), type: U8))")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("volumes[0].data.dims") && e.contains("positive"),
        "{e}"
    );
    let e = parse("Volume(data: Procedural((kind: Homogeneous)))")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("volumes[0].bounds") && e.contains("missing"),
        "{e}"
    );
    let e = parse("Volume(data: File(path: \"a.nrrd\", nomralize: Auto))")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("bad.ron:1:") || e.starts_with("bad.ron:"),
        "{e}"
    );
    assert!(e.contains("nomralize"), "{e}");
    let e = parse("Volume(data: File(path: \"gone.nrrd\"), shading: Gradient(shininess: 0.5))")
        .unwrap_err()
        .to_string();
    assert!(e.contains("volumes[0].shading.shininess"), "{e}");

    let s = parse("Volume(data: File(path: \"gone.nrrd\"))").unwrap();
    let e = Medium::from_scene(&s).unwrap_err().to_string();
    assert!(e.contains("bad.ron") && e.contains("gone.nrrd"), "{e}");

    let p = dir.join("detached.nhdr");
    write(
        &p,
        &[nrrd_header(
            ScalarType::U8,
            Endian::Little,
            "raw",
            "data file: nowhere.raw\n",
        )
        .as_bytes()],
    );
    let e = read_volume_file(&p, None).unwrap_err().to_string();
    assert!(
        e.contains("detached.nhdr") && e.contains("nowhere.raw"),
        "{e}"
    );
}
