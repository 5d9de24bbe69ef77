use crate::error::MetricsError;
use image::{DynamicImage, ImageFormat, ImageReader, Rgb32FImage, RgbImage};
use std::path::Path;

/// An image file as read for comparison: linear radiance, or display-referred sRGB.
#[derive(Clone, Debug, PartialEq)]
pub enum ImageFile {
    /// Float pixels (OpenEXR, Radiance HDR): linear radiance.
    Linear(HdrImage),
    /// Integer pixels (PNG, JPEG, ...): display-referred sRGB, i.e. exposed, tonemapped and
    /// sRGB-encoded; not radiance. `srgb8` holds the encoded values as they would be shown
    /// (16-bit files rounded to 8 bits), `decoded` the sRGB transfer undone (display-linear
    /// values in [0, 1]).
    Display { srgb8: RgbImage, decoded: HdrImage },
}

impl ImageFile {
    /// Read `path`, telling linear float images from display-referred integer ones by the
    /// decoded pixel type.
    pub fn read(path: &Path) -> Result<Self, MetricsError> {
        let img = decode(path)?;
        Ok(match img {
            DynamicImage::ImageRgb32F(_) | DynamicImage::ImageRgba32F(_) => {
                ImageFile::Linear(HdrImage::from_rgb32f(&img.into_rgb32f()))
            }
            _ => {
                let decoded = img.to_rgb32f();
                let mut lin = HdrImage::from_rgb32f(&decoded);
                for p in &mut lin.data {
                    *p = p.map(srgb_eotf);
                }
                ImageFile::Display {
                    srgb8: img.into_rgb8(),
                    decoded: lin,
                }
            }
        })
    }

    /// The image as it is shown, 8-bit sRGB, with those values' sRGB transfer undone: a
    /// display image as it is, a linear one tonemapped with `tonemap` at `exposure_ev`.
    pub fn displayed(&self, tonemap: crate::Tonemap, exposure_ev: f32) -> (RgbImage, HdrImage) {
        match self {
            ImageFile::Display { srgb8, decoded } => (srgb8.clone(), decoded.clone()),
            ImageFile::Linear(img) => {
                let srgb8 = crate::to_srgb8(img, tonemap, exposure_ev);
                let mut decoded = HdrImage::new(img.width, img.height);
                for (d, p) in decoded.data.iter_mut().zip(srgb8.pixels()) {
                    *d = p.0.map(|v| srgb_eotf(f32::from(v) / 255.0));
                }
                (srgb8, decoded)
            }
        }
    }

    /// Width and height.
    pub fn size(&self) -> (u32, u32) {
        match self {
            ImageFile::Linear(i) | ImageFile::Display { decoded: i, .. } => (i.width, i.height),
        }
    }
}

/// The exact sRGB electro-optical transfer function (encoded value in [0, 1] to linear).
pub fn srgb_eotf(v: f32) -> f32 {
    if v <= 0.040_45 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

fn decode(path: &Path) -> Result<DynamicImage, MetricsError> {
    let read = |source| MetricsError::Read {
        path: path.to_path_buf(),
        source,
    };
    ImageReader::open(path)
        .map_err(|e| read(image::ImageError::IoError(e)))?
        .with_guessed_format()
        .map_err(|e| read(image::ImageError::IoError(e)))?
        .decode()
        .map_err(read)
}

/// A linear RGB image in f32, row-major from the top-left pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct HdrImage {
    pub width: u32,
    pub height: u32,
    pub data: Vec<[f32; 3]>,
}

impl HdrImage {
    /// A black image.
    pub fn new(width: u32, height: u32) -> Self {
        HdrImage {
            width,
            height,
            data: vec![[0.0; 3]; width as usize * height as usize],
        }
    }

    /// An image of one colour.
    pub fn filled(width: u32, height: u32, rgb: [f32; 3]) -> Self {
        HdrImage {
            width,
            height,
            data: vec![rgb; width as usize * height as usize],
        }
    }

    /// Build from tightly packed RGBA f32 (e.g. a GPU readback); alpha is dropped.
    pub fn from_rgba_f32(width: u32, height: u32, rgba: &[f32]) -> Result<Self, MetricsError> {
        let expected = width as usize * height as usize * 4;
        if rgba.len() != expected {
            return Err(MetricsError::BufferLength {
                width,
                height,
                expected,
                actual: rgba.len(),
            });
        }
        let data = rgba.chunks_exact(4).map(|p| [p[0], p[1], p[2]]).collect();
        Ok(HdrImage {
            width,
            height,
            data,
        })
    }

    /// Pixel (x, y).
    pub fn get(&self, x: u32, y: u32) -> [f32; 3] {
        self.data[y as usize * self.width as usize + x as usize]
    }

    /// Set pixel (x, y).
    pub fn set(&mut self, x: u32, y: u32, rgb: [f32; 3]) {
        let i = y as usize * self.width as usize + x as usize;
        self.data[i] = rgb;
    }

    /// Mean over all pixels, per channel.
    pub fn mean(&self) -> [f64; 3] {
        let n = self.data.len().max(1) as f64;
        let mut s = [0.0f64; 3];
        for p in &self.data {
            for c in 0..3 {
                s[c] += p[c] as f64;
            }
        }
        s.map(|v| v / n)
    }

    /// Read an OpenEXR (or any format `image` decodes) as f32 RGB, the values as stored: an
    /// 8-bit PNG gives its sRGB-encoded values over 255, not radiance (see [`ImageFile`]).
    pub fn read_exr(path: &Path) -> Result<Self, MetricsError> {
        Ok(HdrImage::from_rgb32f(&decode(path)?.into_rgb32f()))
    }

    fn from_rgb32f(img: &Rgb32FImage) -> Self {
        let (width, height) = img.dimensions();
        let data = img.pixels().map(|p| p.0).collect();
        HdrImage {
            width,
            height,
            data,
        }
    }

    /// Encode as a 32-bit float RGB OpenEXR file.
    pub fn encode_exr(&self) -> Result<Vec<u8>, MetricsError> {
        let flat: Vec<f32> = self.data.iter().flatten().copied().collect();
        let img = Rgb32FImage::from_raw(self.width, self.height, flat).ok_or_else(|| {
            MetricsError::BufferLength {
                width: self.width,
                height: self.height,
                expected: self.width as usize * self.height as usize * 3,
                actual: self.data.len() * 3,
            }
        })?;
        let mut bytes = std::io::Cursor::new(Vec::new());
        img.write_to(&mut bytes, ImageFormat::OpenExr)
            .map_err(|source| MetricsError::Encode {
                format: "OpenEXR",
                source,
            })?;
        Ok(bytes.into_inner())
    }

    /// Write as a 32-bit float RGB OpenEXR file, atomically (`lightprop_io::write_file`):
    /// replaces `path` only once the whole file is on disk.
    pub fn write_exr(&self, path: &Path) -> Result<(), MetricsError> {
        self.write_exr_to(path, true)
    }

    /// As [`HdrImage::write_exr`]; without `overwrite` an existing `path` is an error.
    pub fn write_exr_to(&self, path: &Path, overwrite: bool) -> Result<(), MetricsError> {
        Ok(lightprop_io::write_file(
            path,
            &self.encode_exr()?,
            overwrite,
        )?)
    }
}

/// Encodes an 8-bit image as PNG.
pub fn encode_png<P>(img: &image::ImageBuffer<P, Vec<u8>>) -> Result<Vec<u8>, MetricsError>
where
    P: image::Pixel<Subpixel = u8> + image::PixelWithColorType,
{
    let mut bytes = std::io::Cursor::new(Vec::new());
    img.write_to(&mut bytes, ImageFormat::Png)
        .map_err(|source| MetricsError::Encode {
            format: "PNG",
            source,
        })?;
    Ok(bytes.into_inner())
}

/// Writes an 8-bit image as PNG atomically (`lightprop_io::write_file`): every encode and
/// write error is returned, and no partial file is left.
pub fn save_png<P>(
    img: &image::ImageBuffer<P, Vec<u8>>,
    path: &Path,
    overwrite: bool,
) -> Result<(), MetricsError>
where
    P: image::Pixel<Subpixel = u8> + image::PixelWithColorType,
{
    Ok(lightprop_io::write_file(
        path,
        &encode_png(img)?,
        overwrite,
    )?)
}
