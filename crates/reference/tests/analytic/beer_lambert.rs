//! Ratio tracking and delta tracking in homogeneous media against Beer-Lambert.
use glam::{UVec3, Vec3};
use lightprop_reference::{FreePath, Rng, TrackedMedium, transmittance};
use lightprop_scene::{Aabb, DensityGrid, GridData, Medium, TransferFunction, VolumeInstance};

fn unit_box_medium(grid: DensityGrid, sigma_t: f32) -> TrackedMedium {
    let bounds = Aabb {
        min: Vec3::ZERO,
        max: Vec3::ONE,
    };
    let medium = Medium {
        volumes: vec![VolumeInstance::new(
            bounds,
            grid,
            TransferFunction::linear(sigma_t, Vec3::ONE),
        )],
    };
    TrackedMedium::new(&medium)
}

/// Mean and standard error of `n` estimates.
fn mean_and_se(n: usize, mut f: impl FnMut(usize) -> f64) -> (f64, f64) {
    let (mut s, mut s2) = (0.0, 0.0);
    for i in 0..n {
        let v = f(i);
        s += v;
        s2 += v * v;
    }
    let mean = s / n as f64;
    let var = (s2 / n as f64 - mean * mean).max(0.0) * n as f64 / (n as f64 - 1.0);
    (mean, (var / n as f64).sqrt())
}

#[test]
fn ratio_tracking_matches_beer_lambert() {
    // Tight majorant (density 1 everywhere): each estimate is 0 or 1 with mean exp(-tau).
    // Tolerance: 4 standard errors of the 40k estimates plus the 1e-6 cut.
    let n = 40_000;
    let segments = [
        (Vec3::new(0.5, 0.5, -1.0), Vec3::new(0.5, 0.5, 2.0), 1.0f64),
        (
            Vec3::new(0.3, 0.4, 0.2),
            Vec3::new(0.7, 0.6, 0.9),
            (0.4f64 * 0.4 + 0.2 * 0.2 + 0.7 * 0.7).sqrt(),
        ),
    ];
    for sigma in [0.1f32, 1.0, 3.0, 8.0] {
        let m = unit_box_medium(DensityGrid::from_fn(UVec3::splat(8), |_| 1.0), sigma);
        for (k, (a, b, len)) in segments.iter().enumerate() {
            let expected = (-(sigma as f64) * len).exp();
            let (mean, se) = mean_and_se(n, |i| {
                let mut rng = Rng::for_sample(7, k as u64, i as u64);
                transmittance(&m, *a, *b, &mut rng) as f64
            });
            assert!(
                (mean - expected).abs() <= 4.0 * se + 1e-6,
                "sigma {sigma}, segment {k}: {mean} vs {expected} (se {se})"
            );
        }
    }
}

#[test]
fn ratio_tracking_with_a_loose_majorant_is_unbiased() {
    // Two voxels along x, 0.5 and 1.0, in one brick: the majorant is sigma but a ray along z
    // through the centre of voxel 0 sees sigma / 2, so every tentative collision multiplies
    // the estimate by 1/2: genuine ratio tracking. Expected exp(-sigma/2 * 1).
    let n = 40_000;
    for sigma in [0.5f32, 2.0, 6.0] {
        let grid = DensityGrid {
            dims: UVec3::new(2, 1, 1),
            data: GridData::F32(vec![0.5, 1.0]),
        };
        let m = unit_box_medium(grid, sigma);
        let grid = m.majorants.as_ref().unwrap();
        assert_eq!(grid.majorant(UVec3::ZERO), sigma);
        let (a, b) = (Vec3::new(0.25, 0.5, -0.5), Vec3::new(0.25, 0.5, 1.5));
        let expected = (-(sigma as f64) * 0.5).exp();
        let (mean, se) = mean_and_se(n, |i| {
            let mut rng = Rng::for_sample(11, 0, i as u64);
            transmittance(&m, a, b, &mut rng) as f64
        });
        assert!(
            (mean - expected).abs() <= 4.0 * se + 1e-6,
            "sigma {sigma}: {mean} vs {expected} (se {se})"
        );
        // Ratio tracking's estimates are not just 0 or 1 here.
        assert!(
            se < (expected * (1.0 - expected) / n as f64).sqrt(),
            "se {se}"
        );
    }
}

#[test]
fn delta_tracking_collision_distances_follow_beer_lambert() {
    // P(collision before s) = 1 - exp(-sigma s) for s = L/2 and L, with the loose majorant
    // (null collisions) and the tight one. Bernoulli standard errors, 4 sigma.
    let n = 40_000;
    let cases = [
        (DensityGrid::from_fn(UVec3::splat(8), |_| 1.0), 1.0f64),
        (
            DensityGrid {
                dims: UVec3::new(2, 1, 1),
                data: GridData::F32(vec![0.5, 1.0]),
            },
            0.5,
        ),
    ];
    for (grid, density) in cases {
        let sigma = 2.0f32;
        let m = unit_box_medium(grid, sigma);
        let (o, d) = (Vec3::new(0.25, 0.5, -0.5), Vec3::Z);
        let mut before_half = 0usize;
        let mut before_end = 0usize;
        for i in 0..n {
            let mut rng = Rng::for_sample(3, 1, i as u64);
            if let FreePath::Collision { t, medium } = m.sample_free_path(o, d, 10.0, &mut rng) {
                assert!((0.5..=1.5).contains(&t), "{t}");
                assert!((medium.sigma_t as f64 - sigma as f64 * density).abs() < 1e-5);
                before_end += 1;
                if t < 1.0 {
                    before_half += 1;
                }
            }
        }
        for (count, len) in [(before_half, 0.5f64), (before_end, 1.0)] {
            let p = 1.0 - (-(sigma as f64) * density * len).exp();
            let got = count as f64 / n as f64;
            let se = (p * (1.0 - p) / n as f64).sqrt();
            assert!(
                (got - p).abs() <= 4.0 * se,
                "density {density}, length {len}: {got} vs {p}"
            );
        }
    }
}

#[test]
fn optical_depth_1e4_is_finite_and_fast() {
    // A box of optical depth 1e4: transmittance must come out 0 (exp(-1e4) underflows
    // anyway), collisions happen within the first 1e-2 (P(miss) = exp(-100)), quickly.
    let m = unit_box_medium(DensityGrid::from_fn(UVec3::splat(8), |_| 1.0), 1e4);
    let start = std::time::Instant::now();
    for i in 0..10_000 {
        let mut rng = Rng::for_sample(5, 0, i);
        let t = transmittance(
            &m,
            Vec3::new(0.5, 0.5, -1.0),
            Vec3::new(0.5, 0.5, 2.0),
            &mut rng,
        );
        assert_eq!(t, 0.0);
        match m.sample_free_path(Vec3::new(0.5, 0.5, -1.0), Vec3::Z, 10.0, &mut rng) {
            FreePath::Collision { t, .. } => assert!((1.0..1.01).contains(&t), "{t}"),
            other => panic!("{other:?}"),
        }
    }
    assert!(start.elapsed().as_secs_f64() < 2.0, "{:?}", start.elapsed());
}
