//! Deterministic random numbers and the sampling routines of the path tracer.
use glam::Vec3;
use std::f32::consts::{PI, TAU};

/// SplitMix64 finalizer: a bijective 64-bit mix.
pub(crate) fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// PCG32 (XSH-RR). Seeded per (seed, pixel, sample index) so an image does not depend on
/// how many threads rendered it.
#[derive(Clone, Debug)]
pub struct Rng {
    state: u64,
    inc: u64,
}

impl Rng {
    const MUL: u64 = 6_364_136_223_846_793_005;

    /// A generator from a 64-bit seed.
    pub fn new(seed: u64) -> Self {
        let mut r = Rng {
            state: 0,
            inc: (mix64(seed ^ 0x5851_F42D_4C95_7F2D) << 1) | 1,
        };
        r.next_u32();
        r.state = r.state.wrapping_add(mix64(seed));
        r.next_u32();
        r
    }

    /// The generator of one path: sample `sample` of pixel `pixel` under render seed `seed`.
    pub fn for_sample(seed: u64, pixel: u64, sample: u64) -> Self {
        Rng::new(mix64(
            seed ^ mix64(pixel ^ mix64(sample.wrapping_mul(0xD1B5_4A32_D192_ED03))),
        ))
    }

    /// Next 32 random bits.
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(Self::MUL).wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        xorshifted.rotate_right((old >> 59) as u32)
    }

    /// Uniform in [0, 1).
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u32() >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
    }

    /// An exponential variate with rate `rate` (a free-flight distance).
    pub fn exponential(&mut self, rate: f32) -> f32 {
        -(1.0 - self.next_f32()).ln() / rate
    }
}

/// A unit vector whose cosine with `forward` follows Henyey-Greenstein(g): the new path
/// direction after scattering, for a path travelling along `forward`.
pub fn sample_henyey_greenstein(g: f32, forward: Vec3, rng: &mut Rng) -> Vec3 {
    let xi = rng.next_f32();
    let cos = if g.abs() < 1e-3 {
        1.0 - 2.0 * xi
    } else {
        let s = (1.0 - g * g) / (1.0 - g + 2.0 * g * xi);
        ((1.0 + g * g - s * s) / (2.0 * g)).clamp(-1.0, 1.0)
    };
    around(forward, cos, TAU * rng.next_f32())
}

/// A cosine-distributed direction in the hemisphere around unit `n`.
pub fn sample_cosine_hemisphere(n: Vec3, rng: &mut Rng) -> Vec3 {
    let u = rng.next_f32();
    around(n, (1.0 - u).sqrt(), TAU * rng.next_f32())
}

/// The unit vector at polar cosine `cos` and azimuth `phi` around unit `axis`.
fn around(axis: Vec3, cos: f32, phi: f32) -> Vec3 {
    let sin = (1.0 - cos * cos).max(0.0).sqrt();
    let (t, b) = axis.any_orthonormal_pair();
    (axis * cos + (t * phi.cos() + b * phi.sin()) * sin).normalize()
}

/// A uniform point on the unit disk.
pub fn sample_disk(rng: &mut Rng) -> (f32, f32) {
    let r = rng.next_f32().sqrt();
    let phi = TAU * rng.next_f32();
    (r * phi.cos(), r * phi.sin())
}

/// 1 / pi, the Lambertian normalization.
pub(crate) const INV_PI: f32 = 1.0 / PI;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_in_unit_interval_with_the_right_mean() {
        let mut r = Rng::for_sample(1, 2, 3);
        let n = 100_000;
        let mut s = 0.0f64;
        for _ in 0..n {
            let u = r.next_f32();
            assert!((0.0..1.0).contains(&u));
            s += u as f64;
        }
        // Std error of the mean: sqrt(1/12 / n) = 0.0009.
        assert!((s / n as f64 - 0.5).abs() < 0.004);
    }

    #[test]
    fn henyey_greenstein_mean_cosine_is_g() {
        // The mean cosine of HG(g) is g; per-sample variance <= 1, so 4 std errors at
        // n = 200k is 0.009.
        for g in [-0.7f32, 0.0, 0.3, 0.85] {
            let mut r = Rng::new(9);
            let n = 200_000;
            let f = Vec3::new(0.3, -0.5, 0.8).normalize();
            let mean: f64 = (0..n)
                .map(|_| sample_henyey_greenstein(g, f, &mut r).dot(f) as f64)
                .sum::<f64>()
                / n as f64;
            assert!((mean - g as f64).abs() < 0.009, "g {g}: {mean}");
        }
    }

    #[test]
    fn cosine_hemisphere_mean_cosine_is_two_thirds() {
        // E[cos] = 2/3 for a cosine-weighted hemisphere (1/2 if it were uniform); std of cos
        // is 0.236, so 4 std errors at n = 100k is 0.003.
        let mut r = Rng::new(4);
        let n = Vec3::new(-0.2, 0.9, 0.1).normalize();
        let m = 100_000;
        let mean: f64 = (0..m)
            .map(|_| sample_cosine_hemisphere(n, &mut r).dot(n) as f64)
            .sum::<f64>()
            / m as f64;
        assert!((mean - 2.0 / 3.0).abs() < 0.003, "{mean}");
    }
}
