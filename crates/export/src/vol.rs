//! Mitsuba's binary grid format (`.vol`, version 3, float32): 'V' 'O' 'L' 3, then little-endian
//! int32 encoding (1 = float32), int32 xres, yres, zres, int32 channels, six float32 for the
//! box (xmin, ymin, zmin, xmax, ymax, zmax), then the values with x fastest, channels
//! interleaved: `data[((z * yres + y) * xres + x) * channels + c]`.
use crate::error::ExportError;
use glam::{UVec3, Vec3};
use lightprop_scene::Aabb;
use std::path::Path;

/// Bytes before the values.
pub const VOL_HEADER_BYTES: usize = 48;

/// A grid of `channels` float32 values per voxel, as stored in a `.vol` file.
#[derive(Clone, Debug, PartialEq)]
pub struct VolGrid {
    pub dims: UVec3,
    pub channels: u32,
    /// The box the grid covers (informative for Mitsuba unless `use_grid_bbox` is set).
    pub bounds: Aabb,
    pub data: Vec<f32>,
}

impl VolGrid {
    /// Index of the first channel of voxel (x, y, z).
    pub fn index(&self, x: u32, y: u32, z: u32) -> usize {
        (((z * self.dims.y + y) * self.dims.x + x) * self.channels) as usize
    }

    /// The values of voxel (x, y, z).
    pub fn voxel(&self, x: u32, y: u32, z: u32) -> &[f32] {
        let i = self.index(x, y, z);
        &self.data[i..i + self.channels as usize]
    }

    /// World position of the centre of voxel (x, y, z) (texel centres at (i + 0.5) / n).
    pub fn voxel_center(&self, x: u32, y: u32, z: u32) -> Vec3 {
        let f = (Vec3::new(x as f32, y as f32, z as f32) + 0.5) / self.dims.as_vec3();
        self.bounds.min + f * self.bounds.size()
    }

    /// The file's bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut b = Vec::with_capacity(VOL_HEADER_BYTES + 4 * self.data.len());
        b.extend_from_slice(b"VOL");
        b.push(3);
        for i in [
            1,
            self.dims.x as i32,
            self.dims.y as i32,
            self.dims.z as i32,
            self.channels as i32,
        ] {
            b.extend_from_slice(&i.to_le_bytes());
        }
        for f in self
            .bounds
            .min
            .to_array()
            .into_iter()
            .chain(self.bounds.max.to_array())
        {
            b.extend_from_slice(&f.to_le_bytes());
        }
        for v in &self.data {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b
    }

    /// Write the grid to `path`.
    pub fn write(&self, path: &Path) -> Result<(), ExportError> {
        Ok(lightprop_io::write_file(path, &self.to_bytes(), true)?)
    }

    /// Parse a `.vol` file's bytes; `path` names it in messages.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<VolGrid, ExportError> {
        let bad = |message: String| ExportError::Vol {
            path: path.to_path_buf(),
            message,
        };
        if bytes.len() < VOL_HEADER_BYTES {
            return Err(bad(format!(
                "{} bytes: shorter than the {VOL_HEADER_BYTES}-byte header",
                bytes.len()
            )));
        }
        if &bytes[..3] != b"VOL" || bytes[3] != 3 {
            return Err(bad("does not start with 'VOL' and version 3".into()));
        }
        let word = |i: usize| [bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]];
        let int = |i: usize| i32::from_le_bytes(word(i));
        let float = |i: usize| f32::from_le_bytes(word(i));
        if int(4) != 1 {
            return Err(bad(format!(
                "encoding {}: only 1 (float32) is written by lightprop",
                int(4)
            )));
        }
        let (x, y, z, c) = (int(8), int(12), int(16), int(20));
        if x <= 0 || y <= 0 || z <= 0 || !matches!(c, 1 | 3 | 6) {
            return Err(bad(format!(
                "dims {x}x{y}x{z} with {c} channels: sizes must be positive, channels 1, 3 or 6"
            )));
        }
        let count = x as usize * y as usize * z as usize * c as usize;
        if bytes.len() != VOL_HEADER_BYTES + 4 * count {
            return Err(bad(format!(
                "{} bytes; {x}x{y}x{z}x{c} float32 values need {}",
                bytes.len(),
                VOL_HEADER_BYTES + 4 * count
            )));
        }
        let bounds = Aabb {
            min: Vec3::new(float(24), float(28), float(32)),
            max: Vec3::new(float(36), float(40), float(44)),
        };
        let data = (0..count)
            .map(|i| float(VOL_HEADER_BYTES + 4 * i))
            .collect();
        Ok(VolGrid {
            dims: UVec3::new(x as u32, y as u32, z as u32),
            channels: c as u32,
            bounds,
            data,
        })
    }

    /// Read a `.vol` file.
    pub fn read(path: &Path) -> Result<VolGrid, ExportError> {
        let bytes = std::fs::read(path).map_err(ExportError::io(path))?;
        VolGrid::from_bytes(&bytes, path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips() {
        let g = VolGrid {
            dims: UVec3::new(2, 3, 1),
            channels: 3,
            bounds: Aabb {
                min: Vec3::splat(-1.0),
                max: Vec3::new(1.0, 2.0, 0.5),
            },
            data: (0..18).map(|i| i as f32 * 0.5).collect(),
        };
        let bytes = g.to_bytes();
        assert_eq!(&bytes[..4], b"VOL\x03");
        assert_eq!(bytes.len(), VOL_HEADER_BYTES + 18 * 4);
        let back = VolGrid::from_bytes(&bytes, Path::new("t.vol")).unwrap();
        assert_eq!(back, g);
        assert_eq!(back.voxel(1, 2, 0), &[7.5, 8.0, 8.5]);
        let err = VolGrid::from_bytes(&bytes[..40], Path::new("t.vol"))
            .unwrap_err()
            .to_string();
        assert!(err.starts_with("t.vol: 40 bytes"), "{err}");
    }
}
