//! Each node's parameters as widgets: the literals of a pipeline file's pass calls (numbers,
//! booleans, enum variants), found with their byte ranges in the file's text, so an edit
//! rewrites only that literal and the file is parsed and compiled again as it would be from
//! disk. Which variants an enum offers is asked of the pass's own parameter type: the text is
//! compiled with an impossible variant and the parser's "expected one of" list is read back,
//! so every pass kind gets its menus without a schema of its own.

use lightprop_frame_graph::{NodeSpec, PassBody, PipelineSpec};
use std::ops::Range;

/// What a literal is.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Int(i64),
    Float(f64),
    Bool(bool),
    /// An enum variant: `Aces`, or `VoxelSpacing` of `VoxelSpacing(1.0)` (`payload`).
    Variant {
        name: String,
        payload: bool,
    },
}

/// One editable literal of a node's parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    /// The node's name.
    pub node: String,
    /// The node's pass kind.
    pub kind: String,
    /// Where it sits in the parameters: field names and enclosing variants, `spacing.VoxelSpacing`.
    pub label: String,
    pub value: Value,
    /// Its bytes in the pipeline file's text.
    pub range: Range<usize>,
}

/// The byte offset of 1-based `(line, column)` (columns count characters) in `text`.
fn offset_of(text: &str, (line, col): (u32, u32)) -> Option<usize> {
    let mut start = 0usize;
    for (i, l) in text.split_inclusive('\n').enumerate() {
        if i + 1 == line as usize {
            let c = col.saturating_sub(1) as usize;
            return l
                .char_indices()
                .nth(c)
                .map(|(b, _)| start + b)
                .or(Some(start + l.len()));
        }
        start += l.len();
    }
    None
}

fn nodes<'a>(list: &'a [NodeSpec], out: &mut Vec<&'a NodeSpec>) {
    for n in list {
        out.push(n);
        match &n.pass {
            PassBody::Loop(l) => nodes(&l.per_slice, out),
            PassBody::Lights(l) => nodes(&l.per_light, out),
            PassBody::Call(_) => {}
        }
    }
}

/// Every editable literal of every node of `spec`, parsed from `text` (the file `spec` came
/// from), in file order.
pub fn params(spec: &PipelineSpec, text: &str) -> Vec<Param> {
    let mut all = Vec::new();
    nodes(&spec.frame, &mut all);
    let mut out = Vec::new();
    for n in all {
        let PassBody::Call(call) = &n.pass else {
            continue;
        };
        let Some(start) = offset_of(text, call.params_position) else {
            continue;
        };
        let end = start + call.params.len();
        if text.get(start..end) != Some(call.params.as_str()) {
            // The positions do not match the text (never for a parsed file): offer nothing
            // rather than edit the wrong bytes.
            continue;
        }
        for (label, value, range) in literals(&call.params) {
            out.push(Param {
                node: n.name.clone(),
                kind: call.kind.clone(),
                label,
                value,
                range: start + range.start..start + range.end,
            });
        }
    }
    out.sort_by_key(|p| p.range.start);
    out
}

/// The literals of one parameter text `(a: 1, b: Foo(2.0), c: Bar)` with their labels.
fn literals(text: &str) -> Vec<(String, Value, Range<usize>)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    // The path of keys and variants down to the current position, one entry per open
    // parenthesis or bracket: (the key that opened it, the variant name if any).
    let mut stack: Vec<Vec<String>> = vec![Vec::new()];
    let mut key: Option<String> = None;
    let mut i = 0;
    let label = |stack: &[Vec<String>], key: &Option<String>| {
        let mut parts: Vec<String> = stack.iter().flatten().cloned().collect();
        parts.extend(key.iter().cloned());
        if parts.is_empty() {
            "value".to_owned()
        } else {
            parts.join(".")
        }
    };
    while i < b.len() {
        let c = b[i];
        match c {
            b'/' if b.get(i + 1) == Some(&b'/') => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
            }
            b'/' if b.get(i + 1) == Some(&b'*') => {
                i += 2;
                while i + 1 < b.len() && !(b[i] == b'*' && b[i + 1] == b'/') {
                    i += 1;
                }
                i += 2;
            }
            b'"' => {
                i += 1;
                while i < b.len() && b[i] != b'"' {
                    if b[i] == b'\\' {
                        i += 1;
                    }
                    i += 1;
                }
                i += 1;
            }
            b'(' | b'[' | b'{' => {
                let mut level = Vec::new();
                level.extend(key.take());
                stack.push(level);
                i += 1;
            }
            b')' | b']' | b'}' => {
                if stack.len() > 1 {
                    stack.pop();
                }
                key = None;
                i += 1;
            }
            b',' => {
                key = None;
                i += 1;
            }
            b'-' | b'+' | b'.' | b'0'..=b'9' => {
                let s = i;
                i += 1;
                while i < b.len()
                    && (b[i].is_ascii_alphanumeric() || matches!(b[i], b'.' | b'_' | b'-' | b'+'))
                {
                    // A sign only after an exponent.
                    if matches!(b[i], b'-' | b'+') && !matches!(b[i - 1], b'e' | b'E') {
                        break;
                    }
                    i += 1;
                }
                let lit = &text[s..i];
                let value = if lit.contains(['.', 'e', 'E']) {
                    lit.parse::<f64>().ok().map(Value::Float)
                } else {
                    lit.replace('_', "").parse::<i64>().ok().map(Value::Int)
                };
                if let Some(v) = value {
                    out.push((label(&stack, &key), v, s..i));
                }
            }
            c if c.is_ascii_alphabetic() || c == b'_' => {
                let s = i;
                while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
                    i += 1;
                }
                let word = &text[s..i];
                let mut j = i;
                while j < b.len() && b[j].is_ascii_whitespace() {
                    j += 1;
                }
                match b.get(j) {
                    Some(b':') => key = Some(word.to_owned()),
                    Some(b'(') => {
                        if word.starts_with(|c: char| c.is_ascii_uppercase()) {
                            out.push((
                                label(&stack, &key),
                                Value::Variant {
                                    name: word.to_owned(),
                                    payload: true,
                                },
                                s..i,
                            ));
                        }
                        // The variant's fields sit under the key and the variant's name.
                        let mut level: Vec<String> = key.take().into_iter().collect();
                        level.push(word.to_owned());
                        stack.push(level);
                        i = j + 1;
                    }
                    _ => {
                        let value = match word {
                            "true" => Some(Value::Bool(true)),
                            "false" => Some(Value::Bool(false)),
                            w if w.starts_with(|c: char| c.is_ascii_uppercase()) => {
                                Some(Value::Variant {
                                    name: w.to_owned(),
                                    payload: false,
                                })
                            }
                            _ => None,
                        };
                        if let Some(v) = value {
                            out.push((label(&stack, &key), v, s..i));
                        }
                    }
                }
            }
            _ => i += 1,
        }
    }
    out
}

/// `text` with `param`'s literal replaced by `value` (formatted as RON writes it).
pub fn edit(text: &str, param: &Param, value: &Value) -> String {
    let literal = match value {
        Value::Int(v) => v.to_string(),
        Value::Float(v) => {
            let s = format!("{v}");
            if s.contains(['.', 'e', 'E', 'n', 'i']) {
                s
            } else {
                format!("{s}.0")
            }
        }
        Value::Bool(v) => v.to_string(),
        Value::Variant { name, .. } => name.clone(),
    };
    let mut out = String::with_capacity(text.len() + literal.len());
    out.push_str(&text[..param.range.start]);
    out.push_str(&literal);
    out.push_str(&text[param.range.end..]);
    out
}

/// The variant name RON is asked for when probing an enum's variants.
const PROBE: &str = "LightpropProbeVariant";

/// The variants the enum at `param` admits, read from the error `compile` gives for the text
/// with an impossible variant there (`compile` parses and compiles a pipeline text and
/// returns its error). `None` when the error names no variants.
pub fn variants(
    text: &str,
    param: &Param,
    compile: impl Fn(&str) -> Option<String>,
) -> Option<Vec<String>> {
    let probe = edit(
        text,
        param,
        &Value::Variant {
            name: PROBE.into(),
            payload: false,
        },
    );
    let message = compile(&probe)?;
    let at = message.find(PROBE)?;
    let rest = &message[at + PROBE.len()..];
    let rest = &rest[rest.find("expected")?..];
    let names: Vec<String> = rest
        .split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_owned)
        .filter(|n| n != PROBE && !n.is_empty())
        .collect();
    (!names.is_empty()).then_some(names)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn literals_carry_their_field_paths_and_exact_ranges() {
        let t =
            "(spacing: VoxelSpacing(1.5), skip: true, n: 256, tonemap: Aces, // c: 9\n e: -2e-3)";
        let l = literals(t);
        let got: Vec<(String, Value, &str)> = l
            .iter()
            .map(|(a, v, r)| (a.clone(), v.clone(), &t[r.clone()]))
            .collect();
        assert_eq!(
            got,
            vec![
                (
                    "spacing".into(),
                    Value::Variant {
                        name: "VoxelSpacing".into(),
                        payload: true
                    },
                    "VoxelSpacing"
                ),
                ("spacing.VoxelSpacing".into(), Value::Float(1.5), "1.5"),
                ("skip".into(), Value::Bool(true), "true"),
                ("n".into(), Value::Int(256), "256"),
                (
                    "tonemap".into(),
                    Value::Variant {
                        name: "Aces".into(),
                        payload: false
                    },
                    "Aces"
                ),
                ("e".into(), Value::Float(-2e-3), "-2e-3"),
            ]
        );
    }

    #[test]
    fn strings_and_nested_structs_are_walked_not_edited() {
        let t = "(name: \"a, b: 3\", inner: (x: 1.0, y: [2, 3]))";
        let got: Vec<(String, Value)> = literals(t).into_iter().map(|(a, v, _)| (a, v)).collect();
        assert_eq!(
            got,
            vec![
                ("inner.x".into(), Value::Float(1.0)),
                ("inner.y".into(), Value::Int(2)),
                ("inner.y".into(), Value::Int(3)),
            ]
        );
    }

    #[test]
    fn an_edit_replaces_the_literal_only() {
        let p = Param {
            node: "n".into(),
            kind: "K".into(),
            label: "x".into(),
            value: Value::Float(1.0),
            range: 4..7,
        };
        assert_eq!(
            edit("(x: 1.0, y: 2)", &p, &Value::Float(2.0)),
            "(x: 2.0, y: 2)"
        );
        assert_eq!(
            edit("(x: 1.0, y: 2)", &p, &Value::Float(0.25)),
            "(x: 0.25, y: 2)"
        );
    }

    #[test]
    fn variants_are_read_from_the_parsers_expected_list() {
        let p = Param {
            node: "n".into(),
            kind: "K".into(),
            label: "t".into(),
            value: Value::Variant {
                name: "Aces".into(),
                payload: false,
            },
            range: 4..8,
        };
        let got = variants("(t: Aces)", &p, |text| {
            assert_eq!(text, format!("(t: {PROBE})"));
            Some(format!(
                "f.ron:3:7: Unexpected variant named `{PROBE}` in enum `Tonemap`, expected one of `Aces`, `Reinhard`, `Linear` (parameters of Resolve)"
            ))
        });
        assert_eq!(
            got,
            Some(vec!["Aces".into(), "Reinhard".into(), "Linear".into()])
        );
        assert_eq!(variants("(t: Aces)", &p, |_| None), None);
    }

    #[test]
    fn offsets_count_characters_per_line() {
        let t = "ab\ncdé f\n";
        assert_eq!(offset_of(t, (1, 1)), Some(0));
        assert_eq!(offset_of(t, (2, 1)), Some(3));
        assert_eq!(&t[offset_of(t, (2, 5)).unwrap()..], "f\n");
    }
}
