//! Raw grids: no header; the scene gives the layout.
use super::{ByteSkip, Encoding, Endian, Field, Header, Piece, ScalarType};
use crate::error::SceneError;
use glam::{UVec3, Vec3};
use std::path::Path;

/// The layout of a headerless grid: voxels x fastest, then y, then z.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RawLayout {
    pub dims: UVec3,
    pub scalar: ScalarType,
    pub endian: Endian,
    /// Voxel spacing, file units.
    pub spacing: Vec3,
    /// Centre of the first voxel, file units.
    pub origin: Vec3,
    /// Bytes to skip before the voxels (a header lightprop does not read).
    pub header_bytes: u64,
}

impl RawLayout {
    /// Errors name the raw file and the scene field.
    pub(crate) fn header(&self, path: &Path) -> Result<Header, SceneError> {
        if self.dims.min_element() == 0 {
            return Err(SceneError::volume_file(
                path,
                None,
                "dims",
                format!("{}: every size must be positive", self.dims),
            ));
        }
        if !(self.spacing.is_finite() && self.spacing.min_element() > 0.0) {
            return Err(SceneError::volume_file(
                path,
                None,
                "spacing",
                format!("{}: spacings must be finite and positive", self.spacing),
            ));
        }
        Ok(Header {
            path: path.to_path_buf(),
            referrer: path.display().to_string(),
            dims: self.dims,
            scalar: self.scalar,
            endian: self.endian,
            spacing: self.spacing.as_dvec3(),
            origin: self.origin.as_dvec3(),
            encoding: Encoding::Raw,
            skip_decoded: false,
            pieces: vec![Piece {
                path: path.to_path_buf(),
                start: 0,
                line_skip: 0,
                byte_skip: ByteSkip::Bytes(self.header_bytes as usize),
                compressed_size: None,
            }],
            sizes_field: Field::new("dims", None),
            type_field: Field::new("type", None),
            encoding_field: Field::new("path", None),
            skip_field: Field::new("header_bytes", None),
            origin_field: Field::new("origin", None),
            spacing_field: Field::new("spacing", None),
            directions: None,
        })
    }
}
