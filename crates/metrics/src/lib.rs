//! Image error metrics for lightprop's accuracy methodology.
//!
//! Linear HDR images ([`HdrImage`]) are compared with [`rmse`] and [`rel_mse`]; images
//! tonemapped to 8-bit sRGB ([`to_srgb8`]) with [`ssim`] and [`flip`]. [`compare`] runs all
//! four; [`compare_display`] scores two display-referred images ([`ImageFile::Display`], e.g.
//! PNGs) as they are shown. Every comparison takes the test image first and the reference second.

mod error;
mod flip;
mod hdr;
mod linear;
mod report;
mod ssim;
mod tonemap;

pub use error::MetricsError;
pub use flip::{DEFAULT_PIXELS_PER_DEGREE, FlipResult, flip, flip_with_ppd};
pub use hdr::{HdrImage, ImageFile, encode_png, save_png, srgb_eotf};
pub use linear::{REL_MSE_EPSILON, rel_mse, rmse};
pub use report::{MetricReport, compare, compare_display};
pub use ssim::{ssim, ssim_map};
pub use tonemap::{Tonemap, srgb_oetf, to_srgb8, tonemap_pixel};
