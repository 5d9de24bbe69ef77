//! RON pipeline files: the serde model (`Pipeline(...)`, `Node(...)`, `SliceLoop(...)`) and parsing
//! with `file:line:col` positions, kept for errors found after parsing too.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;
use serde::de::DeserializeOwned;

use crate::error::{GraphError, Location};

/// A whole pipeline file: buffer settings and the frame-level node list.
#[derive(Clone, Debug, Deserialize)]
#[serde(rename = "Pipeline", deny_unknown_fields)]
pub struct PipelineSpec<K> {
    /// Human-readable name, shown in reports.
    pub name: String,
    /// Light-buffer resolution and format.
    #[serde(default)]
    pub light_buffer: LightBufferSpec,
    /// Eye-buffer format.
    #[serde(default)]
    pub eye_buffer: EyeBufferSpec,
    /// Frame-level nodes; their order in the file does not matter.
    pub frame: Vec<NodeSpec<K>>,
}

/// One node: a unique name, a pass kind with its parameters, and slot rebindings.
#[derive(Clone, Debug, Deserialize)]
#[serde(rename = "Node", deny_unknown_fields)]
pub struct NodeSpec<K> {
    /// Unique node name (used in errors, timings, `bind` and prunes).
    pub name: String,
    /// The pass kind and its parameters.
    pub pass: K,
    /// Slot name -> resource name, overriding the slot's default resource.
    #[serde(default)]
    pub bind: BTreeMap<String, String>,
}

/// Parameters of the `SliceLoop` pass kind: the per-slice subgraph and its loop-carried resources.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SliceLoopSpec<K> {
    /// How the caller should choose the slice count (the graph runs whatever count it is given).
    #[serde(default)]
    pub spacing: SpacingSpec,
    /// State resource -> next resource, swapped after every slice (ping-pong).
    #[serde(default = "default_carry")]
    pub carry: BTreeMap<String, String>,
    /// Nodes run once per slice; their order in the file does not matter.
    pub per_slice: Vec<NodeSpec<K>>,
}

/// The default loop carry: `{"light_buffer": "light_next"}`.
pub fn default_carry() -> BTreeMap<String, String> {
    BTreeMap::from([("light_buffer".to_owned(), "light_next".to_owned())])
}

/// How slices are spaced; interpreted by the caller that decides the slice count per frame.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
pub enum SpacingSpec {
    /// Slab thickness in voxels of the volume (1.0 = one slice per voxel).
    VoxelSpacing(f32),
    /// A fixed number of slices.
    Count(u32),
    /// Slab thickness in world units.
    Spacing(f32),
}

impl Default for SpacingSpec {
    fn default() -> Self {
        SpacingSpec::VoxelSpacing(1.0)
    }
}

/// Texture formats a pipeline file may name (a subset of `wgpu::TextureFormat`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
pub enum TextureFormatSpec {
    /// 4 x f16, the default for light and eye buffers.
    #[default]
    Rgba16Float,
    /// 4 x f32.
    Rgba32Float,
    /// 4 x u8 normalized.
    Rgba8Unorm,
    /// 4 x u8 normalized, sRGB-encoded.
    Rgba8UnormSrgb,
    /// 4 x u16 normalized.
    Rgba16Unorm,
    /// 2 x f16.
    Rg16Float,
    /// 2 x f32.
    Rg32Float,
    /// 1 x f16.
    R16Float,
    /// 1 x f32.
    R32Float,
    /// 1 x u8 normalized.
    R8Unorm,
}

impl From<TextureFormatSpec> for wgpu::TextureFormat {
    fn from(spec: TextureFormatSpec) -> Self {
        use wgpu::TextureFormat as F;
        match spec {
            TextureFormatSpec::Rgba16Float => F::Rgba16Float,
            TextureFormatSpec::Rgba32Float => F::Rgba32Float,
            TextureFormatSpec::Rgba8Unorm => F::Rgba8Unorm,
            TextureFormatSpec::Rgba8UnormSrgb => F::Rgba8UnormSrgb,
            TextureFormatSpec::Rgba16Unorm => F::Rgba16Unorm,
            TextureFormatSpec::Rg16Float => F::Rg16Float,
            TextureFormatSpec::Rg32Float => F::Rg32Float,
            TextureFormatSpec::R16Float => F::R16Float,
            TextureFormatSpec::R32Float => F::R32Float,
            TextureFormatSpec::R8Unorm => F::R8Unorm,
        }
    }
}

/// Light-buffer base resolution (`scale` of `GraphConfig::light_size`, xor a fixed `size`) and format.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightBufferSpec {
    /// Scale of the caller's light-buffer base size (default 1.0).
    #[serde(default)]
    pub scale: Option<f32>,
    /// Fixed size in texels, instead of `scale`.
    #[serde(default)]
    pub size: Option<(u32, u32)>,
    /// Texel format of light-buffer resources.
    #[serde(default)]
    pub format: TextureFormatSpec,
}

impl LightBufferSpec {
    /// The light-buffer base size for `config_size` (the caller's base), or why the spec is invalid.
    pub fn resolve(&self, config_size: (u32, u32)) -> Result<(u32, u32), String> {
        match (self.scale, self.size) {
            (Some(_), Some(_)) => Err("give either `scale` or `size`, not both".to_owned()),
            (_, Some((w, h))) if w == 0 || h == 0 => {
                Err(format!("size ({w}, {h}) must be at least (1, 1)"))
            }
            (_, Some(size)) => Ok(size),
            (Some(s), None) if !(s.is_finite() && s > 0.0) => Err(format!(
                "scale {s} must be a positive number, e.g. 0.5 or 1.0"
            )),
            (scale, None) => Ok(crate::resource::scale_size(
                config_size,
                scale.unwrap_or(1.0),
            )),
        }
    }
}

/// Eye-buffer format.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EyeBufferSpec {
    /// Texel format of eye-buffer resources.
    #[serde(default)]
    pub format: TextureFormatSpec,
}

/// A pipeline file's name and text, kept so that errors found after parsing can point into it.
#[derive(Clone, Debug)]
pub struct Source {
    /// File name as shown in errors.
    pub file: String,
    /// The whole file.
    pub text: String,
}

impl Source {
    /// A source from a file name (or any label such as `<inline>`) and its text.
    pub fn new(file: impl AsRef<Path>, text: impl Into<String>) -> Self {
        Source {
            file: file.as_ref().display().to_string(),
            text: text.into(),
        }
    }

    /// The file with no position, for errors about the pipeline as a whole.
    pub fn file_location(&self) -> Location {
        Location::in_file(&self.file)
    }

    /// The position of the `nth` (0-based) `name: "<node>"` in the text, or of the first one when
    /// there are fewer; the file alone when there is none (a pipeline built in code).
    pub fn node_location(&self, node: &str, nth: usize) -> Location {
        let found = name_positions(&self.text, node);
        let position = found.get(nth).or(found.first()).copied();
        Location {
            position,
            ..Location::in_file(&self.file)
        }
    }

    /// The position of the first `key:` in the text (e.g. `light_buffer`, `frame`).
    pub fn key_location(&self, key: &str) -> Location {
        let position = self.text.match_indices(key).find_map(|(at, _)| {
            let before_ok = !self.text[..at]
                .chars()
                .next_back()
                .is_some_and(is_ident_char);
            let after_ok = self.text[at + key.len()..].trim_start().starts_with(':');
            (before_ok && after_ok).then(|| line_col(&self.text, at))
        });
        Location {
            position,
            ..Location::in_file(&self.file)
        }
    }
}

fn is_ident_char(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// 1-based line and column (in characters) of byte offset `at`.
fn line_col(text: &str, at: usize) -> (u32, u32) {
    let before = &text[..at];
    let line = 1 + before.matches('\n').count();
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let col = 1 + before[line_start..].chars().count();
    (saturate(line), saturate(col))
}

fn saturate(value: usize) -> u32 {
    u32::try_from(value).unwrap_or(u32::MAX)
}

/// Positions of every `name: "<node>"` (whitespace allowed around the colon).
fn name_positions(text: &str, node: &str) -> Vec<(u32, u32)> {
    let quoted = format!("\"{}\"", node.escape_default());
    text.match_indices(&quoted)
        .filter_map(|(at, _)| {
            let before = text[..at].trim_end().strip_suffix(':')?.trim_end();
            let name_at = before.strip_suffix("name")?.len();
            let clean = !text[..name_at]
                .chars()
                .next_back()
                .is_some_and(is_ident_char);
            clean.then(|| line_col(text, name_at))
        })
        .collect()
}

/// The node whose `name: "..."` is the last one before 1-based `line`:`col`, to say which node a
/// parse error is in (a name written after the error is missed; good enough for messages).
fn node_before(text: &str, line: usize, col: usize) -> Option<String> {
    let line_start: usize = text
        .split_inclusive('\n')
        .take(line.saturating_sub(1))
        .map(str::len)
        .sum();
    let rest = text.get(line_start..).unwrap_or("");
    let at = line_start
        + rest
            .char_indices()
            .nth(col.saturating_sub(1))
            .map_or(rest.len(), |(i, _)| i);
    let before = &text[..at];
    before.rmatch_indices("name").find_map(|(i, _)| {
        if before[..i].chars().next_back().is_some_and(is_ident_char) {
            return None;
        }
        let value = before[i + 4..]
            .trim_start()
            .strip_prefix(':')?
            .trim_start()
            .strip_prefix('"')?;
        let end = value.find('"')?;
        Some(value[..end].to_owned())
    })
}

/// Parses a pipeline file's text; errors carry `file:line:col` and serde's message (unknown pass
/// kind, unknown / missing / ill-typed field).
pub fn parse_pipeline<K: DeserializeOwned>(
    file: impl AsRef<Path>,
    text: &str,
) -> Result<PipelineSpec<K>, GraphError> {
    let options = ron::Options::default().with_default_extension(
        ron::extensions::Extensions::UNWRAP_VARIANT_NEWTYPES
            | ron::extensions::Extensions::IMPLICIT_SOME,
    );
    options.from_str(text).map_err(|error| {
        let (line, col) = (error.span.start.line, error.span.start.col);
        GraphError::Parse {
            location: Location {
                position: Some((saturate(line), saturate(col))),
                ..Location::in_file(&file.as_ref().display().to_string())
            },
            node: node_before(text, line, col).map(String::into_boxed_str),
            message: error.code.to_string().into(),
        }
    })
}

/// Reads and parses a pipeline file; returns the source too, for `compile`'s error positions.
pub fn load_pipeline<K: DeserializeOwned>(
    path: impl AsRef<Path>,
) -> Result<(PipelineSpec<K>, Source), GraphError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|error| GraphError::Io {
        file: path.display().to_string().into(),
        message: error.to_string().into(),
    })?;
    let spec = parse_pipeline(path, &text)?;
    Ok((spec, Source::new(path, text)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_node_names_and_keys() {
        let text =
            "Pipeline(\n  frame: [\n    Node(name: \"a\"),\n    Node( name :\"b\"),\n  ],\n)";
        let source = Source::new("p.ron", text);
        assert_eq!(source.node_location("a", 0).position, Some((3, 10)));
        assert_eq!(source.node_location("b", 0).position, Some((4, 11)));
        assert_eq!(source.node_location("c", 0).position, None);
        assert_eq!(source.key_location("frame").position, Some((2, 3)));
        assert_eq!(node_before(text, 4, 5).as_deref(), Some("a"));
        assert_eq!(node_before(text, 5, 1).as_deref(), Some("b"));
        assert_eq!(node_before(text, 1, 1), None);
    }

    #[test]
    fn light_buffer_scale_xor_size() {
        let both = LightBufferSpec {
            scale: Some(1.0),
            size: Some((4, 4)),
            ..Default::default()
        };
        assert!(both.resolve((8, 8)).is_err());
        let half = LightBufferSpec {
            scale: Some(0.5),
            ..Default::default()
        };
        assert_eq!(half.resolve((9, 8)), Ok((5, 4)));
        let fixed = LightBufferSpec {
            size: Some((3, 2)),
            ..Default::default()
        };
        assert_eq!(fixed.resolve((9, 8)), Ok((3, 2)));
        assert_eq!(LightBufferSpec::default().resolve((9, 8)), Ok((9, 8)));
    }
}
