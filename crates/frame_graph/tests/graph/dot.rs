//! DOT output is well-formed: balanced braces outside strings, every edge endpoint declared.

use std::collections::BTreeSet;

use crate::mock::compile_text;

const PIPELINE: &str = r#"
Pipeline(
    name: "dot \"quoted\" name",
    frame: [
        Node(name: "seed", pass: Frame(writes: ["light_buffer"])),
        Node(name: "gbuffer", pass: Frame(writes: ["gbuf"], externals: ["scene"])),
        Node(name: "unused", pass: Frame(writes: ["nobody"])),
        Node(name: "slices", pass: SliceLoop(
            carry: {"light_buffer": "light_next"},
            per_slice: [
                Node(name: "eye", pass: Slice(reads: ["gbuf", "light_buffer"], accumulates: ["eye_buffer"])),
                Node(name: "light", pass: Slice(reads: ["light_buffer"], writes: ["light_next"])),
            ],
        )),
        Node(name: "resolve", pass: Frame(reads: ["eye_buffer", "light_next"], sinks: ["output"])),
    ],
)
"#;

/// The double-quoted identifiers of `line`, unescaped, and the line with strings removed.
fn split_quoted(line: &str) -> (Vec<String>, String) {
    let (mut ids, mut bare) = (Vec::new(), String::new());
    let mut chars = line.chars();
    while let Some(c) = chars.next() {
        if c != '"' {
            bare.push(c);
            continue;
        }
        let mut id = String::new();
        while let Some(c) = chars.next() {
            match c {
                '\\' => id.extend(chars.next()),
                '"' => break,
                c => id.push(c),
            }
        }
        ids.push(id);
        bare.push_str("ID");
    }
    (ids, bare)
}

#[test]
fn dot_is_well_formed() {
    let graph = compile_text(PIPELINE, &[]).expect("compiles");
    let dot = graph.to_dot();
    let mut depth = 0i32;
    let mut declared = BTreeSet::new();
    let mut edges = Vec::new();
    for line in dot.lines() {
        let (ids, bare) = split_quoted(line);
        depth += bare.matches('{').count() as i32 - bare.matches('}').count() as i32;
        assert!(depth >= 0, "unbalanced braces at `{line}`:\n{dot}");
        let bare = bare.trim();
        if bare.starts_with("ID -> ID") {
            edges.push((ids[0].clone(), ids[1].clone()));
        } else if bare.starts_with("ID [") {
            declared.insert(ids[0].clone());
        }
    }
    assert_eq!(depth, 0, "unbalanced braces:\n{dot}");
    assert!(
        dot.starts_with("digraph \"dot \\\"quoted\\\" name\" {"),
        "{dot}"
    );
    assert!(dot.contains("subgraph \"cluster_slices\""), "{dot}");
    assert!(
        dot.contains("\"pruned:unused\""),
        "pruned nodes are shown:\n{dot}"
    );
    assert!(
        dot.contains("label=\"light_next\""),
        "edges are labelled by resource:\n{dot}"
    );
    assert!(edges.len() >= 6, "{dot}");
    for (from, to) in &edges {
        assert!(
            declared.contains(from),
            "edge source {from} undeclared:\n{dot}"
        );
        assert!(declared.contains(to), "edge target {to} undeclared:\n{dot}");
    }
    for node in [
        "node:seed",
        "node:eye",
        "node:light",
        "resource:scene",
        "resource:output",
    ] {
        assert!(declared.contains(node), "{node} undeclared:\n{dot}");
    }
}

#[test]
fn a_light_loop_is_a_cluster_around_its_slice_loop() {
    // The seed and the slice loop per light; the G-buffer once, before the loop.
    let text = PIPELINE
        .replace(
            "        Node(name: \"seed\", pass: Frame(writes: [\"light_buffer\"])),\n",
            "",
        )
        .replace(
            "        Node(name: \"slices\"",
            "        Node(name: \"lights\", pass: LightLoop(per_light: [\n        Node(name: \"seed\", pass: Frame(writes: [\"light_buffer\"])),\n        Node(name: \"slices\"",
        )
        .replace(
            "        )),\n        Node(name: \"resolve\"",
            "        )),\n        ])),\n        Node(name: \"resolve\"",
        );
    let graph = compile_text(&text, &[]).expect("compiles");
    let dot = graph.to_dot();
    let (mut depth, mut at) = (0i32, Vec::new());
    for line in dot.lines() {
        let (ids, bare) = split_quoted(line);
        if bare.trim_start().starts_with("subgraph") {
            at.push((ids[0].clone(), depth));
        }
        if bare.trim_start().starts_with("ID [") && ids[0] == "node:gbuffer" {
            at.push((ids[0].clone(), depth));
        }
        depth += bare.matches('{').count() as i32 - bare.matches('}').count() as i32;
    }
    assert_eq!(depth, 0, "unbalanced braces:\n{dot}");
    assert_eq!(
        at,
        [
            ("node:gbuffer".to_owned(), 1),
            ("cluster_lights".to_owned(), 1),
            ("cluster_slices".to_owned(), 2)
        ],
        "the frame-once gbuffer outside, the slice loop inside the light loop:\n{dot}"
    );
}
