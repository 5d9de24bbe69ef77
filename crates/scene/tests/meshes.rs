//! Meshes: every procedural and composite shape is closed, wound outward, with unit normals
//! and the documented bounds; OBJ files load, and bad ones are reported with file and line.
use glam::Vec3;
use lightprop_scene::{
    Material, MeshSource, MeshSpec, Scene, SceneError, Transform, TriMesh, revolve,
};
use std::collections::HashMap;
use std::f32::consts::{PI, TAU};
use std::path::{Path, PathBuf};

fn build(source: MeshSource) -> TriMesh {
    MeshSpec {
        source,
        transform: Transform::default(),
        material: Material {
            albedo: Vec3::splat(0.5),
            opacity: 1.0,
        },
    }
    .triangulate(Path::new("."))
    .unwrap()
}

/// Signed volume enclosed by the triangles (positive when they face outward).
fn signed_volume(m: &TriMesh) -> f32 {
    m.indices
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| m.positions[i as usize].as_dvec3());
            a.dot(b.cross(c)) / 6.0
        })
        .sum::<f64>() as f32
}

/// Vertices welded by position (to 1e-5), so parts that duplicate a vertex per face share it.
fn welded(m: &TriMesh) -> Vec<[u32; 3]> {
    let mut ids: HashMap<[i64; 3], u32> = HashMap::new();
    let key = |p: Vec3| (p * 1e5).round().as_i64vec3().to_array();
    let map: Vec<u32> = m
        .positions
        .iter()
        .map(|p| {
            let n = ids.len() as u32;
            *ids.entry(key(*p)).or_insert(n)
        })
        .collect();
    m.indices
        .iter()
        .map(|t| t.map(|i| map[i as usize]))
        .collect()
}

/// A closed, consistently oriented surface: every directed edge a→b (by welded position) is
/// matched by as many b→a, and no triangle has collapsed corners. Holds for a union of
/// closed parts too.
fn assert_closed(name: &str, m: &TriMesh) {
    assert!(!m.indices.is_empty(), "{name}: no triangles");
    let mut edges: HashMap<(u32, u32), i32> = HashMap::new();
    for t in welded(m) {
        assert!(
            t[0] != t[1] && t[1] != t[2] && t[0] != t[2],
            "{name}: degenerate triangle {t:?}"
        );
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *edges.entry((a.min(b), a.max(b))).or_default() += if a < b { 1 } else { -1 };
        }
    }
    let open = edges.values().filter(|&&c| c != 0).count();
    assert_eq!(
        open, 0,
        "{name}: {open} edges without a matching reverse edge"
    );
}

/// Unit vertex normals within 90 degrees of their triangle's face normal (outward shading).
fn assert_normals(name: &str, m: &TriMesh) {
    assert_eq!(m.normals.len(), m.positions.len(), "{name}");
    for (i, n) in m.normals.iter().enumerate() {
        assert!(
            (n.length() - 1.0).abs() < 1e-4,
            "{name}: normal {i} = {n} is not unit"
        );
    }
    for t in &m.indices {
        let [a, b, c] = t.map(|i| m.positions[i as usize]);
        let face = (b - a).cross(c - a).normalize();
        for &i in t {
            assert!(
                face.dot(m.normals[i as usize]) > 0.0,
                "{name}: vertex normal {} opposes its face {face}",
                m.normals[i as usize]
            );
        }
    }
}

fn assert_bounds(name: &str, m: &TriMesh, min: Vec3, max: Vec3, tol: f32) {
    let b = m.bounds().unwrap();
    assert!(
        (b.min - min).abs().max_element() < tol && (b.max - max).abs().max_element() < tol,
        "{name}: bounds {:?}..{:?}, expected {min}..{max}",
        b.min,
        b.max
    );
}

fn assert_close(name: &str, got: f32, want: f32, rel: f32) {
    assert!(
        ((got - want) / want).abs() < rel,
        "{name}: {got} vs {want} (tolerance {rel})"
    );
}

/// Area of the regular `n`-gon inscribed in the unit circle.
fn ngon(n: u32) -> f32 {
    0.5 * n as f32 * (TAU / n as f32).sin()
}

#[test]
fn cylinder_is_closed_with_exact_prism_volume() {
    let m = build(MeshSource::Cylinder {
        radius: 0.5,
        height: 2.0,
        segments: 64,
    });
    assert_closed("cylinder", &m);
    assert_normals("cylinder", &m);
    assert_bounds(
        "cylinder",
        &m,
        Vec3::new(-0.5, -1.0, -0.5),
        Vec3::new(0.5, 1.0, 0.5),
        1e-5,
    );
    let v = signed_volume(&m);
    assert_close("cylinder vs 64-gon prism", v, ngon(64) * 0.25 * 2.0, 1e-4);
    // 64 segments lose (2 pi / 64)^2 / 6 = 0.16% of the circle.
    assert_close("cylinder vs pi r^2 h", v, PI * 0.25 * 2.0, 0.002);
    // The rim is a crease: side normals horizontal, cap normals vertical.
    for (p, n) in m.positions.iter().zip(&m.normals) {
        let side = (n.y.abs() < 1e-6) && (Vec3::new(p.x, 0.0, p.z).normalize().dot(*n) > 0.99);
        let cap = (n.y.abs() - 1.0).abs() < 1e-6 && n.y * p.y > 0.0;
        assert!(side || cap, "normal {n} at {p}");
    }
}

#[test]
fn cone_is_closed_with_exact_pyramid_volume() {
    let m = build(MeshSource::Cone {
        radius: 1.0,
        height: 1.5,
        segments: 48,
    });
    assert_closed("cone", &m);
    assert_normals("cone", &m);
    assert_bounds(
        "cone",
        &m,
        Vec3::new(-1.0, -0.75, -1.0),
        Vec3::new(1.0, 0.75, 1.0),
        1e-5,
    );
    let v = signed_volume(&m);
    assert_close("cone vs 48-gon pyramid", v, ngon(48) * 1.5 / 3.0, 1e-4);
    assert_close("cone vs pi r^2 h / 3", v, PI * 1.5 / 3.0, 0.003);
}

#[test]
fn sphere_is_closed_smooth_and_near_its_volume() {
    let m = build(MeshSource::Sphere {
        radius: 0.8,
        segments: 64,
    });
    assert_closed("sphere", &m);
    assert_normals("sphere", &m);
    assert_bounds("sphere", &m, Vec3::splat(-0.8), Vec3::splat(0.8), 2e-3);
    // 64 x 32 facets: the inscribed polyhedron is within 1% of the ball.
    assert_close(
        "sphere volume",
        signed_volume(&m),
        4.0 / 3.0 * PI * 0.512,
        0.01,
    );
    // Smooth: every vertex normal is the radial direction, poles included.
    for (p, n) in m.positions.iter().zip(&m.normals) {
        assert!(p.normalize().dot(*n) > 0.9999, "normal {n} at {p}");
    }
}

#[test]
fn torus_is_closed_and_near_its_volume() {
    let m = build(MeshSource::Torus {
        major: 1.0,
        minor: 0.25,
        segments: 64,
        rings: 32,
    });
    assert_closed("torus", &m);
    assert_normals("torus", &m);
    assert_bounds(
        "torus",
        &m,
        Vec3::new(-1.25, -0.25, -1.25),
        Vec3::new(1.25, 0.25, 1.25),
        1e-4,
    );
    // Exactly: 2 ngon(64) times the profile's first moment (major x the 32-gon's area).
    let v = signed_volume(&m);
    assert_close(
        "torus vs tessellated",
        v,
        2.0 * ngon(64) * 1.0 * (ngon(32) * 0.0625),
        1e-4,
    );
    assert_close("torus vs 2 pi^2 R r^2", v, 2.0 * PI * PI * 0.0625, 0.01);
}

#[test]
fn box_is_closed_with_its_volume() {
    let m = build(MeshSource::Box {
        size: Vec3::new(2.0, 1.0, 3.0),
    });
    assert_closed("box", &m);
    assert_normals("box", &m);
    assert_close("box volume", signed_volume(&m), 6.0, 1e-5);
}

#[test]
fn mirroring_transforms_keep_the_winding_outward() {
    let spec = |scale: Vec3| MeshSpec {
        source: MeshSource::Mushroom {
            cap_radius: 0.5,
            stem_radius: 0.14,
            height: 0.8,
            segments: 24,
        },
        transform: Transform {
            translate: Vec3::new(1.0, 2.0, 3.0),
            rotate_deg: Vec3::new(10.0, 20.0, 30.0),
            scale,
        },
        material: Material {
            albedo: Vec3::splat(0.5),
            opacity: 1.0,
        },
    };
    let plain = spec(Vec3::new(1.0, 2.0, 1.0))
        .triangulate(Path::new("."))
        .unwrap();
    let mirrored = spec(Vec3::new(-1.0, 2.0, 1.0))
        .triangulate(Path::new("."))
        .unwrap();
    for (name, m) in [("scaled", &plain), ("mirrored", &mirrored)] {
        assert_closed(name, m);
        assert_normals(name, m);
    }
    let (a, b) = (signed_volume(&plain), signed_volume(&mirrored));
    assert!(a > 0.0 && (a - b).abs() < 1e-4 * a, "{a} vs {b}");
}

#[test]
fn plane_and_disk_face_up() {
    for (name, m) in [
        ("plane", build(MeshSource::Plane { size: (2.0, 1.0) })),
        (
            "disk",
            build(MeshSource::Disk {
                radius: 0.5,
                segments: 32,
            }),
        ),
    ] {
        assert_normals(name, &m);
        assert!(m.normals.iter().all(|n| *n == Vec3::Y), "{name}");
        let b = m.bounds().unwrap();
        assert_eq!((b.min.y, b.max.y), (0.0, 0.0), "{name}");
    }
    let d = build(MeshSource::Disk {
        radius: 0.5,
        segments: 32,
    });
    let area: f32 = d
        .indices
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| d.positions[i as usize]);
            0.5 * (b - a).cross(c - a).length()
        })
        .sum();
    assert_close("disk area", area, ngon(32) * 0.25, 1e-5);
}

#[test]
fn revolve_caps_ends_off_the_axis_and_accepts_either_orientation() {
    // A stepped column: radius 1 for y in [0, 1], radius 0.5 for y in [1, 2].
    let profile = [(1.0, 0.0), (1.0, 1.0), (0.5, 1.0), (0.5, 2.0)];
    let expected = ngon(40) * (1.0 + 0.25);
    let ccw = revolve(&profile, 40);
    assert_closed("step", &ccw);
    assert_normals("step", &ccw);
    assert_close("step volume", signed_volume(&ccw), expected, 1e-4);
    let mut reversed = profile;
    reversed.reverse();
    let cw = revolve(&reversed, 40);
    assert_closed("step reversed", &cw);
    assert_close("step reversed volume", signed_volume(&cw), expected, 1e-4);

    // A profile ending on the axis needs no cap there: a cone by another name.
    let tip = revolve(&[(1.0, 0.0), (0.0, 1.0)], 24);
    assert_closed("tip", &tip);
    assert_close("tip volume", signed_volume(&tip), ngon(24) / 3.0, 1e-4);

    // A loop (last point = first) is a ring with a square section and no caps.
    let ring = revolve(
        &[(1.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0), (1.0, 0.0)],
        32,
    );
    assert_closed("ring", &ring);
    assert_normals("ring", &ring);
    assert_close("ring volume", signed_volume(&ring), ngon(32) * 3.0, 1e-4);
}

#[test]
fn mushroom_rests_on_the_ground_and_is_closed() {
    let m = build(MeshSource::Mushroom {
        cap_radius: 0.5,
        stem_radius: 0.14,
        height: 0.8,
        segments: 32,
    });
    assert_closed("mushroom", &m);
    assert_normals("mushroom", &m);
    assert_bounds(
        "mushroom",
        &m,
        Vec3::new(-0.5, 0.0, -0.5),
        Vec3::new(0.5, 0.8, 0.5),
        1e-5,
    );
    let v = signed_volume(&m);
    // More than the stem alone, less than the cap's cylinder.
    assert!(v > PI * 0.14 * 0.14 * 0.5 && v < PI * 0.25 * 0.8, "{v}");
}

#[test]
fn dart_points_along_z_and_its_parts_are_closed() {
    let m = build(MeshSource::Dart {
        length: 1.0,
        fins: 4,
        segments: 16,
    });
    assert_closed("dart", &m);
    assert_normals("dart", &m);
    let b = m.bounds().unwrap();
    assert!(
        (b.min.z + 0.5).abs() < 1e-5 && (b.max.z - 0.5).abs() < 1e-5,
        "{b:?}"
    );
    assert!(b.max.x < 0.11 && b.max.y < 0.11, "{b:?}");
    // The tip is the only point at z = 0.5.
    let tip: Vec<_> = m.positions.iter().filter(|p| p.z > 0.4999).collect();
    assert!(tip.iter().all(|p| p.x.abs() < 1e-6 && p.y.abs() < 1e-6));
    assert!(signed_volume(&m) > 0.0);
}

#[test]
fn airplane_spans_its_size_and_is_closed() {
    let m = build(MeshSource::Airplane {
        span: 2.0,
        length: 1.8,
        segments: 24,
    });
    assert_closed("airplane", &m);
    assert_normals("airplane", &m);
    let b = m.bounds().unwrap();
    assert!(
        (b.min.x + 1.0).abs() < 1e-5 && (b.max.x - 1.0).abs() < 1e-5,
        "span {b:?}"
    );
    assert!(
        (b.min.z + 0.9).abs() < 1e-5 && (b.max.z - 0.9).abs() < 1e-5,
        "length {b:?}"
    );
    // The fin rises above the fuselage.
    assert!(b.max.y > 0.3, "{b:?}");
    assert!(signed_volume(&m) > 0.0);
}

#[test]
fn desk_rests_on_the_ground_and_is_closed() {
    for drawer in [true, false] {
        let m = build(MeshSource::Desk {
            size: (1.2, 0.6, 0.75),
            drawer,
        });
        assert_closed("desk", &m);
        assert_normals("desk", &m);
        assert_bounds(
            "desk",
            &m,
            Vec3::new(-0.6, 0.0, -0.3),
            Vec3::new(0.6, 0.75, 0.3),
            1e-5,
        );
        let boxes = if drawer { 7 } else { 5 };
        assert_eq!(m.indices.len(), 12 * boxes);
    }
}

fn scene_with(mesh: &str) -> Result<Scene, SceneError> {
    let text = format!(
        "Scene(camera: Perspective(eye: (0, 1, 4), target: (0, 0, 0), fov_y_deg: 40),
            lights: [Directional(direction: (0, -1, 0), irradiance: (1, 1, 1))],
            meshes: [Mesh(source: Box(size: (1, 1, 1)), material: (albedo: (0.5, 0.5, 0.5))),
                     Mesh(source: {mesh}, material: (albedo: (0.5, 0.5, 0.5)))])"
    );
    Scene::parse(&text, "t.ron", Path::new("."))
}

#[test]
fn every_new_source_parses_with_defaults() {
    for (ron, expected) in [
        (
            "Cylinder()",
            MeshSource::Cylinder {
                radius: 0.5,
                height: 1.0,
                segments: 32,
            },
        ),
        (
            "Cone(height: 2)",
            MeshSource::Cone {
                radius: 0.5,
                height: 2.0,
                segments: 32,
            },
        ),
        (
            "Torus(minor: 0.1)",
            MeshSource::Torus {
                major: 0.5,
                minor: 0.1,
                segments: 48,
                rings: 24,
            },
        ),
        (
            "Disk(radius: 2)",
            MeshSource::Disk {
                radius: 2.0,
                segments: 32,
            },
        ),
        (
            "Mushroom()",
            MeshSource::Mushroom {
                cap_radius: 0.5,
                stem_radius: 0.14,
                height: 0.8,
                segments: 32,
            },
        ),
        (
            "Dart(fins: 3)",
            MeshSource::Dart {
                length: 1.0,
                fins: 3,
                segments: 16,
            },
        ),
        (
            "Airplane(span: 3)",
            MeshSource::Airplane {
                span: 3.0,
                length: 1.8,
                segments: 24,
            },
        ),
        (
            "Desk(drawer: false)",
            MeshSource::Desk {
                size: (1.2, 0.6, 0.75),
                drawer: false,
            },
        ),
    ] {
        let scene = scene_with(ron).unwrap_or_else(|e| panic!("{ron}: {e}"));
        assert_eq!(scene.meshes[1].source, expected, "{ron}");
        let meshes = scene.meshes_world().unwrap();
        assert!(!meshes[1].0.indices.is_empty(), "{ron}");
    }
}

#[test]
fn bad_shape_parameters_name_the_field() {
    for (ron, field, what) in [
        ("Cylinder(segments: 2)", "meshes[1].source.segments", "3..="),
        ("Cone(radius: 0)", "meshes[1].source.radius", "positive"),
        (
            "Torus(major: 0.2, minor: 0.3)",
            "meshes[1].source.minor",
            "smaller than major",
        ),
        (
            "Sphere(radius: 1, segments: 1)",
            "meshes[1].source.segments",
            "3..=",
        ),
        (
            "Mushroom(stem_radius: 0.6)",
            "meshes[1].source.stem_radius",
            "smaller than cap_radius",
        ),
        ("Dart(fins: 9)", "meshes[1].source.fins", "0..=8"),
        ("Airplane(span: -1)", "meshes[1].source.span", "positive"),
        (
            "Desk(size: (1, 0, 1))",
            "meshes[1].source.size.1",
            "positive",
        ),
        ("Obj(\"\")", "meshes[1].source", "empty"),
    ] {
        let err = scene_with(ron).unwrap_err().to_string();
        assert!(
            err.starts_with("t.ron: ") && err.contains(&format!("`{field}`")) && err.contains(what),
            "{ron}: {err}"
        );
    }
    let err = scene_with("Cylinder(radus: 1)").unwrap_err().to_string();
    assert!(err.starts_with("t.ron:") && err.contains("radus"), "{err}");
}

/// A fresh folder under the system temp dir for one test.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "lightprop-scene-meshes-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Load `text` as an OBJ through a scene file in a temp folder; returns the mesh or the
/// error message.
fn load_obj_text(name: &str, text: &str) -> Result<TriMesh, String> {
    let dir = temp_dir(name);
    std::fs::write(dir.join(format!("{name}.obj")), text).unwrap();
    let result = obj_scene(&dir, &format!("{name}.obj"))
        .meshes_world()
        .map(|mut m| m.remove(1).0)
        .map_err(|e| e.to_string());
    std::fs::remove_dir_all(&dir).unwrap();
    result
}

fn obj_scene(dir: &Path, obj: &str) -> Scene {
    let text = format!(
        "Scene(camera: Perspective(eye: (0, 1, 4), target: (0, 0, 0), fov_y_deg: 40),
            lights: [Directional(direction: (0, -1, 0), irradiance: (1, 1, 1))],
            meshes: [Mesh(source: Box(size: (1, 1, 1)), material: (albedo: (0.5, 0.5, 0.5))),
                     Mesh(source: Obj(\"{obj}\"), material: (albedo: (0.5, 0.5, 0.5)))])"
    );
    Scene::parse(&text, "scene.ron", dir).unwrap()
}

fn assert_message(err: &str, parts: &[&str]) {
    for p in parts {
        assert!(err.contains(p), "`{p}` missing from: {err}");
    }
}

#[test]
fn missing_obj_names_scene_field_and_path() {
    let dir = temp_dir("missing");
    let err = obj_scene(&dir, "nope/absent.obj")
        .meshes_world()
        .unwrap_err();
    assert!(matches!(&err, SceneError::Mesh { field, .. } if field == "meshes[1].source"));
    let err = err.to_string();
    assert!(
        err.starts_with("scene.ron: field `meshes[1].source`: "),
        "{err}"
    );
    assert_message(&err, &["absent.obj", "cannot read the OBJ file"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn obj_without_faces_names_file_and_last_line() {
    let err = load_obj_text("nofaces", "# a point cloud\nv 0 0 0\nv 1 0 0\nv 0 1 0\n").unwrap_err();
    assert_message(
        &err,
        &[
            "scene.ron: field `meshes[1].source`: ",
            "nofaces.obj:4: ",
            "3 vertices and no faces",
            "`f`",
        ],
    );
    let err = load_obj_text("empty", "").unwrap_err();
    assert_message(&err, &["empty.obj:1: ", "no faces"]);
}

#[test]
fn obj_with_nan_vertex_names_file_and_line() {
    let text = "v 0 0 0\nv 1 0 0\n\nv 0 NaN 1\nf 1 2 3\n";
    let err = load_obj_text("nan", text).unwrap_err();
    assert_message(&err, &["nan.obj:4: ", "vertex 3", "NaN", "finite"]);
    let err = load_obj_text("inf", "v 0 0 0\nv 1 0 inf\nv 0 1 0\nf 1 2 3\n").unwrap_err();
    assert_message(&err, &["inf.obj:2: ", "vertex 2", "finite"]);
    let err = load_obj_text("short", "v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n").unwrap_err();
    assert_message(&err, &["short.obj:2: ", "needs 3 numbers, found 2"]);
    let err = load_obj_text("word", "v 0 0 0\nv 1 zero 0\nv 0 1 0\nf 1 2 3\n").unwrap_err();
    assert_message(&err, &["word.obj:2: ", "`zero` is not a number"]);
    let err = load_obj_text(
        "vn",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 nan 0\nf 1//1 2//1 3//1\n",
    )
    .unwrap_err();
    assert_message(&err, &["vn.obj:4: ", "normal 1", "finite"]);
}

#[test]
fn obj_indices_out_of_range_name_file_and_line() {
    let verts = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    let err = load_obj_text("high", &format!("{verts}f 1 2 3\nf 1 2 9\n")).unwrap_err();
    assert_message(
        &err,
        &["high.obj:5: ", "vertex index 9", "3 v lines", "1..=3"],
    );
    let err = load_obj_text("zero", &format!("{verts}f 0 1 2\n")).unwrap_err();
    assert_message(&err, &["zero.obj:4: ", "vertex index 0", "start at 1"]);
    let err = load_obj_text("negative", &format!("{verts}f -1 -2 -4\n")).unwrap_err();
    assert_message(&err, &["negative.obj:4: ", "vertex index -4", "-1..=-3"]);
    let err = load_obj_text("normal", &format!("{verts}vn 0 0 1\nf 1//1 2//2 3//1\n")).unwrap_err();
    assert_message(&err, &["normal.obj:5: ", "normal index 2", "1..=1"]);
    let err = load_obj_text("two", &format!("{verts}f 1 2\n")).unwrap_err();
    assert_message(&err, &["two.obj:4: ", "at least three corners", "found 2"]);
    let err = load_obj_text("slashes", &format!("{verts}f 1/1/1/1 2 3\n")).unwrap_err();
    assert_message(&err, &["slashes.obj:4: ", "`1/1/1/1`"]);
}

#[test]
fn obj_keeps_zero_area_triangles_but_rejects_an_all_degenerate_mesh() {
    let m = load_obj_text(
        "mixed",
        "v 0 0 0\nv 1 0 0\nv 0 0 1\nv 2 0 0\nf 1 3 2\nf 1 2 4\n",
    )
    .unwrap();
    assert_eq!(m.indices.len(), 2);
    assert_normals(
        "mixed (real triangle)",
        &TriMesh {
            positions: m.positions.clone(),
            normals: m.normals.clone(),
            indices: vec![m.indices[0]],
        },
    );
    assert!(m.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-5));
    let err = load_obj_text("line", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 3 3 1\n").unwrap_err();
    assert_message(&err, &["line.obj: ", "all 2 triangles have zero area"]);
}

#[test]
fn obj_polygons_relative_indices_and_normals_load() {
    // A unit square as one quad with negative indices and a given normal, then a triangle.
    let text = "o square\nv 0 0 0\nv 1 0 0\nv 1 0 -1\nv 0 0 -1\nvn 0 1 0\n\
                f -4//1 -3//1 -2//1 -1//1\ng extra\nv 0 1 0\nf 1 2 5\n";
    let m = load_obj_text("quad", text).unwrap();
    assert_eq!(m.indices.len(), 3);
    assert!(m.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-5));
}

fn bunny_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/bunny.obj")
}

#[test]
fn bunny_loads_with_its_triangle_count() {
    let m = build(MeshSource::Obj(bunny_path().display().to_string()));
    assert_eq!(m.indices.len(), 3674);
    assert_eq!(m.positions.len(), 1839);
    assert!(m.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-5));
    let b = m.bounds().unwrap();
    assert!(
        b.size().min_element() > 1.0 && b.size().max_element() < 10.0,
        "{b:?}"
    );
}

#[test]
fn figure_scenes_parse_and_build_their_meshes() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    let mut names: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let n = p.file_name().unwrap().to_string_lossy();
            (n.starts_with("fig") || n == "mixed_default.ron") && n.ends_with(".ron")
        })
        .collect();
    names.sort();
    assert!(names.len() >= 7, "{names:?}");
    for path in names {
        let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(scene.lights.len(), 1, "{}: one light", path.display());
        assert!(scene.volumes.len() <= 4, "{}", path.display());
        let meshes = scene.meshes_world().unwrap_or_else(|e| panic!("{e}"));
        assert!(!meshes.is_empty(), "{}: no meshes", path.display());
    }
}
