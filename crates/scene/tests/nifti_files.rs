//! NIfTI-1 files written by nibabel (tests/data/nifti/make_nifti.py): the same 5 x 3 x 2 int16
//! grid through an sform with value scaling, a gzip file whose qform runs x backwards, and a
//! big-endian file must read as the same voxels in the same world box; rotated and 4D images
//! are refused with what to do; damaged files give errors that name them.
use glam::{UVec3, Vec3};
use lightprop_scene::{GridData, Normalize, read_volume_file};
use std::path::{Path, PathBuf};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data/nifti")
        .join(name)
}

/// The stored value at voxel (x, y, z) of the x-ascending grid, as make_nifti.py wrote it.
fn value(x: u32, y: u32, z: u32) -> f64 {
    f64::from(100 * x + 10 * y + z) - 50.0
}

/// The grid's values back in file units from u16 storage (int16 shifted by 32768).
fn values(g: &GridData) -> Vec<f64> {
    match g {
        GridData::U16(v) => v.iter().map(|&u| f64::from(u) - 32768.0).collect(),
        // Resampled grids keep the u16 units as f32.
        GridData::F32(v) => v
            .iter()
            .map(|&u| f64::from(u) * 65535.0 - 32768.0)
            .collect(),
        GridData::U8(_) => panic!("int16 data is stored as u16"),
    }
}

#[test]
fn sform_qform_and_big_endian_files_read_as_the_same_grid_in_the_same_place() {
    for file in ["grid_sform.nii", "grid_qform.nii.gz", "grid_big.nii"] {
        let v = read_volume_file(&data(file), Some(Normalize::TypeRange))
            .unwrap_or_else(|e| panic!("{file}: {e}"));
        assert_eq!(v.grid.dims, UVec3::new(5, 3, 2), "{file}");
        let got = values(&v.grid.data);
        for z in 0..2 {
            for y in 0..3 {
                for x in 0..5 {
                    let i = (x + 5 * (y + 3 * z)) as usize;
                    assert_eq!(got[i], value(x, y, z), "{file} at ({x}, {y}, {z})");
                }
            }
        }
        assert!(
            (v.spacing - Vec3::new(0.5, 0.75, 2.0)).abs().max_element() < 1e-5,
            "{file}"
        );
        assert!(
            (v.origin - Vec3::new(10.0, -20.0, 30.0))
                .abs()
                .max_element()
                < 1e-4,
            "{file}: first voxel centre {}",
            v.origin
        );
    }
}

#[test]
fn a_window_is_in_the_images_scaled_values() {
    // grid_sform.nii scales stored values by 2x + 1: real values run from -99 to 763.
    let stored = read_volume_file(&data("grid_big.nii"), Some(Normalize::Window(-50.0, 381.0)));
    let scaled = read_volume_file(
        &data("grid_sform.nii"),
        Some(Normalize::Window(-99.0, 763.0)),
    );
    let (a, b) = (stored.unwrap(), scaled.unwrap());
    assert!((a.window.0 - b.window.0).abs() < 1e-6 && (a.window.1 - b.window.1).abs() < 1e-6);
}

fn error(name: &str) -> String {
    let p = data(name);
    let e = read_volume_file(&p, None).unwrap_err().to_string();
    assert!(e.contains(&p.display().to_string()), "names the file: {e}");
    e
}

#[test]
fn a_rotated_image_is_resampled_where_its_voxels_are() {
    // rotated.nii: the grid turned 30 degrees about z (make_nifti.py). Its values are linear
    // in the voxel index, so every resampled voxel whose centre falls inside the file's voxel
    // centres must hold the value there.
    let v = read_volume_file(&data("rotated.nii"), Some(Normalize::TypeRange)).unwrap();
    assert!(
        v.note.as_deref().unwrap().contains("resampled"),
        "{:?}",
        v.note
    );
    let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    let m = glam::DMat3::from_cols(
        glam::DVec3::new(c, s, 0.0) * 0.5,
        glam::DVec3::new(-s, c, 0.0) * 0.75,
        glam::DVec3::new(0.0, 0.0, 2.0),
    );
    let inverse = m.inverse();
    let got = values(&v.grid.data);
    let d = v.grid.dims;
    let mut checked = 0;
    for z in 0..d.z {
        for y in 0..d.y {
            for x in 0..d.x {
                let w = v.origin.as_dvec3()
                    + glam::DVec3::new(x as f64, y as f64, z as f64) * f64::from(v.spacing.x);
                let q = inverse * (w - glam::DVec3::new(10.0, -20.0, 30.0));
                if q.min_element() < 0.0 || q.x > 4.0 || q.y > 2.0 || q.z > 1.0 {
                    continue;
                }
                let want = 100.0 * q.x + 10.0 * q.y + q.z - 50.0;
                let i = (x + d.x * (y + d.y * z)) as usize;
                assert!(
                    (got[i] - want).abs() < 0.05,
                    "({x}, {y}, {z}): {} vs {want}",
                    got[i]
                );
                checked += 1;
            }
        }
    }
    assert!(checked >= 20, "only {checked} voxels fell inside");
}

#[test]
fn images_it_cannot_hold_say_what_to_do() {
    let e = error("series.nii");
    assert!(e.contains("more than three dimensions"), "{e}");
}

#[test]
fn damaged_files_give_errors_that_name_them() {
    let dir = std::env::temp_dir().join(format!("lightprop-nifti-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = std::fs::read(data("grid_sform.nii")).unwrap();
    let mut cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("empty.nii", Vec::new(), "inside the 348-byte"),
        ("short.nii", good[..200].to_vec(), "inside the 348-byte"),
        ("nodata.nii", good[..360].to_vec(), "short"),
        (
            "text.nii",
            b"Scene(camera: ...)".repeat(30),
            "not a NIfTI-1 file",
        ),
    ];
    let mut two = good.clone();
    two[0..4].copy_from_slice(&540i32.to_le_bytes());
    cases.push(("two.nii", two, "NIfTI-2"));
    let mut pair = good.clone();
    pair[344..348].copy_from_slice(b"ni1\0");
    cases.push(("pair.nii", pair, ".hdr/.img"));
    let mut complex = good.clone();
    complex[70..72].copy_from_slice(&32i16.to_le_bytes());
    cases.push(("complex.nii", complex, "datatype"));
    let mut huge = good.clone();
    for d in 1..4 {
        huge[40 + 2 * d..42 + 2 * d].copy_from_slice(&32767i16.to_le_bytes());
    }
    cases.push(("huge.nii", huge, "dim"));
    let mut offset = good.clone();
    offset[108..112].copy_from_slice(&f32::NAN.to_le_bytes());
    cases.push(("offset.nii", offset, "vox_offset"));
    for (name, bytes, want) in cases {
        let p = dir.join(name);
        std::fs::write(&p, &bytes).unwrap();
        let e = read_volume_file(&p, None).unwrap_err().to_string();
        assert!(e.contains(&p.display().to_string()), "{name}: {e}");
        assert!(e.contains(want), "{name}: `{want}` not in: {e}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
