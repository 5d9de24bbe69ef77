use crate::error::{MetricsError, check_sizes};

const C1: f64 = 0.01 * 0.01;
const C2: f64 = 0.03 * 0.03;
const RADIUS: usize = 5;
const SIGMA: f64 = 1.5;

/// Luma of 8-bit sRGB values with Rec.709 weights, on the encoded values scaled to [0, 1]
/// (not on linear light): SSIM is meant for display-referred images.
fn luma(img: &image::RgbImage) -> Vec<f64> {
    img.pixels()
        .map(|p| (0.2126 * p.0[0] as f64 + 0.7152 * p.0[1] as f64 + 0.0722 * p.0[2] as f64) / 255.0)
        .collect()
}

/// Separable Gaussian blur (11 taps, sigma 1.5). Near the borders the window is cut to the
/// image and renormalized, so every pixel gets a local mean.
fn blur(src: &[f64], w: usize, h: usize) -> Vec<f64> {
    let kernel: Vec<f64> = (0..=2 * RADIUS)
        .map(|i| {
            let d = i as f64 - RADIUS as f64;
            (-d * d / (2.0 * SIGMA * SIGMA)).exp()
        })
        .collect();
    let pass = |src: &[f64],
                stride_along: usize,
                len_along: usize,
                stride_across: usize,
                len_across: usize| {
        let mut out = vec![0.0; src.len()];
        for j in 0..len_across {
            for i in 0..len_along {
                let (mut s, mut wsum) = (0.0, 0.0);
                let lo = i.saturating_sub(RADIUS);
                let hi = (i + RADIUS).min(len_along - 1);
                for k in lo..=hi {
                    let wk = kernel[k + RADIUS - i];
                    s += wk * src[j * stride_across + k * stride_along];
                    wsum += wk;
                }
                out[j * stride_across + i * stride_along] = s / wsum;
            }
        }
        out
    };
    let rows = pass(src, 1, w, w, h);
    pass(&rows, w, h, 1, w)
}

/// Mean SSIM of the luma of two 8-bit sRGB images: Rec.709 weights on the 8-bit values / 255,
/// 11x11 Gaussian window with sigma 1.5 (renormalized at the borders), C1 = (0.01)^2,
/// C2 = (0.03)^2 for a dynamic range of 1. 1 means identical.
pub fn ssim(test: &image::RgbImage, reference: &image::RgbImage) -> Result<f64, MetricsError> {
    let map = ssim_map(test, reference)?;
    if map.is_empty() {
        return Ok(1.0);
    }
    Ok(map.iter().sum::<f64>() / map.len() as f64)
}

/// The per-pixel SSIM that [`ssim`] averages, row by row. Pixels at least 5 from every
/// border see a whole window: their values are scikit-image's `structural_similarity` map
/// (Gaussian weights, sigma 1.5, population covariance, data range 1).
pub fn ssim_map(
    test: &image::RgbImage,
    reference: &image::RgbImage,
) -> Result<Vec<f64>, MetricsError> {
    check_sizes(test.dimensions(), reference.dimensions())?;
    let (w, h) = (test.width() as usize, test.height() as usize);
    if w == 0 || h == 0 {
        return Ok(Vec::new());
    }
    let x = luma(test);
    let y = luma(reference);
    let prod = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| p * q).collect::<Vec<f64>>();
    let mx = blur(&x, w, h);
    let my = blur(&y, w, h);
    let mxx = blur(&prod(&x, &x), w, h);
    let myy = blur(&prod(&y, &y), w, h);
    let mxy = blur(&prod(&x, &y), w, h);
    Ok((0..w * h)
        .map(|i| {
            let (ux, uy) = (mx[i], my[i]);
            let vx = (mxx[i] - ux * ux).max(0.0);
            let vy = (myy[i] - uy * uy).max(0.0);
            let cov = mxy[i] - ux * uy;
            ((2.0 * ux * uy + C1) * (2.0 * cov + C2)) / ((ux * ux + uy * uy + C1) * (vx + vy + C2))
        })
        .collect())
}
