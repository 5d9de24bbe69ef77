//! RON pipeline files: the serde model (`Pipeline(...)`, `Node(...)`, `SliceLoop(...)`,
//! `LightLoop(...)`) and parsing
//! with `file:line:col` positions, kept for errors found after parsing too.

use lightprop_ron_span::Keyed;
use std::collections::BTreeMap;
use std::path::Path;

use ron::value::RawValue;
use serde::Deserialize;
use serde::de::DeserializeOwned;

use crate::error::{GraphError, Location};

/// A whole pipeline file: named buffer classes and the frame-level node list.
#[derive(Clone, Debug)]
pub struct PipelineSpec {
    /// Human-readable name, shown in reports.
    pub name: String,
    /// Buffer classes by name (`"light"`, `"eye"`, ...): the sizes and formats that passes
    /// declaring `SizeRule::Buffer` or asking `BuildContext::format` share. The graph gives no
    /// meaning to the names; the passes do.
    pub buffers: BTreeMap<String, BufferSpec>,
    /// Frame-level nodes; their order in the file does not matter.
    pub frame: Vec<NodeSpec>,
}

/// One node: a unique name, a pass call with its parameters, and slot rebindings.
#[derive(Clone, Debug)]
pub struct NodeSpec {
    /// Unique node name (used in errors, timings, `bind` and prunes).
    pub name: String,
    /// The pass (or the slice loop) and its parameters.
    pub pass: PassBody,
    /// Slot name -> resource name, overriding the slot's default resource.
    pub bind: BTreeMap<String, String>,
}

/// What a node runs: a registered pass, or the graph's own slice loop.
#[derive(Clone, Debug)]
pub enum PassBody {
    /// `Kind(params)`: resolved through the pass registry when the graph is compiled.
    Call(PassCall),
    /// `SliceLoop(carry: {...}, per_slice: [...])`.
    Loop(SliceLoopSpec),
    /// `LightLoop(per_light: [...])`.
    Lights(LightLoopSpec),
}

impl PassBody {
    /// The pass kind as written (`"EyeComposite"`, `"SliceLoop"`).
    pub fn kind(&self) -> &str {
        match self {
            PassBody::Call(call) => &call.kind,
            PassBody::Loop(_) => SLICE_LOOP,
            PassBody::Lights(_) => LIGHT_LOOP,
        }
    }
}

/// The name of the graph's built-in loop kind.
pub const SLICE_LOOP: &str = "SliceLoop";

/// The name of the graph's built-in loop over light sweeps.
pub const LIGHT_LOOP: &str = "LightLoop";

/// A pass kind and the text of its parameters, kept unparsed until the registry knows the
/// parameter type; positions point into the pipeline file.
#[derive(Clone, Debug)]
pub struct PassCall {
    /// The pass kind, e.g. `EyeComposite`.
    pub kind: String,
    /// 1-based line and column of the kind in the file.
    pub kind_position: (u32, u32),
    /// The parameters as written, `(in_slab: false)`; `()` when the call has none.
    pub params: String,
    /// 1-based line and column where `params` starts in the file.
    pub params_position: (u32, u32),
}

impl PassCall {
    /// Parses the parameters as `P`; errors point into the pipeline file.
    pub fn parse_params<P: DeserializeOwned>(&self, file: &str) -> Result<P, GraphError> {
        ron_options()
            .from_str::<P>(&self.params)
            .map_err(|error| GraphError::Parse {
                location: Location {
                    position: Some(shift(
                        self.params_position,
                        (
                            saturate(error.span.start.line),
                            saturate(error.span.start.col),
                        ),
                    )),
                    ..Location::in_file(file)
                },
                node: None,
                message: format!("{} (parameters of {})", error.code, self.kind).into(),
            })
    }
}

/// The position `inner` (1-based, relative to text starting at `base`) in the whole file.
fn shift(base: (u32, u32), inner: (u32, u32)) -> (u32, u32) {
    if inner.0 <= 1 {
        (base.0, base.1 + inner.1.saturating_sub(1))
    } else {
        (base.0 + inner.0 - 1, inner.1)
    }
}

/// Parameters of the built-in `SliceLoop`: the per-slice subgraph and its loop-carried
/// resources. How many slices run each frame is frame data (`SliceCount`), produced by a node.
#[derive(Clone, Debug)]
pub struct SliceLoopSpec {
    /// State resource -> next resource, swapped after every slice (ping-pong).
    pub carry: BTreeMap<String, String>,
    /// Nodes run once per slice; their order in the file does not matter.
    pub per_slice: Vec<NodeSpec>,
}

/// Parameters of the built-in `LightLoop`: the nodes run once per light sweep (frame nodes and
/// the `SliceLoop`). What the loop iterates is frame data (`Sweeps`), supplied by the caller;
/// a node inside that accumulates into a resource read after the loop sums the sweeps.
#[derive(Clone, Debug)]
pub struct LightLoopSpec {
    /// Nodes run once per sweep; their order in the file does not matter.
    pub per_light: Vec<NodeSpec>,
}

/// Texture formats a pipeline file may name (a subset of `wgpu::TextureFormat`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
pub enum TextureFormatSpec {
    /// 4 x f16.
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

/// A buffer class: its size (`scale` of the image size, or of class `of`'s size, xor a fixed
/// `size`) and texel format.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BufferSpec {
    /// Scale of the image size, or of class `of` (default 1.0).
    #[serde(default)]
    pub scale: Option<f32>,
    /// The class `scale` is relative to, e.g. `of: "light"` for a fraction of the light
    /// buffer; default: the image.
    #[serde(default)]
    pub of: Option<String>,
    /// Fixed size in texels, instead of `scale`.
    #[serde(default)]
    pub size: Option<(u32, u32)>,
    /// Texel format; passes using the class give the default.
    #[serde(default)]
    pub format: Option<TextureFormatSpec>,
}

impl BufferSpec {
    /// The class's size for base size `image` (the image's, or class `of`'s), or why the
    /// spec is invalid.
    pub fn resolve(&self, image: (u32, u32)) -> Result<(u32, u32), String> {
        match (self.scale, self.size) {
            (Some(_), Some(_)) => Err("give either `scale` or `size`, not both".to_owned()),
            (_, Some(_)) if self.of.is_some() => {
                Err("`of` scales a class's size: give `scale` with it, not `size`".to_owned())
            }
            (_, Some((w, h))) if w == 0 || h == 0 => {
                Err(format!("size ({w}, {h}) must be at least (1, 1)"))
            }
            (_, Some(size)) => Ok(size),
            (Some(s), None) if !(s.is_finite() && s > 0.0) => Err(format!(
                "scale {s} must be a positive number, e.g. 0.5 or 1.0"
            )),
            (scale, None) => Ok(crate::resource::scale_size(image, scale.unwrap_or(1.0))),
        }
    }
}

/// A pipeline file's name and text, kept so that errors found after parsing can point into it,
/// and the fields of its text as the span-keeping reader ([`lightprop_ron_span`]) found them.
#[derive(Clone, Debug)]
pub struct Source {
    /// File name as shown in errors.
    pub file: String,
    /// The whole file.
    pub text: String,
    /// Every `key: value` field of the text, in text order (as far as it reads).
    keyed: Vec<Keyed>,
}

impl Source {
    /// A source from a file name (or any label such as `<inline>`) and its text.
    pub fn new(file: impl AsRef<Path>, text: impl Into<String>) -> Self {
        let text = text.into();
        Source {
            file: file.as_ref().display().to_string(),
            keyed: keyed_fields(&text),
            text,
        }
    }

    /// The file with no position, for errors about the pipeline as a whole.
    pub fn file_location(&self) -> Location {
        Location::in_file(&self.file)
    }

    /// The position of the `nth` (0-based) `name: "<node>"` field, or of the first one when
    /// there are fewer; the file alone when there is none (a pipeline built in code).
    pub fn node_location(&self, node: &str, nth: usize) -> Location {
        let found: Vec<&Keyed> = self
            .keyed
            .iter()
            .filter(|k| k.key == "name" && k.string.as_deref() == Some(node))
            .collect();
        let position = found
            .get(nth)
            .or(found.first())
            .map(|k| line_col(&self.text, k.key_span.start));
        Location {
            position,
            ..Location::in_file(&self.file)
        }
    }

    /// The position of the first `key:` field in the text (e.g. `buffers`, `frame`).
    pub fn key_location(&self, key: &str) -> Location {
        let position = self
            .keyed
            .iter()
            .find(|k| k.key == key)
            .map(|k| line_col(&self.text, k.key_span.start));
        Location {
            position,
            ..Location::in_file(&self.file)
        }
    }
}

/// The keyed fields of `text` in text order: all of them when it reads, else those read before
/// its first syntax error.
fn keyed_fields(text: &str) -> Vec<Keyed> {
    let mut keyed = match lightprop_ron_span::parse(text) {
        Ok(value) => value.keyed(),
        Err(e) => e.keyed,
    };
    keyed.sort_by_key(|k| k.key_span.start);
    keyed
}

fn is_ident_char(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// 1-based line and column (in characters) of byte offset `at`.
fn line_col(text: &str, at: usize) -> (u32, u32) {
    let (line, col) = lightprop_ron_span::line_col(text, at);
    (saturate(line), saturate(col))
}

fn saturate(value: usize) -> u32 {
    u32::try_from(value).unwrap_or(u32::MAX)
}

/// The node whose `name: "..."` field is the last one before 1-based `line`:`col`, to say which
/// node a parse error is in (a name written after the error is not known to be the node's;
/// good enough for messages).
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
    keyed_fields(text)
        .into_iter()
        .filter(|k| k.key == "name" && k.key_span.start < at)
        .filter_map(|k| k.string)
        .next_back()
}

fn ron_options() -> ron::Options {
    ron::Options::default().with_default_extension(
        ron::extensions::Extensions::UNWRAP_VARIANT_NEWTYPES
            | ron::extensions::Extensions::IMPLICIT_SOME,
    )
}

/// The file as ron first reads it: every pass call kept as raw text.
#[derive(Deserialize)]
#[serde(rename = "Pipeline", deny_unknown_fields)]
struct RawPipeline<'a> {
    name: String,
    #[serde(default)]
    buffers: BTreeMap<String, BufferSpec>,
    #[serde(borrow)]
    frame: Vec<RawNode<'a>>,
}

#[derive(Deserialize)]
#[serde(rename = "Node", deny_unknown_fields)]
struct RawNode<'a> {
    name: String,
    #[serde(borrow)]
    pass: &'a RawValue,
    #[serde(default)]
    bind: BTreeMap<String, String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLoop<'a> {
    #[serde(default)]
    carry: BTreeMap<String, String>,
    #[serde(borrow)]
    per_slice: Vec<RawNode<'a>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLights<'a> {
    #[serde(borrow)]
    per_light: Vec<RawNode<'a>>,
}

/// Turns a ron error at `(line, col)` of `text` (which starts at `base` in the file) into a
/// located parse error.
fn parse_error(
    file: &str,
    whole: &str,
    base: (u32, u32),
    error: &ron::error::SpannedError,
) -> GraphError {
    let position = shift(
        base,
        (
            saturate(error.span.start.line),
            saturate(error.span.start.col),
        ),
    );
    GraphError::Parse {
        location: Location {
            position: Some(position),
            ..Location::in_file(file)
        },
        node: node_before(whole, position.0 as usize, position.1 as usize)
            .map(String::into_boxed_str),
        message: error.code.to_string().into(),
    }
}

/// Byte offset of `part` (a slice of `whole`) in `whole`.
fn offset_in(whole: &str, part: &str) -> usize {
    (part.as_ptr() as usize)
        .saturating_sub(whole.as_ptr() as usize)
        .min(whole.len())
}

struct Parser<'a> {
    file: &'a str,
    text: &'a str,
}

impl<'a> Parser<'a> {
    fn nodes(&self, raw: Vec<RawNode<'a>>) -> Result<Vec<NodeSpec>, GraphError> {
        raw.into_iter().map(|n| self.node(n)).collect()
    }

    fn node(&self, raw: RawNode<'a>) -> Result<NodeSpec, GraphError> {
        let call = raw.pass.trim().get_ron();
        let at = offset_in(self.text, call);
        let position = line_col(self.text, at);
        let kind_len = call
            .char_indices()
            .find(|(_, c)| !is_ident_char(*c))
            .map_or(call.len(), |(i, _)| i);
        let kind = &call[..kind_len];
        let rest = call[kind_len..].trim_start();
        if kind.is_empty()
            || kind.starts_with(|c: char| c.is_ascii_digit())
            || !(rest.is_empty() || rest.starts_with('('))
        {
            return Err(GraphError::Parse {
                location: Location {
                    position: Some(position),
                    ..Location::in_file(self.file)
                },
                node: Some(raw.name.as_str().into()),
                message: format!(
                    "`pass` must be a pass call such as `EyeComposite()` or `Resolve(exposure: 0.5)`, not `{call}`"
                )
                .into(),
            });
        }
        let params_at = offset_in(self.text, rest);
        let params_position = if rest.is_empty() {
            line_col(self.text, at + kind_len)
        } else {
            line_col(self.text, params_at)
        };
        let pass = if kind == SLICE_LOOP {
            let raw_loop: RawLoop<'a> = if rest.is_empty() {
                return Err(GraphError::Parse {
                    location: Location {
                        position: Some(position),
                        ..Location::in_file(self.file)
                    },
                    node: Some(raw.name.as_str().into()),
                    message: "a SliceLoop needs `per_slice: [...]`".into(),
                });
            } else {
                ron_options()
                    .from_str(rest)
                    .map_err(|e| parse_error(self.file, self.text, params_position, &e))?
            };
            PassBody::Loop(SliceLoopSpec {
                carry: raw_loop.carry,
                per_slice: self.nodes(raw_loop.per_slice)?,
            })
        } else if kind == LIGHT_LOOP {
            if rest.is_empty() {
                return Err(GraphError::Parse {
                    location: Location {
                        position: Some(position),
                        ..Location::in_file(self.file)
                    },
                    node: Some(raw.name.as_str().into()),
                    message: "a LightLoop needs `per_light: [...]`".into(),
                });
            }
            let raw_lights: RawLights<'a> = ron_options()
                .from_str(rest)
                .map_err(|e| parse_error(self.file, self.text, params_position, &e))?;
            PassBody::Lights(LightLoopSpec {
                per_light: self.nodes(raw_lights.per_light)?,
            })
        } else {
            PassBody::Call(PassCall {
                kind: kind.to_owned(),
                kind_position: position,
                params: if rest.is_empty() {
                    "()".to_owned()
                } else {
                    rest.to_owned()
                },
                params_position,
            })
        };
        Ok(NodeSpec {
            name: raw.name,
            pass,
            bind: raw.bind,
        })
    }
}

/// Parses a pipeline file's text; errors carry `file:line:col` and serde's message (unknown /
/// missing / ill-typed field). Pass parameters stay text until `compile` resolves each pass
/// kind through the registry, which then reports their errors at their own positions.
pub fn parse_pipeline(file: impl AsRef<Path>, text: &str) -> Result<PipelineSpec, GraphError> {
    let file = file.as_ref().display().to_string();
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let raw: RawPipeline<'_> = ron_options()
        .from_str(text)
        .map_err(|e| parse_error(&file, text, (1, 1), &e))?;
    let parser = Parser { file: &file, text };
    Ok(PipelineSpec {
        name: raw.name,
        buffers: raw.buffers,
        frame: parser.nodes(raw.frame)?,
    })
}

/// Reads and parses a pipeline file; returns the source too, for `compile`'s error positions.
pub fn load_pipeline(path: impl AsRef<Path>) -> Result<(PipelineSpec, Source), GraphError> {
    let path = path.as_ref();
    let text =
        lightprop_io::read_text(path, "a pipeline file").map_err(|error| GraphError::Io {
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
    fn names_in_comments_and_strings_are_not_nodes() {
        let text = "Pipeline(\n  // was Node(name: \"a\")\n  name: \"name: \\\"a\\\"\",\n  frame: [Node(name: \"a\")],\n)";
        let source = Source::new("p.ron", text);
        assert_eq!(source.node_location("a", 0).position, Some((4, 16)));
        assert_eq!(source.key_location("frame").position, Some((4, 3)));
        assert_eq!(node_before(text, 2, 20), None);
    }

    #[test]
    fn buffer_scale_xor_size() {
        let both = BufferSpec {
            scale: Some(1.0),
            size: Some((4, 4)),
            ..Default::default()
        };
        assert!(both.resolve((8, 8)).is_err());
        let half = BufferSpec {
            scale: Some(0.5),
            ..Default::default()
        };
        assert_eq!(half.resolve((9, 8)), Ok((5, 4)));
        let fixed = BufferSpec {
            size: Some((3, 2)),
            ..Default::default()
        };
        assert_eq!(fixed.resolve((9, 8)), Ok((3, 2)));
        assert_eq!(BufferSpec::default().resolve((9, 8)), Ok((9, 8)));
        let sized_of = BufferSpec {
            size: Some((3, 2)),
            of: Some("light".into()),
            ..Default::default()
        };
        assert!(sized_of.resolve((9, 8)).unwrap_err().contains("`of`"));
    }

    #[test]
    fn pass_calls_keep_their_positions() {
        let text = "Pipeline(\n  name: \"p\",\n  frame: [\n    Node(name: \"a\", pass: Seed()),\n    Node(name: \"l\", pass: SliceLoop(\n      per_slice: [Node(name: \"b\", pass: Blur(radius: 1.5, bad: x))],\n    )),\n    Node(name: \"c\", pass: Resolve),\n  ],\n)";
        let spec = parse_pipeline("p.ron", text).expect("parses");
        let PassBody::Call(a) = &spec.frame[0].pass else {
            panic!("call")
        };
        assert_eq!(
            (a.kind.as_str(), a.params.as_str(), a.kind_position),
            ("Seed", "()", (4, 27))
        );
        let PassBody::Loop(lp) = &spec.frame[1].pass else {
            panic!("loop")
        };
        let PassBody::Call(b) = &lp.per_slice[0].pass else {
            panic!("call")
        };
        assert_eq!(b.kind_position, (6, 41));
        assert_eq!(b.params_position, (6, 45));
        #[derive(Debug, Deserialize)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct Blur {
            radius: f32,
        }
        let error = b.parse_params::<Blur>("p.ron").expect_err("unknown field");
        assert!(error.to_string().starts_with("p.ron:6:59"), "{error}");
        let PassBody::Call(c) = &spec.frame[2].pass else {
            panic!("call")
        };
        assert_eq!((c.kind.as_str(), c.params.as_str()), ("Resolve", "()"));
    }
}
