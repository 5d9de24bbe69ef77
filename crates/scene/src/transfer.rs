use glam::Vec3;
use serde::{Deserialize, Serialize};

/// Most control points a transfer function may have (the GPU keeps them in a uniform).
pub const MAX_TF_POINTS: usize = 16;

/// Piecewise-linear transfer function from normalized density to extinction
/// (per world unit, times `density_scale`) and RGB single-scattering albedo. Values
/// outside the first and last control points are clamped to those points.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransferFunction {
    /// (density, extinction) control points, densities ascending.
    #[serde(default = "identity")]
    pub extinction: Vec<(f32, f32)>,
    /// (density, albedo) control points, densities ascending.
    #[serde(default = "grey")]
    pub albedo: Vec<(f32, Vec3)>,
    /// Multiplies extinction: the medium's optical thickness knob.
    #[serde(default = "one")]
    pub density_scale: f32,
}

fn identity() -> Vec<(f32, f32)> {
    vec![(0.0, 0.0), (1.0, 1.0)]
}

fn grey() -> Vec<(f32, Vec3)> {
    vec![(0.0, Vec3::splat(0.9))]
}

fn one() -> f32 {
    1.0
}

impl Default for TransferFunction {
    fn default() -> Self {
        TransferFunction {
            extinction: identity(),
            albedo: grey(),
            density_scale: 1.0,
        }
    }
}

/// Index and weight of `x` in ascending control points `keys` (clamped at the ends).
fn locate(keys: impl ExactSizeIterator<Item = f32> + Clone, x: f32) -> (usize, usize, f32) {
    let n = keys.len();
    let mut prev = (0usize, f32::NEG_INFINITY);
    for (i, k) in keys.enumerate() {
        if x <= k {
            if i == 0 {
                return (0, 0, 0.0);
            }
            let span = k - prev.1;
            let t = if span > 0.0 { (x - prev.1) / span } else { 1.0 };
            return (prev.0, i, t);
        }
        prev = (i, k);
    }
    (n - 1, n - 1, 0.0)
}

/// The control points of a curve restricted to densities [0, 1]: points outside are dropped
/// and the curve's values at 0 and 1 (from `at`) take their place. Never adds points overall.
fn clip_unit<V: Copy>(points: &[(f32, V)], at: impl Fn(f32) -> V) -> Vec<(f32, V)> {
    let mut out = Vec::with_capacity(points.len());
    if points.first().is_some_and(|p| p.0 < 0.0) {
        out.push((0.0, at(0.0)));
    }
    out.extend(
        points
            .iter()
            .copied()
            .filter(|p| (0.0..=1.0).contains(&p.0)),
    );
    if points.last().is_some_and(|p| p.0 > 1.0) {
        out.push((1.0, at(1.0)));
    }
    out
}

impl TransferFunction {
    /// Homogeneous medium helper: extinction `sigma_t` for density 1, zero for density 0.
    pub fn linear(sigma_t: f32, albedo: Vec3) -> Self {
        TransferFunction {
            extinction: identity(),
            albedo: vec![(0.0, albedo)],
            density_scale: sigma_t,
        }
    }

    /// Extinction coefficient for normalized density `rho` (density_scale applied).
    pub fn sigma_t(&self, rho: f32) -> f32 {
        self.extinction_curve(rho) * self.density_scale
    }

    /// The extinction curve at `rho`, before `density_scale`.
    fn extinction_curve(&self, rho: f32) -> f32 {
        let (a, b, t) = locate(self.extinction.iter().map(|p| p.0), rho);
        self.extinction[a].1 * (1.0 - t) + self.extinction[b].1 * t
    }

    /// Single-scattering albedo for normalized density `rho`.
    pub fn albedo(&self, rho: f32) -> Vec3 {
        let (a, b, t) = locate(self.albedo.iter().map(|p| p.0), rho);
        self.albedo[a].1 * (1.0 - t) + self.albedo[b].1 * t
    }

    /// The largest extinction over densities in [lo, hi]: the maximum of a piecewise-linear
    /// function lies at an end of the range or at a control point inside it.
    pub fn max_sigma_t(&self, lo: f32, hi: f32) -> f32 {
        let mut m = self.sigma_t(lo).max(self.sigma_t(hi));
        for &(k, v) in &self.extinction {
            if k > lo && k < hi {
                m = m.max(v * self.density_scale);
            }
        }
        m
    }

    /// This function applied to `clamp((v - lo) / (hi - lo), 0, 1)`, as a function of `v`:
    /// the curves restricted to densities [0, 1], control points moved to `lo + k (hi - lo)`.
    /// Exact, because the curves are piecewise linear and clamped at their end points, so a
    /// normalization window costs the GPU nothing. Keys may leave [0, 1]; with `lo = 0`,
    /// `hi = 1` and keys inside [0, 1] the function is returned unchanged.
    pub fn windowed(&self, lo: f32, hi: f32) -> TransferFunction {
        let span = hi - lo;
        let extinction = clip_unit(&self.extinction, |k| self.extinction_curve(k));
        let albedo = clip_unit(&self.albedo, |k| self.albedo(k));
        TransferFunction {
            extinction: extinction
                .into_iter()
                .map(|(k, e)| (lo + k * span, e))
                .collect(),
            albedo: albedo
                .into_iter()
                .map(|(k, a)| (lo + k * span, a))
                .collect(),
            density_scale: self.density_scale,
        }
    }

    pub(crate) fn validate(&self, field: &str) -> Result<(), (String, String)> {
        let check_keys = |name: &str, keys: &[f32]| -> Result<(), (String, String)> {
            if keys.is_empty() {
                return Err((
                    format!("{field}.{name}"),
                    "needs at least one control point".into(),
                ));
            }
            if keys.len() > MAX_TF_POINTS {
                return Err((
                    format!("{field}.{name}"),
                    format!(
                        "has {} control points; at most {MAX_TF_POINTS} are supported",
                        keys.len()
                    ),
                ));
            }
            if keys.iter().any(|k| !k.is_finite()) || keys.windows(2).any(|w| w[1] < w[0]) {
                return Err((
                    format!("{field}.{name}"),
                    "densities must be finite and ascending".into(),
                ));
            }
            Ok(())
        };
        check_keys(
            "extinction",
            &self.extinction.iter().map(|p| p.0).collect::<Vec<_>>(),
        )?;
        check_keys(
            "albedo",
            &self.albedo.iter().map(|p| p.0).collect::<Vec<_>>(),
        )?;
        if self
            .extinction
            .iter()
            .any(|p| !(p.1 >= 0.0 && p.1.is_finite()))
        {
            return Err((
                format!("{field}.extinction"),
                "extinction values must be finite and >= 0".into(),
            ));
        }
        if self
            .albedo
            .iter()
            .any(|p| !(p.1.is_finite() && p.1.min_element() >= 0.0 && p.1.max_element() <= 1.0))
        {
            return Err((
                format!("{field}.albedo"),
                "albedo values must lie in [0, 1] in every channel (NaN and Inf are not \
                 albedos)"
                    .into(),
            ));
        }
        if !(self.density_scale >= 0.0 && self.density_scale.is_finite()) {
            return Err((
                format!("{field}.density_scale"),
                "must be finite and >= 0".into(),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn piecewise_linear_and_clamped() {
        let tf = TransferFunction {
            extinction: vec![(0.2, 0.0), (0.6, 2.0), (1.0, 1.0)],
            albedo: vec![(0.0, Vec3::ZERO), (1.0, Vec3::ONE)],
            density_scale: 2.0,
        };
        assert_eq!(tf.sigma_t(0.0), 0.0);
        assert!((tf.sigma_t(0.4) - 2.0).abs() < 1e-6);
        assert!((tf.sigma_t(0.8) - 3.0).abs() < 1e-6);
        assert_eq!(tf.sigma_t(5.0), 2.0);
        assert!((tf.albedo(0.5) - Vec3::splat(0.5)).length() < 1e-6);
        assert_eq!(tf.max_sigma_t(0.3, 0.9), 4.0);
        assert!((tf.max_sigma_t(0.0, 0.4) - 2.0).abs() < 1e-6);
    }

    #[test]
    fn windowed_keys_may_leave_the_unit_interval_and_still_validate() {
        let tf = TransferFunction {
            extinction: vec![(-0.5, 1.0), (0.5, 2.0), (1.5, 0.0)],
            albedo: vec![(0.0, Vec3::ZERO), (1.0, Vec3::ONE)],
            density_scale: 2.0,
        };
        let w = tf.windowed(-0.2, 0.3);
        assert_eq!(
            w.extinction.len(),
            3,
            "two clipped ends replace two outside keys"
        );
        assert_eq!(w.extinction[0], (-0.2, 1.5));
        assert_eq!(w.extinction[2], (0.3, 1.0));
        assert!(w.validate("instance").is_ok());
        assert_eq!(w.sigma_t(-1.0), tf.sigma_t(0.0));
        assert_eq!(w.sigma_t(1.0), tf.sigma_t(1.0));
    }
}
