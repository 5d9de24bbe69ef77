//! glTF 2.0 meshes (`.gltf` with external or embedded `data:` buffers, and `.glb`), read with
//! the `gltf` crate's document model. Buffers are resolved here (the GLB's BIN chunk, base64
//! `data:` URIs, files relative to the glTF file) so that a bad one is named with its index
//! and URI, and so that no image decoder is pulled in: textures are not used.
//!
//! Every mesh of the default scene (else the first scene, else every root node) is placed by
//! its node's world matrix. Each triangle primitive (`TRIANGLES`, `TRIANGLE_STRIP`,
//! `TRIANGLE_FAN`) becomes one part with its material's `baseColorFactor` (rgb as albedo,
//! alpha as opacity for `BLEND`; `OPAQUE` and `MASK` are opaque); points and lines are
//! skipped. Errors name the file and the JSON path (`meshes[0].primitives[1]...`).
use crate::error::SceneError;
use crate::mesh::TriMesh;
use ::gltf::Gltf;
use ::gltf::accessor::{DataType, Dimensions};
use ::gltf::buffer::Source;
use ::gltf::material::AlphaMode;
use ::gltf::mesh::Mode;
use base64::Engine;
use glam::{Mat4, Vec3};
use std::path::Path;

/// One primitive of a glTF file, in the file's world space (node transforms applied).
pub(crate) struct GltfPart {
    pub mesh: TriMesh,
    /// The material's base colour factor, rgb.
    pub base_color: Vec3,
    /// The material's alpha: the factor's alpha for `BLEND`, else 1.
    pub alpha: f32,
}

/// A parsed glTF file with its buffers' bytes.
pub(crate) struct GltfFile {
    pub document: ::gltf::Document,
    pub buffers: Vec<Vec<u8>>,
}

pub(crate) fn error(path: &Path, message: String) -> SceneError {
    SceneError::MeshFile {
        path: path.to_path_buf(),
        line: None,
        message,
    }
}

/// Read and validate a glTF or GLB file and every buffer it names.
pub(crate) fn read_gltf(path: &Path) -> Result<GltfFile, SceneError> {
    let bytes = std::fs::read(path).map_err(|e| {
        error(
            path,
            format!(
                "cannot read the glTF file: {e}; mesh paths are relative to the scene file's folder"
            ),
        )
    })?;
    let gltf = Gltf::from_slice(&bytes).map_err(|e| {
        let message = match e {
            ::gltf::Error::Validation(errors) => errors
                .iter()
                .map(|(p, e)| format!("`{}`: {e}", p.as_str()))
                .collect::<Vec<_>>()
                .join("; "),
            ::gltf::Error::Deserialize(e) => {
                format!("{}:{}: not valid glTF JSON: {e}", path.display(), e.line())
            }
            e => e.to_string(),
        };
        error(path, format!("not a valid glTF 2.0 file: {message}"))
    })?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut buffers = Vec::new();
    for buffer in gltf.document.buffers() {
        let field = format!("buffers[{}]", buffer.index());
        let data = match buffer.source() {
            Source::Bin => gltf.blob.clone().ok_or_else(|| {
                error(
                    path,
                    format!(
                        "`{field}` has no uri, so it is the GLB's BIN chunk, but the file has none"
                    ),
                )
            })?,
            Source::Uri(uri) if uri.starts_with("data:") => {
                let Some((_, b64)) = uri.split_once(";base64,") else {
                    return Err(error(
                        path,
                        format!(
                            "`{field}.uri` is a data URI that is not base64 (`data:...;base64,...`)"
                        ),
                    ));
                };
                base64::engine::general_purpose::STANDARD
                    .decode(b64)
                    .map_err(|e| {
                        error(
                            path,
                            format!("`{field}.uri`: the base64 data does not decode: {e}"),
                        )
                    })?
            }
            Source::Uri(uri) => {
                let file = dir.join(percent_decode(uri));
                std::fs::read(&file).map_err(|e| {
                    error(
                        path,
                        format!(
                            "`{field}.uri` names {}, which cannot be read: {e} (buffer files are \
                             relative to the glTF file)",
                            file.display()
                        ),
                    )
                })?
            }
        };
        if data.len() < buffer.length() {
            return Err(error(
                path,
                format!(
                    "`{field}` declares byteLength {} but its data holds {} bytes",
                    buffer.length(),
                    data.len()
                ),
            ));
        }
        buffers.push(data);
    }
    // Every view must lie inside its buffer, so no accessor reads past the data.
    for view in gltf.document.views() {
        let end = view.offset() + view.length();
        if end > view.buffer().length() {
            return Err(error(
                path,
                format!(
                    "`bufferViews[{}]` ends at byte {end}, past the end of `buffers[{}]` ({} bytes)",
                    view.index(),
                    view.buffer().index(),
                    view.buffer().length()
                ),
            ));
        }
    }
    Ok(GltfFile {
        document: gltf.document,
        buffers,
    })
}

/// The external buffer files a glTF file names (not `data:` URIs, not the GLB's chunk); none
/// when it cannot be read or parsed.
pub(crate) fn buffer_files(path: &Path) -> Vec<std::path::PathBuf> {
    let Some(gltf) = std::fs::read(path)
        .ok()
        .and_then(|b| Gltf::from_slice_without_validation(&b).ok())
    else {
        return Vec::new();
    };
    let dir = path.parent().unwrap_or(Path::new("."));
    gltf.document
        .buffers()
        .filter_map(|b| match b.source() {
            Source::Uri(uri) if !uri.starts_with("data:") => Some(dir.join(percent_decode(uri))),
            _ => None,
        })
        .collect()
}

/// `%20` and friends in a relative URI.
fn percent_decode(uri: &str) -> String {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%'
            && i + 2 < bytes.len()
            && let Some(v) = std::str::from_utf8(&bytes[i + 1..i + 3])
                .ok()
                .and_then(|h| u8::from_str_radix(h, 16).ok())
        {
            out.push(v);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// The nodes to draw with their world matrices: the default scene's (else the first
/// scene's, else every root node's), depth first.
pub(crate) fn world_nodes(document: &::gltf::Document) -> Vec<(::gltf::Node<'_>, Mat4)> {
    let roots: Vec<::gltf::Node<'_>> = match document
        .default_scene()
        .or_else(|| document.scenes().next())
    {
        Some(scene) => scene.nodes().collect(),
        None => {
            let mut is_child = vec![false; document.nodes().len()];
            for n in document.nodes() {
                for c in n.children() {
                    is_child[c.index()] = true;
                }
            }
            document.nodes().filter(|n| !is_child[n.index()]).collect()
        }
    };
    let mut out = Vec::new();
    let mut stack: Vec<(::gltf::Node<'_>, Mat4, usize)> = roots
        .into_iter()
        .rev()
        .map(|n| (n, Mat4::IDENTITY, 0))
        .collect();
    while let Some((node, parent, depth)) = stack.pop() {
        // glTF forbids cycles and the crate validates that; the depth bound is a guard.
        if depth > 256 {
            continue;
        }
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        for c in node.children().collect::<Vec<_>>().into_iter().rev() {
            stack.push((c, world, depth + 1));
        }
        out.push((node, world));
    }
    out
}

/// Load every triangle primitive of a glTF file in its world space.
pub(crate) fn load_gltf(path: &Path) -> Result<Vec<GltfPart>, SceneError> {
    let file = read_gltf(path)?;
    let get = |b: ::gltf::Buffer<'_>| file.buffers.get(b.index()).map(Vec::as_slice);
    let mut parts = Vec::new();
    let mut skipped = Vec::new();
    for (node, world) in world_nodes(&file.document) {
        let Some(mesh) = node.mesh() else { continue };
        for prim in mesh.primitives() {
            let field = format!("meshes[{}].primitives[{}]", mesh.index(), prim.index());
            let bad = |message: String| error(path, format!("`{field}`: {message}"));
            let mode = prim.mode();
            if !matches!(
                mode,
                Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
            ) {
                skipped.push(field);
                continue;
            }
            let Some(pos) = prim.get(&::gltf::Semantic::Positions) else {
                return Err(bad("has no POSITION attribute".into()));
            };
            check_accessor(&pos, DataType::F32, Dimensions::Vec3)
                .map_err(|m| bad(format!("POSITION (`accessors[{}]`) {m}", pos.index())))?;
            let reader = prim.reader(get);
            let positions: Vec<Vec3> = reader
                .read_positions()
                .ok_or_else(|| bad("POSITION cannot be read from its buffer".into()))?
                .map(Vec3::from)
                .collect();
            if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
                return Err(bad(format!(
                    "POSITION {i} is {:?}; every coordinate must be a finite number",
                    positions[i].to_array()
                )));
            }
            let normals: Option<Vec<Vec3>> = match prim.get(&::gltf::Semantic::Normals) {
                None => None,
                Some(acc) => {
                    check_accessor(&acc, DataType::F32, Dimensions::Vec3)
                        .map_err(|m| bad(format!("NORMAL (`accessors[{}]`) {m}", acc.index())))?;
                    let n: Vec<Vec3> = reader
                        .read_normals()
                        .ok_or_else(|| bad("NORMAL cannot be read from its buffer".into()))?
                        .map(|n| {
                            let n = Vec3::from(n);
                            if n.is_finite() {
                                n.normalize_or_zero()
                            } else {
                                Vec3::ZERO
                            }
                        })
                        .collect();
                    (n.len() == positions.len() && n.iter().all(|v| *v != Vec3::ZERO)).then_some(n)
                }
            };
            let order: Vec<u32> = match prim.indices() {
                None => (0..positions.len() as u32).collect(),
                Some(acc) => {
                    if acc.dimensions() != Dimensions::Scalar
                        || !matches!(
                            acc.data_type(),
                            DataType::U8 | DataType::U16 | DataType::U32
                        )
                        || acc.count() == 0
                    {
                        return Err(bad(format!(
                            "indices (`accessors[{}]`) must be at least one unsigned byte, short or int scalar",
                            acc.index()
                        )));
                    }
                    reader
                        .read_indices()
                        .ok_or_else(|| bad("indices cannot be read from their buffer".into()))?
                        .into_u32()
                        .collect()
                }
            };
            if let Some(k) = order.iter().position(|&i| i as usize >= positions.len()) {
                return Err(bad(format!(
                    "index {k} is {}, but POSITION has {} vertices",
                    order[k],
                    positions.len()
                )));
            }
            let mut tri = TriMesh {
                positions,
                normals: Vec::new(),
                indices: Vec::new(),
            };
            let n = order.len();
            match mode {
                Mode::Triangles => {
                    tri.indices = order.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
                }
                Mode::TriangleStrip => {
                    for k in 0..n.saturating_sub(2) {
                        tri.indices.push(if k % 2 == 0 {
                            [order[k], order[k + 1], order[k + 2]]
                        } else {
                            [order[k + 1], order[k], order[k + 2]]
                        });
                    }
                }
                _ => {
                    for k in 1..n.saturating_sub(1) {
                        tri.indices.push([order[0], order[k], order[k + 1]]);
                    }
                }
            }
            if tri.indices.is_empty() {
                return Err(bad(format!("{n} corners make no triangle")));
            }
            match normals {
                Some(n) => tri.normals = n,
                None => tri.area_weighted_normals(),
            }
            tri.reject_all_degenerate().map_err(bad)?;
            let material = prim.material();
            let [r, g, b, a] = material.pbr_metallic_roughness().base_color_factor();
            let alpha = match material.alpha_mode() {
                AlphaMode::Blend => a,
                AlphaMode::Opaque | AlphaMode::Mask => 1.0,
            };
            if alpha <= 0.0 {
                // An invisible primitive: nothing to draw.
                continue;
            }
            parts.push(GltfPart {
                mesh: tri.transformed(world),
                base_color: Vec3::new(r, g, b),
                alpha,
            });
        }
    }
    if parts.is_empty() {
        let why = if skipped.is_empty() {
            "no node of its scene has a mesh".to_owned()
        } else {
            format!(
                "its primitives are points or lines only ({}), and lightprop draws triangles",
                skipped.join(", ")
            )
        };
        return Err(error(
            path,
            format!("the file has no triangles to draw: {why}"),
        ));
    }
    Ok(parts)
}

/// An accessor of `data_type` elements of `dims` with at least one element.
fn check_accessor(
    acc: &::gltf::Accessor<'_>,
    data_type: DataType,
    dims: Dimensions,
) -> Result<(), String> {
    if acc.data_type() != data_type || acc.dimensions() != dims || acc.normalized() {
        return Err(format!(
            "must be {dims:?} of {data_type:?}, found {:?} of {:?}{}",
            acc.dimensions(),
            acc.data_type(),
            if acc.normalized() {
                " (normalized)"
            } else {
                ""
            }
        ));
    }
    if acc.count() == 0 {
        return Err("has count 0".into());
    }
    Ok(())
}
