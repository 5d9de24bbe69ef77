//! Measures the reference renderer on the default scene: paths/s per mode and the time to a
//! converged image. `cargo run -p lightprop-reference --release --example reference_throughput
//! -- [size] [target_rel_error] [out_dir] [single|multiple|both]`.
use lightprop_reference::{Mode, RenderSettings, render};
use lightprop_scene::{Medium, Scene};
use std::path::PathBuf;

fn main() {
    let mut args = std::env::args().skip(1);
    let size: u32 = args.next().and_then(|s| s.parse().ok()).unwrap_or(256);
    let target: f32 = args.next().and_then(|s| s.parse().ok()).unwrap_or(0.01);
    let out_dir: Option<PathBuf> = args.next().filter(|d| d != "-").map(PathBuf::from);
    let modes = match args.next().as_deref() {
        Some("single") => vec![Mode::Single],
        Some("multiple") => vec![Mode::Multiple],
        _ => vec![Mode::Single, Mode::Multiple],
    };
    let scene = Scene::default_scene();
    let t = std::time::Instant::now();
    let medium = Medium::from_scene(&scene).expect("the default scene loads");
    println!(
        "medium generated in {:.2} s; {} threads",
        t.elapsed().as_secs_f64(),
        rayon::current_num_threads()
    );
    for mode in modes {
        let settings = RenderSettings {
            width: size,
            height: size,
            mode,
            spp: 1 << 16,
            target_rel_error: Some(target),
            ..RenderSettings::default()
        };
        let out = render(&scene, &medium, &settings, None).expect("renders");
        println!(
            "{mode}: {size}x{size}, {} spp to mean rel. std. error {:.3}% ({:?}) in {:.1} s, {:.0} paths/s, {} non-finite",
            out.spp_done,
            out.mean_rel_std_error * 100.0,
            out.stopped_by,
            out.elapsed.as_secs_f64(),
            out.paths_per_sec,
            out.nonfinite_samples,
        );
        // The mean above counts noiseless pixels (rays that miss the medium) too; report
        // the pixels that have noise separately (luminance of the per-channel errors).
        let lum = |c: [f32; 3]| 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
        let mut rel: Vec<f32> = out
            .image
            .data
            .iter()
            .zip(&out.std_error.data)
            .filter(|(m, e)| lum(**m) > 1e-4 && lum(**e) > 0.0)
            .map(|(m, e)| lum(*e) / lum(*m))
            .collect();
        rel.sort_by(f32::total_cmp);
        if !rel.is_empty() {
            println!(
                "  {} of {} pixels are noisy: their rel. std. error is {:.2}% mean, {:.2}% at the 95th percentile",
                rel.len(),
                out.image.data.len(),
                rel.iter().sum::<f32>() / rel.len() as f32 * 100.0,
                rel[rel.len() * 95 / 100] * 100.0,
            );
        }
        if let Some(dir) = &out_dir {
            std::fs::create_dir_all(dir).expect("output folder");
            out.image
                .write_exr(&dir.join(format!("default_{mode}.exr")))
                .expect("write exr");
            lightprop_metrics::to_srgb8(&out.image, lightprop_metrics::Tonemap::Aces, 0.0)
                .save(dir.join(format!("default_{mode}.png")))
                .expect("write png");
        }
    }
}
