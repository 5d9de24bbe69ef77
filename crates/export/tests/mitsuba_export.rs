//! `export_mitsuba` round trips: the written XML, `.vol` grids, OBJ files and the report are
//! read back and compared with the lightprop scene they came from.
use glam::{Mat4, UVec3, Vec3};
use lightprop_export::mitsuba::{
    BACKGROUND_TXT, SCENE_XML, apply, orthographic_scale, spot_to_world,
};
use lightprop_export::{Depth, ExportError, MitsubaOptions, VolGrid, export_mitsuba};
use lightprop_scene::{
    Aabb, Camera, Light, Material, Medium, MeshSource, MeshSpec, ProceduralKind, ProceduralSpec,
    Scene, TransferFunction, Transform, VolumeData, VolumeSpec,
};
use std::path::{Path, PathBuf};

/// One XML element: tag, attributes in order, children.
#[derive(Debug, Default)]
struct Node {
    tag: String,
    attrs: Vec<(String, String)>,
    children: Vec<Node>,
}

impl Node {
    fn attr(&self, k: &str) -> &str {
        self.attrs
            .iter()
            .find(|(a, _)| a == k)
            .map(|(_, v)| v.as_str())
            .unwrap_or_else(|| panic!("<{}> has no `{k}`: {:?}", self.tag, self.attrs))
    }

    fn all<'a>(&'a self, tag: &'a str) -> impl Iterator<Item = &'a Node> + 'a {
        self.children.iter().filter(move |c| c.tag == tag)
    }

    /// The children with `tag` and `type`.
    fn of_type<'a>(&'a self, tag: &'a str, ty: &'a str) -> Vec<&'a Node> {
        self.all(tag).filter(|c| c.attr("type") == ty).collect()
    }

    /// The child property `<kind name=name value=.../>`'s value.
    fn prop(&self, name: &str) -> &str {
        self.children
            .iter()
            .find(|c| c.attrs.iter().any(|(k, v)| k == "name" && v == name))
            .unwrap_or_else(|| panic!("<{}> has no property `{name}`", self.tag))
            .attr("value")
    }

    fn child(&self, tag: &str) -> &Node {
        self.children
            .iter()
            .find(|c| c.tag == tag)
            .unwrap_or_else(|| panic!("<{}> has no <{tag}>", self.tag))
    }
}

fn unescape(s: &str) -> String {
    s.replace("&quot;", "\"")
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&amp;", "&")
}

/// A tiny reader for the XML the exporter writes: elements, attributes in double quotes,
/// comments and the declaration skipped, no text content.
fn parse_xml(text: &str) -> Node {
    let mut stack = vec![Node::default()];
    let mut rest = text;
    while let Some(start) = rest.find('<') {
        rest = &rest[start..];
        if rest.starts_with("<!--") {
            let end = rest.find("-->").expect("comment closes");
            rest = &rest[end + 3..];
            continue;
        }
        if rest.starts_with("<?") {
            let end = rest.find("?>").expect("declaration closes");
            rest = &rest[end + 2..];
            continue;
        }
        let end = rest.find('>').expect("tag closes");
        let body = &rest[1..end];
        rest = &rest[end + 1..];
        if let Some(name) = body.strip_prefix('/') {
            let node = stack.pop().expect("balanced");
            assert_eq!(node.tag, name.trim(), "mismatched close");
            stack.last_mut().unwrap().children.push(node);
            continue;
        }
        let selfclosing = body.ends_with('/');
        let body = body.trim_end_matches('/');
        let (tag, mut attrs_text) = body.split_once(' ').unwrap_or((body, ""));
        let mut node = Node {
            tag: tag.to_owned(),
            ..Node::default()
        };
        loop {
            attrs_text = attrs_text.trim_start();
            let Some(eq) = attrs_text.find("=\"") else {
                break;
            };
            let key = attrs_text[..eq].trim().to_owned();
            let after = &attrs_text[eq + 2..];
            let close = after.find('"').expect("attribute closes");
            node.attrs.push((key, unescape(&after[..close])));
            attrs_text = &after[close + 1..];
        }
        if selfclosing {
            stack.last_mut().unwrap().children.push(node);
        } else {
            stack.push(node);
        }
    }
    assert_eq!(stack.len(), 1, "unclosed elements");
    let mut top = stack.pop().unwrap();
    assert_eq!(top.children.len(), 1, "one root element");
    top.children.pop().unwrap()
}

fn vec3(s: &str) -> Vec3 {
    let v: Vec<f32> = s
        .split(',')
        .map(|x| x.trim().parse().expect("a number"))
        .collect();
    assert_eq!(v.len(), 3, "{s}");
    Vec3::new(v[0], v[1], v[2])
}

fn mat4(s: &str) -> Mat4 {
    let v: Vec<f32> = s
        .split_whitespace()
        .map(|x| x.parse().expect("a number"))
        .collect();
    assert_eq!(v.len(), 16, "{s}");
    Mat4::from_cols_array(&v.try_into().unwrap()).transpose()
}

fn to_world(node: &Node) -> Mat4 {
    mat4(node.child("transform").child("matrix").attr("value"))
}

fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
    (a - b).abs().max_element() <= tol * (1.0 + b.abs().max_element())
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn fresh_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    if d.exists() {
        std::fs::remove_dir_all(&d).unwrap();
    }
    d
}

struct Exported {
    dir: PathBuf,
    xml: Node,
    report: lightprop_export::ExportReport,
}

fn export(scene: &Scene, name: &str, opts: &MitsubaOptions) -> Exported {
    let medium = Medium::from_scene(scene).unwrap();
    let dir = fresh_dir(name);
    let report = export_mitsuba(scene, &medium, &dir, opts).unwrap();
    let xml = parse_xml(&std::fs::read_to_string(dir.join(SCENE_XML)).unwrap());
    assert_eq!(xml.tag, "scene");
    assert_eq!(xml.attr("version"), "3.0.0");
    let readme = std::fs::read_to_string(dir.join("README.txt")).unwrap();
    assert_eq!(readme, report.to_string());
    for f in &report.files {
        assert!(dir.join(f).is_file(), "{} listed but missing", f.display());
    }
    Exported { dir, xml, report }
}

fn default(xml: &Node, name: &str) -> String {
    xml.all("default")
        .find(|d| d.attr("name") == name)
        .unwrap_or_else(|| panic!("no <default name={name}>"))
        .attr("value")
        .to_owned()
}

/// The common checks: integrator, film, sensor pose, environment, background, media against
/// `Medium::sample`, meshes against `Scene::meshes_world`.
fn check_common(scene: &Scene, e: &Exported, opts: &MitsubaOptions) {
    let xml = &e.xml;
    assert_eq!(default(xml, "spp"), opts.spp.to_string());
    assert_eq!(default(xml, "resx"), opts.size.0.to_string());
    assert_eq!(default(xml, "resy"), opts.size.1.to_string());
    assert_eq!(
        default(xml, "max_depth"),
        opts.depth.max_depth().to_string()
    );
    let integrator = xml.child("integrator");
    assert_eq!(integrator.attr("type"), "volpath");
    assert_eq!(integrator.prop("max_depth"), "$max_depth");
    assert_eq!(integrator.prop("hide_emitters"), "true");

    let sensor = xml.child("sensor");
    let film = sensor.child("film");
    assert_eq!(film.prop("width"), "$resx");
    assert_eq!(film.prop("height"), "$resy");
    assert_eq!(film.prop("pixel_format"), "rgba");
    assert_eq!(sensor.child("sampler").prop("sample_count"), "$spp");
    let lookat = sensor.child("transform").child("lookat");
    let (eye, target, up) = match &scene.camera {
        Camera::Perspective {
            eye,
            target,
            up,
            fov_y_deg,
        } => {
            assert_eq!(sensor.attr("type"), "perspective");
            assert_eq!(sensor.prop("fov").parse::<f32>().unwrap(), *fov_y_deg);
            assert_eq!(sensor.prop("fov_axis"), "y");
            (eye, target, up)
        }
        Camera::Orthographic {
            eye,
            target,
            up,
            height,
        } => {
            assert_eq!(sensor.attr("type"), "orthographic");
            let s = sensor.child("transform").child("scale");
            let want = orthographic_scale(*height, opts.size);
            assert_eq!(s.attr("x").parse::<f32>().unwrap(), want);
            assert_eq!(s.attr("y").parse::<f32>().unwrap(), want);
            (eye, target, up)
        }
    };
    assert_eq!(vec3(lookat.attr("origin")), *eye);
    assert_eq!(vec3(lookat.attr("target")), *target);
    assert_eq!(vec3(lookat.attr("up")), *up);

    // Environment: the constant emitter carries ambient; background.txt the background.
    let constant = xml.of_type("emitter", "constant");
    if scene.ambient.max_element() > 0.0 {
        assert_eq!(constant.len(), 1);
        assert_eq!(vec3(constant[0].prop("radiance")), scene.ambient);
    } else {
        assert!(constant.is_empty());
    }
    let bg: Vec<f32> = std::fs::read_to_string(e.dir.join(BACKGROUND_TXT))
        .unwrap()
        .split_whitespace()
        .map(|x| x.parse().unwrap())
        .collect();
    assert_eq!(Vec3::from_slice(&bg), scene.background);

    // Media: every grid against Medium::sample at its voxel centres.
    let medium = Medium::from_scene(scene).unwrap();
    let media: Vec<&Node> = xml.of_type("medium", "heterogeneous");
    let cubes = xml.of_type("shape", "cube");
    assert_eq!(media.len(), cubes.len());
    for (m, cube) in media.iter().zip(&cubes) {
        let id = m.attr("id");
        assert_eq!(cube.child("ref").attr("id"), id);
        assert_eq!(cube.child("ref").attr("name"), "interior");
        assert_eq!(cube.child("bsdf").attr("type"), "null");
        assert_eq!(m.prop("scale"), "1");
        let phase = m.child("phase");
        assert_eq!(phase.attr("type"), "hg");
        assert_eq!(phase.prop("g").parse::<f32>().unwrap(), scene.phase_g);
        let vols: Vec<&Node> = m.of_type("volume", "gridvolume");
        assert_eq!(vols.len(), 2);
        let sigma_node = vols.iter().find(|v| v.attr("name") == "sigma_t").unwrap();
        let albedo_node = vols.iter().find(|v| v.attr("name") == "albedo").unwrap();
        let sigma = VolGrid::read(&e.dir.join(sigma_node.prop("filename"))).unwrap();
        let albedo = VolGrid::read(&e.dir.join(albedo_node.prop("filename"))).unwrap();
        assert_eq!((sigma.channels, albedo.channels), (1, 3));
        assert_eq!(sigma.dims, albedo.dims);
        assert_eq!(sigma.bounds, albedo.bounds);
        // The grid's to_world maps the unit cube onto the box in the file's header, and the
        // boundary cube holds that box with a small margin.
        let b = sigma.bounds;
        for v in [sigma_node, albedo_node] {
            let m = to_world(v);
            assert!(close(apply(m, Vec3::ZERO), b.min, 1e-6));
            assert!(close(apply(m, Vec3::ONE), b.max, 1e-6));
        }
        let c = to_world(cube);
        let (lo, hi) = (apply(c, Vec3::NEG_ONE), apply(c, Vec3::ONE));
        assert!(lo.cmplt(b.min).all() && hi.cmpgt(b.max).all());
        assert!(close(lo, b.min, 1e-2) && close(hi, b.max, 1e-2));
        let n = sigma.dims;
        let mut nonzero = 0;
        for k in 0..97u32 {
            let (x, y, z) = ((k * 37) % n.x, (k * 11 + n.y / 2) % n.y, (k * 53) % n.z);
            let p = b.min + (UVec3::new(x, y, z).as_vec3() + 0.5) / n.as_vec3() * b.size();
            let want = medium.sample(p);
            let got = sigma.voxel(x, y, z)[0];
            assert!(
                (got - want.sigma_t).abs() <= 1e-5 * (1.0 + want.sigma_t),
                "σt at voxel ({x}, {y}, {z}) = {p}: {got} vs {}",
                want.sigma_t
            );
            if want.sigma_t > 0.0 {
                nonzero += 1;
                let a = Vec3::from_slice(albedo.voxel(x, y, z));
                assert!(
                    close(a, want.albedo, 1e-5),
                    "albedo at {p}: {a} vs {}",
                    want.albedo
                );
            }
        }
        assert!(nonzero > 0, "{id}: every probed voxel is empty");
    }

    // Meshes: one OBJ per mesh with the same triangle count, two-sided diffuse albedo.
    let meshes = scene.meshes_world().unwrap();
    let shapes = xml.of_type("shape", "obj");
    assert_eq!(shapes.len(), meshes.len());
    for (s, (tri, mat)) in shapes.iter().zip(&meshes) {
        let obj = std::fs::read_to_string(e.dir.join(s.prop("filename"))).unwrap();
        let faces = obj.lines().filter(|l| l.starts_with("f ")).count();
        let verts: Vec<Vec3> = obj
            .lines()
            .filter_map(|l| l.strip_prefix("v "))
            .map(|l| vec3(&l.split_whitespace().collect::<Vec<_>>().join(",")))
            .collect();
        assert_eq!(faces, tri.indices.len());
        assert_eq!(verts, tri.positions, "world-space positions");
        let mut bsdf = s.child("bsdf");
        if mat.opacity < 1.0 {
            assert_eq!(bsdf.attr("type"), "mask");
            assert_eq!(bsdf.prop("opacity").parse::<f32>().unwrap(), mat.opacity);
            bsdf = bsdf.child("bsdf");
        }
        assert_eq!(bsdf.attr("type"), "twosided");
        let diffuse = bsdf.child("bsdf");
        assert_eq!(diffuse.attr("type"), "diffuse");
        assert_eq!(vec3(diffuse.prop("reflectance")), mat.albedo);
    }
}

/// Directional lights in the XML against the scene's.
fn check_directional(scene: &Scene, xml: &Node) {
    let written = xml.of_type("emitter", "directional");
    let lights: Vec<_> = scene
        .lights
        .iter()
        .filter_map(|l| match l {
            Light::Directional {
                direction,
                irradiance,
            } => Some((*direction, *irradiance)),
            _ => None,
        })
        .collect();
    assert_eq!(written.len(), lights.len());
    for (w, (d, e)) in written.iter().zip(lights) {
        assert_eq!(vec3(w.prop("direction")), d);
        assert_eq!(vec3(w.prop("irradiance")), e);
    }
}

#[test]
fn mixed_default_round_trips() {
    let scene = Scene::load(&root().join("scenes/mixed_default.ron")).unwrap();
    let opts = MitsubaOptions {
        size: (320, 240),
        spp: 16,
        ..MitsubaOptions::default()
    };
    let e = export(&scene, "mitsuba-mixed-default", &opts);
    check_common(&scene, &e, &opts);
    check_directional(&scene, &e.xml);
    // The two boxes are apart: one medium each, on each volume's own grid.
    let media = e.xml.of_type("medium", "heterogeneous");
    assert_eq!(media.len(), 2);
    let medium = Medium::from_scene(&scene).unwrap();
    for (m, v) in media.iter().zip(&medium.volumes) {
        let f = m
            .of_type("volume", "gridvolume")
            .into_iter()
            .find(|n| n.attr("name") == "sigma_t")
            .unwrap()
            .prop("filename")
            .to_owned();
        let g = VolGrid::read(&e.dir.join(f)).unwrap();
        assert_eq!(g.dims, v.grid.dims);
        assert_eq!(g.bounds, v.bounds);
    }
    let text = e.report.to_string();
    for needle in [
        "Background and ambient",
        "ambient model",
        "meshes[1]",
        "medium_1",
    ] {
        assert!(text.contains(needle), "report lacks `{needle}`:\n{text}");
    }
}

#[test]
fn clouds_backlit_round_trips() {
    let scene = Scene::load(&root().join("scenes/clouds_backlit.ron")).unwrap();
    let opts = MitsubaOptions {
        size: (256, 256),
        spp: 4,
        depth: Depth::Single,
        ..MitsubaOptions::default()
    };
    let e = export(&scene, "mitsuba-clouds-backlit", &opts);
    check_common(&scene, &e, &opts);
    check_directional(&scene, &e.xml);
    assert_eq!(default(&e.xml, "max_depth"), "2");
    let vol = VolGrid::read(&e.dir.join("volumes/medium_0_sigma_t.vol")).unwrap();
    assert_eq!(vol.dims, UVec3::new(128, 64, 96));
    // The header as the format describes it, byte for byte.
    let bytes = std::fs::read(e.dir.join("volumes/medium_0_sigma_t.vol")).unwrap();
    assert_eq!(&bytes[..4], b"VOL\x03");
    let int = |i: usize| i32::from_le_bytes(bytes[i..i + 4].try_into().unwrap());
    assert_eq!(
        [int(4), int(8), int(12), int(16), int(20)],
        [1, 128, 64, 96, 1]
    );
    assert_eq!(bytes.len(), 48 + 4 * 128 * 64 * 96);
    assert!(e.report.to_string().contains("2: one scattering event"));
}

/// A scene built in code with every light kind, an orthographic camera, a semi-transparent
/// mesh and two overlapping volumes (baked into one union grid).
fn every_feature_scene(dir: &Path) -> Scene {
    let tex = dir.join("spot.png");
    image::RgbaImage::from_fn(4, 2, |x, y| {
        image::Rgba([x as u8 * 60, y as u8 * 200, 7, 255])
    })
    .save(&tex)
    .unwrap();
    let cube = |min: Vec3, max: Vec3, res: u32, sigma: f32| VolumeSpec {
        bounds: Some(Aabb { min, max }),
        data: VolumeData::Procedural(ProceduralSpec {
            kind: ProceduralKind::Box {
                min: Vec3::splat(0.1),
                max: Vec3::splat(0.9),
            },
            resolution: (res, res, res),
        }),
        transfer: TransferFunction::linear(sigma, Vec3::new(0.9, 0.8, 0.7)),
        shading: None,
    };
    let scene = Scene {
        camera: Camera::Orthographic {
            eye: Vec3::new(0.0, 1.0, 6.0),
            target: Vec3::new(0.0, 0.5, 0.0),
            up: Vec3::Y,
            height: 3.0,
        },
        lights: vec![
            Light::RectArea {
                center: Vec3::new(0.5, 3.0, 0.2),
                direction: Vec3::new(0.1, -1.0, 0.2),
                up: Vec3::Z,
                size: (0.8, 0.4),
                radiance: Vec3::new(9.0, 8.0, 7.0),
            },
            Light::DiskArea {
                center: Vec3::new(-2.0, 1.5, 1.0),
                direction: Vec3::new(1.0, -0.5, -0.3),
                radius: 0.3,
                radiance: Vec3::splat(4.0),
            },
            Light::Spot {
                position: Vec3::new(2.0, 2.0, 2.0),
                direction: Vec3::new(-1.0, -1.0, -1.0),
                intensity: Vec3::splat(20.0),
                outer_deg: 30.0,
                inner_deg: 10.0,
                falloff: true,
                texture: Some("spot.png".into()),
            },
            Light::Point {
                position: Vec3::new(0.0, 4.0, 0.0),
                intensity: Vec3::splat(3.0),
                falloff: false,
            },
        ],
        volumes: vec![
            cube(
                Vec3::new(-1.0, 0.0, -1.0),
                Vec3::new(0.5, 1.0, 1.0),
                16,
                5.0,
            ),
            cube(Vec3::new(0.0, 0.2, -0.5), Vec3::new(1.0, 1.2, 0.5), 20, 3.0),
        ],
        meshes: vec![MeshSpec {
            source: MeshSource::Box {
                size: Vec3::new(0.4, 0.4, 0.4),
            },
            transform: Transform {
                translate: Vec3::new(-1.5, 0.2, 0.0),
                rotate_deg: Vec3::new(0.0, 30.0, 0.0),
                scale: Vec3::ONE,
            },
            material: Material {
                albedo: Vec3::new(0.2, 0.5, 0.8),
                opacity: 0.4,
            },
        }],
        phase_g: -0.2,
        ambient: Vec3::ZERO,
        background: Vec3::new(0.1, 0.2, 0.3),
        base_dir: dir.to_path_buf(),
        source_name: "every-feature (built in code)".into(),
    };
    scene.validate().unwrap();
    scene
}

#[test]
fn area_spot_point_orthographic_and_union_round_trip() {
    let assets = fresh_dir("mitsuba-every-feature-assets");
    std::fs::create_dir_all(&assets).unwrap();
    let scene = every_feature_scene(&assets);
    let opts = MitsubaOptions {
        size: (200, 100),
        spp: 8,
        depth: Depth::Max(5),
        ..MitsubaOptions::default()
    };
    let e = export(&scene, "mitsuba-every-feature", &opts);
    check_common(&scene, &e, &opts);
    let xml = &e.xml;

    // Rectangle: the corners of Mitsuba's [-1, 1]^2 land on lightprop's rectangle, and the
    // frame's +z (the emitting side) is the light's direction.
    let rect = xml.of_type("shape", "rectangle");
    assert_eq!(rect.len(), 1);
    let m = to_world(rect[0]);
    let (c, n, hu, hv) = scene.lights[0].rect_frame().unwrap();
    assert!(m.determinant() > 0.0, "right-handed, so +z is the normal");
    assert!(close(m.col(2).truncate(), n, 1e-6));
    let corners: Vec<Vec3> = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
        .iter()
        .map(|&(s, t)| apply(m, Vec3::new(s, t, 0.0)))
        .collect();
    for (s, t) in [(-1.0f32, -1.0f32), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
        let want = c + hu * s + hv * t;
        assert!(
            corners.iter().any(|p| close(*p, want, 1e-5)),
            "corner {want}"
        );
    }
    let area = (m.col(0).truncate() * 2.0)
        .cross(m.col(1).truncate() * 2.0)
        .length();
    assert!((area - scene.lights[0].area()).abs() < 1e-5);
    let emitter = rect[0].child("emitter");
    assert_eq!(emitter.attr("type"), "area");
    assert_eq!(vec3(emitter.prop("radiance")), Vec3::new(9.0, 8.0, 7.0));
    assert_eq!(rect[0].child("bsdf").attr("type"), "null");

    // Disk: centre, normal, radius.
    let disk = xml.of_type("shape", "disk");
    assert_eq!(disk.len(), 1);
    let m = to_world(disk[0]);
    let Light::DiskArea {
        center,
        direction,
        radius,
        ..
    } = scene.lights[1]
    else {
        unreachable!()
    };
    assert!(m.determinant() > 0.0);
    assert!(close(apply(m, Vec3::ZERO), center, 1e-6));
    assert!(close(m.col(2).truncate(), direction.normalize(), 1e-6));
    assert!((m.col(0).truncate().length() - radius).abs() < 1e-6);
    assert!((m.col(1).truncate().length() - radius).abs() < 1e-6);
    assert_eq!(
        vec3(disk[0].child("emitter").prop("radiance")),
        Vec3::splat(4.0)
    );

    // Spot: pose, cone angles, intensity, and the texture written as linear RGB with the
    // cone's fade (lightprop's smoothstep in the cosine) baked in, Mitsuba's own fade a step
    // at the cutoff.
    let spot = xml.of_type("emitter", "spot");
    assert_eq!(spot.len(), 1);
    let m = to_world(spot[0]);
    assert!(close(m.col(3).truncate(), Vec3::splat(2.0), 1e-6));
    assert!(close(
        m.col(2).truncate(),
        Vec3::splat(-1.0).normalize(),
        1e-6
    ));
    assert_eq!(m, spot_to_world(Vec3::splat(2.0), Vec3::splat(-1.0)));
    assert_eq!(spot[0].prop("cutoff_angle"), "30");
    let beam: f32 = spot[0].prop("beam_width").parse().unwrap();
    assert!(
        (beam - 30.0).abs() < 0.01 && beam < 30.0,
        "beam_width {beam}"
    );
    assert_eq!(vec3(spot[0].prop("intensity")), Vec3::splat(20.0));
    let tex = spot[0].child("texture");
    assert_eq!(tex.prop("raw"), "true");
    let img = image::open(e.dir.join(tex.prop("filename")))
        .unwrap()
        .to_rgb32f();
    assert_eq!(img.dimensions(), (256, 256));
    let gobo = lightprop_scene::SpotTexture::load(&assets.join("spot.png")).unwrap();
    // The middle (no fade), the gobo's (3, 1) texel inside the fade, and beyond the cone.
    for (x, y) in [(128u32, 128u32), (224, 192), (10, 10)] {
        let (u, v) = ((x as f32 + 0.5) / 256.0, (y as f32 + 0.5) / 256.0);
        let want = gobo.sample(u, v) * lightprop_scene::spot_cone_at_uv(u, v, 10.0, 30.0);
        let got = Vec3::from_array(img.get_pixel(x, y).0);
        assert!(
            close(got, want, 1e-6),
            "texel ({x}, {y}): {got} against {want}"
        );
    }
    let fade = lightprop_scene::spot_cone_at_uv(224.5 / 256.0, 192.5 / 256.0, 10.0, 30.0);
    assert!(
        fade > 0.05 && fade < 0.95,
        "the texel lies in the fade: {fade}"
    );
    assert_eq!(img.get_pixel(10, 10).0, [0.0; 3], "beyond the cutoff");

    // Point light, and the falloff it cannot drop.
    let point = xml.of_type("emitter", "point");
    assert_eq!(point.len(), 1);
    assert_eq!(vec3(point[0].prop("position")), Vec3::new(0.0, 4.0, 0.0));
    assert_eq!(vec3(point[0].prop("intensity")), Vec3::splat(3.0));
    let report = e.report.to_string();
    for needle in [
        "lights[3]: `falloff: false`",
        "smoothstep",
        "Semi-transparent polygons (meshes [0])",
        "boxes overlap",
    ] {
        assert!(
            report.contains(needle),
            "report lacks `{needle}`:\n{report}"
        );
    }

    // Overlapping volumes: one union grid at the finest voxel size.
    let media = xml.of_type("medium", "heterogeneous");
    assert_eq!(media.len(), 1);
    let g = VolGrid::read(&e.dir.join("volumes/medium_0_sigma_t.vol")).unwrap();
    assert_eq!(
        g.bounds,
        Aabb {
            min: Vec3::new(-1.0, 0.0, -1.0),
            max: Vec3::new(1.0, 1.2, 1.0)
        }
    );
    // The finest voxel on each axis: 1 / 20 (the second volume's) in x, y and z.
    let medium = Medium::from_scene(&scene).unwrap();
    let voxel = medium.min_voxel_size().unwrap();
    assert_eq!(g.dims, (g.bounds.size() / voxel).ceil().as_uvec3());
    assert_eq!(g.dims, UVec3::new(40, 24, 40));
    // A voxel where both boxes hold medium has the sum of their extinctions.
    let (mut both, mut checked) = (false, 0);
    for z in 0..g.dims.z {
        for x in 0..g.dims.x {
            let y = g.dims.y / 2;
            let p = g.voxel_center(x, y, z);
            let s: Vec<f32> = medium.volumes.iter().map(|v| v.sample(p).sigma_t).collect();
            assert!((g.voxel(x, y, z)[0] - s.iter().sum::<f32>()).abs() < 1e-4);
            both |= s.iter().all(|&v| v > 1.0);
            checked += 1;
        }
    }
    assert!(both && checked > 0);
}

#[test]
fn refuses_a_non_empty_folder_without_force() {
    let scene = Scene::load(&root().join("scenes/mixed_default.ron")).unwrap();
    let medium = Medium::from_scene(&scene).unwrap();
    let dir = fresh_dir("mitsuba-refuse");
    std::fs::create_dir_all(dir.join("meshes")).unwrap();
    std::fs::write(dir.join("notes.txt"), b"precious").unwrap();
    std::fs::write(dir.join("meshes/mesh_7.obj"), b"stale").unwrap();
    let opts = MitsubaOptions::default();
    let err = export_mitsuba(&scene, &medium, &dir, &opts).unwrap_err();
    assert!(matches!(err, ExportError::NotEmpty { .. }), "{err}");
    let msg = err.to_string();
    assert!(
        msg.contains(&dir.display().to_string()) && msg.contains("--force"),
        "{msg}"
    );
    assert!(!dir.join(SCENE_XML).exists(), "nothing written");

    let forced = MitsubaOptions {
        force: true,
        ..opts
    };
    export_mitsuba(&scene, &medium, &dir, &forced).unwrap();
    assert!(dir.join(SCENE_XML).is_file());
    assert_eq!(std::fs::read(dir.join("notes.txt")).unwrap(), b"precious");
    assert!(
        !dir.join("meshes/mesh_7.obj").exists(),
        "stale export file removed"
    );

    // A file where the folder should be, and bad options, name what is wrong.
    let file = dir.join("notes.txt");
    let err = export_mitsuba(&scene, &medium, &file, &forced).unwrap_err();
    assert!(err.to_string().contains("notes.txt"), "{err}");
    let err = export_mitsuba(
        &scene,
        &medium,
        &fresh_dir("mitsuba-bad-spp"),
        &MitsubaOptions { spp: 0, ..opts },
    )
    .unwrap_err();
    assert!(err.to_string().starts_with("--spp"), "{err}");
}
