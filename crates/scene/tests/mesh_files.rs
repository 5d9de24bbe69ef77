//! PLY and glTF meshes: a cube written as ASCII PLY, binary PLY (both endians), glTF with
//! embedded and external buffers and GLB loads as the same triangles as the OBJ cube; glTF
//! node transforms and base colours apply; bad files are errors naming the file and the line,
//! element or JSON field.
use base64::Engine;
use glam::Vec3;
use lightprop_scene::{Material, Scene, SceneError, TriMesh};
use std::path::{Path, PathBuf};

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "lightprop-scene-mesh-files-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A scene in `dir` whose one mesh is `source`, with a white material.
fn scene(dir: &Path, source: &str) -> Scene {
    scene_with_material(dir, source, "(albedo: (1, 1, 1))")
}

fn scene_with_material(dir: &Path, source: &str, material: &str) -> Scene {
    let text = format!(
        "Scene(camera: Perspective(eye: (0, 1, 4), target: (0, 0, 0), fov_y_deg: 40),
            lights: [Directional(direction: (0, -1, 0), irradiance: (1, 1, 1))],
            meshes: [Mesh(source: {source}, material: {material})])"
    );
    Scene::parse(&text, "scene.ron", dir).unwrap()
}

fn parts(dir: &Path, source: &str) -> Result<Vec<(TriMesh, Material)>, String> {
    scene(dir, source).meshes_world().map_err(|e| e.to_string())
}

fn one(dir: &Path, source: &str) -> TriMesh {
    let mut p = parts(dir, source).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(p.len(), 1);
    p.remove(0).0
}

fn assert_message(err: &str, parts: &[&str]) {
    for p in parts {
        assert!(err.contains(p), "`{p}` missing from: {err}");
    }
}

#[path = "support/cube.rs"]
mod cube;
use cube::{CORNERS, QUADS};

fn cube_obj() -> String {
    let mut s = String::new();
    for c in CORNERS {
        s += &format!("v {} {} {}\n", c[0], c[1], c[2]);
    }
    for q in QUADS {
        s += &format!("f {} {} {} {}\n", q[0] + 1, q[1] + 1, q[2] + 1, q[3] + 1);
    }
    s
}

fn ply_header(format: &str, extra: &str) -> String {
    format!(
        "ply\nformat {format} 1.0\ncomment made by lightprop's tests\nelement vertex 8\n\
         property float x\nproperty float y\nproperty float z\n{extra}element face 6\n\
         property list uchar int vertex_indices\nend_header\n"
    )
}

fn cube_ply_ascii() -> String {
    let mut s = ply_header("ascii", "");
    for c in CORNERS {
        s += &format!("{} {} {}\n", c[0], c[1], c[2]);
    }
    for q in QUADS {
        s += &format!("4 {} {} {} {}\n", q[0], q[1], q[2], q[3]);
    }
    s
}

fn cube_ply_binary(big: bool) -> Vec<u8> {
    let format = if big {
        "binary_big_endian"
    } else {
        "binary_little_endian"
    };
    let mut b = ply_header(format, "").into_bytes();
    let f = |v: f32| {
        if big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        }
    };
    let i = |v: u32| {
        if big {
            (v as i32).to_be_bytes()
        } else {
            (v as i32).to_le_bytes()
        }
    };
    for c in CORNERS {
        for v in c {
            b.extend(f(v));
        }
    }
    for q in QUADS {
        b.push(4);
        for v in q {
            b.extend(i(v));
        }
    }
    b
}

/// Triangles as position triples, rotated so the smallest corner comes first (winding
/// kept), sorted: two meshes with the same set of oriented triangles compare equal.
fn triangle_set(m: &TriMesh) -> Vec<[[i32; 3]; 3]> {
    let key = |p: Vec3| (p * 1000.0).round().to_array().map(|v| v as i32);
    let mut out: Vec<[[i32; 3]; 3]> = m
        .indices
        .iter()
        .map(|t| {
            let mut c = t.map(|i| key(m.positions[i as usize]));
            let k = (0..3).min_by_key(|&k| c[k]).unwrap();
            c.rotate_left(k);
            c
        })
        .collect();
    out.sort();
    out
}

#[test]
fn ply_cube_ascii_and_binary_load_as_the_obj_cube() {
    let dir = temp_dir("ply-cube");
    std::fs::write(dir.join("cube.obj"), cube_obj()).unwrap();
    std::fs::write(dir.join("ascii.ply"), cube_ply_ascii()).unwrap();
    std::fs::write(dir.join("le.ply"), cube_ply_binary(false)).unwrap();
    std::fs::write(dir.join("be.ply"), cube_ply_binary(true)).unwrap();
    let obj = one(&dir, "Obj(\"cube.obj\")");
    assert_eq!(obj.indices.len(), 12);
    for file in ["ascii.ply", "le.ply", "be.ply"] {
        let ply = one(&dir, &format!("Ply(\"{file}\")"));
        assert_eq!(triangle_set(&ply), triangle_set(&obj), "{file}");
        assert_eq!(ply.normals.len(), ply.positions.len());
        // Area-weighted corner normals point outward, along the corner's diagonal.
        for (p, n) in ply.positions.iter().zip(&ply.normals) {
            assert!((n.length() - 1.0).abs() < 1e-5 && n.dot(*p) > 0.0, "{file}");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn ply_normals_doubles_and_tristrips_load() {
    let dir = temp_dir("ply-strips");
    // A quad as one triangle strip (0 1 2 3), a restart, and a lone triangle; double
    // coordinates and normals along +z.
    let text = "ply\nformat ascii 1.0\nelement vertex 5\nproperty double x\nproperty double y\n\
                property double z\nproperty float nx\nproperty float ny\nproperty float nz\n\
                element tristrips 1\nproperty list int int vertex_indices\nend_header\n\
                0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n1 1 0 0 0 1\n2 2 0 0 0 1\n\
                8 0 1 2 3 -1 3 1 4\n";
    std::fs::write(dir.join("strip.ply"), text).unwrap();
    let m = one(&dir, "Ply(\"strip.ply\")");
    assert_eq!(m.indices.len(), 3);
    assert!(m.normals.iter().all(|n| *n == Vec3::Z));
    // Every strip triangle faces +z, like the normals.
    for t in &m.indices {
        let [a, b, c] = t.map(|i| m.positions[i as usize]);
        assert!((b - a).cross(c - a).z > 0.0, "{t:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_ply_files_name_the_file_and_the_line_or_element() {
    let dir = temp_dir("ply-bad");
    let ascii = cube_ply_ascii();
    let header_lines = ascii.lines().position(|l| l == "end_header").unwrap() + 1;
    let cases: Vec<(&str, Vec<u8>, Vec<String>)> = vec![
        (
            "range.ply",
            ascii.replace("4 1 2 6 5", "4 1 2 6 8").into_bytes(),
            vec![
                // The sixth face, on the header's lines + 8 vertices + 6.
                format!("range.ply:{}: ", header_lines + 8 + 6),
                "face 5 uses vertex index 8".into(),
                "0..=7 are valid".into(),
            ],
        ),
        (
            // ASCII: the reader refuses a word that is not a number, on its line.
            "word.ply",
            ascii
                .replacen("0.5 0.5 -0.5", "0.5 nan -0.5", 1)
                .into_bytes(),
            vec![
                format!("word.ply:{}: ", header_lines + 3),
                "not a valid PLY file".into(),
                "'0.5 nan -0.5".into(),
                "error at 1:5".into(),
            ],
        ),
        (
            // Binary: a NaN coordinate is read, then refused.
            "nan.ply",
            {
                let mut b = cube_ply_binary(false);
                let at = b.len() - 6 * 17 - 8 * 12 + 2 * 12 + 4;
                b[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
                b
            },
            vec![
                "nan.ply: ".into(),
                "vertex 2 (counting from 0) is (0.5, NaN, -0.5)".into(),
                "finite".into(),
            ],
        ),
        (
            "twocorners.ply",
            ascii.replace("4 0 3 2 1", "2 0 3").into_bytes(),
            vec![
                format!("twocorners.ply:{}: ", header_lines + 9),
                "at least three".into(),
            ],
        ),
        (
            "header.ply",
            ascii
                .replace("property float y", "property flot y")
                .into_bytes(),
            vec!["header.ply:6: ".into(), "not a valid PLY file".into()],
        ),
        (
            "noply.ply",
            b"solid cube\nfacet normal 0 0 1\n".to_vec(),
            vec![
                "noply.ply:1: ".into(),
                "must start with the line `ply`".into(),
            ],
        ),
        (
            "nofaces.ply",
            ascii
                .split("element face")
                .next()
                .map(|h| {
                    let mut s = h.to_owned() + "end_header\n";
                    for c in CORNERS {
                        s += &format!("{} {} {}\n", c[0], c[1], c[2]);
                    }
                    s
                })
                .unwrap()
                .into_bytes(),
            vec!["nofaces.ply: ".into(), "8 vertices and no faces".into()],
        ),
        (
            "truncated.ply",
            {
                let mut b = cube_ply_binary(false);
                b.truncate(b.len() - 10);
                b
            },
            vec!["truncated.ply".into(), "not a valid PLY file".into()],
        ),
        (
            "binrange.ply",
            {
                let mut b = cube_ply_binary(true);
                let n = b.len();
                b[n - 4..].copy_from_slice(&99i32.to_be_bytes());
                b
            },
            vec![
                "binrange.ply: ".into(),
                "face 5 (counting from 0) uses vertex index 99".into(),
            ],
        ),
    ];
    for (file, bytes, want) in cases {
        std::fs::write(dir.join(file), bytes).unwrap();
        let err = parts(&dir, &format!("Ply(\"{file}\")")).unwrap_err();
        let mut want: Vec<&str> = want.iter().map(String::as_str).collect();
        want.push("scene.ron: field `meshes[0].source`: ");
        assert_message(&err, &want);
    }
    let err = parts(&dir, "Ply(\"absent.ply\")").unwrap_err();
    assert_message(&err, &["absent.ply", "cannot read the PLY file"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The cube's buffer for glTF: 8 float positions, then 36 u16 indices.
fn cube_buffer() -> Vec<u8> {
    let mut b = Vec::new();
    for c in CORNERS {
        for v in c {
            b.extend(v.to_le_bytes());
        }
    }
    for q in QUADS {
        for i in [q[0], q[1], q[2], q[0], q[2], q[3]] {
            b.extend((i as u16).to_le_bytes());
        }
    }
    b
}

/// A glTF document with the cube as two primitives (faces 0-2 and 3-5, materials 0 and 1)
/// under a node translated by (0, 1, 0) and scaled by 2, its buffer at `uri` (None: GLB).
fn cube_gltf(uri: Option<&str>, len: usize) -> String {
    let uri = uri.map_or(String::new(), |u| format!(r#""uri": "{u}", "#));
    format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  "scene": 0,
  "scenes": [{{"nodes": [0]}}],
  "nodes": [{{"children": [1], "translation": [0, 1, 0]}}, {{"mesh": 0, "scale": [2, 2, 2]}}],
  "meshes": [{{"primitives": [
    {{"attributes": {{"POSITION": 0}}, "indices": 1, "material": 0}},
    {{"attributes": {{"POSITION": 0}}, "indices": 2, "material": 1}}
  ]}}],
  "materials": [
    {{"pbrMetallicRoughness": {{"baseColorFactor": [0.2, 0.4, 0.6, 0.5]}}, "alphaMode": "BLEND"}},
    {{"pbrMetallicRoughness": {{"baseColorFactor": [1.0, 0.5, 0.25, 0.5]}}}}
  ],
  "buffers": [{{{uri}"byteLength": {len}}}],
  "bufferViews": [
    {{"buffer": 0, "byteOffset": 0, "byteLength": 96}},
    {{"buffer": 0, "byteOffset": 96, "byteLength": 72}}
  ],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 8, "type": "VEC3",
      "min": [-0.5, -0.5, -0.5], "max": [0.5, 0.5, 0.5]}},
    {{"bufferView": 1, "byteOffset": 0, "componentType": 5123, "count": 18, "type": "SCALAR"}},
    {{"bufferView": 1, "byteOffset": 36, "componentType": 5123, "count": 18, "type": "SCALAR"}}
  ]
}}"#
    )
}

fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
    let mut j = json.as_bytes().to_vec();
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let mut b = bin.to_vec();
    while !b.len().is_multiple_of(4) {
        b.push(0);
    }
    let total = 12 + 8 + j.len() + 8 + b.len();
    let mut out = Vec::new();
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((j.len() as u32).to_le_bytes());
    out.extend(0x4E4F_534Au32.to_le_bytes());
    out.extend(j);
    out.extend((b.len() as u32).to_le_bytes());
    out.extend(0x004E_4942u32.to_le_bytes());
    out.extend(b);
    out
}

#[test]
fn gltf_embedded_external_and_glb_load_with_node_transforms_and_base_colours() {
    let dir = temp_dir("gltf-cube");
    let buffer = cube_buffer();
    let b64 = base64::engine::general_purpose::STANDARD.encode(&buffer);
    std::fs::write(
        dir.join("embedded.gltf"),
        cube_gltf(
            Some(&format!("data:application/octet-stream;base64,{b64}")),
            buffer.len(),
        ),
    )
    .unwrap();
    std::fs::create_dir_all(dir.join("bin")).unwrap();
    std::fs::write(dir.join("bin/cube data.bin"), &buffer).unwrap();
    std::fs::write(
        dir.join("external.gltf"),
        cube_gltf(Some("bin/cube%20data.bin"), buffer.len()),
    )
    .unwrap();
    std::fs::write(
        dir.join("cube.glb"),
        glb(&cube_gltf(None, buffer.len()), &buffer),
    )
    .unwrap();
    std::fs::write(dir.join("cube.obj"), cube_obj()).unwrap();
    // The OBJ cube placed as the glTF nodes place theirs: scale 2, then up by 1.
    let obj = scene(
        &dir,
        "Obj(\"cube.obj\"), transform: (translate: (0, 1, 0), scale: (2, 2, 2))",
    )
    .meshes_world()
    .unwrap()
    .remove(0)
    .0;
    for file in ["embedded.gltf", "external.gltf", "cube.glb"] {
        let s = scene_with_material(
            &dir,
            &format!("Gltf(\"{file}\")"),
            "(albedo: (0.5, 1, 1), opacity: 0.8)",
        );
        let p = s.meshes_world().unwrap_or_else(|e| panic!("{file}: {e}"));
        assert_eq!(p.len(), 2, "{file}: one part per primitive");
        // Scene material times the file's: BLEND keeps alpha, OPAQUE is opaque.
        assert!((p[0].1.albedo - Vec3::new(0.1, 0.4, 0.6)).length() < 1e-6);
        assert!((p[0].1.opacity - 0.4).abs() < 1e-6);
        assert!((p[1].1.albedo - Vec3::new(0.5, 0.5, 0.25)).length() < 1e-6);
        assert!((p[1].1.opacity - 0.8).abs() < 1e-6);
        let mut all = p[0].0.clone();
        all.append(p[1].0.clone());
        assert_eq!(triangle_set(&all), triangle_set(&obj), "{file}");
        let b = all.bounds().unwrap();
        assert!(
            (b.min - Vec3::new(-1.0, 0.0, -1.0)).length() < 1e-6,
            "{file}"
        );
        assert!((b.max - Vec3::new(1.0, 2.0, 1.0)).length() < 1e-6, "{file}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_gltf_files_name_the_file_and_the_field() {
    let dir = temp_dir("gltf-bad");
    let buffer = cube_buffer();
    let write = |file: &str, bytes: Vec<u8>| std::fs::write(dir.join(file), bytes).unwrap();
    write(
        "missing.gltf",
        cube_gltf(Some("nowhere.bin"), buffer.len()).into_bytes(),
    );
    write(
        "short.glb",
        glb(&cube_gltf(None, buffer.len()), &buffer[..100]),
    );
    let mut bad_index = buffer.clone();
    let n = bad_index.len();
    bad_index[n - 2..].copy_from_slice(&40u16.to_le_bytes());
    write("index.glb", glb(&cube_gltf(None, buffer.len()), &bad_index));
    write(
        "json.gltf",
        cube_gltf(None, 1)
            .replacen("\"scene\": 0,", "\"scene\": 0,,", 1)
            .into_bytes(),
    );
    write(
        "accessor.gltf",
        cube_gltf(None, buffer.len())
            .replace("\"indices\": 1,", "\"indices\": 7,")
            .into_bytes(),
    );
    write(
        "nomesh.gltf",
        br#"{"asset": {"version": "2.0"}, "nodes": [{"name": "empty"}]}"#.to_vec(),
    );
    let cases: [(&str, &[&str]); 6] = [
        (
            "missing.gltf",
            &[
                "missing.gltf: ",
                "`buffers[0].uri`",
                "nowhere.bin",
                "relative to the glTF file",
            ],
        ),
        (
            "short.glb",
            &[
                "short.glb: ",
                "`buffers[0]` declares byteLength 168",
                "holds 100 bytes",
            ],
        ),
        (
            "index.glb",
            &[
                "index.glb: ",
                "`meshes[0].primitives[1]`",
                "index 17 is 40",
                "8 vertices",
            ],
        ),
        (
            "json.gltf",
            &["json.gltf", "json.gltf:3: ", "not valid glTF JSON"],
        ),
        (
            "accessor.gltf",
            &[
                "accessor.gltf: ",
                "not a valid glTF 2.0 file",
                "meshes[0].primitives[0].indices",
            ],
        ),
        (
            "nomesh.gltf",
            &[
                "nomesh.gltf: ",
                "no triangles",
                "no node of its scene has a mesh",
            ],
        ),
    ];
    for (file, want) in cases {
        let err = parts(&dir, &format!("Gltf(\"{file}\")")).unwrap_err();
        let mut want = want.to_vec();
        want.push("scene.ron: field `meshes[0].source`: ");
        assert_message(&err, &want);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn empty_mesh_file_paths_are_refused_at_parse_time() {
    for source in ["Ply(\"\")", "Gltf(\" \")"] {
        let text = format!(
            "Scene(camera: Perspective(eye: (0, 1, 4), target: (0, 0, 0), fov_y_deg: 40),
                lights: [Directional(direction: (0, -1, 0), irradiance: (1, 1, 1))],
                meshes: [Mesh(source: {source}, material: (albedo: (1, 1, 1)))])"
        );
        let err = Scene::parse(&text, "scene.ron", Path::new(".")).unwrap_err();
        assert!(matches!(err, SceneError::Invalid { .. }), "{err}");
        assert!(err.to_string().contains("meshes[0].source"), "{err}");
    }
}
