//! Wavefront OBJ meshes. The text is checked line by line first, so a bad file is reported
//! with the line that is wrong (tobj, which then does the loading, gives no line numbers).
use crate::error::SceneError;
use crate::mesh::TriMesh;
use glam::Vec3;
use std::path::Path;

/// Load an OBJ file as one triangle mesh (all objects and groups together, polygons fanned
/// into triangles, `p` and `l` elements ignored). Normals come from `vn` when every corner
/// has one, else from the area-weighted face normals; zero-area triangles are kept, but a
/// file whose triangles all have zero area is an error.
pub(crate) fn load_obj(path: &Path) -> Result<TriMesh, SceneError> {
    let error = |line: Option<usize>, message: String| SceneError::ObjFile {
        path: path.to_path_buf(),
        line,
        message,
    };
    let text = lightprop_io::read_text_capped(path, lightprop_io::OBJ_CAP, "an OBJ file").map_err(|e| match e {
        lightprop_io::TextError::Io(e) if e.kind() == std::io::ErrorKind::NotFound => error(
            None,
            format!(
                "cannot read the OBJ file: {e}; OBJ paths are relative to the scene file's folder"
            ),
        ),
        lightprop_io::TextError::Io(e) => error(None, format!("cannot read the OBJ file: {e}")),
        lightprop_io::TextError::NotUtf8 { line, .. } => error(Some(line), e.to_string()),
    })?;
    parse_obj(path, &text)
}

/// Parse OBJ text as [`load_obj`] does after reading it; `path` names it in errors (the
/// fuzz targets call this without a file).
pub fn parse_obj(path: &Path, text: &str) -> Result<TriMesh, SceneError> {
    let error = |line: Option<usize>, message: String| SceneError::ObjFile {
        path: path.to_path_buf(),
        line,
        message,
    };
    check(text).map_err(|(line, message)| error(Some(line), message))?;
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let (models, _materials) = tobj::load_obj_buf(&mut text.as_bytes(), &options, |_| {
        Err(tobj::LoadError::OpenFileFailed)
    })
    .map_err(|e| error(None, format!("cannot load the OBJ: {e}")))?;

    let mut out = TriMesh::default();
    for model in models {
        let mesh = model.mesh;
        let base = out.positions.len() as u32;
        out.positions.extend(
            mesh.positions
                .chunks_exact(3)
                .map(|p| Vec3::new(p[0], p[1], p[2])),
        );
        let first_tri = out.indices.len();
        out.indices.extend(
            mesh.indices
                .chunks_exact(3)
                .map(|t| [base + t[0], base + t[1], base + t[2]]),
        );
        let given: Vec<Vec3> = mesh
            .normals
            .chunks_exact(3)
            .map(|n| Vec3::new(n[0], n[1], n[2]).normalize_or_zero())
            .collect();
        out.normals.resize(out.positions.len(), Vec3::ZERO);
        let own = &mut out.normals[base as usize..];
        if given.len() == own.len() && given.iter().all(|n| *n != Vec3::ZERO) {
            own.copy_from_slice(&given);
        } else {
            for tri in &out.indices[first_tri..] {
                let [a, b, c] = tri.map(|i| out.positions[i as usize]);
                let n = (b - a).cross(c - a);
                for &i in tri {
                    out.normals[i as usize] += n;
                }
            }
            // A corner touched only by zero-area triangles has no direction of its own.
            for n in &mut out.normals[base as usize..] {
                *n = n.try_normalize().unwrap_or(Vec3::Y);
            }
        }
    }
    let degenerate = out
        .indices
        .iter()
        .filter(|t| {
            let [a, b, c] = t.map(|i| out.positions[i as usize]);
            (b - a).cross(c - a) == Vec3::ZERO
        })
        .count();
    if degenerate == out.indices.len() {
        return Err(error(
            None,
            format!(
                "all {degenerate} triangles have zero area (their corners are collinear or \
                 coincide); the mesh would be invisible"
            ),
        ));
    }
    Ok(out)
}

/// Element counts of one kind (`v`, `vt` or `vn`) for index checks.
#[derive(Default)]
struct Counts {
    v: usize,
    vt: usize,
    vn: usize,
}

/// Check an OBJ text: every `v`/`vn` has three finite numbers and every `vt` at least one
/// number, every `f` has at least three corners whose indices name existing elements, and
/// there is at least one `f`. Errors are (1-based line, message).
fn check(text: &str) -> Result<(), (usize, String)> {
    let mut total = Counts::default();
    for (i, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        let line_no = i + 1;
        match words.next() {
            Some("v") => {
                total.v += 1;
                let p = numbers(words, 3, "`v`").map_err(|m| (line_no, m))?;
                if !p.iter().all(|x| x.is_finite()) {
                    return Err((
                        line_no,
                        format!(
                            "vertex {} is ({}, {}, {}); every coordinate must be a finite number",
                            total.v, p[0], p[1], p[2]
                        ),
                    ));
                }
            }
            Some("vn") => {
                total.vn += 1;
                let n = numbers(words, 3, "`vn`").map_err(|m| (line_no, m))?;
                if !n.iter().all(|x| x.is_finite()) {
                    return Err((
                        line_no,
                        format!(
                            "normal {} is ({}, {}, {}); every component must be a finite number",
                            total.vn, n[0], n[1], n[2]
                        ),
                    ));
                }
            }
            Some("vt") => {
                total.vt += 1;
                numbers(words, 1, "`vt`").map_err(|m| (line_no, m))?;
            }
            _ => {}
        }
    }
    let mut seen = Counts::default();
    let mut faces = 0usize;
    for (i, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        let line_no = i + 1;
        match words.next() {
            Some("v") => seen.v += 1,
            Some("vt") => seen.vt += 1,
            Some("vn") => seen.vn += 1,
            Some("f") => {
                faces += 1;
                let corners: Vec<&str> = words.collect();
                if corners.len() < 3 {
                    return Err((
                        line_no,
                        format!(
                            "a face needs at least three corners (`f 1 2 3`), found {}",
                            corners.len()
                        ),
                    ));
                }
                for corner in corners {
                    check_corner(corner, &seen, &total).map_err(|m| (line_no, m))?;
                }
            }
            _ => {}
        }
    }
    if faces == 0 {
        let last = text.lines().count().max(1);
        return Err((
            last,
            format!(
                "the file ends with {} vertices and no faces; a mesh needs at least one `f` line",
                total.v
            ),
        ));
    }
    Ok(())
}

/// The first `count` numbers after a keyword.
fn numbers<'a>(
    mut words: impl Iterator<Item = &'a str>,
    count: usize,
    what: &str,
) -> Result<Vec<f32>, String> {
    (0..count)
        .map(|k| {
            let word = words
                .next()
                .ok_or_else(|| format!("{what} needs {count} numbers, found {k}"))?;
            word.parse::<f32>()
                .map_err(|_| format!("{what}: `{word}` is not a number"))
        })
        .collect()
}

/// Check one face corner `v`, `v/vt`, `v//vn` or `v/vt/vn`. Positive indices count from 1
/// over the whole file; negative ones count back from the last element defined so far.
fn check_corner(corner: &str, seen: &Counts, total: &Counts) -> Result<(), String> {
    let parts: Vec<&str> = corner.split('/').collect();
    if parts.len() > 3 || parts[0].is_empty() {
        return Err(format!(
            "face corner `{corner}` is not of the form v, v/vt, v//vn or v/vt/vn"
        ));
    }
    let kinds = [
        ("vertex", "v", seen.v, total.v),
        ("texture coordinate", "vt", seen.vt, total.vt),
        ("normal", "vn", seen.vn, total.vn),
    ];
    for (part, (name, keyword, so_far, in_file)) in parts.iter().zip(kinds) {
        if part.is_empty() {
            continue;
        }
        let index: i64 = part
            .parse()
            .map_err(|_| format!("face corner `{corner}`: `{part}` is not an integer index"))?;
        let ok = match index {
            0 => false,
            i if i > 0 => i as usize <= in_file,
            i => i.unsigned_abs() as usize <= so_far,
        };
        if !ok {
            let range = if index < 0 {
                format!(
                    "{so_far} {keyword} lines come before this face, so -1..=-{so_far} are valid"
                )
            } else {
                format!("the file has {in_file} {keyword} lines, so 1..={in_file} are valid")
            };
            return Err(format!(
                "face corner `{corner}` uses {name} index {index}, which is out of range: {range} \
                 (indices start at 1)"
            ));
        }
    }
    Ok(())
}
