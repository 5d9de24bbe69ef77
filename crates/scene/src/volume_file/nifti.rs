//! NIfTI-1 (`.nii`, `.nii.gz`; single-file images with magic `n+1`): the 348-byte binary
//! header in either byte order, its dims, datatype, voxel offset and value scaling, and its
//! affine (the sform when set, else the qform, else the voxel spacing alone). A grid whose
//! axes are the world's (spacings that may be negative) is read as it is; a rotated or
//! permuted one is resampled onto an axis-aligned grid, as for every format.

use super::{ByteSkip, Encoding, Endian, Field, Header, Normalize, Piece, ScalarType};
use crate::error::SceneError;
use glam::{DMat3, DQuat, DVec3, UVec3};
use std::io::Read;
use std::path::Path;

/// Bytes of a NIfTI-1 header.
const HEADER_BYTES: usize = 348;

fn err(path: &Path, field: &str, message: impl Into<String>) -> SceneError {
    SceneError::volume_file(path, None, field, message)
}

/// Whether `path` is gzip-compressed NIfTI (`.nii.gz`).
pub(crate) fn is_gzip(path: &Path) -> bool {
    path.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.to_ascii_lowercase().ends_with(".nii.gz"))
}

/// The header's first 348 bytes, decompressed for `.nii.gz`.
fn header_bytes(path: &Path, referrer: &str) -> Result<Vec<u8>, SceneError> {
    let io = |source| SceneError::Io {
        file: referrer.to_string(),
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let mut bytes = Vec::with_capacity(HEADER_BYTES);
    let read = if is_gzip(path) {
        flate2::read::GzDecoder::new(file)
            .take(HEADER_BYTES as u64)
            .read_to_end(&mut bytes)
    } else {
        file.take(HEADER_BYTES as u64).read_to_end(&mut bytes)
    };
    read.map_err(|e| {
        err(
            path,
            "header",
            format!("cannot read the NIfTI header ({e}); is it a .nii or .nii.gz file?"),
        )
    })?;
    if bytes.len() < HEADER_BYTES {
        return Err(err(
            path,
            "header",
            format!(
                "the file ends after {} bytes, inside the {HEADER_BYTES}-byte NIfTI-1 header",
                bytes.len()
            ),
        ));
    }
    Ok(bytes)
}

struct Fields<'a> {
    b: &'a [u8],
    endian: Endian,
}

impl Fields<'_> {
    fn i16(&self, at: usize) -> i16 {
        let v = [self.b[at], self.b[at + 1]];
        match self.endian {
            Endian::Little => i16::from_le_bytes(v),
            Endian::Big => i16::from_be_bytes(v),
        }
    }

    fn i32(&self, at: usize) -> i32 {
        let v = [self.b[at], self.b[at + 1], self.b[at + 2], self.b[at + 3]];
        match self.endian {
            Endian::Little => i32::from_le_bytes(v),
            Endian::Big => i32::from_be_bytes(v),
        }
    }

    fn f32(&self, at: usize) -> f64 {
        f64::from(f32::from_bits(self.i32(at) as u32))
    }
}

/// The header of a NIfTI-1 file, and the value scaling (slope, intercept) its voxels take.
pub(crate) fn parse(path: &Path, referrer: &str) -> Result<(Header, (f64, f64)), SceneError> {
    let b = header_bytes(path, referrer)?;
    let le = i32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    let be = i32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    let endian = match (le, be) {
        (348, _) => Endian::Little,
        (_, 348) => Endian::Big,
        (540, _) | (_, 540) => {
            return Err(err(
                path,
                "sizeof_hdr",
                "this is a NIfTI-2 file (a 540-byte header); lightprop reads NIfTI-1: convert \
                 it (e.g. `nibabel.Nifti1Image`)",
            ));
        }
        _ => {
            return Err(err(
                path,
                "sizeof_hdr",
                format!("{le}: not a NIfTI-1 file (its first field must be 348)"),
            ));
        }
    };
    let f = Fields { b: &b, endian };
    let magic = &b[344..348];
    if magic != b"n+1\0" {
        return Err(err(
            path,
            "magic",
            if magic == b"ni1\0" {
                "a NIfTI .hdr/.img pair is not read; save the image as one .nii file".to_owned()
            } else {
                format!("{magic:?}: not a single-file NIfTI-1 image (magic `n+1`)")
            },
        ));
    }
    let dim: Vec<i16> = (0..8).map(|i| f.i16(40 + 2 * i)).collect();
    let rank = dim[0];
    if !(1..=7).contains(&rank) {
        return Err(err(path, "dim", format!("dim[0] = {rank}: must be 1 to 7")));
    }
    let size = |i: usize| if (i as i16) <= rank { dim[i] } else { 1 };
    if (4..=rank as usize).any(|i| size(i) > 1) {
        return Err(err(
            path,
            "dim",
            format!(
                "{:?}: the image has more than three dimensions (time points or components); \
                 lightprop reads one 3D volume: extract one (e.g. `fslroi`)",
                &dim[1..=rank as usize]
            ),
        ));
    }
    if (1..=3).any(|i| size(i) < 1) {
        return Err(err(
            path,
            "dim",
            format!("{:?}: every size must be positive", &dim[1..4]),
        ));
    }
    let dims = UVec3::new(size(1) as u32, size(2) as u32, size(3) as u32);
    let datatype = f.i16(70);
    let scalar = match datatype {
        2 => ScalarType::U8,
        4 => ScalarType::I16,
        8 => ScalarType::I32,
        16 => ScalarType::F32,
        64 => ScalarType::F64,
        256 => ScalarType::I8,
        512 => ScalarType::U16,
        768 => ScalarType::U32,
        other => {
            return Err(err(
                path,
                "datatype",
                format!(
                    "{other}: lightprop reads uint8 (2), int16 (4), int32 (8), float32 (16), \
                     float64 (64), int8 (256), uint16 (512) and uint32 (768) images"
                ),
            ));
        }
    };
    let vox_offset = f.f32(108);
    if !(vox_offset.is_finite() && vox_offset >= HEADER_BYTES as f64 && vox_offset < 1e12) {
        return Err(err(
            path,
            "vox_offset",
            format!("{vox_offset}: the data must start at byte 348 or later"),
        ));
    }
    let pixdim: Vec<f64> = (0..8).map(|i| f.f32(76 + 4 * i)).collect();
    let spacing = DVec3::new(pixdim[1], pixdim[2], pixdim[3]).abs();
    let (qform, sform) = (f.i16(252), f.i16(254));
    let (m, offset, which) = if sform > 0 {
        let row = |at: usize| DVec3::new(f.f32(at), f.f32(at + 4), f.f32(at + 8));
        let (x, y, z) = (row(280), row(296), row(312));
        (
            DMat3::from_cols(x, y, z).transpose(),
            DVec3::new(f.f32(292), f.f32(308), f.f32(324)),
            "srow_x, srow_y, srow_z (the sform)",
        )
    } else if qform > 0 {
        let (qb, qc, qd) = (f.f32(256), f.f32(260), f.f32(264));
        let qa = (1.0 - (qb * qb + qc * qc + qd * qd)).max(0.0).sqrt();
        let r = DMat3::from_quat(DQuat::from_xyzw(qb, qc, qd, qa));
        let qfac = if pixdim[0] < 0.0 { -1.0 } else { 1.0 };
        let s = DVec3::new(spacing.x, spacing.y, spacing.z * qfac);
        (
            r * DMat3::from_diagonal(s),
            DVec3::new(f.f32(268), f.f32(272), f.f32(276)),
            "quatern_b, quatern_c, quatern_d (the qform)",
        )
    } else {
        (DMat3::from_diagonal(spacing), DVec3::ZERO, "pixdim")
    };
    // Column i is where one step along the grid's axis i goes in the world.
    let cols = [m.x_axis, m.y_axis, m.z_axis].map(|c| c.to_array());
    let (signed, directions) = super::axes(path, &Field::new(which, None), cols)?;
    let slope = f.f32(112);
    let inter = f.f32(116);
    // A slope of 0 means no scaling (the standard's rule).
    let scaling = if slope != 0.0 && slope.is_finite() && inter.is_finite() {
        (slope, inter)
    } else {
        (1.0, 0.0)
    };
    let field = |n: &str| Field::new(n, None);
    let gzip = is_gzip(path);
    let header = Header {
        path: path.to_path_buf(),
        referrer: referrer.to_string(),
        dims,
        scalar,
        endian,
        spacing: signed,
        origin: offset,
        encoding: if gzip { Encoding::Gzip } else { Encoding::Raw },
        skip_decoded: gzip,
        pieces: vec![Piece {
            path: path.to_path_buf(),
            start: 0,
            line_skip: 0,
            byte_skip: ByteSkip::Bytes(vox_offset as usize),
            compressed_size: None,
        }],
        sizes_field: field("dim"),
        type_field: field("datatype"),
        encoding_field: field("path"),
        skip_field: field("vox_offset"),
        origin_field: field(which),
        spacing_field: field(which),
        directions,
    };
    Ok((header, scaling))
}

/// `normalize` given in the image's real values (`slope * stored + intercept`) as the same
/// mapping of stored values. `TypeRange` and `Auto` are unchanged by a linear map with a
/// positive slope; a negative slope swaps a window's ends.
pub(crate) fn stored_normalize(
    normalize: Option<Normalize>,
    (slope, inter): (f64, f64),
) -> Option<Normalize> {
    match normalize {
        Some(Normalize::Window(lo, hi)) if (slope, inter) != (1.0, 0.0) => {
            let (a, b) = ((lo - inter) / slope, (hi - inter) / slope);
            Some(Normalize::Window(a.min(b), a.max(b)))
        }
        n => n,
    }
}
