use crate::error::{MetricsError, check_sizes};

/// Pixels per degree of visual angle FLIP assumes by default (0.7 m from a 0.7 m wide
/// 4K monitor).
pub const DEFAULT_PIXELS_PER_DEGREE: f32 = nv_flip::DEFAULT_PIXELS_PER_DEGREE;

/// FLIP's verdict: the mean error in [0, 1] and the per-pixel error map coloured with the
/// magma LUT.
#[derive(Clone, Debug)]
pub struct FlipResult {
    pub mean: f64,
    pub error_map: image::RgbImage,
}

/// LDR FLIP between two 8-bit sRGB images at 67 pixels per degree.
pub fn flip(
    test: &image::RgbImage,
    reference: &image::RgbImage,
) -> Result<FlipResult, MetricsError> {
    flip_with_ppd(test, reference, DEFAULT_PIXELS_PER_DEGREE)
}

/// LDR FLIP with an explicit viewing condition in pixels per degree.
pub fn flip_with_ppd(
    test: &image::RgbImage,
    reference: &image::RgbImage,
    pixels_per_degree: f32,
) -> Result<FlipResult, MetricsError> {
    check_sizes(test.dimensions(), reference.dimensions())?;
    let (w, h) = reference.dimensions();
    if w == 0 || h == 0 {
        return Ok(FlipResult {
            mean: 0.0,
            error_map: image::RgbImage::new(w, h),
        });
    }
    let r = nv_flip::FlipImageRgb8::with_data(w, h, reference.as_raw());
    let t = nv_flip::FlipImageRgb8::with_data(w, h, test.as_raw());
    let errors = nv_flip::flip(r, t, pixels_per_degree);
    let mean = nv_flip::FlipPool::from_image(&errors).mean() as f64;
    let colours = errors.apply_color_lut(&nv_flip::magma_lut()).to_vec();
    let error_map = image::RgbImage::from_raw(w, h, colours)
        .unwrap_or_else(|| unreachable!("nv-flip returns a w x h RGB8 map"));
    Ok(FlipResult { mean, error_map })
}
