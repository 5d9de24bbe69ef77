//! Stanford PLY meshes, ASCII and binary (either endian), as pbrt-v4 and 3D scanners write
//! them, read with `ply-rs-bw` (the maintained fork of ply-rs; it reports header lines).
//!
//! What is used: the `vertex` element's `x`, `y`, `z` (any numeric type) and, when all three
//! are there, `nx`, `ny`, `nz`; the `face` element's `vertex_indices` (or `vertex_index`) lists
//! of three or more corners, fanned into triangles; the `tristrips` element's lists, `-1`
//! restarting a strip. Other elements and properties (colours, uv, materials) are ignored.
//! Errors name the file and, for ASCII files, the line; for binary ones the element's index.
use crate::error::SceneError;
use crate::mesh::TriMesh;
use glam::Vec3;
use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{
    DefaultElement, Encoding, Header, Property, PropertyAccess, PropertyAccessResult,
};
use std::path::Path;

/// Load a PLY file as one triangle mesh. Normals come from `nx ny nz` when every vertex has a
/// non-zero one, else from the area-weighted face normals.
pub(crate) fn load_ply(path: &Path) -> Result<TriMesh, SceneError> {
    let error = |line: Option<usize>, message: String| SceneError::MeshFile {
        path: path.to_path_buf(),
        line,
        message,
    };
    let bytes = std::fs::read(path).map_err(|e| {
        error(
            None,
            format!(
                "cannot read the PLY file: {e}; mesh paths are relative to the scene file's folder"
            ),
        )
    })?;
    if !bytes.starts_with(b"ply") {
        return Err(error(
            Some(1),
            "not a PLY file: it must start with the line `ply`".into(),
        ));
    }
    let located = |e: ply_rs_bw::parser::ParseError| {
        let text = e.to_string();
        let message = match e.line() {
            Some(l) => text
                .strip_prefix(&format!("Line {l}: "))
                .unwrap_or(&text)
                .to_owned(),
            None => text,
        };
        // The reader's messages span lines (`String: '...'\n\tError: ...`), and nested readers
        // repeat the line: one line here, the outermost statement and the innermost cause.
        let message = message.split_whitespace().collect::<Vec<_>>().join(" ");
        let parts: Vec<&str> = message.split(" Error: ").collect();
        let message = match parts.as_slice() {
            [first, .., last] => format!("{first}; {last}"),
            _ => message.clone(),
        };
        error(e.line(), format!("not a valid PLY file: {message}"))
    };
    // Elements are read in the header's order into compact types (a vertex is six numbers, a
    // face its index list), not into a map per element: a scan's millions of vertices cost
    // what their numbers do.
    let mut reader = Reader::new(std::io::BufReader::new(bytes.as_slice()));
    let header: Header = Parser::<DefaultElement>::new()
        .read_header(&mut reader)
        .map_err(located)?;
    let mut vertices: Vec<Vertex> = Vec::new();
    let mut faces_in: Vec<Corners> = Vec::new();
    let mut strips_in: Vec<Corners> = Vec::new();
    for (name, def) in &header.elements {
        match name.as_str() {
            "vertex" => {
                vertices = Parser::<Vertex>::new()
                    .read_payload_for_element(&mut reader, def, &header)
                    .map_err(located)?;
            }
            "face" | "tristrips" => {
                let list = Parser::<Corners>::new()
                    .read_payload_for_element(&mut reader, def, &header)
                    .map_err(located)?;
                if name == "face" {
                    faces_in = list;
                } else {
                    strips_in = list;
                }
            }
            _ => {
                Parser::<Skip>::new()
                    .read_payload_for_element(&mut reader, def, &header)
                    .map_err(located)?;
            }
        }
    }
    let ply = Parsed { header };
    let ascii = ply.header.encoding == Encoding::Ascii;
    // In an ASCII file, instance i of an element is on the line after the header and after
    // every instance of the elements before it.
    let header_lines = bytes
        .split(|b| *b == b'\n')
        .position(|l| l.trim_ascii() == b"end_header")
        .map_or(0, |i| i + 1);
    let line_of = |element: &str, i: usize| -> Option<usize> {
        if !ascii {
            return None;
        }
        let before: usize = ply
            .header
            .elements
            .iter()
            .take_while(|(name, _)| name.as_str() != element)
            .map(|(_, e)| e.count)
            .sum();
        Some(header_lines + before + i + 1)
    };
    let at = |element: &str, i: usize| -> String {
        if ascii {
            format!("{element} {i}")
        } else {
            format!("{element} {i} (counting from 0)")
        }
    };

    let Some(vertex_def) = ply.header.elements.get("vertex") else {
        return Err(error(
            None,
            "the header declares no `vertex` element; a mesh needs `element vertex N` with \
             `property float x`, `y` and `z`"
                .into(),
        ));
    };
    for axis in ["x", "y", "z"] {
        if !vertex_def.properties.contains_key(axis) {
            return Err(error(
                None,
                format!(
                    "the `vertex` element has no `{axis}` property; a mesh needs `property float x`, `y` and `z`"
                ),
            ));
        }
    }
    let has_normals = ["nx", "ny", "nz"]
        .iter()
        .all(|n| vertex_def.properties.contains_key(*n));
    let mut mesh = TriMesh::default();
    let mut normals = Vec::new();
    for (i, v) in vertices.iter().enumerate() {
        let [x, y, z] = v.p;
        let p = Vec3::new(x as f32, y as f32, z as f32);
        if !p.is_finite() {
            return Err(error(
                line_of("vertex", i),
                format!(
                    "{} is ({x}, {y}, {z}); every coordinate must be a finite number",
                    at("vertex", i)
                ),
            ));
        }
        mesh.positions.push(p);
        if has_normals {
            let n = Vec3::new(v.n[0] as f32, v.n[1] as f32, v.n[2] as f32);
            normals.push(if n.is_finite() {
                n.normalize_or_zero()
            } else {
                Vec3::ZERO
            });
        }
    }
    let count = mesh.positions.len();
    let corner = |element: &str, i: usize, index: i64| -> Result<u32, SceneError> {
        if index < 0 || index as usize >= count {
            return Err(error(
                line_of(element, i),
                format!(
                    "{} uses vertex index {index}, which is out of range: the file has {count} \
                     vertices, so 0..={} are valid (indices start at 0)",
                    at(element, i),
                    count.saturating_sub(1) as i64
                ),
            ));
        }
        Ok(index as u32)
    };
    let has_list = |element: &str| -> bool {
        ply.header
            .elements
            .get(element)
            .is_some_and(|def| LIST_NAMES.iter().any(|k| def.properties.contains_key(*k)))
    };
    let mut faces = 0usize;
    if has_list("face") {
        for (i, f) in faces_in.iter().enumerate() {
            let list = &f.0;
            if list.len() < 3 {
                return Err(error(
                    line_of("face", i),
                    format!(
                        "{} has {} corners; a face needs at least three",
                        at("face", i),
                        list.len()
                    ),
                ));
            }
            let idx = list
                .iter()
                .map(|&k| corner("face", i, k))
                .collect::<Result<Vec<u32>, _>>()?;
            for k in 1..idx.len() - 1 {
                mesh.indices.push([idx[0], idx[k], idx[k + 1]]);
            }
            faces += 1;
        }
    } else if ply.header.elements.contains_key("face") {
        return Err(error(
            None,
            "the `face` element has no `vertex_indices` list; declare \
             `property list uchar int vertex_indices`"
                .into(),
        ));
    }
    if has_list("tristrips") {
        for (i, s) in strips_in.iter().enumerate() {
            for strip in s.0.split(|k| *k == -1) {
                let idx = strip
                    .iter()
                    .map(|&k| corner("tristrips", i, k))
                    .collect::<Result<Vec<u32>, _>>()?;
                for k in 0..idx.len().saturating_sub(2) {
                    // Every other triangle of a strip runs the other way round.
                    let t = if k % 2 == 0 {
                        [idx[k], idx[k + 1], idx[k + 2]]
                    } else {
                        [idx[k + 1], idx[k], idx[k + 2]]
                    };
                    mesh.indices.push(t);
                    faces += 1;
                }
            }
        }
    }
    if faces == 0 {
        return Err(error(
            None,
            format!(
                "the file has {count} vertices and no faces; a mesh needs an `element face N` \
                 with a `vertex_indices` list (or `tristrips`)"
            ),
        ));
    }
    if has_normals && normals.iter().all(|n| *n != Vec3::ZERO) {
        mesh.normals = normals;
    } else {
        mesh.area_weighted_normals();
    }
    mesh.reject_all_degenerate()
        .map_err(|message| error(None, message))?;
    Ok(mesh)
}

/// The list properties that hold a face's or strip's corners.
const LIST_NAMES: [&str; 2] = ["vertex_indices", "vertex_index"];

/// What the reader parsed that the checks need after the payload: the header.
struct Parsed {
    header: Header,
}

/// A vertex: position and normal (zero where the file has none).
struct Vertex {
    p: [f64; 3],
    n: [f64; 3],
}

impl PropertyAccess for Vertex {
    fn new() -> Self {
        Vertex {
            p: [0.0; 3],
            n: [0.0; 3],
        }
    }

    fn set_property(&mut self, name: &str, property: Property) -> PropertyAccessResult {
        let slot = match name {
            "x" => &mut self.p[0],
            "y" => &mut self.p[1],
            "z" => &mut self.p[2],
            "nx" => &mut self.n[0],
            "ny" => &mut self.n[1],
            "nz" => &mut self.n[2],
            _ => return PropertyAccessResult::Ignored,
        };
        match scalar(&property) {
            Some(v) => {
                *slot = v;
                PropertyAccessResult::Set
            }
            None => PropertyAccessResult::UnsupportedType,
        }
    }
}

/// A face's or a strip's corner indices.
struct Corners(Vec<i64>);

impl PropertyAccess for Corners {
    fn new() -> Self {
        Corners(Vec::new())
    }

    fn set_property(&mut self, name: &str, property: Property) -> PropertyAccessResult {
        if !LIST_NAMES.contains(&name) {
            return PropertyAccessResult::Ignored;
        }
        match list(&property) {
            Some(v) => {
                self.0 = v;
                PropertyAccessResult::Set
            }
            None => PropertyAccessResult::UnsupportedType,
        }
    }
}

/// An element lightprop does not use: read past, nothing kept.
struct Skip;

impl PropertyAccess for Skip {
    fn new() -> Self {
        Skip
    }
}

fn scalar(p: &Property) -> Option<f64> {
    Some(match *p {
        Property::Char(v) => v.into(),
        Property::UChar(v) => v.into(),
        Property::Short(v) => v.into(),
        Property::UShort(v) => v.into(),
        Property::Int(v) => v.into(),
        Property::UInt(v) => v.into(),
        Property::Float(v) => v.into(),
        Property::Double(v) => v,
        _ => return None,
    })
}

fn list(p: &Property) -> Option<Vec<i64>> {
    Some(match p {
        Property::ListChar(v) => v.iter().map(|&x| x.into()).collect(),
        Property::ListUChar(v) => v.iter().map(|&x| x.into()).collect(),
        Property::ListShort(v) => v.iter().map(|&x| x.into()).collect(),
        Property::ListUShort(v) => v.iter().map(|&x| x.into()).collect(),
        Property::ListInt(v) => v.iter().map(|&x| x.into()).collect(),
        Property::ListUInt(v) => v.iter().map(|&x| x.into()).collect(),
        _ => return None,
    })
}
