//! The eye passes' sampling: supersampling (the eye buffer class's `scale`, box-filtered by
//! `Resolve`) and in-slab light attenuation (`EyeComposite(in_slab)`).
use crate::harness::{gpu, gpu_lock, render, root, scene};
use lightprop::PipelineFile;
use lightprop::metrics::{HdrImage, Tonemap, compare};
use lightprop_reference::{Mode, ReferenceCache, RenderSettings};

/// An embedded pipeline with its buffer classes replaced: the light buffer at a fixed size
/// (so it does not follow the image) and the eye class at `eye_scale`.
fn pipeline_with(file: &str, eye_scale: f32, spacing: &str) -> PipelineFile {
    let text = pipeline_text(file, eye_scale, spacing);
    PipelineFile::parse(file, &text).unwrap_or_else(|e| panic!("{e}"))
}

/// The text of [`pipeline_with`].
fn pipeline_text(file: &str, eye_scale: f32, spacing: &str) -> String {
    let text = std::fs::read_to_string(root().join("pipelines").join(file)).expect("pipeline");
    let start = text.find("buffers: {").expect("a buffers map");
    let end = start + text[start..].find("},").expect("its end") + 2;
    let buffers = format!(
        "buffers: {{\"light\": (size: (128, 128), format: Rgba32Float), \"eye\": (scale: {eye_scale}, format: Rgba32Float)}},"
    );
    format!("{}{buffers}{}", &text[..start], &text[end..]).replace("VoxelSpacing(1.0)", spacing)
}

/// `img` area-filtered to `w` x `h`: each output pixel the mean of the input over its footprint,
/// each input texel weighted by the part of it the footprint covers (written independently of
/// the resolve shader).
fn area_filter(img: &HdrImage, w: u32, h: u32) -> HdrImage {
    let kx = img.width as f64 / w as f64;
    let ky = img.height as f64 / h as f64;
    let mut out = HdrImage::new(w, h);
    let overlap = |a: f64, b: f64, i: u32| (b.min(i as f64 + 1.0) - a.max(i as f64)).max(0.0);
    for y in 0..h {
        let (ay, by) = (y as f64 * ky, (y + 1) as f64 * ky);
        for x in 0..w {
            let (ax, bx) = (x as f64 * kx, (x + 1) as f64 * kx);
            let mut sum = [0.0f64; 3];
            for iy in ay.floor() as u32..(by.ceil() as u32).min(img.height) {
                let wy = overlap(ay, by, iy);
                for ix in ax.floor() as u32..(bx.ceil() as u32).min(img.width) {
                    let wgt = wy * overlap(ax, bx, ix);
                    let p = img.data[(iy * img.width + ix) as usize];
                    for c in 0..3 {
                        sum[c] += wgt * f64::from(p[c]);
                    }
                }
            }
            out.data[(y * w + x) as usize] = sum.map(|s| (s / (kx * ky)) as f32);
        }
    }
    out
}

fn max_abs_difference(a: &HdrImage, b: &HdrImage) -> (f32, f32) {
    assert_eq!((a.width, a.height), (b.width, b.height));
    let mut worst = 0.0f32;
    let mut peak = 0.0f32;
    for (p, q) in a.data.iter().zip(&b.data) {
        for c in 0..3 {
            worst = worst.max((p[c] - q[c]).abs());
            peak = peak.max(q[c].abs());
        }
    }
    (worst, peak)
}

/// Fog, a floor and a torus: medium, opaque edges and shadows both ways.
const MIXED: &str = "Scene(
    camera: Perspective(eye: (0.3, 1.6, 3.2), target: (0.0, 0.3, 0.0), fov_y_deg: 40.0),
    lights: [Directional(direction: (-0.4, -1.0, -0.3), irradiance: (4.0, 4.0, 4.0))],
    volumes: [Volume(bounds: (min: (-1.0, 0.0, -1.0), max: (1.0, 0.5, 1.0)),
        data: Procedural((kind: Clouds(seed: 2, ellipsoids: 5, octaves: 3, disturbance: 0.4), resolution: (32, 16, 32))),
        transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, (0.9, 0.9, 0.9))], density_scale: 8.0))],
    meshes: [
        Mesh(source: Plane(size: (4.0, 4.0)), material: (albedo: (0.7, 0.7, 0.7))),
        Mesh(source: Torus(major: 0.3, minor: 0.08), transform: (translate: (0.2, 0.75, 0.0), rotate_deg: (60.0, 0.0, 0.0)), material: (albedo: (0.8, 0.5, 0.3))),
    ],
    ambient: (0.03, 0.03, 0.03),
    background: (0.1, 0.12, 0.15))";

/// A supersampled eye renders what the same pipeline renders at the eye buffer's size, area
/// filtered to the image: every eye pass works at the eye class's size, and `Resolve` filters
/// by area, for a whole factor and a fractional one.
#[test]
fn a_supersampled_eye_is_the_larger_render_area_filtered() {
    let Some(gpu) = gpu() else { return };
    for (scale, large) in [(2.0f32, 96u32), (1.5, 72)] {
        let _g = gpu_lock();
        let small = 48;
        let (_, ss) = render(
            gpu,
            scene(MIXED),
            &pipeline_with("mixed_hard.ron", scale, "Count(40)"),
            (small, small),
        );
        let (_, big) = render(
            gpu,
            scene(MIXED),
            &pipeline_with("mixed_hard.ron", 1.0, "Count(40)"),
            (large, large),
        );
        assert_eq!(ss.plan.count, big.plan.count);
        let filtered = area_filter(&big.hdr, small, small);
        let (worst, peak) = max_abs_difference(&ss.hdr, &filtered);
        println!("eye x{scale}: largest difference {worst:.2e} (peak radiance {peak:.3})");
        // Stated tolerance: the same texels summed in another order, in f32.
        assert!(
            worst <= 1e-4 * peak.max(1.0),
            "eye x{scale}: supersampled render differs from the area-filtered {large}x{large} render by {worst} (peak {peak})"
        );
    }
}

/// Supersampling the eye lowers the error at opaque edges against the path tracer (the
/// path tracer box-filters each pixel over its area).
#[test]
fn supersampling_lowers_the_edge_error_against_the_reference() {
    let Some(gpu) = gpu() else { return };
    let s = scene(MIXED);
    let size = (64, 64);
    let settings = RenderSettings {
        width: size.0,
        height: size.1,
        mode: Mode::Single,
        spp: 512,
        seed: 3,
        ..RenderSettings::default()
    };
    let truth = ReferenceCache::new(root().join("target/lightprop-cache/reference"))
        .get_or_render(&s, &settings, None)
        .unwrap_or_else(|e| panic!("{e}"))
        .image;
    let mut flips = Vec::new();
    for eye in [1.0f32, 3.0] {
        let _g = gpu_lock();
        let (_, out) = render(
            gpu,
            s.clone(),
            &pipeline_with("mixed_hard.ron", eye, "VoxelSpacing(1.0)"),
            size,
        );
        let f = compare(&out.hdr, &truth, Tonemap::Aces, 0.0)
            .unwrap()
            .flip_mean;
        println!("eye x{eye}: FLIP {f:.4} against 512 spp");
        flips.push(f);
    }
    // Stated tolerance: at 64x64 the torus and floor edges are a large part of the error; nine
    // eye samples per pixel must remove at least a fifth of it.
    assert!(
        flips[1] < 0.8 * flips[0],
        "supersampling x3 gives FLIP {:.4} against {:.4} without",
        flips[1],
        flips[0]
    );
}

/// The relative error of the centre pixel against `expected`, without and with in-slab
/// attenuation: the scene seen straight down through `file` at 16x16 with `spacing`, its
/// `eye_call` (the pipeline's `EyeComposite(...)` text) given `in_slab`.
fn in_slab_errors(
    scene_text: &str,
    file: &str,
    spacing: &str,
    eye_call: &str,
    expected: f32,
) -> [f32; 2] {
    let gpu = gpu().expect("a GPU");
    [false, true].map(|in_slab| {
        let _g = gpu_lock();
        let text = std::fs::read_to_string(root().join("pipelines").join(file))
            .unwrap()
            .replace("VoxelSpacing(1.0)", spacing);
        assert!(text.contains(eye_call), "{file} has no `{eye_call}`");
        // `EyeComposite(...)` with `in_slab` added to its parameters.
        let params = &eye_call["EyeComposite(".len()..eye_call.len() - 1];
        let sep = if params.is_empty() { "" } else { ", " };
        let with = format!("EyeComposite({params}{sep}in_slab: {in_slab})");
        let text = text.replace(eye_call, &with);
        let p = PipelineFile::parse(file, &text).unwrap_or_else(|e| panic!("{e}"));
        let (_, out) = render(gpu, scene(scene_text), &p, (16, 16));
        let centre = out.hdr.data[(8 * 16 + 8) as usize][0];
        let rel = (centre - expected) / expected;
        println!(
            "in_slab {in_slab}: {} slices, radiance {centre:.5}, analytic {expected:.5}, relative error {rel:+.4}",
            out.plan.count
        );
        rel
    })
}

/// A homogeneous slab under a light from straight above, seen from straight above through an
/// orthographic camera: single scattering leaves it with radiance
/// albedo p E (1 - e^-(2 tau)) / 2 over the ambient's albedo (1 - e^-tau) A, at optical
/// depth tau. With few slices the point sample lights each slab with the light at its plane
/// and is too bright; with in-slab attenuation each slab is exact.
#[test]
fn in_slab_attenuation_is_exact_for_a_homogeneous_slab() {
    if gpu().is_none() {
        return;
    }
    let (sigma, depth, albedo, e, ambient) = (4.0f32, 0.5f32, 0.8f32, 3.0f32, 0.05f32);
    // The slab is wider than the view, so every pixel sees its full depth.
    let text = format!(
        "Scene(
        camera: Orthographic(eye: (0.0, 2.0, 0.0), target: (0.0, 0.0, 0.0), up: (0.0, 0.0, -1.0), height: 1.0),
        lights: [Directional(direction: (0.0, -1.0, 0.0), irradiance: ({e}, {e}, {e}))],
        volumes: [Volume(bounds: (min: (-2.0, -{depth}, -2.0), max: (2.0, 0.0, 2.0)),
            data: Procedural((kind: Homogeneous, resolution: (4, 4, 4))),
            transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, ({albedo}, {albedo}, {albedo}))], density_scale: {sigma}))],
        ambient: ({ambient}, {ambient}, {ambient}),
        background: (0.0, 0.0, 0.0))"
    );
    let tau = sigma * depth;
    let phase = 1.0 / (4.0 * std::f32::consts::PI);
    let expected = albedo * phase * e * (1.0 - (-2.0 * tau).exp()) / 2.0
        + albedo * ambient * (1.0 - (-tau).exp());
    let errors = in_slab_errors(
        &text,
        "volume_hard.ron",
        "Count(8)",
        "EyeComposite()",
        expected,
    );
    // Stated tolerances: 8 slabs of optical depth 0.25 each. The point sample is too bright by
    // about tau_slab / 2 of the lit part (measured +9%); in-slab attenuation is exact for
    // slabs that hold the medium throughout, so only the f32 sums remain.
    assert!(
        errors[0] > 0.05,
        "the point sample should be measurably too bright here: {:+.4}",
        errors[0]
    );
    assert!(
        errors[1].abs() < 0.005,
        "in-slab attenuation is off the analytic answer by {:+.4}",
        errors[1]
    );
}

/// A floor at the bottom of a homogeneous fog layer, light and orthographic camera straight
/// down: the floor receives E e^-tau and is seen through e^-tau more, over the fog's own
/// single scattering. With 4 slabs the floor lies in the last one: the point sample lights it
/// with the light at that slab's near face, in-slab attenuation with the light at the floor.
#[test]
fn in_slab_attenuation_lights_a_surface_inside_a_slab() {
    if gpu().is_none() {
        return;
    }
    let (sigma, depth, albedo, rho, e) = (2.0f32, 0.5f32, 0.8f32, 0.6f32, 3.0f32);
    let text = format!(
        "Scene(
        camera: Orthographic(eye: (0.0, 2.0, 0.0), target: (0.0, 0.0, 0.0), up: (0.0, 0.0, -1.0), height: 1.0),
        lights: [Directional(direction: (0.0, -1.0, 0.0), irradiance: ({e}, {e}, {e}))],
        volumes: [Volume(bounds: (min: (-2.0, 0.0, -2.0), max: (2.0, {depth}, 2.0)),
            data: Procedural((kind: Homogeneous, resolution: (4, 4, 4))),
            transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, ({albedo}, {albedo}, {albedo}))], density_scale: {sigma}))],
        meshes: [Mesh(source: Plane(size: (4.0, 4.0)), transform: (translate: (0.0, 0.001, 0.0)), material: (albedo: ({rho}, {rho}, {rho})))],
        ambient: (0.0, 0.0, 0.0),
        background: (0.0, 0.0, 0.0))"
    );
    let tau = sigma * depth;
    let phase = 1.0 / (4.0 * std::f32::consts::PI);
    let fog = albedo * phase * e * (1.0 - (-2.0 * tau).exp()) / 2.0;
    let floor = rho / std::f32::consts::PI * e * (-2.0 * tau).exp();
    let expected = fog + floor;
    let errors = in_slab_errors(
        &text,
        "mixed_hard.ron",
        "Count(4)",
        "EyeComposite()",
        expected,
    );
    // Stated tolerances: the point sample lights the floor e^(tau / 4) too brightly and the fog
    // by about half a slab (measured +20% together); in-slab attenuation is exact for both up to
    // the floor's 0.001 above the fog's bottom (0.2%) and f32 sums.
    assert!(
        errors[0] > 0.1,
        "the point sample should light the floor measurably too brightly: {:+.4}",
        errors[0]
    );
    assert!(
        errors[1].abs() < 0.005,
        "in-slab attenuation is off the analytic answer by {:+.4}",
        errors[1]
    );
}

/// A dense cloud in a general position: an oblique camera and a tilted light from the
/// camera's side (slices front to back), or from behind with `behind`. Black background, so
/// a pixel's radiance is what its eye buffer holds; phase g 0.
fn dense_cloud(behind: bool) -> String {
    let z = if behind { 0.5 } else { -0.5 };
    format!(
        "Scene(
    camera: Perspective(eye: (1.3, 1.4, 3.4), target: (0.0, 0.35, 0.0), fov_y_deg: 42.0),
    lights: [Directional(direction: (-0.35, -0.8, {z}), irradiance: (4.0, 4.0, 4.0))],
    volumes: [Volume(bounds: (min: (-1.0, -0.2, -0.8), max: (1.0, 0.9, 0.8)),
        data: Procedural((kind: Clouds(seed: 11, ellipsoids: 7, octaves: 3, disturbance: 0.5), resolution: (40, 24, 32))),
        transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, (0.9, 0.9, 0.9))], density_scale: 30.0))],
    phase_g: 0.0,
    ambient: (0.05, 0.05, 0.05),
    background: (0.0, 0.0, 0.0))"
    )
}

/// [`render_eye`] with `EyeComposite(stop)` (an RON value).
fn render_stop(
    scene_text: &str,
    file: &str,
    stop: &str,
    size: u32,
) -> (lightprop::RenderOutput, Vec<f32>) {
    render_eye(scene_text, file, &format!("stop: {stop}"), size)
}

/// Renders `scene` under `file` with `EyeComposite(params)` and an f32 eye buffer; returns the
/// frame and the eye buffer's texels (premultiplied radiance and opacity).
fn render_eye(
    scene_text: &str,
    file: &str,
    params: &str,
    size: u32,
) -> (lightprop::RenderOutput, Vec<f32>) {
    let gpu = gpu().expect("checked by the caller");
    let text = pipeline_text(file, 1.0, "Count(64)")
        .replace("EyeComposite()", &format!("EyeComposite({params})"));
    assert!(
        text.contains(&format!("EyeComposite({params})")),
        "{file} has no EyeComposite() to set"
    );
    let pipeline = PipelineFile::parse(file, &text).unwrap_or_else(|e| panic!("{e}"));
    let mut r = lightprop::Renderer::new(
        gpu,
        scene(scene_text),
        &pipeline,
        lightprop::RenderOptions {
            size: (size, size),
            strict: false,
            keep_alive: vec!["eye_buffer".into()],
            volume_bricks: Default::default(),
        },
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let out = r.render(gpu).unwrap_or_else(|e| panic!("{e}"));
    let eye = r.read("eye_buffer", gpu).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(eye.len(), (4 * size * size) as usize);
    (out, eye)
}

/// Early ray termination (`EyeComposite(stop)`), front to back, holds exactly to what it
/// promises, on a dense cloud and on a mixed scene in general positions:
/// - a pixel whose full composite stays below the threshold opacity is never marked, so it is
///   bit for bit the render without termination;
/// - a pixel that differs was stopped at an opacity of at least the threshold, and lost only
///   what lay behind: its opacity grows by at most the transmittance left at the stop, and
///   its radiance by at most that opacity times the brightest premultiplied radiance per
///   unit opacity the scene's samples can carry (albedo times (irradiance times the phase
///   peak 1/(4 pi), or 1/pi for a Lambertian surface) plus ambient);
/// - with a low threshold the stop must act: most opaque pixels lose light.
#[test]
fn early_termination_loses_only_the_light_behind_opaque_pixels() {
    if gpu().is_none() {
        return;
    }
    let _g = gpu_lock();
    let size = 64u32;
    let mixed = MIXED.replace(
        "background: (0.1, 0.12, 0.15)",
        "background: (0.0, 0.0, 0.0)",
    );
    // (scene, pipeline, brightest radiance per unit opacity, whether opaque pixels have
    // medium behind their stop: the mixed scene's are mostly its floor, with nothing behind)
    let pi = std::f32::consts::PI;
    let cases = [
        (
            dense_cloud(false),
            "volume_hard.ron",
            0.9 * (4.0 / (4.0 * pi) + 0.05),
            true,
        ),
        (
            mixed,
            "mixed_hard.ron",
            (0.9 * (4.0 / (4.0 * pi) + 0.03)).max(0.8 * (4.0 / pi + 0.03)),
            false,
        ),
    ];
    for (text, file, per_alpha, acts) in &cases {
        let (full, full_eye) = render_stop(text, file, "None", size);
        assert_eq!(
            full.plan.order,
            lightprop::slicing::SliceOrder::FrontToBack,
            "{file}: the case needs front-to-back slices"
        );
        for (alpha, every) in [(0.9f32, 3u32), (0.5, 1)] {
            let stop = format!("(alpha: {alpha}, every: {every})");
            let (_, cut_eye) = render_stop(text, file, &stop, size);
            let (mut opaque, mut lost, mut unmarked) = (0, 0, 0);
            for i in 0..(size * size) as usize {
                let (f, c) = (&full_eye[4 * i..4 * i + 4], &cut_eye[4 * i..4 * i + 4]);
                let same = f == c;
                if f[3] >= 0.99 {
                    opaque += 1;
                    lost += usize::from(!same);
                }
                if f[3] < alpha {
                    unmarked += 1;
                    assert!(
                        same,
                        "{file} {stop}: pixel {i} below the threshold changed: {f:?} -> {c:?}"
                    );
                    continue;
                }
                if same {
                    continue;
                }
                let left = 1.0 - c[3];
                assert!(
                    c[3] >= alpha - 1e-6,
                    "{file} {stop}: pixel {i} stopped at opacity {} < {alpha}",
                    c[3]
                );
                let grown = f[3] - c[3];
                assert!(
                    (-1e-6..=left + 1e-6).contains(&grown),
                    "{file} {stop}: pixel {i}'s opacity behind the stop is {grown}, not in [0, {left}]"
                );
                for ch in 0..3 {
                    let behind = f[ch] - c[ch];
                    let most = grown * per_alpha * 1.001 + 1e-6;
                    assert!(
                        (-1e-6..=most).contains(&behind),
                        "{file} {stop}: pixel {i} channel {ch} lost {behind}, outside [0, {most}]"
                    );
                }
            }
            println!(
                "{file} {stop}: {opaque} pixels of opacity >= 0.99, {lost} of them lose light; {unmarked} below the threshold unchanged"
            );
            assert!(
                opaque > 200,
                "{file}: the case needs opaque pixels ({opaque})"
            );
            if alpha == 0.5 && *acts {
                assert!(
                    lost * 2 > opaque,
                    "{file} {stop}: only {lost} of {opaque} opaque pixels lost light: the stop does not act"
                );
            }
        }
    }
}

/// Back to front, early termination cannot apply (what is composited last lies in front):
/// the image is bit for bit the one without it.
#[test]
fn early_termination_leaves_back_to_front_slices_alone() {
    if gpu().is_none() {
        return;
    }
    let _g = gpu_lock();
    let text = dense_cloud(true);
    let (full, full_eye) = render_stop(&text, "volume_hard.ron", "None", 48);
    assert_eq!(
        full.plan.order,
        lightprop::slicing::SliceOrder::BackToFront,
        "the case needs back-to-front slices"
    );
    let (_, cut_eye) = render_stop(&text, "volume_hard.ron", "(alpha: 0.5, every: 1)", 48);
    assert!(
        full_eye == cut_eye,
        "back to front, a stop changed the image"
    );
}

/// Empty-space skipping (`EyeComposite(skip_empty)`) is exact: whatever it drops held no
/// medium. The eye buffer is bit for bit the one without it, front to back and back to front,
/// with and without early termination, under single and multiple scattering, for a
/// perspective camera in general position, an orthographic one, a coarse grid of large
/// boxes, and two cases where the frame falls back to drawing every slab: a camera inside the
/// medium's bounds, and clouds with every brick occupied (too little to skip).
#[test]
fn empty_space_skipping_changes_nothing() {
    if gpu().is_none() {
        return;
    }
    let _g = gpu_lock();
    let camera =
        "camera: Perspective(eye: (1.3, 1.4, 3.4), target: (0.0, 0.35, 0.0), fov_y_deg: 42.0)";
    let ortho = dense_cloud(false).replace(
        camera,
        "camera: Orthographic(eye: (1.3, 1.4, 3.4), target: (0.0, 0.35, 0.0), height: 2.6)",
    );
    let inside = dense_cloud(false).replace(
        camera,
        "camera: Perspective(eye: (0.2, 0.3, 0.5), target: (-0.5, 0.2, -0.6), fov_y_deg: 60.0)",
    );
    assert_ne!(ortho, dense_cloud(false), "the camera edit must apply");
    assert_ne!(inside, dense_cloud(false), "the camera edit must apply");
    // A wide, thin homogeneous slab on a coarse grid: few, large boxes, whose faces span much
    // of the image (a face's depth must be right at every pixel, not only at its corners).
    let slab = "Scene(
    camera: Perspective(eye: (0.4, 2.2, 3.4), target: (0.0, 0.35, 0.0), fov_y_deg: 40.0),
    lights: [Directional(direction: (0.5, -1.0, -0.25), irradiance: (3.0, 3.0, 3.0))],
    volumes: [Volume(bounds: (min: (-1.5, 0.0, -1.5), max: (1.5, 0.12, 1.5)),
        data: Procedural((kind: Box(min: (0.0, 0.0, 0.0), max: (0.3, 1.0, 1.0)), resolution: (32, 8, 32))),
        transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, (0.9, 0.9, 0.9))], density_scale: 6.0))],
    ambient: (0.05, 0.05, 0.05),
    background: (0.0, 0.0, 0.0))"
        .to_string();
    // Clouds whose thin parts carry no extinction, so that some bricks are empty.
    let thresholded = |t: String| {
        let e = "extinction: [(0.0, 0.0), (1.0, 1.0)]";
        assert!(t.contains(e), "the transfer edit must apply");
        t.replace(e, "extinction: [(0.0, 0.0), (0.3, 0.0), (1.0, 1.0)]")
    };
    let (ortho, inside) = (thresholded(ortho), thresholded(inside));
    let cases = [
        ("coarse slab", slab, "volume_hard.ron"),
        ("full bricks", dense_cloud(false), "volume_hard.ron"),
        (
            "front to back",
            thresholded(dense_cloud(false)),
            "volume_hard.ron",
        ),
        (
            "back to front",
            thresholded(dense_cloud(true)),
            "volume_hard.ron",
        ),
        ("orthographic", ortho, "volume_hard.ron"),
        ("camera inside", inside, "volume_hard.ron"),
        (
            "multiple, front to back",
            thresholded(dense_cloud(false)),
            "volume_multiple.ron",
        ),
        (
            "multiple, back to front",
            thresholded(dense_cloud(true)),
            "volume_multiple.ron",
        ),
    ];
    for (what, text, file) in &cases {
        for stop in ["None", "(alpha: 0.998, every: 8)"] {
            let (_, off) = render_eye(text, file, &format!("stop: {stop}, skip_empty: false"), 64);
            let (out, on) = render_eye(text, file, &format!("stop: {stop}, skip_empty: true"), 64);
            let covered = off.chunks(4).filter(|p| p[3] > 0.0).count();
            println!(
                "{what} ({file}, stop {stop}): {:?}, {} slices, {covered} pixels see medium",
                out.plan.order, out.plan.count
            );
            assert!(
                covered > 200,
                "{what}: the case needs medium in view ({covered})"
            );
            // The skipping ran, but for the camera inside the bounds (the classifier's test,
            // SliceDraws::skippable, computed again here).
            let s = scene(text);
            let medium = lightprop::scene::Medium::from_scene(&s).expect("medium");
            let boxes = lightprop::regions::occupied_boxes(&medium);
            let (eye, forward) = (s.camera.eye(), s.camera.basis().2);
            let p = &out.plan;
            let bricks: u32 = medium
                .volumes
                .iter()
                .map(|v| v.bricks.bricks.element_product())
                .sum();
            let full = boxes.len() as u32 * 10 >= bricks * 9;
            let ahead = !full
                && boxes.iter().all(|b| {
                    b.corners().iter().all(|&c| {
                        let q = c.dot(p.axis);
                        (c - eye).dot(forward) > 1e-4
                            && q >= p.z0 - 0.99 * p.spacing
                            && q <= p.z0 + (p.count as f32 - 0.01) * p.spacing
                    })
                });
            assert_eq!(
                ahead,
                !matches!(*what, "camera inside" | "full bricks"),
                "{what}: whether the skipping runs"
            );
            let differ = off.iter().zip(&on).filter(|(a, b)| a != b).count();
            assert_eq!(
                differ, 0,
                "{what} ({file}, stop {stop}): skipping changed {differ} eye-buffer values"
            );
        }
    }
}
