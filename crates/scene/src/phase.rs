use std::f32::consts::PI;

/// Henyey-Greenstein phase function, normalized over the sphere (1/(4 pi) for g = 0).
///
/// `cos_theta` is the cosine between the light's propagation direction and the scattered
/// direction (both pointing the way light travels): g > 0 favours forward scattering.
pub fn henyey_greenstein(g: f32, cos_theta: f32) -> f32 {
    let g2 = g * g;
    let denom = (1.0 + g2 - 2.0 * g * cos_theta).max(1e-6);
    (1.0 - g2) / (4.0 * PI * denom * denom.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrates_to_one() {
        for g in [-0.8f32, -0.3, 0.0, 0.4, 0.9] {
            let n = 20000;
            let mut sum = 0.0f64;
            for i in 0..n {
                let mu = -1.0 + (i as f64 + 0.5) * 2.0 / n as f64;
                sum += henyey_greenstein(g, mu as f32) as f64 * 2.0 / n as f64;
            }
            let total = sum * 2.0 * std::f64::consts::PI;
            assert!((total - 1.0).abs() < 1e-3, "g={g}: {total}");
        }
    }
}
