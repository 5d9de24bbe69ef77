//! Seeded Perlin gradient noise and its fractal sums, for procedural volumes.
use glam::Vec3;

/// SplitMix64: a small deterministic generator for seeding procedural content.
#[derive(Clone, Debug)]
pub(crate) struct SplitMix(u64);

impl SplitMix {
    pub(crate) fn new(seed: u64) -> Self {
        SplitMix(seed ^ 0x9E37_79B9_7F4A_7C15)
    }

    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub(crate) fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    pub(crate) fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.next_f32()
    }
}

/// Improved Perlin noise with a permutation shuffled from a seed. Output in about [-1, 1].
#[derive(Clone, Debug)]
pub(crate) struct Perlin {
    perm: [u8; 512],
}

impl Perlin {
    pub(crate) fn new(seed: u64) -> Self {
        let mut p: Vec<u8> = (0..=255u8).collect();
        let mut rng = SplitMix::new(seed);
        for i in (1..256).rev() {
            let j = (rng.next_u64() % (i as u64 + 1)) as usize;
            p.swap(i, j);
        }
        let mut perm = [0u8; 512];
        for i in 0..512 {
            perm[i] = p[i & 255];
        }
        Perlin { perm }
    }

    fn grad(hash: u8, x: f32, y: f32, z: f32) -> f32 {
        let h = hash & 15;
        let u = if h < 8 { x } else { y };
        let v = if h < 4 {
            y
        } else if h == 12 || h == 14 {
            x
        } else {
            z
        };
        (if h & 1 == 0 { u } else { -u }) + (if h & 2 == 0 { v } else { -v })
    }

    fn fade(t: f32) -> f32 {
        t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
    }

    pub(crate) fn noise(&self, p: Vec3) -> f32 {
        let f = p.floor();
        let (xi, yi, zi) = (
            (f.x as i64 & 255) as usize,
            (f.y as i64 & 255) as usize,
            (f.z as i64 & 255) as usize,
        );
        let (x, y, z) = (p.x - f.x, p.y - f.y, p.z - f.z);
        let (u, v, w) = (Self::fade(x), Self::fade(y), Self::fade(z));
        let pm = &self.perm;
        let a = pm[xi] as usize + yi;
        let aa = pm[a] as usize + zi;
        let ab = pm[a + 1] as usize + zi;
        let b = pm[xi + 1] as usize + yi;
        let ba = pm[b] as usize + zi;
        let bb = pm[b + 1] as usize + zi;
        let lerp = |t: f32, a: f32, b: f32| a + t * (b - a);
        lerp(
            w,
            lerp(
                v,
                lerp(
                    u,
                    Self::grad(pm[aa], x, y, z),
                    Self::grad(pm[ba], x - 1.0, y, z),
                ),
                lerp(
                    u,
                    Self::grad(pm[ab], x, y - 1.0, z),
                    Self::grad(pm[bb], x - 1.0, y - 1.0, z),
                ),
            ),
            lerp(
                v,
                lerp(
                    u,
                    Self::grad(pm[aa + 1], x, y, z - 1.0),
                    Self::grad(pm[ba + 1], x - 1.0, y, z - 1.0),
                ),
                lerp(
                    u,
                    Self::grad(pm[ab + 1], x, y - 1.0, z - 1.0),
                    Self::grad(pm[bb + 1], x - 1.0, y - 1.0, z - 1.0),
                ),
            ),
        )
    }

    /// Fractal Brownian motion: octaves of noise, each at twice the frequency and half the
    /// amplitude of the one before. About [-1, 1].
    pub(crate) fn fbm(&self, p: Vec3, octaves: u32) -> f32 {
        let (mut sum, mut amp, mut freq, mut norm) = (0.0, 1.0, 1.0, 0.0);
        for _ in 0..octaves {
            sum += amp * self.noise(p * freq);
            norm += amp;
            amp *= 0.5;
            freq *= 2.0;
        }
        if norm > 0.0 { sum / norm } else { 0.0 }
    }

    /// Perlin turbulence: the fractal sum of |noise|. About [0, 1].
    pub(crate) fn turbulence(&self, p: Vec3, octaves: u32) -> f32 {
        let (mut sum, mut amp, mut freq, mut norm) = (0.0, 1.0, 1.0, 0.0);
        for _ in 0..octaves {
            sum += amp * self.noise(p * freq).abs();
            norm += amp;
            amp *= 0.5;
            freq *= 2.0;
        }
        if norm > 0.0 { sum / norm } else { 0.0 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deterministic_and_bounded() {
        let a = Perlin::new(3);
        let b = Perlin::new(3);
        let c = Perlin::new(4);
        let p = Vec3::new(1.3, 2.7, 0.4);
        assert_eq!(a.noise(p), b.noise(p));
        assert_ne!(a.noise(p), c.noise(p));
        for i in 0..1000 {
            let q = Vec3::new(i as f32 * 0.173, i as f32 * 0.071, i as f32 * 0.029);
            let n = a.noise(q);
            assert!(n.abs() <= 1.05, "{n}");
        }
        assert_eq!(
            a.noise(Vec3::new(1.0, 2.0, 3.0)),
            0.0,
            "zero at lattice points"
        );
    }
}
