//! Parameter paths into a pipeline file and the edit that sets one.
//!
//! - `nodes.<node>.<field>`: the parameter `<field>` of the pass run by node `<node>` (frame or
//!   per-slice), e.g. `nodes.plan.spacing` is `spacing` of `SlicePlanner` in
//!   `Node(name: "plan", pass: SlicePlanner(spacing: ...))`.
//! - `buffers.<class>.<field>`: a field (`scale`, `size`, `format`) of a buffer class, e.g.
//!   `buffers.light.scale` is `scale` in `buffers: {"light": (scale: ...)}`.
//!
//! Setting a path replaces the value's text in the pipeline file (everything else, comments
//! included, stays), or adds the field where the file leaves it at its default. Whether the
//! new value is valid for the pass is the frame graph's to say when the pipeline compiles.

use lightprop_ron_span::{self as ron_span, Kind, Value};
use std::fmt;

/// The fields a buffer class has (`lightprop_frame_graph::BufferSpec`).
pub const BUFFER_FIELDS: &[&str] = &["scale", "size", "format"];

/// A parsed parameter path.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ParamPath {
    /// `nodes.<node>.<field>`.
    Node {
        /// Node name.
        node: String,
        /// Parameter of its pass.
        field: String,
    },
    /// `buffers.<class>.<field>`.
    Buffer {
        /// Buffer class (`light`, `eye`).
        class: String,
        /// `scale`, `size` or `format`.
        field: String,
    },
}

impl fmt::Display for ParamPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamPath::Node { node, field } => write!(f, "nodes.{node}.{field}"),
            ParamPath::Buffer { class, field } => write!(f, "buffers.{class}.{field}"),
        }
    }
}

const PATH_HELP: &str = "write `nodes.<node>.<field>` (e.g. `nodes.plan.spacing`) or `buffers.<class>.<field>` (e.g. `buffers.light.scale`)";

impl ParamPath {
    /// Parses `nodes.<node>.<field>` or `buffers.<class>.<field>`.
    pub fn parse(path: &str) -> Result<ParamPath, String> {
        let parts: Vec<&str> = path.split('.').collect();
        let ident = |s: &str| !s.is_empty() && s.chars().all(|c| c.is_alphanumeric() || c == '_');
        match parts.as_slice() {
            ["nodes", node, field] if ident(node) && ident(field) => Ok(ParamPath::Node {
                node: (*node).to_owned(),
                field: (*field).to_owned(),
            }),
            ["buffers", class, field] if ident(class) && ident(field) => {
                if !BUFFER_FIELDS.contains(field) {
                    return Err(format!(
                        "a buffer class has no field `{field}`; its fields are {}",
                        quoted_list(BUFFER_FIELDS.iter().copied())
                    ));
                }
                Ok(ParamPath::Buffer {
                    class: (*class).to_owned(),
                    field: (*field).to_owned(),
                })
            }
            [first, ..] if !matches!(*first, "nodes" | "buffers") => Err(format!(
                "`{path}` does not start with `nodes.` or `buffers.`; {PATH_HELP}"
            )),
            _ => Err(format!(
                "`{path}` is not a parameter path of three parts; {PATH_HELP}"
            )),
        }
    }

    /// `pipeline_text` with this parameter set to the RON text `value`. Errors say what the
    /// pipeline has instead (its node names or buffer classes).
    pub fn apply(&self, pipeline_text: &str, value: &str) -> Result<String, String> {
        let root = ron_span::parse(pipeline_text).map_err(|e| {
            let (l, c) = ron_span::line_col(pipeline_text, e.at);
            format!(
                "the pipeline does not read as RON at {l}:{c}: {}",
                e.message
            )
        })?;
        match self {
            ParamPath::Buffer { class, field } => {
                let Some(buffers) = root.field("buffers") else {
                    return Err(format!(
                        "the pipeline has no `buffers`; add `buffers: {{\"{class}\": ({field}: ...)}}` to it"
                    ));
                };
                let Some((_, spec)) = buffers.value.map_entry(class) else {
                    let classes = match &buffers.value.kind {
                        Kind::Map(e) => quoted_list(e.iter().filter_map(|(k, _)| k.as_str())),
                        _ => "none".to_owned(),
                    };
                    return Err(format!(
                        "the pipeline has no buffer class `{class}`; its classes are {classes}"
                    ));
                };
                set_field(pipeline_text, spec, field, value)
            }
            ParamPath::Node { node, field } => {
                let mut nodes = Vec::new();
                collect_nodes(pipeline_text, &root, &mut nodes);
                let Some((_, pass)) = nodes.iter().find(|(n, _)| n == node) else {
                    return Err(format!(
                        "the pipeline has no node `{node}`; its nodes are {}",
                        quoted_list(nodes.iter().map(|(n, _)| n.as_str()))
                    ));
                };
                match pass.name(pipeline_text) {
                    Some("SliceLoop") => Err(format!(
                        "node `{node}` is the SliceLoop, whose carry and per-slice nodes are structure, not parameters; address a per-slice node instead (its nodes are {})",
                        quoted_list(nodes.iter().map(|(n, _)| n.as_str()))
                    )),
                    Some("LightLoop") => Err(format!(
                        "node `{node}` is the LightLoop, whose per-light nodes are structure, not parameters; address one of its nodes instead (the pipeline's nodes are {})",
                        quoted_list(nodes.iter().map(|(n, _)| n.as_str()))
                    )),
                    Some(kind) => {
                        if matches!(pass.kind, Kind::Atom) {
                            // `pass: Resolve` with no parentheses.
                            let mut out = pipeline_text.to_owned();
                            out.replace_range(
                                pass.span.clone(),
                                &format!("{kind}({field}: {value})"),
                            );
                            Ok(out)
                        } else {
                            set_field(pipeline_text, pass, field, value)
                        }
                    }
                    None => Err(format!(
                        "node `{node}` has no pass call (`pass: Kind(...)`) to set `{field}` in"
                    )),
                }
            }
        }
    }
}

/// `"a", "b"` for messages.
fn quoted_list<'a>(items: impl Iterator<Item = &'a str>) -> String {
    let v: Vec<String> = items.map(|s| format!("`{s}`")).collect();
    if v.is_empty() {
        "none".to_owned()
    } else {
        v.join(", ")
    }
}

/// Every `Node(name: "...", pass: ...)` under the pipeline, loops' per-slice nodes included.
fn collect_nodes<'v>(text: &str, root: &'v Value, out: &mut Vec<(String, &'v Value)>) {
    let Some(frame) = root.field("frame") else {
        return;
    };
    walk_list(text, &frame.value, out);
}

fn walk_list<'v>(text: &str, list: &'v Value, out: &mut Vec<(String, &'v Value)>) {
    let Kind::List(items) = &list.kind else {
        return;
    };
    for item in items {
        let (Some(name), Some(pass)) = (
            item.field("name").and_then(|f| f.value.as_str()),
            item.field("pass"),
        ) else {
            continue;
        };
        out.push((name.to_owned(), &pass.value));
        let inner = match pass.value.name(text) {
            Some("SliceLoop") => pass.value.field("per_slice"),
            Some("LightLoop") => pass.value.field("per_light"),
            _ => None,
        };
        if let Some(inner) = inner {
            walk_list(text, &inner.value, out);
        }
    }
}

/// Sets keyed field `field` of the tuple `target` to `value`: replaces the value's text, or
/// inserts `field: value` when the tuple leaves the field out.
fn set_field(text: &str, target: &Value, field: &str, value: &str) -> Result<String, String> {
    let Kind::Tuple { fields, open, .. } = &target.kind else {
        return Err(format!(
            "`{}` is not a `(field: value, ...)` group that could hold `{field}`",
            target.text(text)
        ));
    };
    let mut out = text.to_owned();
    if let Some(f) = target.field(field) {
        out.replace_range(f.value.span.clone(), value);
        return Ok(out);
    }
    if fields.iter().any(|f| f.key.is_none()) {
        return Err(format!(
            "`{}` has positional values, not named fields, so `{field}` cannot be set in it",
            target.text(text)
        ));
    }
    match fields.last() {
        Some(last) => out.insert_str(last.value.span.end, &format!(", {field}: {value}")),
        None => out.insert_str(open + 1, &format!("{field}: {value}")),
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const PIPE: &str = r#"// volume
Pipeline(
    name: "v",
    buffers: {
        "light": (scale: 1.0, format: Rgba32Float),
        "eye": (format: Rgba32Float),
    },
    frame: [
        Node(name: "plan", pass: SlicePlanner(spacing: VoxelSpacing(1.0))),
        Node(name: "regions", pass: RegionClassifier()),
        Node(name: "slices", pass: SliceLoop(
            carry: {"light_buffer": "light_next"},
            per_slice: [
                Node(name: "eye", pass: EyeComposite()),
                Node(name: "light", pass: LightAttenuate(occluders: true,)),
            ],
        )),
        Node(name: "resolve", pass: Resolve),
    ],
)
"#;

    fn set(path: &str, value: &str) -> Result<String, String> {
        ParamPath::parse(path)?.apply(PIPE, value)
    }

    #[test]
    fn parses_paths() {
        assert_eq!(
            ParamPath::parse("nodes.plan.spacing"),
            Ok(ParamPath::Node {
                node: "plan".into(),
                field: "spacing".into()
            })
        );
        assert_eq!(
            ParamPath::parse("buffers.light.scale").unwrap().to_string(),
            "buffers.light.scale"
        );
        for bad in [
            "slices.spacing",
            "nodes.plan",
            "nodes..x",
            "buffers.light.scal",
            "",
        ] {
            assert!(ParamPath::parse(bad).is_err(), "{bad}");
        }
        assert!(
            ParamPath::parse("light_buffer.scale")
                .unwrap_err()
                .contains("buffers.light.scale")
        );
    }

    #[test]
    fn replaces_and_inserts_values() {
        let t = set("nodes.plan.spacing", "Count(64)").unwrap();
        assert!(t.contains("SlicePlanner(spacing: Count(64))"), "{t}");
        assert!(t.starts_with("// volume\n"));
        let t = set("buffers.light.scale", "0.5").unwrap();
        assert!(t.contains("\"light\": (scale: 0.5, format: Rgba32Float)"));
        let t = set("buffers.eye.scale", "0.5").unwrap();
        assert!(t.contains("\"eye\": (format: Rgba32Float, scale: 0.5)"));
        let t = set("nodes.regions.cluster_triangles", "64").unwrap();
        assert!(t.contains("RegionClassifier(cluster_triangles: 64)"));
        let t = set("nodes.light.occluders", "false").unwrap();
        assert!(t.contains("LightAttenuate(occluders: false,)"));
        let t = set("nodes.resolve.exposure", "1.0").unwrap();
        assert!(t.contains("pass: Resolve(exposure: 1.0)"));
        let t = set("nodes.eye.surfaces", "true").unwrap();
        assert!(t.contains("EyeComposite(surfaces: true)"));
    }

    #[test]
    fn missing_targets_say_what_exists() {
        let e = set("nodes.planner.spacing", "1").unwrap_err();
        assert!(
            e.contains("no node `planner`") && e.contains("`plan`, `regions`"),
            "{e}"
        );
        let e = set("buffers.shadow.scale", "1").unwrap_err();
        assert!(e.contains("`light`, `eye`"), "{e}");
        let e = set("nodes.slices.carry", "{}").unwrap_err();
        assert!(e.contains("SliceLoop"), "{e}");
    }
}
