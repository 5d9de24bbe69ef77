//! Volumes stored in bricks (crates/kit/src/bricks.rs): the same image as the dense
//! texture through every pass that reads the medium, in general positions; a grid past the
//! adapter's 3D texture limit renders, where it was refused; and a brick that cannot fit is a
//! clear error.
use crate::harness::{gpu, gpu_lock, pipeline, render_options, scene};
use crate::volume_files::temp_dir;
use lightprop::Bricking;
use lightprop::gpu::GpuContext;
use lightprop::metrics::{HdrImage, Tonemap, compare};
use lightprop::scene::Scene;
use lightprop::{PipelineFile, RenderOptions, Renderer, RendererError};

fn render_with(
    gpu: &GpuContext,
    scene: Scene,
    pipeline: &PipelineFile,
    size: (u32, u32),
    bricks: Bricking,
) -> (Renderer, HdrImage) {
    let options = RenderOptions {
        size,
        volume_bricks: bricks,
        ..Default::default()
    };
    let (r, out) = render_options(gpu, scene, pipeline, options);
    (r, out.hdr)
}

/// The largest per-pixel difference over the image's brightest channel value.
fn worst_relative(a: &HdrImage, b: &HdrImage) -> f32 {
    let peak = b.data.iter().flatten().fold(0.0f32, |m, &v| m.max(v));
    let worst = a
        .data
        .iter()
        .flatten()
        .zip(b.data.iter().flatten())
        .fold(0.0f32, |m, (x, y)| m.max((x - y).abs()));
    worst / peak.max(1e-12)
}

/// Two volumes of sizes that are no multiple of the bricks (a cloud, and a box with gradient
/// shading and empty margins), a floor and a torus, a tilted point light and an oblique
/// camera.
fn oblique_mixed(light: &str) -> Scene {
    scene(&format!(
        "Scene(
            camera: Perspective(eye: (2.3, 1.7, 3.1), target: (-0.1, 0.55, 0.05), up: (0.0, 1.0, 0.0), fov_y_deg: 40.0),
            lights: [{light}],
            volumes: [
                Volume(
                    bounds: (min: (-1.3, 0.3, -0.8), max: (0.3, 1.4, 0.7)),
                    data: Procedural((kind: Clouds(seed: 11, ellipsoids: 7, octaves: 4, disturbance: 0.5), resolution: (45, 31, 37))),
                    transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, (0.95, 0.93, 0.9))], density_scale: 24.0),
                ),
                Volume(
                    bounds: (min: (0.1, 0.0, -0.9), max: (1.5, 0.5, 0.9)),
                    data: Procedural((kind: Box(min: (0.2, 0.0, 0.15), max: (0.8, 0.7, 0.85)), resolution: (29, 11, 35))),
                    transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, (0.8, 0.9, 0.97))], density_scale: 9.0),
                    shading: Gradient(diffuse: 0.6, specular: 0.3, shininess: 32.0, gain: 2.0),
                ),
            ],
            meshes: [
                Mesh(source: Plane(size: (5.0, 4.0)), material: (albedo: (0.7, 0.68, 0.62))),
                Mesh(source: Torus(major: 0.3, minor: 0.09), transform: (translate: (0.8, 0.95, 0.1), rotate_deg: (60.0, 20.0, 0.0)), material: (albedo: (0.85, 0.45, 0.25))),
            ],
            ambient: (0.05, 0.06, 0.08),
            background: (0.2, 0.25, 0.3),
        )"
    ))
}

/// The bound on a bricked image against the dense one. The bricked sample is the dense
/// sample computed from the same voxels (the apron holds the next brick's first ones); only
/// the sampler's rounding of a coordinate that now differs in its low bits moves it.
const WORST_RELATIVE: f32 = 2e-3;
const FLIP: f64 = 1e-3;

#[test]
fn bricked_volumes_render_as_their_dense_textures() {
    let Some(gpu) = gpu() else { return };
    let _g = gpu_lock();
    let point = "Point(position: (-1.9, 2.6, 1.4), intensity: (9.0, 8.5, 8.0))";
    let rect = "RectArea(center: (-0.6, 2.9, 1.5), direction: (0.25, -1.0, -0.45), up: (0.0, 1.0, 0.0), size: (0.9, 0.7), radiance: (24.0, 23.0, 21.0))";
    let cases = [
        ("mixed_hard.ron", point, 7),
        ("mixed_multiple.ron", point, 8),
        ("mixed_soft.ron", rect, 16),
    ];
    for (file, light, side) in cases {
        let p = pipeline(file, "VoxelSpacing(1.0)");
        let size = (72, 64);
        let (_, dense) = render_with(gpu, oblique_mixed(light), &p, size, Bricking::Auto);
        let (r, bricked) = render_with(gpu, oblique_mixed(light), &p, size, Bricking::Always(side));
        for (i, u) in r.uploads().iter().enumerate() {
            let b = u
                .bricked
                .as_ref()
                .unwrap_or_else(|| panic!("{file}: volume {i} is not bricked"));
            assert_eq!(b.brick, side);
            assert!(!b.past_limit);
            println!(
                "{file}, bricks of {side}: volume {i}: {} of {} stored, {} bytes against {} dense",
                b.stored, b.total, u.bytes, b.dense_bytes
            );
        }
        // The box's margins are empty: its bricks there are not stored.
        let b = r.uploads()[1].bricked.as_ref().unwrap();
        assert!(b.stored < b.total as u32, "{file}: {b:?}");
        let worst = worst_relative(&bricked, &dense);
        let f = compare(&bricked, &dense, Tonemap::Aces, 0.0)
            .unwrap()
            .flip_mean;
        let mean = dense.mean();
        println!("{file}: worst {worst:.2e} of the peak, FLIP {f:.2e}, mean {mean:?}");
        assert!(mean[1] > 0.05, "{file}: the scene is lit ({mean:?})");
        assert!(
            worst <= WORST_RELATIVE && f <= FLIP,
            "{file}: bricked against dense: worst {worst} of the peak (bound {WORST_RELATIVE}), \
             FLIP {f} (bound {FLIP})"
        );
    }
}

/// A grid of `n` x 8 x 8 voxels (u8) holding a function that is linear along x and y, so
/// that trilinear filtering reproduces it exactly at any resolution along x.
fn ramp(n: u32) -> Vec<u8> {
    let mut v = Vec::with_capacity(n as usize * 64);
    for _z in 0..8 {
        for y in 0..8 {
            for x in 0..n {
                let u = (x as f32 + 0.5) / n as f32;
                let w = 0.25 + 0.75 * y as f32 / 7.0;
                v.push((255.0 * u * w).round() as u8);
            }
        }
    }
    v
}

/// The ramp of `n` voxels in `file`, in a unit box seen obliquely under a tilted light.
fn ramp_scene(dir: &std::path::Path, file: &str, n: u32) -> Scene {
    Scene::parse(
        &format!(
            "Scene(camera: Perspective(eye: (2.2, 1.6, 2.9), target: (0.5, 0.5, 0.5), fov_y_deg: 34),
                   lights: [Directional(direction: (-0.4, -1.0, -0.25), irradiance: (3, 3, 3))],
                   volumes: [Volume(bounds: (min: (0, 0, 0), max: (1, 1, 1)),
                                    data: Raw(path: \"{file}\", dims: ({n}, 8, 8), type: U8, normalize: TypeRange),
                                    transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, (0.9, 0.9, 0.9))], density_scale: 5.0))],
                   background: (0.1, 0.1, 0.12))"
        ),
        "ramp.ron",
        dir,
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

/// A grid longer than the adapter's 3D texture limit renders in bricks (it was refused), and
/// matches the same ramp at half the length rendered as one texture: trilinear filtering
/// reproduces a function linear in x at either resolution, so the images differ only by the
/// grids' u8 rounding and the half voxel clamped at each end.
#[test]
fn a_volume_past_the_3d_texture_limit_renders_in_bricks() {
    let Some(gpu) = gpu() else { return };
    let _g = gpu_lock();
    let limit = gpu.device.limits().max_texture_dimension_3d;
    let dir = temp_dir("bricks-limit");
    let long = limit + 64;
    let short = long / 2;
    std::fs::write(dir.join("long.raw"), ramp(long)).unwrap();
    std::fs::write(dir.join("short.raw"), ramp(short)).unwrap();
    let p = pipeline("volume_hard.ron", "Count(48)");
    let size = (64, 48);
    let (r, bricked) = render_with(
        gpu,
        ramp_scene(&dir, "long.raw", long),
        &p,
        size,
        Bricking::Auto,
    );
    let u = &r.uploads()[0];
    let b = u.bricked.as_ref().expect("past the limit: bricked");
    assert!(b.past_limit, "{b:?}");
    println!(
        "{long} x 8 x 8: {} of {} bricks stored, {} bytes against {} dense",
        b.stored, b.total, u.bytes, b.dense_bytes
    );
    let (r, dense) = render_with(
        gpu,
        ramp_scene(&dir, "short.raw", short),
        &p,
        size,
        Bricking::Auto,
    );
    assert!(r.uploads()[0].bricked.is_none());
    assert!(
        bricked.data.iter().flatten().all(|v| v.is_finite()),
        "finite"
    );
    let f = compare(&bricked, &dense, Tonemap::Aces, 0.0)
        .unwrap()
        .flip_mean;
    let (mb, md) = (bricked.mean()[1], dense.mean()[1]);
    println!("FLIP {f:.2e}, mean {mb} against {md}");
    assert!(md > 0.01, "the ramp is seen ({md})");
    assert!(
        f <= 0.01 && (mb / md - 1.0).abs() <= 0.01,
        "past the limit, bricked: FLIP {f} (bound 0.01), mean {mb} against {md} (bound 1%)"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A brick that cannot fit the adapter's limit is an error naming the scene, the volume and
/// the fix, before anything is rendered.
#[test]
fn a_brick_past_the_limit_is_a_clear_error() {
    let Some(gpu) = gpu() else { return };
    let _g = gpu_lock();
    let limit = gpu.device.limits().max_texture_dimension_3d;
    let dir = temp_dir("bricks-too-large");
    std::fs::write(dir.join("long.raw"), ramp(limit + 1)).unwrap();
    let err = Renderer::new(
        gpu,
        ramp_scene(&dir, "long.raw", limit + 1),
        &pipeline("volume_hard.ron", "VoxelSpacing(1.0)"),
        RenderOptions {
            size: (16, 16),
            volume_bricks: Bricking::Always(limit),
            ..Default::default()
        },
    )
    .expect_err("a brick of the limit's size has no room for its apron");
    let _ = std::fs::remove_dir_all(&dir);
    assert!(matches!(err, RendererError::SceneStorage { .. }), "{err}");
    let m = err.to_string();
    assert!(
        m.contains("ramp.ron")
            && m.contains("volume 0")
            && m.contains(&format!("at most {} voxels", limit - 1)),
        "{m}"
    );
}
