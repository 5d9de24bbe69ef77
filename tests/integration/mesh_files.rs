//! PLY and glTF meshes render as the same OBJ mesh does: a cube in a fog slab over a floor,
//! written as OBJ, binary PLY and glTF (external buffer), under the shadowed mixed pipeline.
use crate::harness::{gpu, gpu_lock, pipeline, render};
use lightprop::scene::Scene;

#[path = "../../crates/scene/tests/support/cube.rs"]
mod cube;
use cube::{CORNERS, QUADS};

fn write_cubes(dir: &std::path::Path) {
    let mut obj = String::new();
    for c in CORNERS {
        obj += &format!("v {} {} {}\n", c[0], c[1], c[2]);
    }
    for q in QUADS {
        obj += &format!("f {} {} {} {}\n", q[0] + 1, q[1] + 1, q[2] + 1, q[3] + 1);
    }
    std::fs::write(dir.join("cube.obj"), obj).unwrap();

    let mut ply = b"ply\nformat binary_little_endian 1.0\nelement vertex 8\nproperty float x\n\
                    property float y\nproperty float z\nelement face 6\n\
                    property list uchar uint vertex_indices\nend_header\n"
        .to_vec();
    for c in CORNERS {
        for v in c {
            ply.extend(v.to_le_bytes());
        }
    }
    for q in QUADS {
        ply.push(4);
        for i in q {
            ply.extend(i.to_le_bytes());
        }
    }
    std::fs::write(dir.join("cube.ply"), ply).unwrap();

    let mut bin = Vec::new();
    for c in CORNERS {
        for v in c {
            bin.extend(v.to_le_bytes());
        }
    }
    for q in QUADS {
        for i in [q[0], q[1], q[2], q[0], q[2], q[3]] {
            bin.extend(i.to_le_bytes());
        }
    }
    std::fs::write(dir.join("cube.bin"), &bin).unwrap();
    let gltf = format!(
        r#"{{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": [0]}}],
  "nodes": [{{"mesh": 0}}],
  "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}, "indices": 1}}]}}],
  "buffers": [{{"uri": "cube.bin", "byteLength": {}}}],
  "bufferViews": [{{"buffer": 0, "byteLength": 96}}, {{"buffer": 0, "byteOffset": 96, "byteLength": 144}}],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 8, "type": "VEC3", "min": [-0.5, -0.5, -0.5], "max": [0.5, 0.5, 0.5]}},
    {{"bufferView": 1, "componentType": 5125, "count": 36, "type": "SCALAR"}}]}}"#,
        bin.len()
    );
    std::fs::write(dir.join("cube.gltf"), gltf).unwrap();
}

fn cube_scene(dir: &std::path::Path, source: &str) -> Scene {
    let text = format!(
        "Scene(
            camera: Perspective(eye: (1.6, 1.4, 3.0), target: (0, 0.3, 0), fov_y_deg: 40),
            lights: [Directional(direction: (0.4, -1.0, -0.3), irradiance: (4, 4, 4))],
            volumes: [Volume(
                bounds: (min: (-1.5, -0.5, -1.5), max: (1.5, 1.0, 1.5)),
                data: Procedural((kind: Homogeneous, resolution: (8, 8, 8))),
                transfer: (extinction: [(0.0, 0.3), (1.0, 0.3)], albedo: [(0.0, (0.9, 0.9, 0.9))], density_scale: 1.0),
            )],
            meshes: [
                Mesh(source: Plane(size: (4, 4)), transform: (translate: (0, -0.5, 0)), material: (albedo: (0.7, 0.7, 0.7))),
                Mesh(source: {source}, transform: (translate: (0, 0.2, 0), rotate_deg: (0, 25, 0)), material: (albedo: (0.8, 0.5, 0.3))),
            ],
            ambient: (0.05, 0.05, 0.05),
            background: (0.2, 0.3, 0.4),
        )"
    );
    Scene::parse(&text, "cube.ron", dir).unwrap_or_else(|e| panic!("{e}"))
}

/// Measured on lavapipe at 96x96: the PLY cube's image is the OBJ cube's bit for bit (max
/// |difference| 0), the glTF cube's differs by at most 5.5e-5 (float rounding: the same
/// triangles come in another vertex order); the bound is 1e-4.
#[test]
fn ply_and_gltf_cubes_render_as_the_obj_cube() {
    let Some(gpu) = gpu() else { return };
    let _g = gpu_lock();
    let dir = std::env::temp_dir().join(format!("lightprop-mesh-files-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    write_cubes(&dir);
    let p = pipeline("mixed_hard.ron", "Count(48)");
    let image = |source: &str| render(gpu, cube_scene(&dir, source), &p, (96, 96)).1.hdr;
    let max_diff = |a: &lightprop::metrics::HdrImage, b: &lightprop::metrics::HdrImage| {
        a.data
            .iter()
            .zip(&b.data)
            .flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).abs()))
            .fold(0.0f32, f32::max)
    };
    let obj = image("Obj(\"cube.obj\")");
    // The cube is in the picture: without it (a speck of a plane instead) pixels change a lot.
    let without = image("Plane(size: (0.001, 0.001))");
    assert!(
        max_diff(&obj, &without) > 0.05,
        "{}",
        max_diff(&obj, &without)
    );
    for source in ["Ply(\"cube.ply\")", "Gltf(\"cube.gltf\")"] {
        let other = image(source);
        let max = max_diff(&obj, &other);
        eprintln!("{source}: max |difference| to the OBJ cube {max:e}");
        assert!(max < 1e-4, "{source}: max |difference| {max}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A scene that takes its camera and its three lights (directional, point, spot) from a glTF
/// file renders a floor lit by them: a sweep per light, a finite image, far brighter than
/// with the scene's own dim light alone.
#[test]
fn a_gltf_camera_and_lights_render_a_lit_floor() {
    let Some(g) = crate::harness::gpu() else {
        return;
    };
    let _lock = crate::harness::gpu_lock();
    let dir = crate::harness::root().join("tests/data/gltf");
    let scene = |lights: bool| {
        lightprop::scene::Scene::parse(
            &format!(
                "Scene(gltf: (path: \"camera_lights.gltf\", lights: {lights}),
                       lights: [Directional(direction: (0, -1, 0), irradiance: (0.2, 0.2, 0.2))],
                       meshes: [Mesh(source: Plane(size: (6.0, 6.0)), material: (albedo: (0.8, 0.8, 0.8)))])"
            ),
            "<gltf scene>",
            &dir,
        )
        .unwrap_or_else(|e| panic!("{e}"))
    };
    let p = crate::harness::pipeline("mixed_hard.ron", "VoxelSpacing(1.0)");
    let (_, lit) = crate::harness::render(g, scene(true), &p, (48, 40));
    let (_, dim) = crate::harness::render(g, scene(false), &p, (48, 40));
    // The scene's own light and the file's sun both shine straight down: they share a sweep.
    assert_eq!(
        lit.lights.len(),
        3,
        "one sweep per light, the two suns as one"
    );
    assert_eq!(lit.lights[0].members, vec![0, 1]);
    assert!(lit.hdr.data.iter().flatten().all(|v| v.is_finite()));
    let mean = |o: &lightprop::RenderOutput| o.hdr.mean()[1];
    assert!(
        mean(&lit) > 2.0 * mean(&dim),
        "{} vs {}",
        mean(&lit),
        mean(&dim)
    );
}
