//! Mixed polygons and volumes (paper section 4.1) against analytic answers and the reference:
//! a volume's shadow on a plane (Beer-Lambert), a polygon's shadow in a volume, polygons
//! shadowing each other, semi-transparent layers, polygons in every region in both slice
//! orders, and exact slice skipping.
use crate::harness::{Texels, gpu, gpu_lock, pipeline, render, root, scene};
use glam::Vec3;
use lightprop::metrics::{HdrImage, Tonemap, compare};
use lightprop::regions::Region;
use lightprop::scene::Scene;
use lightprop::slicing::SliceOrder;
use lightprop_reference::{Mode, ReferenceCache, RenderSettings};

const INV_PI: f32 = std::f32::consts::FRAC_1_PI;

fn v(p: Vec3) -> String {
    format!("({:.6}, {:.6}, {:.6})", p.x, p.y, p.z)
}

/// A camera low over a ground plane y = 0 that sees the plane under a slab without looking
/// through the slab, a directional light, and `extra` volumes and meshes.
fn ground_scene(light: Vec3, volumes: &str, meshes: &str) -> String {
    format!(
        "Scene(
            camera: Perspective(eye: (0.0, 0.35, 2.6), target: (0.0, 0.0, 0.0), fov_y_deg: 50.0),
            lights: [Directional(direction: {}, irradiance: (2.0, 2.0, 2.0))],
            volumes: [{volumes}],
            meshes: [Mesh(source: Plane(size: (8.0, 8.0)), material: (albedo: (0.8, 0.8, 0.8))), {meshes}],
        )",
        v(light)
    )
}

fn slab(y0: f32, y1: f32, sigma: f32) -> String {
    format!(
        "Volume(bounds: (min: (-3.0, {y0}, -3.0), max: (3.0, {y1}, 3.0)),
            data: Procedural((kind: Homogeneous, resolution: (8, 8, 8))),
            transfer: (albedo: [(0.0, (0.8, 0.8, 0.8))], density_scale: {sigma}))"
    )
}

/// The ground point seen through pixel centre (x, y), if the ray hits y = 0.
fn ground_point(s: &Scene, size: (u32, u32), x: u32, y: u32) -> Option<Vec3> {
    let ray = s
        .camera
        .ray_pixel(x as f32 + 0.5, y as f32 + 0.5, size.0, size.1);
    (ray.dir.y < -1e-3).then(|| ray.origin + ray.dir * (-ray.origin.y / ray.dir.y))
}

/// Unshadowed radiance of the ground plane: albedo / pi * cos * E.
fn lit_ground(light: Vec3) -> f32 {
    0.8 * INV_PI * (-light.normalize()).dot(Vec3::Y) * 2.0
}

/// For every pixel showing ground in `region` (a closure on the ground point), the relative
/// error of its radiance against `expected(point)`; returns (max error, pixels checked).
fn ground_error(
    s: &Scene,
    img: &HdrImage,
    keep: impl Fn(Vec3) -> bool,
    expected: impl Fn(Vec3) -> f32,
) -> (f32, u32) {
    let size = (img.width, img.height);
    let mut worst = 0.0f32;
    let mut at = (0, 0, 0.0, 0.0);
    let mut n = 0;
    for y in 0..img.height {
        for x in 0..img.width {
            let Some(p) = ground_point(s, size, x, y) else {
                continue;
            };
            if !keep(p) {
                continue;
            }
            let want = expected(p);
            let got = img.get(x, y)[0];
            let e = (got - want).abs() / want.max(1e-3);
            if e > worst {
                worst = e;
                at = (x, y, got, want);
            }
            n += 1;
        }
    }
    println!(
        "  worst pixel {:?}: got {:.5}, want {:.5}",
        (at.0, at.1),
        at.2,
        at.3
    );
    (worst, n)
}

#[test]
fn a_volume_shadow_on_a_polygon_follows_beer_lambert() {
    let Some(gpu) = gpu() else { return };
    let _g = gpu_lock();
    let light = Vec3::new(0.35, -1.0, -0.2);
    let text = ground_scene(light, &slab(0.6, 0.85, 3.0), "");
    let s = scene(&text);
    let size = (96, 96);
    // Slab boundaries oblique to the slices cost a first-order error in the spacing; 0.004
    // world units keeps it well under the 2% asked.
    let (r, out) = render(
        gpu,
        s.clone(),
        &pipeline("mixed_hard.ron", "Spacing(0.004)"),
        size,
    );
    let medium = r.medium();
    let l = light.normalize();
    // Every ground pixel lies under the wide slab: T = exp(-optical depth toward the light).
    let (err, n) = ground_error(
        &s,
        &out.hdr,
        |p| p.x.abs() < 1.5 && p.z.abs() < 1.5,
        |p| lit_ground(light) * (-medium.optical_depth(p, p - l * 10.0, 4000)).exp(),
    );
    let tau = medium.optical_depth(Vec3::ZERO, -l * 10.0, 4000);
    println!("volume onto plane: tau {tau:.3}, {n} pixels, max relative error {err:.4}");
    assert!(n > 1000, "{n} ground pixels");
    assert!(tau > 0.5, "a real shadow: tau {tau}");
    assert!(
        err < 0.02,
        "transmittance on the plane within 2% of exp(-tau): {err}"
    );
    // The wide plane straddles the slices' range: one region-2 cluster whose pixels split
    // between slice-by-slice compositing and region-3 shading where they cross the last
    // interval; the bound above holds on both sides.
    assert_eq!(out.regions.regions, vec![Region::Inside]);
}

#[test]
fn a_polygon_shadow_falls_into_a_volume() {
    let Some(gpu) = gpu() else { return };
    let _g = gpu_lock();
    let light = Vec3::new(0.0, -1.0, 0.0);
    // A thin volume slab; an opaque square above it, in air (region 1).
    let occluder = "Mesh(source: Box(size: (0.6, 0.05, 0.6)), transform: (translate: (0.3, 1.5, 0.0)), material: (albedo: (0.5, 0.5, 0.5)))";
    let text = format!(
        "Scene(
            camera: Perspective(eye: (-1.5, 3.0, 0.01), target: (0.0, 0.0, 0.0), fov_y_deg: 60.0),
            lights: [Directional(direction: {}, irradiance: (2.0, 2.0, 2.0))],
            volumes: [{}],
            meshes: [{occluder}],
        )",
        v(light),
        slab(0.2, 0.4, 2.0)
    );
    let (r, out) = render(
        gpu,
        scene(&text),
        &pipeline("mixed_hard.ron", "VoxelSpacing(0.5)"),
        (96, 96),
    );
    let t = Texels::read(&r, gpu, "light_next", r.light_size());
    let lf = &out.plan.light_frame;
    let alpha_at = |p: Vec3| {
        let uv = lf.uv_of(out.plan.axis, p);
        let x = (uv.x * t.width as f32) as u32;
        let y = (uv.y * t.height as f32) as u32;
        (t.data[4 * (y * t.width + x) as usize + 3], t.red(x, y))
    };
    let (a_in, t_in) = alpha_at(Vec3::new(0.3, 0.3, 0.0));
    let (a_out, t_out) = alpha_at(Vec3::new(-1.5, 0.3, -1.5));
    println!(
        "light buffer under the occluder: a {a_in}, rgb {t_in}; away from it: a {a_out}, rgb {t_out}"
    );
    assert!(a_in < 0.01, "the occluder blocks the light ray: {a_in}");
    assert!(a_out > 0.99, "away from it the ray passes: {a_out}");
    let expected = (-2.0f32 * 0.2).exp();
    assert!(
        ((t_out - expected) / expected).abs() < 0.03,
        "medium transmittance {t_out} vs {expected} (slab quantization is first order)"
    );
    assert_eq!(
        out.regions.counts.clusters[0], 1,
        "the occluder is region 1"
    );
    // Seen from above, the slab under the occluder gets no direct light: its in-scatter is
    // zero where the occluder does not hide it from the eye either.
    let s = scene(&text);
    let seen = |p: Vec3| {
        let (x, y) = s.camera.project_pixel(p, 96, 96).unwrap();
        out.hdr.get(x as u32, y as u32)[0]
    };
    let shadowed = seen(Vec3::new(0.3, 0.4, 0.0));
    let lit = seen(Vec3::new(-0.4, 0.4, -0.4));
    println!("slab radiance in the polygon shadow {shadowed}, lit {lit}");
    assert!(lit > 0.02, "lit slab scatters: {lit}");
    assert!(
        shadowed < 0.1 * lit,
        "the polygon's shadow darkens the volume: {shadowed} vs {lit}"
    );
}

#[test]
fn polygons_alone_shadow_each_other_in_one_step() {
    let Some(gpu) = gpu() else { return };
    let _g = gpu_lock();
    let light = Vec3::new(0.3, -1.0, 0.1);
    let sphere = "Mesh(source: Sphere(radius: 0.25), transform: (translate: (0.0, 0.6, 0.0)), material: (albedo: (0.9, 0.4, 0.3)))";
    let text = ground_scene(light, "", sphere);
    let s = scene(&text);
    let size = (96, 96);
    let (_, out) = render(
        gpu,
        s.clone(),
        &pipeline("mixed_hard.ron", "VoxelSpacing(1.0)"),
        size,
    );
    assert!(out.regions.slices.is_empty(), "no medium, no slices");
    assert!(
        out.regions.regions.iter().all(|r| *r == Region::Before),
        "pure region 1"
    );
    let l = light.normalize();
    let centre = Vec3::new(0.0, 0.6, 0.0);
    // Distance of the light ray through a ground point from the sphere centre.
    let miss = |p: Vec3| {
        let d = centre - p;
        (d - (-l) * d.dot(-l)).length()
    };
    let (err_lit, n_lit) = ground_error(
        &s,
        &out.hdr,
        |p| miss(p) > 0.32 && p.length() < 2.0,
        |_| lit_ground(light),
    );
    let (err_dark, n_dark) = ground_error(&s, &out.hdr, |p| miss(p) < 0.18, |_| 0.0);
    println!(
        "ground lit: {n_lit} px, max rel err {err_lit:.4}; umbra: {n_dark} px, max abs {err_dark:.4}"
    );
    assert!(
        n_lit > 500 && n_dark > 10,
        "{n_lit} lit, {n_dark} umbra pixels"
    );
    assert!(err_lit < 0.01, "no shadow acne on lit ground: {err_lit}");
    // In the umbra the radiance is zero (no ambient): the relative error is the radiance
    // over 1e-3.
    assert!(err_dark * 1e-3 < 1e-4, "umbra is dark: {}", err_dark * 1e-3);
}

#[test]
fn light_through_semi_transparent_layers_inside_a_volume() {
    let Some(gpu) = gpu() else { return };
    let _g = gpu_lock();
    let light = Vec3::new(0.2, -1.0, 0.15);
    // Two semi-transparent squares inside the slab: the ground under both sees
    // exp(-tau) * (1 - 0.5) * (1 - 0.4).
    let layers = "
        Mesh(source: Plane(size: (1.2, 1.2)), transform: (translate: (0.0, 0.65, 0.0)), material: (albedo: (0.5, 0.5, 0.5), opacity: 0.5)),
        Mesh(source: Plane(size: (1.2, 1.2)), transform: (translate: (0.0, 0.75, 0.0)), material: (albedo: (0.5, 0.5, 0.5), opacity: 0.4))";
    let text = ground_scene(light, &slab(0.6, 0.85, 1.5), layers);
    let s = scene(&text);
    let size = (96, 96);
    let (r, out) = render(
        gpu,
        s.clone(),
        &pipeline("mixed_hard.ron", "Spacing(0.004)"),
        size,
    );
    let l = light.normalize();
    let medium = r.medium();
    // Ground points whose light ray crosses both squares well inside their edges.
    let under = |p: Vec3, y: f32| {
        let q = p - l * ((y - p.y) / -l.y);
        q.x.abs() < 0.45 && q.z.abs() < 0.45
    };
    let (err, n) = ground_error(
        &s,
        &out.hdr,
        |p| under(p, 0.65) && under(p, 0.75),
        |p| lit_ground(light) * (-medium.optical_depth(p, p - l * 10.0, 4000)).exp() * 0.5 * 0.6,
    );
    println!("two layers: {n} px, max relative error {err:.4}");
    assert!(n > 50, "{n} pixels under both layers");
    assert!(err < 0.02, "within 2% of exp(-tau) * 0.5 * 0.6: {err}");
    assert!(
        out.regions.slices.iter().any(|s| !s.transparent.is_empty()),
        "semi-transparent polygons are drawn slice by slice"
    );
}

fn reference(s: &Scene, size: (u32, u32), spp: u32) -> HdrImage {
    let settings = RenderSettings {
        width: size.0,
        height: size.1,
        mode: Mode::Single,
        spp,
        seed: 1,
        ..RenderSettings::default()
    };
    ReferenceCache::new(root().join("target/lightprop-cache/reference"))
        .get_or_render(s, &settings, None)
        .unwrap_or_else(|e| panic!("{e}"))
        .image
}

/// Polygons before, inside and after a cloud, lit from behind the camera (front-to-back
/// slices) and from in front of it (back to front).
fn regions_scene(light: Vec3) -> String {
    format!(
        "Scene(
            camera: Perspective(eye: (0.0, 1.2, 3.2), target: (0.0, 0.5, 0.0), fov_y_deg: 45.0),
            lights: [Directional(direction: {}, irradiance: (2.5, 2.5, 2.5))],
            volumes: [Volume(bounds: (min: (-0.7, 0.3, -0.7), max: (0.7, 1.1, 0.7)),
                data: Procedural((kind: Sphere(center: (0.5, 0.5, 0.5), radius: 0.45), resolution: (32, 32, 32))),
                transfer: (albedo: [(0.0, (0.9, 0.9, 0.9))], density_scale: 4.0))],
            meshes: [
                Mesh(source: Plane(size: (5.0, 5.0)), material: (albedo: (0.7, 0.7, 0.7))),
                Mesh(source: Sphere(radius: 0.15, segments: 24), transform: (translate: (0.0, 0.7, 0.0)), material: (albedo: (0.9, 0.3, 0.2))),
                Mesh(source: Box(size: (0.2, 0.2, 0.2)), transform: (translate: (0.45, 1.3, 1.7)), material: (albedo: (0.3, 0.5, 0.9))),
                Mesh(source: Box(size: (0.3, 0.3, 0.3)), transform: (translate: (-0.3, 0.15, -1.4)), material: (albedo: (0.3, 0.8, 0.4))),
            ],
            ambient: (0.02, 0.02, 0.02),
            background: (0.05, 0.05, 0.08),
        )",
        v(light)
    )
}

#[test]
fn polygons_in_every_region_match_the_reference_in_both_slice_orders() {
    let Some(gpu) = gpu() else { return };
    let size = (96, 96);
    for (light, order) in [
        (Vec3::new(0.2, -1.0, -0.6), SliceOrder::FrontToBack),
        (Vec3::new(0.2, -1.0, 0.8), SliceOrder::BackToFront),
    ] {
        let s = scene(&regions_scene(light));
        let reference = reference(&s, size, 256);
        let _g = gpu_lock();
        let (_, out) = render(
            gpu,
            s,
            &pipeline("mixed_hard.ron", "VoxelSpacing(0.5)"),
            size,
        );
        assert_eq!(out.plan.order, order);
        let m = compare(&out.hdr, &reference, Tonemap::Aces, 0.0).unwrap();
        let c = out.regions.counts.clusters;
        println!(
            "{order:?}: regions {c:?}, FLIP {:.4}, RMSE {:.4}",
            m.flip_mean, m.rmse
        );
        assert!(c.iter().all(|&n| n > 0), "a cluster in every region: {c:?}");
        assert!(m.flip_mean <= 0.05, "{order:?}: FLIP {}", m.flip_mean);
    }
}

fn small_slab(y0: f32, y1: f32) -> String {
    format!(
        "Volume(bounds: (min: (-0.2, {y0}, -0.2), max: (0.2, {y1}, 0.2)),
            data: Procedural((kind: Homogeneous, resolution: (8, 8, 8))),
            transfer: (albedo: [(0.0, (0.8, 0.8, 0.8))], density_scale: 2.0))"
    )
}

#[test]
fn skipping_empty_slices_changes_nothing() {
    let Some(gpu) = gpu() else { return };
    let _g = gpu_lock();
    // Two slabs far apart along the light with air between them, and polygons in the air.
    let text = ground_scene(
        Vec3::new(0.1, -1.0, 0.1),
        &format!("{}, {}", small_slab(0.1, 0.2), small_slab(2.0, 2.1)),
        "Mesh(source: Box(size: (0.3, 0.3, 0.3)), transform: (translate: (0.0, 0.9, 0.0)), material: (albedo: (0.6, 0.6, 0.2)))",
    );
    let skip = pipeline("mixed_hard.ron", "Count(64)");
    let all = pipeline("mixed_hard.ron", "Count(64)");
    let all = lightprop::PipelineFile::parse(
        "mixed_hard.ron (no skipping)",
        &all.source
            .text
            .replace("skip_empty_slices: true", "skip_empty_slices: false"),
    )
    .unwrap();
    let (_, a) = render(gpu, scene(&text), &skip, (64, 64));
    let (_, b) = render(gpu, scene(&text), &all, (64, 64));
    println!(
        "slices run: {} skipping, {} without; frame {:.0} vs {:.0} ms",
        a.regions.slices.len(),
        b.regions.slices.len(),
        a.report.frame_ms,
        b.report.frame_ms
    );
    assert!(
        a.regions.skipped > 32,
        "most of the air between the slabs is skipped: {} of 64",
        a.regions.skipped
    );
    assert_eq!(b.regions.skipped, 0);
    let m = compare(&a.hdr, &b.hdr, Tonemap::Aces, 0.0).unwrap();
    assert!(
        m.rmse < 2e-3,
        "skipping is exact up to rounding: RMSE {}",
        m.rmse
    );
}

/// The scenes of the paper's figures 10 to 14 against the reference in single-scattering
/// mode at high settings (half the voxel spacing, a light buffer at twice the image size):
/// FLIP mean at most 0.05.
#[test]
fn figure_scenes_match_the_reference() {
    let Some(gpu) = gpu() else { return };
    let size = (96, 96);
    let mut failures = Vec::new();
    let high = lightprop::PipelineFile::parse(
        "mixed_hard.ron (high settings)",
        &pipeline("mixed_hard.ron", "VoxelSpacing(0.5)")
            .source
            .text
            .replace("light_buffer: (scale: 1.0,", "light_buffer: (scale: 2.0,"),
    )
    .unwrap();
    for (name, bound) in [
        ("fig10_mushrooms", 0.05),
        ("fig11_dart", 0.05),
        ("fig12_bunny_cube", 0.05),
        ("fig13_desk_smoke", 0.05),
        ("fig14_airplane", 0.05),
    ] {
        let s = Scene::load(&root().join(format!("scenes/{name}.ron")))
            .unwrap_or_else(|e| panic!("{e}"));
        let reference = reference(&s, size, 1024);
        let _g = gpu_lock();
        let (_, out) = render(gpu, s, &high, size);
        let m = compare(&out.hdr, &reference, Tonemap::Aces, 0.0).unwrap();
        println!(
            "{name}: FLIP {:.4}, RMSE {:.4}, SSIM {:.3}, {} slices, {:.0} ms",
            m.flip_mean,
            m.rmse,
            m.ssim,
            out.regions.slices.len(),
            out.report.frame_ms
        );
        if m.flip_mean > bound {
            failures.push(format!("{name}: FLIP {:.4} > {bound}", m.flip_mean));
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}

/// A 1 x 1 x 1 box standing on the ground under a 45-degree light, seen from above at an
/// angle, with a coarse light-depth map (64 texels over the scene's 8-unit extent, 0.125 a
/// texel, 0.18 on the ground) so that the shadow map's filtering spans pixels. The box's
/// shadow covers the ground from its foot (x = 0.5) to 1.5 (its height times tan 45): in full
/// shadow from the foot to short of its end by what the shadow map's offsets and filter
/// blur (below), and fully lit from one texel footprint beyond its end.
#[test]
fn a_box_on_the_ground_casts_its_shadow_from_its_foot_to_its_length() {
    let Some(gpu) = gpu() else { return };
    let _g = gpu_lock();
    let light = Vec3::new(1.0, -1.0, 0.0);
    let text = format!(
        "Scene(
            camera: Perspective(eye: (1.0, 4.0, 2.0), target: (1.0, 0.0, 0.0), fov_y_deg: 45.0),
            lights: [Directional(direction: {}, irradiance: (2.0, 2.0, 2.0))],
            meshes: [
                Mesh(source: Plane(size: (8.0, 8.0)), material: (albedo: (0.8, 0.8, 0.8))),
                Mesh(source: Box(size: (1.0, 1.0, 1.0)), transform: (translate: (0.0, 0.5, 0.0)),
                     material: (albedo: (0.5, 0.5, 0.5))),
            ],
        )",
        v(light)
    );
    let s = scene(&text);
    let size = (128, 128);
    let shipped = std::fs::read_to_string(root().join("pipelines/mixed_hard.ron")).unwrap();
    let coarse = shipped.replace("light_depth_size: 2048", "light_depth_size: 64");
    assert_ne!(coarse, shipped, "the edit must find the prepass");
    let p = lightprop::PipelineFile::parse("mixed_hard.ron (coarse light depth)", &coarse).unwrap();
    let (_, out) = render(gpu, s.clone(), &p, size);
    // The footprint of a texel on the ground is 0.125 / cos 45 = 0.18 along x and 0.125 along
    // z; the normal offset (1.5 texels along the ground's normal) moves the shadow's edges in
    // by about one footprint, and the 2x2 filter's ramp spans up to two more: full shadow is
    // held 0.5 short of the shadow's end and 0.3 inside its sides (|z| < 0.2).
    let (err_dark, n_dark) = ground_error(
        &s,
        &out.hdr,
        |p| p.z.abs() < 0.2 && (0.55..1.0).contains(&p.x),
        |_| 0.0,
    );
    let (err_lit, n_lit) = ground_error(
        &s,
        &out.hdr,
        |p| p.z.abs() < 0.2 && (1.7..2.5).contains(&p.x),
        |_| lit_ground(light),
    );
    let dark = err_dark * 1e-3;
    println!(
        "shadow: {n_dark} px, max radiance {dark:.5} (lit {:.4}); beyond: {n_lit} px, max rel \
         err {err_lit:.4}",
        lit_ground(light)
    );
    assert!(
        n_dark > 100 && n_lit > 100,
        "{n_dark} shadow, {n_lit} lit pixels"
    );
    // In the shadow the radiance is zero (no ambient): ground_error's relative error is it
    // over 1e-3.
    assert!(
        dark < 0.01 * lit_ground(light),
        "the shadow is full from the box's foot on: radiance {dark} against {} lit",
        lit_ground(light)
    );
    assert!(
        err_lit < 0.01,
        "beyond the shadow the ground is lit: {err_lit}"
    );
}

/// A one-sided sheet a small gap in front of a surface shadows it: the contact resolution
/// docs/mixed.md states. A receiver point is lit when its light depth (along the slicing
/// axis), less the normal offset and the depth bias, lies before the first hit the map holds
/// for its light ray. So a sheet parallel to the light plane shadows a surface behind it once
/// the gap along the axis exceeds `depth_bias + normal_offset` light-depth texels (1 + 1.5 =
/// 2.5 by default), and nearer sheets leak (the price of no shadow acne). Under a tilted
/// light seen obliquely, a gap of 3 texels of a coarse 32-texel map: a bias one texel larger
/// than stated lights the whole shadow.
#[test]
fn a_sheet_three_light_texels_in_front_of_a_surface_shadows_it() {
    let Some(gpu) = gpu() else { return };
    let _g = gpu_lock();
    let l = Vec3::new(0.35, -1.0, 0.25).normalize();
    // The view 75 degrees from the light, so the shadow shows beside the sheet.
    let view = glam::Quat::from_axis_angle(l.cross(Vec3::Z).normalize(), 75f32.to_radians()) * l;
    let eye = -view * 3.6;
    // The slicing axis for a medium-free scene centred at the origin (SlicePlan::new).
    let axis = if view.dot(l) >= 0.0 {
        view + l
    } else {
        l - view
    }
    .normalize();
    let q = glam::Quat::from_rotation_arc(Vec3::Y, -axis);
    let (a, b, c) = q.to_euler(glam::EulerRot::XYZ);
    let rotate = Vec3::new(a.to_degrees(), b.to_degrees(), c.to_degrees());
    let frame = lightprop::scene::Transform {
        rotate_deg: rotate,
        ..Default::default()
    }
    .matrix();
    let n = frame.transform_vector3(Vec3::Y).normalize();
    assert!(n.dot(-axis) > 0.99999, "the sheets face the light plane");
    let (tu, tw) = (
        frame.transform_vector3(Vec3::X).normalize(),
        frame.transform_vector3(Vec3::Z).normalize(),
    );
    let (half_recv, half_occ) = (1.2f32, 0.6f32);
    let side = 32u32;
    let shipped = std::fs::read_to_string(root().join("pipelines/mixed_hard.ron")).unwrap();
    let coarse = shipped.replace(
        "light_depth_size: 2048",
        &format!("light_depth_size: {side}"),
    );
    assert_ne!(coarse, shipped, "the edit must find the prepass");
    let p =
        lightprop::PipelineFile::parse("mixed_hard.ron (32-texel light depth)", &coarse).unwrap();
    let text = |gap: f32| {
        format!(
            "Scene(
                camera: Perspective(eye: {}, target: (0.0, 0.0, 0.0), fov_y_deg: 45.0),
                lights: [Directional(direction: {}, irradiance: (2.0, 2.0, 2.0))],
                meshes: [
                    Mesh(source: Plane(size: ({s}, {s})), transform: (rotate_deg: {r}),
                         material: (albedo: (0.8, 0.8, 0.8))),
                    Mesh(source: Plane(size: ({o}, {o})), transform: (rotate_deg: {r}, translate: {t}),
                         material: (albedo: (0.5, 0.5, 0.5))),
                ],
            )",
            v(eye),
            v(l),
            s = 2.0 * half_recv,
            o = 2.0 * half_occ,
            r = v(rotate),
            t = v(n * gap),
        )
    };
    // The texel: the light-depth map covers the meshes' box on the light plane, which the
    // gap hardly changes; measured on the scene itself.
    let texel_of = |out: &lightprop::RenderOutput| {
        assert!(
            out.plan.axis.dot(axis) > 0.99999,
            "slicing axis {} against {axis}",
            out.plan.axis
        );
        lightprop::regions::light_depth_frame(&out.plan, &out.plan.extent).texel_size((side, side))
    };
    let (_, out) = render(gpu, scene(&text(0.1)), &p, (16, 16));
    let texel = texel_of(&out);
    let gap = 3.0 * texel;
    let s = scene(&text(gap));
    let size = (128, 128);
    let (_, out) = render(gpu, s.clone(), &p, size);
    let texel_now = texel_of(&out);
    assert!(
        (texel_now - texel).abs() < 0.01 * texel,
        "texel {texel_now} against {texel} probed"
    );
    let lit = 0.8 * INV_PI * 2.0 * l.dot(axis);
    // The 2x2 filter reads texels up to one away: 1.5 texels from an edge the answer is full.
    // The normal offset (1.5 texels toward the light) moves the lookup across the light by
    // 1.5 tan(light, axis) texels: the shadow's edges by as much.
    let margin = 1.5 * texel;
    let tan = l.angle_between(axis).tan();
    let edge = (1.5 + 1.5 * tan) * texel;
    let (mut dark, mut n_dark, mut worst_lit, mut n_lit) = (0.0f32, 0, 0.0f32, 0);
    // Where the ray through pixel point (px, py) meets the receiver: 0 in full shadow, 1
    // fully lit, None hidden by the sheet, off the receiver or near an edge.
    let class = |px: f32, py: f32| {
        let ray = s.camera.ray_pixel(px, py, size.0, size.1);
        let hit = |c: Vec3| {
            let t = n.dot(c - ray.origin) / n.dot(ray.dir);
            (t, ray.origin + ray.dir * t - c)
        };
        let radius = |d: Vec3| d.dot(tu).abs().max(d.dot(tw).abs());
        let (t_occ, d_occ) = hit(n * gap);
        let (t_recv, d_recv) = hit(Vec3::ZERO);
        // The receiver point's light ray meets the sheet's plane this far from its centre.
        let shade = radius(d_recv - l * (gap / l.dot(axis)));
        if t_recv <= 0.0
            || radius(d_recv) > half_recv - margin
            || (t_occ < t_recv && radius(d_occ) < half_occ)
        {
            None
        } else if shade < half_occ - edge {
            Some(0)
        } else if shade > half_occ + edge {
            Some(1)
        } else {
            None
        }
    };
    for y in 0..size.1 {
        for x in 0..size.0 {
            // The whole pixel in one class (antialiasing blends a pixel's area).
            let (fx, fy) = (x as f32, y as f32);
            let c = class(fx + 0.5, fy + 0.5);
            if [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)]
                .iter()
                .any(|&(a, b)| class(fx + a, fy + b) != c)
            {
                continue;
            }
            let got = out.hdr.get(x, y)[0];
            match c {
                Some(0) => {
                    dark = dark.max(got);
                    n_dark += 1;
                }
                Some(_) => {
                    worst_lit = worst_lit.max((got - lit).abs() / lit);
                    n_lit += 1;
                }
                None => {}
            }
        }
    }
    println!(
        "texel {texel:.4}, gap {gap:.4}: shadow {n_dark} px, max radiance {dark:.5} (lit {lit:.4}); \
         lit {n_lit} px, max rel err {worst_lit:.4}"
    );
    assert!(
        n_dark > 100 && n_lit > 500,
        "{n_dark} shadow, {n_lit} lit pixels"
    );
    assert!(
        dark < 0.01 * lit,
        "a sheet 3 texels in front shadows the surface: radiance {dark} against {lit} lit"
    );
    assert!(worst_lit < 0.01, "no acne on the lit surface: {worst_lit}");
}
