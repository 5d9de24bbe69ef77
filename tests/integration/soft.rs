//! Soft shadows from area lights (crates/soft_shadow) and scenes with several lights: the
//! penumbra width against the analytic width and the path tracer (also with the slices 30 and
//! 60 degrees off the light), the umbra, the point-light limit, a medium's soft shadow, solid
//! closed meshes, several lights, and the desk in smoke
//! under an area light.
use crate::harness::{gpu, gpu_lock, root, scene};
use crate::targets;
use lightprop::gpu::GpuContext;
use lightprop::metrics::{HdrImage, Tonemap, compare};
use lightprop::scene::Scene;
use lightprop::{PipelineFile, RenderOutput};
use lightprop_reference::{Mode, ReferenceCache, RenderSettings};

/// `pipelines/<name>.ron`, with `edit` applied to its text.
fn pipeline_edited(name: &str, edit: impl Fn(String) -> String) -> PipelineFile {
    let file = format!("{name}.ron");
    let text = std::fs::read_to_string(root().join("pipelines").join(&file)).expect("pipeline");
    PipelineFile::parse(&file, &edit(text)).unwrap_or_else(|e| panic!("{e}"))
}

fn pipeline(name: &str) -> PipelineFile {
    pipeline_edited(name, |t| t)
}

fn render(gpu: &GpuContext, scene: Scene, p: &PipelineFile, size: (u32, u32)) -> RenderOutput {
    crate::harness::render(gpu, scene, p, size).1
}

/// The single-scattering reference (cached under target/lightprop-cache/reference).
fn reference(scene: &Scene, size: (u32, u32), spp: u32) -> HdrImage {
    let settings = RenderSettings {
        width: size.0,
        height: size.1,
        mode: Mode::Single,
        spp,
        ..RenderSettings::default()
    };
    ReferenceCache::new(root().join("target/lightprop-cache/reference"))
        .get_or_render(scene, &settings, None)
        .unwrap_or_else(|e| panic!("reference: {e}"))
        .image
}

fn flip(test: &HdrImage, truth: &HdrImage) -> f32 {
    compare(test, truth, Tonemap::Aces, 0.0).unwrap().flip_mean as f32
}

const PENUMBRA_SIZE: (u32, u32) = (256, 256);
/// Light height and side of the square light; the occluder is a 1 x 1 square.
const LIGHT_HEIGHT: f32 = 4.0;
const LIGHT_SIDE: f32 = 0.6;
/// Half the width the orthographic camera sees (x from -1.5 to 1.5).
const HALF_VIEW: f32 = 1.5;

/// The camera straight above, seeing x and z in [-1.5, 1.5].
fn top_camera() -> String {
    format!(
        "Orthographic(eye: (0.0, 6.0, 0.0), target: (0.0, 0.0, 0.0), up: (0.0, 0.0, -1.0), height: {})",
        2.0 * HALF_VIEW
    )
}

/// A square of side `side` at `height` (None: none) over a floor, under a square light
/// straight above.
fn penumbra_scene(occluder: Option<(f32, f32)>, ambient: f32, camera: &str) -> Scene {
    let occluder = occluder.map_or(String::new(), |(h, side)| {
        format!(
            "Mesh(source: Plane(size: ({side}, {side})), transform: (translate: (0.0, {h}, 0.0)), \
             material: (albedo: (0.5, 0.5, 0.5))),"
        )
    });
    scene(&format!(
        r#"Scene(
    camera: {camera},
    lights: [RectArea(center: (0.0, {LIGHT_HEIGHT}, 0.0), direction: (0.0, -1.0, 0.0), up: (0.0, 0.0, 1.0),
        size: ({LIGHT_SIDE}, {LIGHT_SIDE}), radiance: (40.0, 40.0, 40.0))],
    meshes: [
        Mesh(source: Plane(size: (6.0, 6.0)), material: (albedo: (0.8, 0.8, 0.8))),
        {occluder}
    ],
    ambient: ({ambient}, {ambient}, {ambient}),
    background: (0.0, 0.0, 0.0),
)"#
    ))
}

/// Occluded over open radiance along x (red channel), averaged over the 20 rows through z = 0.
fn shadow_profile(occluded: &HdrImage, open: &HdrImage) -> Vec<f32> {
    let (w, h) = (occluded.width, occluded.height);
    (0..w)
        .map(|x| {
            let rows = h / 2 - 10..h / 2 + 10;
            let n = rows.len() as f32;
            rows.map(|y| occluded.get(x, y)[0] / open.get(x, y)[0].max(1e-9))
                .sum::<f32>()
                / n
        })
        .collect()
}

/// Where the profile's right half first rises through 10% and 90%, in world x.
fn rise_10_90(profile: &[f32]) -> (f32, f32) {
    let n = profile.len();
    let x = |i: f32| (i + 0.5) / n as f32 * 2.0 * HALF_VIEW - HALF_VIEW;
    let crossing = |t: f32| {
        (n / 2 + 1..n)
            .find(|&i| profile[i - 1] < t && profile[i] >= t)
            .map(|i| {
                let f = (t - profile[i - 1]) / (profile[i] - profile[i - 1]);
                x(i as f32 - 1.0 + f)
            })
            .unwrap_or_else(|| panic!("the shadow profile never rises through {t}: {profile:?}"))
    };
    (crossing(0.1), crossing(0.9))
}

#[test]
fn penumbra_width_matches_the_analytic_width_and_the_reference() {
    let Some(gpu) = gpu() else { return };
    let soft = pipeline("mixed_soft");
    let top = top_camera();
    let open_ref = reference(&penumbra_scene(None, 0.0, &top), PENUMBRA_SIZE, 256);
    let _g = gpu_lock();
    let open = render(gpu, penumbra_scene(None, 0.0, &top), &soft, PENUMBRA_SIZE).hdr;
    eprintln!("| occluder height | analytic 10-90% | slicer | reference |");
    eprintln!("|---|---|---|---|");
    for h in [1.0f32, 1.5, 2.0] {
        let with = penumbra_scene(Some((h, 1.0)), 0.0, &top);
        let occluded = render(gpu, with.clone(), &soft, PENUMBRA_SIZE).hdr;
        let truth = reference(&with, PENUMBRA_SIZE, 256);
        // A box light behind a straight edge: visibility ramps linearly over the penumbra
        // W = L (z_r - z_o) / z_o (distances from the light), so 10-90% spans 0.8 W.
        let analytic = 0.8 * LIGHT_SIDE * h / (LIGHT_HEIGHT - h);
        let (a10, a90) = rise_10_90(&shadow_profile(&occluded, &open));
        let (r10, r90) = rise_10_90(&shadow_profile(&truth, &open_ref));
        let (slicer, traced) = (a90 - a10, r90 - r10);
        eprintln!(
            "| {h} | {analytic:.4} | {slicer:.4} ({a10:.3}..{a90:.3}) | {traced:.4} ({r10:.3}..{r90:.3}) |"
        );
        assert!(
            (slicer - analytic).abs() <= 0.1 * analytic,
            "height {h}: penumbra {slicer:.4}, analytic {analytic:.4}"
        );
        assert!(
            (slicer - traced).abs() <= 0.1 * traced,
            "height {h}: penumbra {slicer:.4}, reference {traced:.4}"
        );
        // The penumbra's centre, the hard shadow's edge 0.5 z_r / z_o, within a pixel or two.
        let centre = 0.5 * LIGHT_HEIGHT / (LIGHT_HEIGHT - h);
        let pixel = 2.0 * HALF_VIEW / PENUMBRA_SIZE.0 as f32;
        assert!(
            (0.5 * (a10 + a90) - centre).abs() <= 2.0 * pixel,
            "height {h}: penumbra centred at {:.4}, analytic {centre:.4}",
            0.5 * (a10 + a90)
        );
    }
}

/// The oblique penumbra scene: `penumbra_scene`'s floor and 1 x 1 square at `h`, the 0.6 x 0.6
/// light at height 4 with its normal tilted `tilt_deg` about x (toward +z), and an orthographic
/// camera at `elev_deg` elevation in the y-z plane, from +z.
fn oblique_penumbra_scene(occluder: Option<f32>, tilt_deg: f32, elev_deg: f32) -> Scene {
    let occluder = occluder.map_or(String::new(), |h| {
        format!(
            "Mesh(source: Plane(size: (1.0, 1.0)), transform: (translate: (0.0, {h}, 0.0)), \
             material: (albedo: (0.5, 0.5, 0.5))),"
        )
    });
    let (t, e) = (tilt_deg.to_radians(), elev_deg.to_radians());
    let (eye, up) = if elev_deg >= 89.9 {
        ("(0.0, 6.0, 0.0)".to_owned(), "(0.0, 0.0, -1.0)")
    } else {
        (
            format!("(0.0, {}, {})", 6.0 * e.sin(), 6.0 * e.cos()),
            "(0.0, 1.0, 0.0)",
        )
    };
    scene(&format!(
        r#"Scene(
    camera: Orthographic(eye: {eye}, target: (0.0, 0.0, 0.0), up: {up}, height: {}),
    lights: [RectArea(center: (0.0, {LIGHT_HEIGHT}, 0.0), direction: (0.0, {}, {}), up: (1.0, 0.0, 0.0),
        size: ({LIGHT_SIDE}, {LIGHT_SIDE}), radiance: (40.0, 40.0, 40.0))],
    meshes: [
        Mesh(source: Plane(size: (6.0, 6.0)), material: (albedo: (0.8, 0.8, 0.8))),
        {occluder}
    ],
    ambient: (0.0, 0.0, 0.0),
    background: (0.0, 0.0, 0.0),
)"#,
        2.0 * HALF_VIEW,
        -t.cos(),
        t.sin(),
    ))
}

/// Occluded over open radiance on the floor along z at x = 0 (the columns within 0.05 of it),
/// as (z, ratio) for the floor points the pixels see, sorted by z.
fn floor_profile_z(
    camera: &lightprop::scene::Camera,
    occluded: &HdrImage,
    open: &HdrImage,
) -> Vec<(f32, f32)> {
    let (w, h) = (occluded.width, occluded.height);
    let mut rows: Vec<(f32, f32)> = Vec::new();
    for y in 0..h {
        let (mut zs, mut rs, mut n) = (0.0, 0.0, 0.0);
        for x in 0..w {
            let ray = camera.ray_pixel(x as f32 + 0.5, y as f32 + 0.5, w, h);
            let t = -ray.origin.y / ray.dir.y;
            let p = ray.origin + ray.dir * t;
            if p.x.abs() < 0.05 {
                zs += p.z;
                rs += occluded.get(x, y)[0] / open.get(x, y)[0].max(1e-9);
                n += 1.0;
            }
        }
        if n > 0.0 {
            rows.push((zs / n, rs / n));
        }
    }
    rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    rows
}

/// Where a (z, ratio) profile first rises through 10% and 90% going from z = `from` toward +z.
fn rise_10_90_z(profile: &[(f32, f32)], from: f32) -> (f32, f32) {
    let start = profile.iter().position(|p| p.0 >= from).unwrap_or(0).max(1);
    let crossing = |t: f32| {
        (start..profile.len())
            .find(|&i| profile[i - 1].1 < t && profile[i].1 >= t)
            .map(|i| {
                let (a, b) = (profile[i - 1], profile[i]);
                a.0 + (t - a.1) / (b.1 - a.1) * (b.0 - a.0)
            })
            .unwrap_or_else(|| panic!("the profile never rises through {t}: {profile:?}"))
    };
    (crossing(0.1), crossing(0.9))
}

/// The floor's irradiance at (0, 0, z) under the tilted light, occluded by the square at `h`
/// over open, integrated over the light (400 x 400 points; cosines at both ends, 1 / r^2).
fn analytic_ratio_z(z: f32, h: f32, tilt_deg: f32) -> f32 {
    let t = tilt_deg.to_radians();
    let n = glam::Vec3::new(0.0, -t.cos(), t.sin());
    let u = glam::Vec3::X;
    let v = n.cross(u).normalize();
    let c = glam::Vec3::new(0.0, LIGHT_HEIGHT, 0.0);
    let p = glam::Vec3::new(0.0, 0.0, z);
    let k = 400;
    let (mut open, mut lit) = (0.0f64, 0.0f64);
    for i in 0..k {
        for j in 0..k {
            let a = ((i as f32 + 0.5) / k as f32 - 0.5) * LIGHT_SIDE;
            let b = ((j as f32 + 0.5) / k as f32 - 0.5) * LIGHT_SIDE;
            let y = c + u * a + v * b;
            let d = y - p;
            let r2 = d.length_squared();
            let w = f64::from((d.y / r2.sqrt()) * (-n.dot(d) / r2.sqrt()).max(0.0) / r2);
            open += w;
            // The segment meets the occluder's plane at p + d (h / d.y).
            let q = p + d * (h / d.y);
            if q.x.abs() > 0.5 || q.z.abs() > 0.5 {
                lit += w;
            }
        }
    }
    (lit / open) as f32
}

/// A penumbra scene without and with its occluder, traced (256 spp) and rendered with `p`:
/// (open truth, truth, open render, occluded render).
fn penumbra_renders(
    gpu: &GpuContext,
    p: &PipelineFile,
    open: &Scene,
    occluded: &Scene,
) -> (HdrImage, HdrImage, RenderOutput, RenderOutput) {
    let open_ref = reference(open, PENUMBRA_SIZE, 256);
    let truth = reference(occluded, PENUMBRA_SIZE, 256);
    let _g = gpu_lock();
    (
        open_ref,
        truth,
        render(gpu, open.clone(), p, PENUMBRA_SIZE),
        render(gpu, occluded.clone(), p, PENUMBRA_SIZE),
    )
}

#[test]
fn penumbra_width_holds_at_any_angle_between_the_light_and_the_slices() {
    let Some(gpu) = gpu() else { return };
    let soft = pipeline("mixed_soft");
    let h = 1.5;
    eprintln!("| slice axis to light normal | analytic 10-90% | slicer | reference |");
    eprintln!("|---|---|---|---|");
    // (light tilt, camera elevation): the half-angle axis lies (90 - elevation) / 2 from the
    // light's direction, the light's normal `tilt` further.
    for (tilt, elev, angle) in [
        (0.0f32, 90.0f32, 0.0f32),
        (0.0, 30.0, 30.0),
        (30.0, 30.0, 60.0),
    ] {
        let open_s = oblique_penumbra_scene(None, tilt, elev);
        let with_s = oblique_penumbra_scene(Some(h), tilt, elev);
        let (open_ref, truth, open, occluded) = penumbra_renders(gpu, &soft, &open_s, &with_s);
        let normal = glam::Vec3::new(0.0, -tilt.to_radians().cos(), tilt.to_radians().sin());
        let measured_angle = occluded
            .plan
            .axis
            .dot(normal)
            .abs()
            .min(1.0)
            .acos()
            .to_degrees();
        assert!(
            (measured_angle - angle).abs() < 1.0,
            "the slices lie {measured_angle:.1} deg from the light's normal, not {angle}"
        );
        let camera = &with_s.camera;
        // The square's +z edge at 0.5 casts its penumbra around z = 0.5 * 4 / (4 - h).
        let from = 0.3;
        let (a10, a90) = rise_10_90_z(&floor_profile_z(camera, &occluded.hdr, &open.hdr), from);
        let (r10, r90) = rise_10_90_z(&floor_profile_z(camera, &truth, &open_ref), from);
        let analytic: Vec<(f32, f32)> = (0..=300)
            .map(|i| {
                let z = from + 1.2 * i as f32 / 300.0;
                (z, analytic_ratio_z(z, h, tilt))
            })
            .collect();
        let (n10, n90) = rise_10_90_z(&analytic, from);
        let (slicer, traced, exact) = (a90 - a10, r90 - r10, n90 - n10);
        eprintln!(
            "| {angle} deg | {exact:.4} ({n10:.3}..{n90:.3}) | {slicer:.4} ({a10:.3}..{a90:.3}) | {traced:.4} ({r10:.3}..{r90:.3}) |"
        );
        // The truth itself: the path tracer within 10% of the integral (its noise and pixels).
        assert!(
            (traced - exact).abs() <= 0.1 * exact,
            "{angle} deg: the reference's penumbra {traced:.4} against the integral's {exact:.4}"
        );
        targets::hold(
            &format!("soft.oblique_penumbra.{angle} deg"),
            (slicer - exact).abs() <= 0.1 * exact && (slicer - traced).abs() <= 0.1 * traced,
            f64::from(slicer / exact),
            "a penumbra width (10-90%) within 10% of the analytic width and of the reference's, at any angle between the slices and the light",
        );
    }
}

#[test]
fn the_umbra_receives_no_direct_light() {
    let Some(gpu) = gpu() else { return };
    let _g = gpu_lock();
    // A 2 x 2 square at height 1 seen obliquely from the front, so the floor under it shows:
    // from the light's centre its umbra spans |x|, |z| < 1.333 - 0.1 (half the penumbra).
    let s = penumbra_scene(
        Some((1.0, 2.0)),
        0.1,
        "Orthographic(eye: (0.0, 2.0, 4.0), target: (0.0, 0.0, 0.0), up: (0.0, 1.0, 0.0), height: 4.0)",
    );
    let out = render(gpu, s.clone(), &pipeline("mixed_soft"), (128, 128));
    // Floor points (x, 0, z) with |x| < 0.5 and z in [0.2, 0.8] lie in the umbra and in view
    // (the square hides z in (-3, -1)): radiance there is albedo * ambient, exactly.
    let camera = &s.camera;
    let expected = 0.8 * 0.1;
    let mut checked = 0;
    for y in 0..128 {
        for x in 0..128 {
            let ray = camera.ray_pixel(x as f32 + 0.5, y as f32 + 0.5, 128, 128);
            let t = -ray.origin.y / ray.dir.y;
            let p = ray.origin + ray.dir * t;
            if p.x.abs() < 0.5 && (0.2..0.8).contains(&p.z) {
                let r = out.hdr.get(x, y)[0];
                assert!(
                    (r - expected).abs() <= 1e-4,
                    "umbra pixel ({x}, {y}) at {p}: {r}, expected {expected}"
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 50, "only {checked} umbra pixels in view");
}

/// `scenes/<name>.ron`.
fn scene_file(name: &str) -> Scene {
    Scene::load(&root().join("scenes").join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// A rect light of side `side` at `center` facing `target`, giving irradiance `e` there
/// (from its centre).
fn rect_light(
    center: glam::Vec3,
    target: glam::Vec3,
    side: f32,
    e: f32,
) -> lightprop::scene::Light {
    let d = target - center;
    lightprop::scene::Light::RectArea {
        center,
        direction: d.normalize(),
        up: if d.normalize().y.abs() > 0.9 {
            glam::Vec3::Z
        } else {
            glam::Vec3::Y
        },
        size: (side, side),
        radiance: glam::Vec3::splat(e * d.length_squared() / (side * side)),
    }
}

#[test]
fn the_soft_pipelines_become_the_hard_ones_as_the_light_shrinks() {
    let Some(gpu) = gpu() else { return };
    let _g = gpu_lock();
    let mut mixed = scene_file("soft_box_slab.ron");
    let c = mixed.lights[0].position().unwrap();
    mixed.lights = vec![rect_light(c, glam::Vec3::new(-0.1, 0.5, 0.0), 0.002, 5.0)];
    let mut clouds = scene_file("clouds_backlit.ron");
    clouds.lights = vec![rect_light(
        glam::Vec3::new(0.5, 3.0, -2.0),
        glam::Vec3::ZERO,
        0.002,
        3.0,
    )];
    for (s, soft, hard) in [
        (mixed, "mixed_soft", "mixed_hard"),
        (clouds, "volume_soft", "volume_hard"),
    ] {
        let a = render(gpu, s.clone(), &pipeline(soft), (128, 128));
        let b = render(gpu, s, &pipeline(hard), (128, 128));
        let f = flip(&a.hdr, &b.hdr);
        eprintln!("{soft} against {hard} under a 0.002 light: FLIP {f:.5}");
        assert!(f <= 0.01, "{soft} against {hard}: FLIP {f}");
    }
}

const REF_SIZE: (u32, u32) = (96, 96);
const REF_SPP: u32 = 1024;

/// FLIP of the soft and hard pipelines against the reference, printed.
fn soft_and_hard(gpu: &GpuContext, what: &str, s: &Scene, soft: &str, hard: &str) -> (f32, f32) {
    let truth = reference(s, REF_SIZE, REF_SPP);
    let _g = gpu_lock();
    let a = flip(
        &render(gpu, s.clone(), &pipeline(soft), REF_SIZE).hdr,
        &truth,
    );
    let b = flip(
        &render(gpu, s.clone(), &pipeline(hard), REF_SIZE).hdr,
        &truth,
    );
    eprintln!("{what}: FLIP against the reference: {soft} {a:.4}, {hard} {b:.4}");
    (a, b)
}

#[test]
fn a_medium_sphere_casts_a_soft_shadow_on_a_plane() {
    let Some(gpu) = gpu() else { return };
    let s = scene(
        r#"Scene(
    camera: Perspective(eye: (0.0, 2.6, 3.2), target: (0.0, 0.4, 0.0), up: (0.0, 1.0, 0.0), fov_y_deg: 40.0),
    lights: [RectArea(center: (0.6, 3.2, 0.4), direction: (-0.18, -1.0, -0.12), up: (0.0, 0.0, 1.0), size: (1.2, 1.2), radiance: (8.0, 8.0, 8.0))],
    volumes: [Volume(bounds: (min: (-0.45, 0.7, -0.45), max: (0.45, 1.6, 0.45)),
        data: Procedural((kind: Sphere(center: (0.5, 0.5, 0.5), radius: 0.48), resolution: (32, 32, 32))),
        transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, (0.9, 0.9, 0.9))], density_scale: 6.0))],
    meshes: [Mesh(source: Plane(size: (4.0, 4.0)), material: (albedo: (0.8, 0.8, 0.8)))],
    ambient: (0.03, 0.03, 0.03),
    background: (0.1, 0.12, 0.15),
)"#,
    );
    let (soft, hard) = soft_and_hard(gpu, "medium sphere", &s, "mixed_soft", "mixed_hard");
    // The reference's own noise (two seeds): FLIP 0.009.
    assert!(soft < hard, "soft {soft} not below hard {hard}");
    assert!(soft <= 0.06, "soft {soft}");
}

/// A tall box over a slab of fog under a 1 x 1 light straight above, seen from the front.
fn pillar_scene() -> Scene {
    scene(
        r#"Scene(
    camera: Perspective(eye: (0.0, 1.6, 3.4), target: (0.0, 0.3, 0.0), up: (0.0, 1.0, 0.0), fov_y_deg: 40.0),
    lights: [RectArea(center: (0.0, 4.0, 0.0), direction: (0.0, -1.0, 0.0), up: (0.0, 0.0, 1.0), size: (1.0, 1.0), radiance: (16.0, 16.0, 16.0))],
    volumes: [Volume(bounds: (min: (-1.5, 0.0, -1.0), max: (1.5, 0.4, 1.0)),
        data: Procedural((kind: Box(min: (0.02, 0.0, 0.02), max: (0.98, 0.95, 0.98)), resolution: (48, 8, 32))),
        transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, (0.9, 0.9, 0.9))], density_scale: 6.0))],
    meshes: [Mesh(source: Box(size: (0.5, 1.6, 0.5)), transform: (translate: (0.0, 1.6, 0.0)), material: (albedo: (0.7, 0.5, 0.3)))],
    ambient: (0.0, 0.0, 0.0),
    background: (0.0, 0.0, 0.0),
)"#,
    )
}

#[test]
fn closed_meshes_cast_solid_shadows_on_the_medium() {
    let Some(gpu) = gpu() else { return };
    // The pillar's shadow in the fog under it. Seen as its first hits alone (a thin plate at
    // its top, 1.6 above its bottom) the box would let the oblique rays that pass the top's
    // edge and leave through its side light the fog under it (measured: 0.12 under / beside,
    // four times the reference); the exit map's second layer blocks them.
    let s = pillar_scene();
    let truth = reference(&s, REF_SIZE, REF_SPP);
    let _g = gpu_lock();
    let out = render(gpu, s.clone(), &pipeline("mixed_soft"), REF_SIZE);
    // Pixels of the fog's top under the pillar and in the open beside it.
    let camera = &s.camera;
    let mean = |img: &HdrImage, under: bool| {
        let (mut sum, mut n) = (0.0f32, 0);
        for y in 0..REF_SIZE.1 {
            for x in 0..REF_SIZE.0 {
                let ray = camera.ray_pixel(x as f32 + 0.5, y as f32 + 0.5, REF_SIZE.0, REF_SIZE.1);
                let t = (0.4 - ray.origin.y) / ray.dir.y;
                let p = ray.origin + ray.dir * t;
                let inside = p.x.abs() < 0.12 && p.z.abs() < 0.12 && p.z > 0.0;
                let beside = (0.9..1.2).contains(&p.x.abs()) && p.z.abs() < 0.3;
                if (under && inside) || (!under && beside) {
                    sum += img.get(x, y)[0];
                    n += 1;
                }
            }
        }
        assert!(n > 3, "too few pixels");
        sum / n as f32
    };
    let ratio = |img: &HdrImage| mean(img, true) / mean(img, false);
    let (solid, traced) = (ratio(&out.hdr), ratio(&truth));
    eprintln!("pillar shadow on fog, under / beside: {solid:.4}, reference {traced:.4}");
    assert!(
        (solid - traced).abs() <= 0.1 * traced + 0.02,
        "solid {solid}, reference {traced}"
    );
}

/// The default scene's cloud alone, lit by `lights`.
fn cloud_with(lights: &str) -> Scene {
    scene(&format!(
        r#"Scene(
    camera: Perspective(eye: (0.0, 0.6, 3.2), target: (0.0, 0.0, 0.0), up: (0.0, 1.0, 0.0), fov_y_deg: 40.0),
    lights: [{lights}],
    volumes: [Volume(bounds: (min: (-0.8, -0.5, -0.8), max: (0.8, 0.5, 0.8)),
        data: Procedural((kind: Clouds(seed: 3, ellipsoids: 9, octaves: 4, disturbance: 0.5), resolution: (48, 32, 48))),
        transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, (0.95, 0.95, 0.95))], density_scale: 12.0))],
    phase_g: 0.3,
    ambient: (0.02, 0.02, 0.03),
    background: (0.1, 0.12, 0.16),
)"#
    ))
}

const LEFT: &str = "Directional(direction: (0.8, -0.5, -0.2), irradiance: (2.0, 1.6, 1.2))";
const RIGHT: &str = "Directional(direction: (-0.8, -0.4, 0.3), irradiance: (0.8, 1.2, 2.0))";

#[test]
fn several_lights_add_and_match_the_reference() {
    let Some(gpu) = gpu() else { return };
    // Two directional lights from opposite sides: each its own sweep (their half-angle axes
    // differ), the images add exactly: background and ambient count once.
    let both = cloud_with(&format!("{LEFT}, {RIGHT}"));
    let truth = reference(&both, REF_SIZE, REF_SPP);
    let _g = gpu_lock();
    let hard = pipeline("volume_hard");
    let out = render(gpu, both.clone(), &hard, REF_SIZE);
    assert_eq!(out.lights.len(), 2, "one sweep per light");
    assert_ne!(
        out.lights[0].slices, 0,
        "the first light's sweep ran no slice"
    );
    let left = render(gpu, cloud_with(LEFT), &hard, REF_SIZE).hdr;
    let mut right_scene = cloud_with(RIGHT);
    right_scene.background = glam::Vec3::ZERO;
    right_scene.ambient = glam::Vec3::ZERO;
    let right = render(gpu, right_scene, &hard, REF_SIZE).hdr;
    let mut worst = 0.0f32;
    for ((p, l), r) in out.hdr.data.iter().zip(&left.data).zip(&right.data) {
        for ((p, l), r) in p.iter().zip(l).zip(r) {
            let sum = l + r;
            worst = worst.max((p - sum).abs() / sum.abs().max(1e-3));
        }
    }
    assert!(
        worst <= 1e-5,
        "two lights differ from the sum of each: {worst}"
    );
    let two = flip(&out.hdr, &truth);
    let one = flip(&left, &truth);
    eprintln!("two directional lights: FLIP {two:.4} (the first light alone: {one:.4})");
    assert!(two <= 0.05, "two lights against the reference: FLIP {two}");
    assert!(
        one > 2.0 * two,
        "the second light should matter: {one} vs {two}"
    );

    // Lights that differ only in power share one sweep.
    let twins = cloud_with(&format!(
        "{LEFT}, {}",
        LEFT.replace("(2.0, 1.6, 1.2)", "(1.0, 1.0, 1.0)")
    ));
    let out = render(gpu, twins, &hard, REF_SIZE);
    assert_eq!(out.lights.len(), 1);
    assert_eq!(out.lights[0].members, vec![0, 1]);
}

/// `volume_hard.ron` without its light loop: one sweep per frame.
const ONE_SWEEP: &str = r#"Pipeline(
    name: "volume, hard shadows, one light",
    buffers: {"light": (scale: 1.0, format: Rgba32Float), "eye": (format: Rgba32Float)},
    frame: [
        Node(name: "plan", pass: SlicePlanner(spacing: VoxelSpacing(1.0))),
        Node(name: "regions", pass: RegionClassifier()),
        Node(name: "light_seed", pass: LightSeed()),
        Node(name: "slices", pass: SliceLoop(
            per_slice: [
                Node(name: "eye", pass: EyeComposite()),
                Node(name: "light", pass: LightAttenuate()),
            ],
        )),
        Node(name: "resolve", pass: Resolve(tonemap: Aces, exposure: 0.0)),
    ],
)"#;

#[test]
fn a_pipeline_without_a_light_loop_renders_one_light_and_refuses_two() {
    let Some(gpu) = gpu() else { return };
    let _g = gpu_lock();
    let flat = PipelineFile::parse("one_sweep.ron", ONE_SWEEP).unwrap_or_else(|e| panic!("{e}"));
    // One light: the same image as the light loop's, to the byte.
    let looped = render(gpu, cloud_with(LEFT), &pipeline("volume_hard"), (64, 64));
    let alone = render(gpu, cloud_with(LEFT), &flat, (64, 64));
    assert_eq!(alone.display.as_raw(), looped.display.as_raw());
    assert_eq!(looped.lights.len(), 1);
    // Two lights that emit differently: refused, saying what to add.
    let both = cloud_with(&format!("{LEFT}, {RIGHT}"));
    let options = lightprop::RenderOptions {
        size: (64, 64),
        ..Default::default()
    };
    let Err(e) = lightprop::Renderer::new(gpu, both, &flat, options) else {
        panic!("two lights without a light loop are refused");
    };
    let e = e.to_string();
    for part in [
        "one_sweep.ron",
        "2 lights",
        "LightLoop(per_light",
        "LightSum",
        "light_sum",
    ] {
        assert!(e.contains(part), "`{part}` not in: {e}");
    }
    // A flip blend outside the loop would be ignored: refused where it stands.
    let stray = ONE_SWEEP.replace(
        "        Node(name: \"light_seed\"",
        "        Node(name: \"flip\", pass: FlipBlend(degrees: 6.0)),\n        Node(name: \"light_seed\"",
    );
    let e = PipelineFile::parse("stray_flip.ron", &stray)
        .and_then(|p| lightprop::compile_pipeline(&p, (64, 64), &[]))
        .expect_err("a flip blend outside a light loop is refused")
        .to_string();
    for part in ["stray_flip.ron:7:", "`flip`", "LightLoop"] {
        assert!(e.contains(part), "`{part}` not in: {e}");
    }
}

#[test]
fn a_point_light_and_an_area_light_match_the_reference() {
    let Some(gpu) = gpu() else { return };
    let mut s = scene_file("soft_box_slab.ron");
    s.lights.push(lightprop::scene::Light::Point {
        position: glam::Vec3::new(-1.6, 1.4, 1.2),
        intensity: glam::Vec3::new(3.0, 2.2, 1.4),
        falloff: true,
    });
    let (soft, hard) = soft_and_hard(gpu, "point + rect light", &s, "mixed_soft", "mixed_hard");
    let _g = gpu_lock();
    let mut area_only = s.clone();
    area_only.lights.truncate(1);
    let truth = reference(&s, REF_SIZE, REF_SPP);
    let one = flip(
        &render(gpu, area_only, &pipeline("mixed_soft"), REF_SIZE).hdr,
        &truth,
    );
    eprintln!("point + rect light: the rect light alone {one:.4}");
    assert!(soft <= hard + 0.002, "soft {soft}, hard {hard}");
    // What users need: soft shadows no worse than hard ones against area-light truth.
    let ratio = f64::from(soft / hard);
    targets::hold(
        "soft.no_worse_than_hard.point + rect light",
        ratio <= 1.0,
        ratio,
        "soft's FLIP at most hard's",
    );
    assert!(soft <= 0.06, "soft {soft}");
    assert!(
        one > soft + 0.01,
        "the point light should matter: {one} vs {soft}"
    );
}

#[test]
fn the_desk_in_smoke_under_an_area_light_matches_the_reference() {
    let Some(gpu) = gpu() else { return };
    // Figure 13 with the sun replaced by a 1 x 1 rect light outside the window: the window's
    // edges and the desk cut penumbrae out of the shaft.
    let mut s = scene_file("fig13_desk_smoke.ron");
    s.lights = vec![rect_light(
        glam::Vec3::new(-0.45, 2.1, -3.3),
        glam::Vec3::new(0.0, 0.8, 0.4),
        1.0,
        6.0,
    )];
    let (soft, hard) = soft_and_hard(
        gpu,
        "desk in smoke, rect light",
        &s,
        "mixed_soft",
        "mixed_hard",
    );
    // The reference's own noise here (two seeds, 1024 spp): FLIP 0.036. Measured: soft 0.10,
    // hard 0.21 (the rest is the haze above the window, lit too much).
    assert!(soft < 0.6 * hard, "soft {soft} not well below hard {hard}");
    assert!(soft <= 0.12, "soft {soft}");
}

/// The penumbra scene with the 1 x 1 occluder made of medium instead of a polygon: a 0.04
/// thick slab of optical depth 16 across it (opaque; albedo 0, so it scatters nothing), at
/// height `h`, lit straight down and seen from above.
fn medium_penumbra_scene(occluder: Option<f32>) -> Scene {
    let volume = occluder.map_or(String::new(), |h| {
        format!(
            "Volume(bounds: (min: (-0.5, {}, -0.5), max: (0.5, {}, 0.5)),
                data: Procedural((kind: Homogeneous, resolution: (16, 4, 16))),
                transfer: (albedo: [(0.0, (0.0, 0.0, 0.0))], density_scale: 400.0)),",
            h - 0.02,
            h + 0.02
        )
    });
    scene(&format!(
        r#"Scene(
    camera: {},
    lights: [RectArea(center: (0.0, {LIGHT_HEIGHT}, 0.0), direction: (0.0, -1.0, 0.0), up: (1.0, 0.0, 0.0),
        size: ({LIGHT_SIDE}, {LIGHT_SIDE}), radiance: (40.0, 40.0, 40.0))],
    volumes: [{volume}],
    meshes: [Mesh(source: Plane(size: (6.0, 6.0)), material: (albedo: (0.8, 0.8, 0.8)))],
    ambient: (0.0, 0.0, 0.0),
    background: (0.0, 0.0, 0.0),
)"#,
        top_camera()
    ))
}

/// The medium's own soft shadow (the per-slice blur of the light buffer and the blocker
/// channel, read by the floor behind it) has the width of the polygon's: the 10-90% rise
/// within 10% of the analytic integral over the light's square and of the reference's.
#[test]
fn a_medium_casts_the_penumbra_a_polygon_of_its_shape_casts() {
    let Some(gpu) = gpu() else { return };
    let soft = pipeline("mixed_soft");
    let h = 1.5;
    let (open_s, with_s) = (medium_penumbra_scene(None), medium_penumbra_scene(Some(h)));
    let (open_ref, truth, open, occluded) = penumbra_renders(gpu, &soft, &open_s, &with_s);
    let from = 0.3;
    let camera = &with_s.camera;
    let (a10, a90) = rise_10_90_z(&floor_profile_z(camera, &occluded.hdr, &open.hdr), from);
    let (r10, r90) = rise_10_90_z(&floor_profile_z(camera, &truth, &open_ref), from);
    let analytic: Vec<(f32, f32)> = (0..=300)
        .map(|i| {
            let z = from + 1.2 * i as f32 / 300.0;
            (z, analytic_ratio_z(z, h, 0.0))
        })
        .collect();
    let (n10, n90) = rise_10_90_z(&analytic, from);
    let (slicer, traced, exact) = (a90 - a10, r90 - r10, n90 - n10);
    println!(
        "medium penumbra: analytic {exact:.4} ({n10:.3}..{n90:.3}), slicer {slicer:.4} \
         ({a10:.3}..{a90:.3}), reference {traced:.4} ({r10:.3}..{r90:.3})"
    );
    assert!(
        (traced - exact).abs() <= 0.1 * exact,
        "the reference's penumbra {traced:.4} against the integral's {exact:.4}"
    );
    targets::hold(
        "soft.medium_penumbra",
        (slicer - exact).abs() <= 0.1 * exact && (slicer - traced).abs() <= 0.1 * traced,
        f64::from(slicer / exact),
        "a medium's penumbra width (10-90%) within 10% of the analytic width and of the reference's",
    );
}
