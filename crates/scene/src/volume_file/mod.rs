//! Volume files: NRRD (`.nrrd` with attached data, `.nhdr` with a detached data file),
//! MetaImage (`.mhd` with a data file, `.mha` with local data) and raw grids whose layout the
//! scene gives. Each format reader turns its header into a [`Header`]; one decoder then reads
//! the voxels, checks their count and values, and stores them in a [`GridData`] type the GPU
//! can filter: 8-bit types as u8, 16-bit types as u16 (signed ones shifted by their minimum,
//! which is exact), wider and float types as f32.

mod metaimage;
mod nifti;
mod nrrd;
mod raw;
mod vdb;

pub use raw::RawLayout;

use crate::error::SceneError;
use crate::grid::{DensityGrid, GridData};
use crate::spec::Aabb;
use glam::{DMat3, DVec3, UVec3, Vec3};
use serde::{Deserialize, Serialize};
use std::io::Read;
use std::path::{Path, PathBuf};

/// A voxel type as a file stores it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ScalarType {
    U8,
    I8,
    U16,
    I16,
    U32,
    I32,
    F32,
    F64,
}

impl ScalarType {
    /// Bytes per value.
    pub fn size(self) -> usize {
        match self {
            ScalarType::U8 | ScalarType::I8 => 1,
            ScalarType::U16 | ScalarType::I16 => 2,
            ScalarType::U32 | ScalarType::I32 | ScalarType::F32 => 4,
            ScalarType::F64 => 8,
        }
    }

    /// Name used in messages.
    pub fn name(self) -> &'static str {
        match self {
            ScalarType::U8 => "uint8",
            ScalarType::I8 => "int8",
            ScalarType::U16 => "uint16",
            ScalarType::I16 => "int16",
            ScalarType::U32 => "uint32",
            ScalarType::I32 => "int32",
            ScalarType::F32 => "float32",
            ScalarType::F64 => "float64",
        }
    }

    /// Whether values are floating point.
    pub fn is_float(self) -> bool {
        matches!(self, ScalarType::F32 | ScalarType::F64)
    }

    /// The range [`Normalize::TypeRange`] maps onto [0, 1]: the integer type's full range;
    /// [0, 1] for float data, which is then used as stored.
    pub fn type_range(self) -> (f64, f64) {
        match self {
            ScalarType::U8 => (0.0, u8::MAX as f64),
            ScalarType::I8 => (i8::MIN as f64, i8::MAX as f64),
            ScalarType::U16 => (0.0, u16::MAX as f64),
            ScalarType::I16 => (i16::MIN as f64, i16::MAX as f64),
            ScalarType::U32 => (0.0, u32::MAX as f64),
            ScalarType::I32 => (i32::MIN as f64, i32::MAX as f64),
            ScalarType::F32 | ScalarType::F64 => (0.0, 1.0),
        }
    }

    /// What a volume without `normalize` uses: the type range for integers, the data's own
    /// range for float data (whose units are arbitrary).
    pub fn default_normalize(self) -> Normalize {
        if self.is_float() {
            Normalize::Auto
        } else {
            Normalize::TypeRange
        }
    }
}

/// Byte order of multi-byte values.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Endian {
    #[default]
    Little,
    Big,
}

/// How a file's values map onto normalized density: the chosen range maps linearly onto
/// [0, 1] and values outside it clamp to its ends.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Normalize {
    /// The integer type's full range (u16: [0, 65535], i16: [-32768, 32767]); float data is
    /// used as stored.
    TypeRange,
    /// [min, max] in the file's own units.
    Window(f64, f64),
    /// The data's own minimum and maximum.
    Auto,
}

impl Normalize {
    pub(crate) fn validate(&self) -> Result<(), String> {
        match *self {
            Normalize::Window(lo, hi) if !(lo.is_finite() && hi.is_finite() && lo < hi) => Err(
                format!("Window({lo}, {hi}): min and max must be finite with min < max"),
            ),
            _ => Ok(()),
        }
    }
}

/// The volume file formats, chosen by file extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VolumeFormat {
    /// `.nrrd` (attached data) or `.nhdr` (detached header).
    Nrrd,
    /// `.mha` (local data) or `.mhd` (header with a data file).
    MetaImage,
    /// `.vdb`: an OpenVDB file's float grid, made dense.
    OpenVdb,
    /// `.nii` or `.nii.gz`: a single-file NIfTI-1 image.
    Nifti,
}

impl VolumeFormat {
    /// The format a path's extension names, if any (case-insensitive).
    pub fn of(path: &Path) -> Option<VolumeFormat> {
        if nifti::is_gzip(path) {
            return Some(VolumeFormat::Nifti);
        }
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "nrrd" | "nhdr" => Some(VolumeFormat::Nrrd),
            "mha" | "mhd" => Some(VolumeFormat::MetaImage),
            "vdb" => Some(VolumeFormat::OpenVdb),
            "nii" => Some(VolumeFormat::Nifti),
            _ => None,
        }
    }
}

/// What the volume file extensions are, for messages.
pub(crate) const EXTENSIONS: &str = ".nrrd, .nhdr (NRRD), .mha or .mhd (MetaImage), .vdb (OpenVDB)";

/// A volume read into memory, before it is placed in a scene.
#[derive(Clone, Debug)]
pub struct LoadedVolume {
    /// Voxels, x fastest; axes the header runs backwards are flipped into ascending order.
    pub grid: DensityGrid,
    /// The type the file stores.
    pub scalar: ScalarType,
    /// Voxel spacing in file units (positive).
    pub spacing: Vec3,
    /// Centre of the first voxel (lowest coordinates) in file units.
    pub origin: Vec3,
    /// The normalization range in the grid's own normalized units (what
    /// [`GridData::value`] returns): `window.0` maps to density 0, `window.1` to 1.
    pub window: (f32, f32),
    /// What was converted on load (type changes, the range `Auto` found), for the summary.
    pub note: Option<String>,
    /// The header and data files read.
    pub files: Vec<PathBuf>,
}

impl LoadedVolume {
    /// The box whose voxel centres sit at `origin + i * spacing`, times `scale`.
    pub fn bounds(&self, scale: f32) -> Aabb {
        let half = self.spacing * 0.5;
        Aabb {
            min: (self.origin - half) * scale,
            max: (self.origin + self.grid.dims.as_vec3() * self.spacing - half) * scale,
        }
    }
}

/// Read a NRRD or MetaImage file (format by extension). `normalize: None` uses the type's
/// default ([`ScalarType::default_normalize`]).
pub fn read_volume_file(
    path: &Path,
    normalize: Option<Normalize>,
) -> Result<LoadedVolume, SceneError> {
    read_volume_file_for(path, normalize, None, &path.display().to_string())
}

/// As [`read_volume_file`]; `referrer` names who asked for the file in I/O errors.
pub(crate) fn read_volume_file_for(
    path: &Path,
    normalize: Option<Normalize>,
    grid: Option<&str>,
    referrer: &str,
) -> Result<LoadedVolume, SceneError> {
    match VolumeFormat::of(path) {
        Some(VolumeFormat::OpenVdb) => vdb::read(path, normalize, grid, referrer),
        Some(VolumeFormat::Nifti) => {
            let (header, scaling) = nifti::parse(path, referrer)?;
            decode(&header, nifti::stored_normalize(normalize, scaling))
        }
        _ => decode(&read_header(path, referrer)?, normalize),
    }
}

/// Read a raw grid whose layout is given.
pub fn read_raw_volume(
    path: &Path,
    layout: &RawLayout,
    normalize: Option<Normalize>,
) -> Result<LoadedVolume, SceneError> {
    read_raw_volume_for(path, layout, normalize, &path.display().to_string())
}

/// As [`read_raw_volume`]; `referrer` names who asked for the file in I/O errors.
pub(crate) fn read_raw_volume_for(
    path: &Path,
    layout: &RawLayout,
    normalize: Option<Normalize>,
    referrer: &str,
) -> Result<LoadedVolume, SceneError> {
    let mut header = layout.header(path)?;
    header.referrer = referrer.to_string();
    decode(&header, normalize)
}

/// The files a volume file consists of: the header and every data file it names.
pub fn volume_file_parts(path: &Path, referrer: &str) -> Result<Vec<PathBuf>, SceneError> {
    if matches!(
        VolumeFormat::of(path),
        Some(VolumeFormat::OpenVdb | VolumeFormat::Nifti)
    ) {
        return Ok(vec![path.to_path_buf()]);
    }
    Ok(read_header(path, referrer)?.files())
}

/// The most bytes of a volume file read as its header: a header ends within them, and
/// attached data is read from the file again, capped by what the header declares.
pub(crate) const HEADER_CAP: u64 = 1 << 20;

/// Bytes a data file may hold beyond what its header declares (line skips, a byte skip of -1,
/// trailing bytes that are then reported exactly as too long).
const DATA_SLACK: u64 = 64 << 20;

fn read_header(path: &Path, referrer: &str) -> Result<Header, SceneError> {
    let io = |source| SceneError::Io {
        file: referrer.to_string(),
        path: path.to_path_buf(),
        source,
    };
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(HEADER_CAP).read_to_end(&mut bytes))
        .map_err(io)?;
    match VolumeFormat::of(path) {
        Some(VolumeFormat::Nrrd) => nrrd::parse(path, &bytes),
        Some(VolumeFormat::MetaImage) => metaimage::parse(path, &bytes),
        Some(VolumeFormat::OpenVdb | VolumeFormat::Nifti) | None => Err(SceneError::volume_file(
            path,
            None,
            "path",
            format!("unknown volume file extension; expected {EXTENSIONS}"),
        )),
    }
}

/// How a file encodes its voxels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Encoding {
    Raw,
    Gzip,
    Zlib,
    Ascii,
}

/// A header field, for messages: its name and line in the header.
#[derive(Clone, Debug)]
pub(crate) struct Field {
    pub name: String,
    pub line: Option<usize>,
}

impl Field {
    pub fn new(name: &str, line: Option<usize>) -> Field {
        Field {
            name: name.to_string(),
            line,
        }
    }
}

/// Where the data starts in a piece, after its line skip.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ByteSkip {
    Bytes(usize),
    /// The data is the last bytes of the file.
    FromEnd,
}

/// The lines of a header read from raw bytes (binary data may follow it): yields
/// (1-based line number, the line without its `\n`, the offset just after it).
pub(crate) fn header_lines(bytes: &[u8]) -> impl Iterator<Item = (usize, &[u8], usize)> {
    let mut pos = 0;
    let mut line_no = 0;
    std::iter::from_fn(move || {
        if pos >= bytes.len() {
            return None;
        }
        let (raw, next) = match bytes[pos..].iter().position(|&b| b == b'\n') {
            Some(n) => (&bytes[pos..pos + n], pos + n + 1),
            None => (&bytes[pos..], bytes.len()),
        };
        pos = next;
        line_no += 1;
        Some((line_no, raw, next))
    })
}

impl ByteSkip {
    /// Parse a header's byte-skip value: a count, or -1 (data at the end of the file) where
    /// `from_end_ok`; otherwise the message says what -1 needs (`needs`).
    pub(crate) fn parse(value: &str, from_end_ok: bool, needs: &str) -> Result<ByteSkip, String> {
        match value.parse::<i64>() {
            Ok(-1) if from_end_ok => Ok(ByteSkip::FromEnd),
            Ok(-1) => Err(format!("-1 (data at the end of the file) needs {needs}")),
            Ok(n) if n >= 0 => Ok(ByteSkip::Bytes(n as usize)),
            _ => Err(format!("`{value}`: expected a non-negative integer or -1")),
        }
    }
}

/// One file (or the header's own tail) holding the next part of the voxels.
#[derive(Clone, Debug)]
pub(crate) struct Piece {
    pub path: PathBuf,
    /// Offset of the data in the file (after an attached header).
    pub start: usize,
    pub line_skip: usize,
    pub byte_skip: ByteSkip,
    /// Length of the compressed stream, when the header gives it.
    pub compressed_size: Option<usize>,
}

/// What a header says about the voxels, in one form for every format.
#[derive(Clone, Debug)]
pub(crate) struct Header {
    /// The header file (or the raw file), named in errors about fields.
    pub path: PathBuf,
    /// Who names the data files, for I/O errors: the header, or the scene for a raw file.
    pub referrer: String,
    pub dims: UVec3,
    pub scalar: ScalarType,
    pub endian: Endian,
    /// Voxel spacing per axis; negative when the axis runs backwards (flipped on load).
    pub spacing: DVec3,
    /// Position of the first stored voxel's centre, file units.
    pub origin: DVec3,
    pub encoding: Encoding,
    /// Whether the byte skip applies to the decompressed data rather than to the file.
    pub skip_decoded: bool,
    pub pieces: Vec<Piece>,
    /// The fields that give the size, the type, the encoding and the skip, for messages.
    pub sizes_field: Field,
    pub type_field: Field,
    pub encoding_field: Field,
    pub skip_field: Field,
    /// The fields that give the origin and the spacing, for messages.
    pub origin_field: Field,
    pub spacing_field: Field,
    /// For a grid whose axes are not the world's: column i is one step along grid axis i in
    /// file units (`spacing` then holds the columns' lengths). The grid is resampled onto an
    /// axis-aligned one on load ([`resample`]).
    pub directions: Option<DMat3>,
}

impl Header {
    fn files(&self) -> Vec<PathBuf> {
        let mut files = vec![self.path.clone()];
        for p in &self.pieces {
            if !files.contains(&p.path) {
                files.push(p.path.clone());
            }
        }
        files
    }

    /// "128 x 128 x 16".
    fn dims_text(&self) -> String {
        format!("{} x {} x {}", self.dims.x, self.dims.y, self.dims.z)
    }

    /// The most bytes read from a piece's file: its offset, skips and declared data (with
    /// room for deflate's worst-case growth, or for ascii text), plus [`DATA_SLACK`].
    fn data_cap(&self, piece: &Piece, per_piece: usize) -> u64 {
        let per_piece = per_piece as u64;
        let data = match self.encoding {
            Encoding::Raw => per_piece,
            Encoding::Gzip | Encoding::Zlib => per_piece.saturating_add(per_piece / 64),
            // A value and its separator: at most 40 characters for any type's full precision.
            Encoding::Ascii => (per_piece / self.scalar.size() as u64).saturating_mul(40),
        };
        let skip = match piece.byte_skip {
            ByteSkip::Bytes(n) => n as u64,
            ByteSkip::FromEnd => 0,
        };
        (piece.start as u64)
            .saturating_add(skip)
            .saturating_add(piece.compressed_size.unwrap_or(0) as u64)
            .saturating_add(data)
            .saturating_add((piece.line_skip as u64).saturating_mul(1 << 16))
            .saturating_add(DATA_SLACK)
    }

    /// Checks what the header declares before anything is read or allocated: the voxels
    /// against the memory budget, and the origin and spacing finite with a box that single
    /// precision holds.
    fn check_declared(&self) -> Result<(), SceneError> {
        // The file's bytes, the decoded values and the stored grid are alive together.
        let need = (self.voxels() as u64).saturating_mul(2 * self.scalar.size() as u64 + 4);
        let what = format!(
            "{} gives {} voxels of {} {}, which",
            self.cite(&self.sizes_field),
            self.dims_text(),
            self.cite(&self.type_field),
            self.scalar.name()
        );
        lightprop_io::check_budget(need, &what).map_err(|m| {
            SceneError::volume_file(
                &self.path,
                self.sizes_field.line,
                self.sizes_field.name.clone(),
                m,
            )
        })?;
        // Coordinates the renderer works with in f32; past 1e15 file units the box's size and
        // its voxel spacing no longer resolve.
        const MAX: f64 = 1e15;
        let o = self.origin;
        if !o.is_finite() || o.abs().max_element() > MAX {
            return Err(SceneError::volume_file(
                &self.path,
                self.origin_field.line,
                self.origin_field.name.clone(),
                format!(
                    "({}, {}, {}): the origin must be finite and within ±{MAX:e} file units; \
                     fix the header's origin",
                    o.x, o.y, o.z
                ),
            ));
        }
        let s = self.spacing.abs();
        let extent = s * self.dims.as_dvec3();
        if !s.is_finite() || extent.max_element() > MAX || s.min_element() < 1e-12 {
            return Err(SceneError::volume_file(
                &self.path,
                self.spacing_field.line,
                self.spacing_field.name.clone(),
                format!(
                    "spacing ({}, {}, {}) over {} voxels: each spacing must be at least 1e-12 \
                     and the grid at most {MAX:e} file units across; fix the header's spacing",
                    s.x,
                    s.y,
                    s.z,
                    self.dims_text()
                ),
            ));
        }
        Ok(())
    }

    fn voxels(&self) -> usize {
        self.dims.x as usize * self.dims.y as usize * self.dims.z as usize
    }

    /// "`sizes` (head.nhdr line 4)".
    fn cite(&self, f: &Field) -> String {
        match f.line {
            Some(l) => format!("`{}` ({} line {l})", f.name, self.path.display()),
            None => format!("`{}`", f.name),
        }
    }

    /// The file a data-size error names: the one data file, or the header for a list.
    fn data_file(&self) -> &Path {
        match self.pieces.as_slice() {
            [one] => &one.path,
            _ => &self.path,
        }
    }

    fn size_error(&self, got: usize, want: usize, unit: &str) -> SceneError {
        let d = self.dims;
        let what = if got < want { "short" } else { "long" };
        SceneError::volume_file(
            self.data_file(),
            None,
            self.sizes_field.name.clone(),
            format!(
                "the data holds {got} {unit}, but {} gives {} x {} x {} voxels of {} {}, which \
                 need {want} {unit}: the data is too {what}",
                self.cite(&self.sizes_field),
                d.x,
                d.y,
                d.z,
                self.cite(&self.type_field),
                self.scalar.name(),
            ),
        )
    }

    /// The decoded data: bytes, or text for the ascii encoding.
    fn read_data(&self) -> Result<Data, SceneError> {
        let want = self.voxels() * self.scalar.size();
        let per_piece = want / self.pieces.len().max(1);
        let mut out = Vec::new();
        for piece in &self.pieces {
            let cap = self.data_cap(piece, per_piece);
            let what = format!(
                "the data of {} {} voxels",
                self.dims_text(),
                self.scalar.name()
            );
            let owned = lightprop_io::read_capped(&piece.path, cap, &what).map_err(|source| {
                SceneError::Io {
                    file: self.referrer.clone(),
                    path: piece.path.clone(),
                    source,
                }
            })?;
            let bytes: &[u8] = &owned;
            if piece.start > bytes.len() {
                return Err(self.size_error(0, per_piece, "bytes"));
            }
            let mut start = piece.start;
            for i in 0..piece.line_skip {
                match bytes[start..].iter().position(|&b| b == b'\n') {
                    Some(n) => start += n + 1,
                    None => {
                        return Err(SceneError::volume_file(
                            &piece.path,
                            None,
                            "line skip",
                            format!(
                                "the data file ends after {i} lines; the header asks to skip {}",
                                piece.line_skip
                            ),
                        ));
                    }
                }
            }
            let skip = |start: usize, len: usize, field: &Field| -> Result<usize, SceneError> {
                match piece.byte_skip {
                    ByteSkip::Bytes(n) if start + n <= len => Ok(start + n),
                    ByteSkip::Bytes(n) => Err(SceneError::volume_file(
                        &piece.path,
                        None,
                        field.name.clone(),
                        format!(
                            "{} skips {n} bytes but only {} follow: the data file is too short",
                            self.cite(field),
                            len - start
                        ),
                    )),
                    ByteSkip::FromEnd if len - start >= per_piece => Ok(len - per_piece),
                    ByteSkip::FromEnd => Err(self.size_error(len - start, per_piece, "bytes")),
                }
            };
            if !self.skip_decoded {
                start = skip(start, bytes.len(), &self.skip_field)?;
            }
            match self.encoding {
                Encoding::Raw | Encoding::Ascii => out.extend_from_slice(&bytes[start..]),
                Encoding::Gzip | Encoding::Zlib => {
                    let end = match piece.compressed_size {
                        Some(n) if start + n <= bytes.len() => start + n,
                        Some(n) => {
                            return Err(SceneError::volume_file(
                                &piece.path,
                                None,
                                "CompressedDataSize",
                                format!(
                                    "the header gives {n} compressed bytes but the file holds {}",
                                    bytes.len() - start
                                ),
                            ));
                        }
                        None => bytes.len(),
                    };
                    let limit = per_piece
                        + match (self.skip_decoded, piece.byte_skip) {
                            (true, ByteSkip::Bytes(n)) => n,
                            _ => 0,
                        };
                    let decoded = self.inflate(&piece.path, &bytes[start..end], limit)?;
                    let from = if self.skip_decoded {
                        skip(0, decoded.len(), &self.skip_field)?
                    } else {
                        0
                    };
                    out.extend_from_slice(&decoded[from..]);
                }
            }
        }
        if self.encoding == Encoding::Ascii {
            return String::from_utf8(out).map(Data::Text).map_err(|e| {
                SceneError::volume_file(
                    self.data_file(),
                    None,
                    self.encoding_field.name.clone(),
                    format!(
                        "{} is ascii but byte {} of the data is not text",
                        self.cite(&self.encoding_field),
                        e.utf8_error().valid_up_to()
                    ),
                )
            });
        }
        if out.len() != want {
            return Err(self.size_error(out.len(), want, "bytes"));
        }
        Ok(Data::Bytes(out))
    }

    /// Decompresses at most `limit` bytes (what the header declares, with a decoded byte
    /// skip): a stream that holds more stops at `limit + 1` bytes and is reported as too
    /// long, so a small file that inflates to gigabytes costs no more than its declared size.
    fn inflate(&self, path: &Path, compressed: &[u8], limit: usize) -> Result<Vec<u8>, SceneError> {
        let mut out = Vec::with_capacity(limit.min(compressed.len().saturating_mul(4) + 4096));
        let take = limit as u64 + 1;
        let (kind, result, used) = match self.encoding {
            Encoding::Gzip => {
                let d = flate2::bufread::MultiGzDecoder::new(compressed);
                let r = d.take(take).read_to_end(&mut out);
                ("gzip", r, compressed.len())
            }
            _ => {
                let mut d = flate2::bufread::ZlibDecoder::new(compressed);
                let r = (&mut d).take(take).read_to_end(&mut out);
                ("zlib", r, d.total_in() as usize)
            }
        };
        let fail = |message: String| {
            SceneError::volume_file(path, None, self.encoding_field.name.clone(), message)
        };
        result.map_err(|e| {
            fail(format!(
                "{} says {kind} but the data does not decompress: {e}",
                self.cite(&self.encoding_field)
            ))
        })?;
        if out.len() > limit {
            return Err(SceneError::volume_file(
                self.data_file(),
                None,
                self.sizes_field.name.clone(),
                format!(
                    "the {kind} data decompresses to more than the {limit} bytes {} and {} \
                     declare ({} voxels of {}{}): the data is too long (lightprop stops \
                     decompressing there)",
                    self.cite(&self.sizes_field),
                    self.cite(&self.type_field),
                    self.dims_text(),
                    self.scalar.name(),
                    if limit > self.voxels() * self.scalar.size() / self.pieces.len().max(1) {
                        ", after the byte skip"
                    } else {
                        ""
                    },
                ),
            ));
        }
        if used < compressed.len() {
            return Err(fail(format!(
                "{} bytes follow the end of the {kind} stream: the data file is too long",
                compressed.len() - used
            )));
        }
        Ok(out)
    }
}

enum Data {
    Bytes(Vec<u8>),
    Text(String),
}

/// A value type a file can hold.
trait Scalar: Copy + Send + Sync + 'static {
    const SIZE: usize;
    fn read(bytes: &[u8], endian: Endian) -> Self;
    fn parse(text: &str) -> Option<Self>;
    fn to_f64(self) -> f64;
    /// The grid form: exact for 8- and 16-bit types (shifted by the type minimum), f32
    /// `(v - lo) / (hi - lo)` otherwise.
    fn store(values: Vec<Self>, lo: f64, hi: f64) -> GridData;
}

fn rescale<T: Scalar>(values: Vec<T>, lo: f64, hi: f64) -> GridData {
    let inv = 1.0 / (hi - lo);
    GridData::F32(
        values
            .into_iter()
            .map(|v| ((v.to_f64() - lo) * inv) as f32)
            .collect(),
    )
}

macro_rules! scalar {
    ($t:ty, $store:expr) => {
        impl Scalar for $t {
            const SIZE: usize = std::mem::size_of::<$t>();
            fn read(bytes: &[u8], endian: Endian) -> Self {
                let mut a = [0u8; std::mem::size_of::<$t>()];
                a.copy_from_slice(bytes);
                match endian {
                    Endian::Little => <$t>::from_le_bytes(a),
                    Endian::Big => <$t>::from_be_bytes(a),
                }
            }
            fn parse(text: &str) -> Option<Self> {
                text.parse().ok()
            }
            fn to_f64(self) -> f64 {
                self as f64
            }
            fn store(values: Vec<Self>, lo: f64, hi: f64) -> GridData {
                let f: fn(Vec<Self>, f64, f64) -> GridData = $store;
                f(values, lo, hi)
            }
        }
    };
}

scalar!(u8, |v, _, _| GridData::U8(v));
scalar!(i8, |v, _, _| GridData::U8(
    v.into_iter().map(|x| (x as u8) ^ 0x80).collect()
));
scalar!(u16, |v, _, _| GridData::U16(v));
scalar!(i16, |v, _, _| GridData::U16(
    v.into_iter().map(|x| (x as u16) ^ 0x8000).collect()
));
scalar!(u32, rescale);
scalar!(i32, rescale);
scalar!(f32, rescale);
scalar!(f64, rescale);

fn decode(header: &Header, normalize: Option<Normalize>) -> Result<LoadedVolume, SceneError> {
    header.check_declared()?;
    let data = header.read_data()?;
    match header.scalar {
        ScalarType::U8 => finish::<u8>(header, data, normalize),
        ScalarType::I8 => finish::<i8>(header, data, normalize),
        ScalarType::U16 => finish::<u16>(header, data, normalize),
        ScalarType::I16 => finish::<i16>(header, data, normalize),
        ScalarType::U32 => finish::<u32>(header, data, normalize),
        ScalarType::I32 => finish::<i32>(header, data, normalize),
        ScalarType::F32 => finish::<f32>(header, data, normalize),
        ScalarType::F64 => finish::<f64>(header, data, normalize),
    }
}

fn parse_text<T: Scalar>(h: &Header, text: &str) -> Result<Vec<T>, SceneError> {
    let want = h.voxels();
    // Each value takes at least two bytes of text (a digit and a separator): never reserve
    // more than the text can hold, whatever the header declares.
    let mut values = Vec::with_capacity(want.min(text.len() / 2 + 1));
    for (i, token) in text.split_ascii_whitespace().enumerate() {
        if i >= want {
            let got = text.split_ascii_whitespace().count();
            return Err(h.size_error(got, want, "values"));
        }
        let v = T::parse(token).ok_or_else(|| {
            SceneError::volume_file(
                h.data_file(),
                None,
                h.type_field.name.clone(),
                format!(
                    "value {i} `{token}` is not a {} as {} says",
                    h.scalar.name(),
                    h.cite(&h.type_field)
                ),
            )
        })?;
        values.push(v);
    }
    if values.len() != want {
        return Err(h.size_error(values.len(), want, "values"));
    }
    Ok(values)
}

fn finish<T: Scalar>(
    h: &Header,
    data: Data,
    normalize: Option<Normalize>,
) -> Result<LoadedVolume, SceneError> {
    let values: Vec<T> = match data {
        Data::Bytes(b) => b
            .chunks_exact(T::SIZE)
            .map(|c| T::read(c, h.endian))
            .collect(),
        Data::Text(t) => parse_text(h, &t)?,
    };
    let dims = h.dims;
    if h.scalar.is_float()
        && let Some(i) = values.iter().position(|v| !v.to_f64().is_finite())
    {
        let (x, y, z) = (
            i as u32 % dims.x,
            (i as u32 / dims.x) % dims.y,
            i as u32 / (dims.x * dims.y),
        );
        return Err(SceneError::volume_file(
            h.data_file(),
            None,
            "data",
            format!(
                "voxel ({x}, {y}, {z}) (value {i} in file order) is {}; {} data must be finite \
                 (lightprop rejects NaN and Inf rather than guess a value: replace them, e.g. \
                 with 0)",
                values[i].to_f64(),
                h.scalar.name()
            ),
        ));
    }
    let values = flip_axes(values, dims, h.spacing.to_array().map(|s| s < 0.0));
    let normalize = normalize.unwrap_or(h.scalar.default_normalize());
    let type_range = h.scalar.type_range();
    let mut notes = Vec::new();
    let (lo, hi) = match normalize {
        Normalize::TypeRange => type_range,
        Normalize::Window(lo, hi) => (lo, hi),
        Normalize::Auto => {
            let (lo, hi) = values
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                    (lo.min(v.to_f64()), hi.max(v.to_f64()))
                });
            if lo < hi {
                notes.push(format!("Auto range [{lo}, {hi}]"));
                (lo, hi)
            } else {
                notes.push(format!(
                    "Auto: every voxel is {lo}, so the type range is used instead"
                ));
                type_range
            }
        }
    };
    let grid = T::store(values, lo, hi);
    let window = match grid {
        GridData::U8(_) | GridData::U16(_) => {
            let unit = |v: f64| ((v - type_range.0) / (type_range.1 - type_range.0)) as f32;
            (unit(lo), unit(hi))
        }
        GridData::F32(_) => (0.0, 1.0),
    };
    if window.1 <= window.0 {
        return Err(SceneError::volume_file(
            &h.path,
            None,
            "normalize",
            format!(
                "the range [{lo}, {hi}] is too narrow for {} data: widen the window",
                h.scalar.name()
            ),
        ));
    }
    match h.scalar {
        ScalarType::I8 => notes.insert(0, "int8 stored as u8 by adding 128, exactly".into()),
        ScalarType::I16 => notes.insert(0, "int16 stored as u16 by adding 32768, exactly".into()),
        ScalarType::U32 | ScalarType::I32 | ScalarType::F64 => notes.insert(
            0,
            format!("{} stored as f32, normalized on load", h.scalar.name()),
        ),
        ScalarType::F32 if (lo, hi) != (0.0, 1.0) => {
            notes.insert(0, "float32 normalized on load".into())
        }
        _ => {}
    }
    let volume = LoadedVolume {
        grid: DensityGrid { dims, data: grid },
        scalar: h.scalar,
        spacing: h.spacing.abs().as_vec3(),
        origin: h.origin.as_vec3()
            + (h.spacing.min(DVec3::ZERO) * (dims.as_dvec3() - 1.0)).as_vec3(),
        window,
        note: (!notes.is_empty()).then(|| notes.join("; ")),
        files: h.files(),
    };
    match h.directions {
        Some(m) => resample(volume, m, h.origin, &h.path, &h.spacing_field),
        None => Ok(volume),
    }
}

/// Reverse the axes marked in `flip` (x fastest order).
fn flip_axes<T: Copy>(values: Vec<T>, dims: UVec3, flip: [bool; 3]) -> Vec<T> {
    if !flip.contains(&true) {
        return values;
    }
    let (nx, ny, nz) = (dims.x as usize, dims.y as usize, dims.z as usize);
    let pick = |i: usize, n: usize, f: bool| if f { n - 1 - i } else { i };
    let mut out = Vec::with_capacity(values.len());
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                let (sx, sy, sz) = (
                    pick(x, nx, flip[0]),
                    pick(y, ny, flip[1]),
                    pick(z, nz, flip[2]),
                );
                out.push(values[sx + nx * (sy + ny * sz)]);
            }
        }
    }
    out
}

/// Parse `n` whitespace-separated numbers of a header field.
pub(crate) fn parse_numbers<T: std::str::FromStr>(
    path: &Path,
    field: &Field,
    value: &str,
    n: usize,
    what: &str,
) -> Result<Vec<T>, SceneError> {
    let tokens: Vec<&str> = value.split_ascii_whitespace().collect();
    let bad = || {
        SceneError::volume_file(
            path,
            field.line,
            field.name.clone(),
            format!("`{value}`: expected {n} {what}"),
        )
    };
    if tokens.len() != n {
        return Err(bad());
    }
    tokens
        .iter()
        .map(|t| t.parse::<T>().map_err(|_| bad()))
        .collect()
}

/// Check sizes parsed as signed integers: every one positive, and the voxel count addressable.
pub(crate) fn positive_sizes(
    path: &Path,
    field: &Field,
    sizes: &[i64],
) -> Result<UVec3, SceneError> {
    for (axis, &s) in sizes.iter().enumerate() {
        if s <= 0 || s > u32::MAX as i64 {
            return Err(SceneError::volume_file(
                path,
                field.line,
                field.name.clone(),
                format!(
                    "axis {axis} has size {s}; sizes must be positive integers (at most {})",
                    u32::MAX
                ),
            ));
        }
    }
    let dims = UVec3::new(sizes[0] as u32, sizes[1] as u32, sizes[2] as u32);
    if dims.as_u64vec3().element_product() > (isize::MAX as u64) / 8 {
        return Err(SceneError::volume_file(
            path,
            field.line,
            field.name.clone(),
            format!("{dims} voxels cannot be held in memory"),
        ));
    }
    Ok(dims)
}

/// Check the per-axis spacing of an axis-aligned grid: finite and non-zero (negative means
/// the axis runs backwards).
pub(crate) fn check_spacing(
    path: &Path,
    field: &Field,
    spacing: DVec3,
) -> Result<DVec3, SceneError> {
    for (axis, s) in spacing.to_array().into_iter().enumerate() {
        if !s.is_finite() || s == 0.0 {
            return Err(SceneError::volume_file(
                path,
                field.line,
                field.name.clone(),
                format!("axis {axis} has spacing {s}; spacings must be finite and non-zero"),
            ));
        }
    }
    Ok(spacing)
}

/// A grid's placement from its three axis vectors (`m[i]` is one step along grid axis `i`, in
/// file units): the signed spacings when the axes are the world's (backwards ones negative),
/// else the vectors' lengths and the direction matrix, for [`resample`]. Entries must be finite
/// and at most 1e15, and the vectors independent.
pub(crate) fn axes(
    path: &Path,
    field: &Field,
    m: [[f64; 3]; 3],
) -> Result<(DVec3, Option<DMat3>), SceneError> {
    let fail =
        |message: String| SceneError::volume_file(path, field.line, field.name.clone(), message);
    if let Some(v) = m
        .iter()
        .flatten()
        .find(|v| !(v.is_finite() && v.abs() <= 1e15))
    {
        return Err(fail(format!(
            "{m:?} holds {v}: every entry must be finite and at most 1e15 in magnitude (file \
             units per voxel); fix the header"
        )));
    }
    let cols = m.map(DVec3::from_array);
    let lengths = DVec3::new(cols[0].length(), cols[1].length(), cols[2].length());
    let matrix = DMat3::from_cols(cols[0], cols[1], cols[2]);
    let det = matrix.determinant().abs();
    if !(lengths.min_element() > 0.0 && det > 1e-9 * lengths.x * lengths.y * lengths.z) {
        return Err(fail(format!(
            "{m:?}: the three axis vectors must be non-zero and independent (the grid would be \
             flat); fix the header"
        )));
    }
    let largest = m.iter().flatten().fold(0.0f64, |a, &b| a.max(b.abs()));
    let aligned = (0..3).all(|i| (0..3).all(|j| i == j || m[i][j].abs() <= 1e-6 * largest));
    if aligned {
        Ok((DVec3::new(m[0][0], m[1][1], m[2][2]), None))
    } else {
        Ok((lengths, Some(matrix)))
    }
}

/// The most voxels a resampled grid may have per voxel of the file's grid: a thin voxel
/// spacing along one axis of a rotated grid would otherwise ask for a huge box.
const MAX_RESAMPLE_GROWTH: f64 = 64.0;

/// A rotated or permuted grid (`directions`, columns in file units per grid step; `origin`
/// the first voxel's centre) made axis-aligned: a grid over the box the rotated cells cover,
/// at the finest of the file's spacings, each voxel the trilinear value of the file's grid at
/// its centre, and the lowest normalized value (density 0) outside it.
pub(crate) fn resample(
    volume: LoadedVolume,
    directions: DMat3,
    origin: DVec3,
    path: &Path,
    field: &Field,
) -> Result<LoadedVolume, SceneError> {
    let fail =
        |message: String| SceneError::volume_file(path, field.line, field.name.clone(), message);
    let n = volume.grid.dims.as_dvec3();
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for c in 0..8 {
        let corner = DVec3::new(
            if c & 1 == 0 { -0.5 } else { n.x - 0.5 },
            if c & 2 == 0 { -0.5 } else { n.y - 0.5 },
            if c & 4 == 0 { -0.5 } else { n.z - 0.5 },
        );
        let p = origin + directions * corner;
        lo = lo.min(p);
        hi = hi.max(p);
    }
    let step = [directions.x_axis, directions.y_axis, directions.z_axis]
        .iter()
        .map(|c| c.length())
        .fold(f64::INFINITY, f64::min);
    let dims = ((hi - lo) / step).ceil().max(DVec3::ONE);
    let voxels = dims.x * dims.y * dims.z;
    let source = n.x * n.y * n.z;
    if !(voxels.is_finite() && voxels <= MAX_RESAMPLE_GROWTH * source.max(1.0)) {
        return Err(fail(format!(
            "the rotated grid of {} x {} x {} voxels resamples onto {} x {} x {} at its finest \
             spacing {step}, over {MAX_RESAMPLE_GROWTH} times as many voxels: resample it \
             yourself to a coarser axis-aligned grid",
            n.x, n.y, n.z, dims.x, dims.y, dims.z
        )));
    }
    let dims = UVec3::new(dims.x as u32, dims.y as u32, dims.z as u32);
    lightprop_io::check_budget(
        (voxels as u64).saturating_mul(8),
        &format!(
            "resampling the rotated grid onto {} x {} x {} voxels, which",
            dims.x, dims.y, dims.z
        ),
    )
    .map_err(fail)?;
    let first = lo + DVec3::splat(step * 0.5);
    let inverse = directions.inverse();
    // At or below the window's low end: density 0 once normalized.
    let outside = volume.window.0;
    let grid = &volume.grid;
    let (nx, ny) = (dims.x as usize, dims.y as usize);
    use rayon::prelude::*;
    let values: Vec<f32> = (0..dims.z as usize)
        .into_par_iter()
        .flat_map_iter(|z| {
            (0..ny * nx).map(move |i| {
                let (x, y) = (i % nx, i / nx);
                let p = first + DVec3::new(x as f64, y as f64, z as f64) * step;
                let q = inverse * (p - origin);
                if q.cmplt(DVec3::splat(-0.5)).any() || q.cmpgt(n - 0.5).any() {
                    outside
                } else {
                    grid.sample(((q + 0.5) / n).as_vec3())
                }
            })
        })
        .collect();
    let mut note = volume.note.clone().unwrap_or_default();
    if !note.is_empty() {
        note.push_str("; ");
    }
    note.push_str(&format!(
        "rotated grid resampled onto {} x {} x {} axis-aligned voxels at spacing {step:.4}",
        dims.x, dims.y, dims.z
    ));
    Ok(LoadedVolume {
        grid: DensityGrid {
            dims,
            data: GridData::F32(values),
        },
        spacing: Vec3::splat(step as f32),
        origin: first.as_vec3(),
        note: Some(note),
        ..volume
    })
}
