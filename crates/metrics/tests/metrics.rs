//! Metric sanity checks on images whose errors are known by construction.

use lightprop_metrics::{
    HdrImage, MetricsError, Tonemap, compare, flip, rel_mse, rmse, srgb_oetf, ssim, ssim_map,
    to_srgb8, tonemap_pixel,
};

/// SplitMix64 plus Box-Muller: deterministic Gaussian noise for the tests.
struct Noise(u64);

impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn gaussian(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// A smooth, varied test picture in [0.05, 1.5].
fn gradient(w: u32, h: u32) -> HdrImage {
    let mut img = HdrImage::new(w, h);
    for y in 0..h {
        for x in 0..w {
            let (u, v) = (x as f32 / w as f32, y as f32 / h as f32);
            img.set(x, y, [0.05 + 1.2 * u, 0.1 + 0.8 * v, 0.05 + 1.4 * u * v]);
        }
    }
    img
}

/// Black on the left of column `edge`, white from it on.
fn edge(w: u32, h: u32, edge: u32) -> image::RgbImage {
    image::RgbImage::from_fn(w, h, |x, _| {
        if x < edge {
            image::Rgb([0, 0, 0])
        } else {
            image::Rgb([255, 255, 255])
        }
    })
}

#[test]
fn identical_images_have_zero_error() {
    let a = gradient(64, 48);
    let r = compare(&a, &a, Tonemap::Aces, 0.0).unwrap();
    assert_eq!(r.rmse, 0.0);
    assert_eq!(r.rel_mse, 0.0);
    assert_eq!(r.flip_mean, 0.0);
    assert!((r.ssim - 1.0).abs() < 1e-12, "{}", r.ssim);
    let text = r.to_string();
    assert_eq!(text.lines().count(), 4, "{text}");
}

#[test]
fn gaussian_noise_rmse_matches_its_sigma() {
    // 128*128*3 = 49152 samples: the sample std of N(0, s) has relative error ~1/sqrt(2N)
    // = 0.3%, so 5% is a loose bound that still fails if RMSE forgets the square root or
    // averages over pixels instead of channels.
    let reference = HdrImage::filled(128, 128, [0.5; 3]);
    for s in [0.01f64, 0.1, 0.3] {
        let mut noise = Noise(42);
        let mut test = reference.clone();
        for p in &mut test.data {
            for c in p.iter_mut() {
                *c += (s * noise.gaussian()) as f32;
            }
        }
        let e = rmse(&test, &reference).unwrap();
        assert!((e - s).abs() < 0.05 * s, "sigma {s}: rmse {e}");
    }
}

#[test]
fn constant_offset_gives_exact_rmse_and_rel_mse() {
    // Values chosen exactly representable in f32 so the expected numbers are exact.
    let reference = HdrImage::filled(16, 8, [0.5, 0.25, 1.0]);
    let test = HdrImage::filled(16, 8, [0.75, 0.5, 1.25]);
    let d = 0.25f64;
    assert!((rmse(&test, &reference).unwrap() - d).abs() < 1e-12);
    let expected = (d * d / (0.25 + 0.01) + d * d / (0.0625 + 0.01) + d * d / (1.0 + 0.01)) / 3.0;
    let got = rel_mse(&test, &reference).unwrap();
    assert!((got - expected).abs() < 1e-12, "{got} vs {expected}");
    // relMSE is normalized by the reference, so swapping the arguments changes it.
    assert!((rel_mse(&reference, &test).unwrap() - expected).abs() > 1e-3);
}

#[test]
fn one_pixel_edge_shift_gives_bounded_flip() {
    // A full-contrast vertical edge moved by one column: every row has exactly one pixel
    // that flips black <-> white (1/64 of the image at error ~1) plus FLIP's spatial
    // spread of a few pixels (measured: 0.052). So the mean must be clearly above 0 (> 0.02)
    // and well below 0.15,
    // the error of ~10 fully wrong columns.
    let reference = edge(64, 64, 32);
    let test = edge(64, 64, 33);
    let r = flip(&test, &reference).unwrap();
    println!("FLIP mean of a one-pixel edge shift: {}", r.mean);
    assert!(r.mean > 0.02, "{}", r.mean);
    assert!(r.mean < 0.15, "{}", r.mean);
    assert_eq!(r.error_map.dimensions(), (64, 64));
    // The error map is brightest on the changed column.
    let on = r
        .error_map
        .get_pixel(32, 32)
        .0
        .iter()
        .map(|&v| v as u32)
        .sum::<u32>();
    let off = r
        .error_map
        .get_pixel(5, 32)
        .0
        .iter()
        .map(|&v| v as u32)
        .sum::<u32>();
    assert!(on > off, "{on} vs {off}");
}

#[test]
fn ssim_drops_for_a_shifted_image() {
    let reference = to_srgb8(&gradient(64, 64), Tonemap::Aces, 0.0);
    let mut shifted = image::RgbImage::new(64, 64);
    for y in 0..64 {
        for x in 0..64 {
            shifted.put_pixel(x, y, *reference.get_pixel(x.saturating_sub(3), y));
        }
    }
    let sharp_ref = edge(64, 64, 32);
    let sharp_test = edge(64, 64, 33);
    let s_smooth = ssim(&shifted, &reference).unwrap();
    let s_edge = ssim(&sharp_test, &sharp_ref).unwrap();
    println!("SSIM: 3-pixel shift of a gradient {s_smooth}, 1-pixel edge shift {s_edge}");
    assert!(s_smooth < 0.999 && s_smooth > 0.5, "{s_smooth}");
    assert!(s_edge < 0.99, "{s_edge}");
    assert!((ssim(&reference, &reference).unwrap() - 1.0).abs() < 1e-12);
}

#[test]
fn size_mismatch_names_both_sizes() {
    let a = HdrImage::new(4, 3);
    let b = HdrImage::new(5, 3);
    let msg = rmse(&a, &b).unwrap_err().to_string();
    assert!(msg.contains("4x3") && msg.contains("5x3"), "{msg}");
    let msg = ssim(&image::RgbImage::new(2, 2), &image::RgbImage::new(3, 2))
        .unwrap_err()
        .to_string();
    assert!(msg.contains("2x2") && msg.contains("3x2"), "{msg}");
}

#[test]
fn exr_round_trip_keeps_f32_and_bad_path_is_named() {
    let dir = std::env::temp_dir().join(format!("lightprop-metrics-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("round_trip.exr");
    let mut img = gradient(7, 5);
    img.set(3, 2, [1234.5678, 1e-5, 0.0]);
    img.write_exr(&path).unwrap();
    let back = HdrImage::read_exr(&path).unwrap();
    assert_eq!(back, img);
    let missing = dir.join("does-not-exist.exr");
    let err = HdrImage::read_exr(&missing).unwrap_err();
    assert!(matches!(err, MetricsError::Read { .. }));
    assert!(err.to_string().contains("does-not-exist.exr"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn rgba_buffer_drops_alpha_and_checks_length() {
    let img = HdrImage::from_rgba_f32(2, 1, &[1.0, 2.0, 3.0, 9.0, 4.0, 5.0, 6.0, 9.0]).unwrap();
    assert_eq!(img.data, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
    assert!(matches!(
        HdrImage::from_rgba_f32(2, 2, &[0.0; 8]),
        Err(MetricsError::BufferLength { .. })
    ));
}

#[test]
fn tonemaps_match_their_formulas() {
    // sRGB OETF at its two branches and the 8-bit rounding.
    assert!((srgb_oetf(0.001) - 0.012_92).abs() < 1e-7);
    assert!((srgb_oetf(0.5) - 0.735_356_6).abs() < 1e-5);
    let close = |a: [f32; 3], b: [f32; 3]| a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-6);
    assert!(close(
        tonemap_pixel([1.0, 0.0, 4.0], Tonemap::Linear, 0.0),
        [1.0, 0.0, 1.0]
    ));
    let r = tonemap_pixel([1.0; 3], Tonemap::Reinhard, 1.0)[0];
    assert!((r - srgb_oetf(2.0 / 3.0)).abs() < 1e-6, "{r}");
    let c = 0.8f32;
    let aces = (c * (2.51 * c + 0.03)) / (c * (2.43 * c + 0.59) + 0.14);
    assert!((tonemap_pixel([c; 3], Tonemap::Aces, 0.0)[1] - srgb_oetf(aces)).abs() < 1e-6);
    assert!(close(
        tonemap_pixel([100.0; 3], Tonemap::Aces, 0.0),
        [1.0; 3]
    ));
    assert!(close(
        tonemap_pixel([f32::NAN, -1.0, f32::INFINITY], Tonemap::Aces, 0.0),
        [0.0, 0.0, 1.0]
    ));
    let img = to_srgb8(
        &HdrImage::filled(1, 1, [0.5, 0.0, 1.0]),
        Tonemap::Linear,
        0.0,
    );
    assert_eq!(img.get_pixel(0, 0).0, [188, 0, 255]);
    assert_eq!(Tonemap::default(), Tonemap::Aces);
}

/// The pattern pair of the pinned values: integer formulas a script can reproduce exactly.
fn pattern(w: u32, h: u32, noisy: bool) -> image::RgbImage {
    image::RgbImage::from_fn(w, h, |x, y| {
        let (x, y) = (x as i64, y as i64);
        let mut c = [(x * 4 + y) % 256, (x * y) % 256, (255 - 3 * x).max(0)];
        if noisy {
            let d = (x * 7 + y * 13) % 9 - 4;
            c = c.map(|v| (v + d).clamp(0, 255));
        }
        image::Rgb(c.map(|v| v as u8))
    })
}

/// FLIP and SSIM pinned to the published implementations on fixed pairs: FLIP to NVIDIA's
/// `flip-evaluator` 1.7 (PyPI; `evaluate(reference, test, "LDR")` on the 8-bit values / 255,
/// 67 pixels per degree), SSIM to scikit-image 0.26's `structural_similarity` (Gaussian
/// weights, sigma 1.5, population covariance, data range 1, on the same Rec.709 luma). Every
/// FLIP bound of the suite rests on the first. scikit-image averages SSIM over the interior
/// only (it drops the 5-pixel border), where lightprop renormalizes the window at the border
/// and averages every pixel: over the interior the two agree to rounding; over the whole
/// image lightprop's mean differs by 0.0204 (edge) and 0.0013 (pattern) on these pairs.

#[test]
fn flip_and_ssim_match_the_published_implementations() {
    // (test, reference, FLIP of flip-evaluator, SSIM of scikit-image)
    let pairs = [
        (
            "edge shifted by one column",
            edge(64, 64, 33),
            edge(64, 64, 32),
            0.051731642335653305,
            0.8693113825718883,
        ),
        (
            "pattern with +-4 noise",
            pattern(64, 48, true),
            pattern(64, 48, false),
            0.01642073132097721,
            0.997782704901636,
        ),
    ];
    for (what, test, reference, published_flip, skimage_ssim) in pairs {
        let f = flip(&test, &reference).unwrap().mean;
        let (w, h) = (test.width() as usize, test.height() as usize);
        let map = ssim_map(&test, &reference).unwrap();
        let interior: Vec<f64> = (5..h - 5)
            .flat_map(|y| (5..w - 5).map(move |x| (x, y)))
            .map(|(x, y)| map[y * w + x])
            .collect();
        let s = interior.iter().sum::<f64>() / interior.len() as f64;
        let whole = ssim(&test, &reference).unwrap();
        println!(
            "{what}: FLIP {f} (published {published_flip}), SSIM over the interior {s} \
             (scikit-image {skimage_ssim}), over the whole image {whole}"
        );
        assert!(
            (f - published_flip).abs() <= 1e-5,
            "{what}: FLIP {f}, the published implementation gives {published_flip}"
        );
        assert!(
            (s - skimage_ssim).abs() <= 1e-9,
            "{what}: SSIM {s}, scikit-image gives {skimage_ssim}"
        );
    }
}

#[test]
fn png_reads_as_display_srgb_and_exr_as_linear() {
    use lightprop_metrics::{ImageFile, srgb_eotf, srgb_oetf};
    let dir = std::env::temp_dir().join(format!("lightprop-metrics-png-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("display.png");
    image::RgbImage::from_pixel(2, 2, image::Rgb([188, 0, 255]))
        .save(&png)
        .unwrap();
    match ImageFile::read(&png).unwrap() {
        ImageFile::Display { srgb8, decoded } => {
            assert_eq!(srgb8.get_pixel(1, 1).0, [188, 0, 255]);
            let p = decoded.get(0, 0);
            // 188/255 sRGB-encoded is 0.5029 linear, not 0.737.
            assert!((p[0] - 0.502_886).abs() < 1e-4, "{p:?}");
            assert_eq!(p[1], 0.0);
            assert!((p[2] - 1.0).abs() < 1e-6);
        }
        other => panic!("a PNG is display-referred: {other:?}"),
    }
    for v in [0.0, 0.002, 0.2, 0.5, 1.0] {
        assert!((srgb_eotf(srgb_oetf(v)) - v).abs() < 1e-5, "{v}");
    }
    let exr = dir.join("linear.exr");
    gradient(3, 2).write_exr(&exr).unwrap();
    assert_eq!(
        ImageFile::read(&exr).unwrap(),
        ImageFile::Linear(gradient(3, 2))
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
