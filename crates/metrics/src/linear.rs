use crate::error::{MetricsError, check_sizes};
use crate::hdr::HdrImage;

/// The epsilon in relMSE's denominator, (a - b)^2 / (b^2 + eps): keeps dark reference pixels
/// from dominating.
pub const REL_MSE_EPSILON: f64 = 0.01;

/// Mean over pixels and channels of `f(test, reference)`.
fn mean_over_channels(
    test: &HdrImage,
    reference: &HdrImage,
    f: impl Fn(f64, f64) -> f64,
) -> Result<f64, MetricsError> {
    check_sizes(
        (test.width, test.height),
        (reference.width, reference.height),
    )?;
    if test.data.is_empty() {
        return Ok(0.0);
    }
    let sum: f64 = test
        .data
        .iter()
        .zip(&reference.data)
        .map(|(a, b)| (0..3).map(|c| f(a[c] as f64, b[c] as f64)).sum::<f64>())
        .sum();
    Ok(sum / (test.data.len() * 3) as f64)
}

/// Root mean squared error over all pixels and channels.
pub fn rmse(test: &HdrImage, reference: &HdrImage) -> Result<f64, MetricsError> {
    mean_over_channels(test, reference, |a, b| (a - b) * (a - b)).map(f64::sqrt)
}

/// Relative MSE: mean over pixels and channels of (a - b)^2 / (b^2 + 0.01), b = reference.
pub fn rel_mse(test: &HdrImage, reference: &HdrImage) -> Result<f64, MetricsError> {
    mean_over_channels(test, reference, |a, b| {
        (a - b) * (a - b) / (b * b + REL_MSE_EPSILON)
    })
}
