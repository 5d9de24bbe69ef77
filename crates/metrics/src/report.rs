use crate::error::MetricsError;
use crate::hdr::HdrImage;
use crate::tonemap::{Tonemap, to_srgb8};
use std::fmt;

/// All four metrics of a test image against a reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetricReport {
    /// RMSE of the linear images.
    pub rmse: f64,
    /// relMSE of the linear images.
    pub rel_mse: f64,
    /// Mean SSIM of the tonemapped images (1 = identical).
    pub ssim: f64,
    /// Mean FLIP of the tonemapped images (0 = identical).
    pub flip_mean: f64,
}

impl fmt::Display for MetricReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "RMSE:   {:.6}", self.rmse)?;
        writeln!(f, "relMSE: {:.6}", self.rel_mse)?;
        writeln!(f, "SSIM:   {:.6}", self.ssim)?;
        write!(f, "FLIP:   {:.6}", self.flip_mean)
    }
}

/// Compare `test` with `reference`: RMSE and relMSE on the linear images, SSIM and FLIP
/// after both are tonemapped with the same operator and exposure.
pub fn compare(
    test: &HdrImage,
    reference: &HdrImage,
    tonemap: Tonemap,
    exposure_ev: f32,
) -> Result<MetricReport, MetricsError> {
    let rmse = crate::linear::rmse(test, reference)?;
    let rel_mse = crate::linear::rel_mse(test, reference)?;
    let t8 = to_srgb8(test, tonemap, exposure_ev);
    let r8 = to_srgb8(reference, tonemap, exposure_ev);
    let ssim = crate::ssim::ssim(&t8, &r8)?;
    let flip_mean = crate::flip::flip(&t8, &r8)?.mean;
    Ok(MetricReport {
        rmse,
        rel_mse,
        ssim,
        flip_mean,
    })
}

/// Compare two display-referred images (8-bit sRGB, as `lightprop render` writes PNGs): SSIM
/// and FLIP on the images as they are shown (no second tonemap), RMSE and relMSE on the
/// sRGB-decoded display values, which are not radiance.
pub fn compare_display(
    test: (&image::RgbImage, &HdrImage),
    reference: (&image::RgbImage, &HdrImage),
) -> Result<MetricReport, MetricsError> {
    Ok(MetricReport {
        rmse: crate::linear::rmse(test.1, reference.1)?,
        rel_mse: crate::linear::rel_mse(test.1, reference.1)?,
        ssim: crate::ssim::ssim(test.0, reference.0)?,
        flip_mean: crate::flip::flip(test.0, reference.0)?.mean,
    })
}
