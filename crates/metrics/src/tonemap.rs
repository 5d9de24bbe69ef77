use crate::hdr::HdrImage;
use serde::{Deserialize, Serialize};

/// Display mapping from linear radiance to [0, 1]. Keep in sync with the GPU resolve shader,
/// which is checked against [`tonemap_pixel`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Tonemap {
    /// Clamp to [0, 1].
    Linear,
    /// c / (1 + c) per channel.
    Reinhard,
    /// Narkowicz's fit of the ACES filmic curve, clamped to [0, 1].
    #[default]
    Aces,
}

/// The exact sRGB opto-electronic transfer function of a value in [0, 1].
pub fn srgb_oetf(c: f32) -> f32 {
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// One pixel to display-referred sRGB in [0, 1]: scale by 2^exposure_ev, tonemap, sRGB
/// encode. Negative or NaN input maps to 0.
pub fn tonemap_pixel(rgb: [f32; 3], tonemap: Tonemap, exposure_ev: f32) -> [f32; 3] {
    let scale = exposure_ev.exp2();
    rgb.map(|v| {
        let c = v * scale;
        let c = if c > 0.0 { c } else { 0.0 };
        let mapped = match tonemap {
            Tonemap::Linear => c,
            Tonemap::Reinhard => c / (1.0 + c),
            Tonemap::Aces => (c * (2.51 * c + 0.03)) / (c * (2.43 * c + 0.59) + 0.14),
        };
        let mapped = if mapped.is_nan() {
            1.0
        } else {
            mapped.clamp(0.0, 1.0)
        };
        srgb_oetf(mapped)
    })
}

/// Tonemap and encode a whole image to 8-bit sRGB (rounded to nearest).
pub fn to_srgb8(image: &HdrImage, tonemap: Tonemap, exposure_ev: f32) -> image::RgbImage {
    let mut out = image::RgbImage::new(image.width, image.height);
    for (dst, src) in out.pixels_mut().zip(&image.data) {
        let d = tonemap_pixel(*src, tonemap, exposure_ev);
        dst.0 = d.map(|v| (v * 255.0).round() as u8);
    }
    out
}
