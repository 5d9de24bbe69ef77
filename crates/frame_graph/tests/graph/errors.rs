//! One test per error kind: each message names the file, line:col, the node and the resource.

use lightprop_frame_graph::GraphError;

use crate::mock::{compile_text, registry};

/// `test.ron:line:col` of `name: "<node>"` in `text`.
fn at(text: &str, node: &str) -> String {
    let needle = format!("name: \"{node}\"");
    let offset = text
        .find(&needle)
        .unwrap_or_else(|| panic!("{needle} not in text"));
    let line = text[..offset].matches('\n').count() + 1;
    let col = offset - text[..offset].rfind('\n').map_or(0, |i| i + 1) + 1;
    format!("test.ron:{line}:{col}")
}

fn error(text: &str, prunes: &[(&str, &str)]) -> GraphError {
    match compile_text(text, prunes) {
        Ok(graph) => panic!("expected an error, compiled:\n{graph}"),
        Err(error) => error,
    }
}

fn assert_mentions(error: &GraphError, parts: &[&str]) {
    let message = error.to_string();
    for part in parts {
        assert!(
            message.contains(part),
            "message should mention `{part}`:\n{message}"
        );
    }
}

/// A valid frame around `body` lines (a seed, a loop that writes the next, a resolve).
fn pipeline(frame: &str, per_slice: &str) -> String {
    format!(
        r#"Pipeline(
    name: "errors",
    frame: [
        Node(name: "seed", pass: Frame(writes: ["light_buffer"])),
        Node(name: "slices", pass: SliceLoop(
            carry: {{"light_buffer": "light_next"}},
            per_slice: [
                Node(name: "light", pass: Slice(reads: ["light_buffer"], writes: ["light_next"])),
{per_slice}
            ],
        )),
        Node(name: "resolve", pass: Frame(reads: ["light_next"], sinks: ["output"])),
{frame}
    ],
)
"#
    )
}

#[test]
fn valid_base_pipeline_compiles() {
    compile_text(&pipeline("", ""), &[]).expect("the base of the error tests is valid");
}

/// `test.ron:line:col` of the first `needle` in `text`.
fn position_of(text: &str, needle: &str) -> String {
    let offset = text
        .find(needle)
        .unwrap_or_else(|| panic!("{needle} not in text"));
    let line = text[..offset].matches('\n').count() + 1;
    let col = text[..offset]
        .rsplit('\n')
        .next()
        .map_or(0, |l| l.chars().count())
        + 1;
    format!("test.ron:{line}:{col}")
}

/// `test.ron:line:` of `name: "<node>"`: the node's line.
fn line_of(text: &str, node: &str) -> String {
    let at = at(text, node);
    let (line, _) = at.rsplit_once(':').expect("line:col");
    format!("{line}:")
}

#[test]
fn unknown_pass_kind_is_located_at_the_kind_and_lists_the_known_ones() {
    let text = pipeline(r#"        Node(name: "bogus", pass: Bogus()),"#, "");
    let e = error(&text, &[]);
    let GraphError::UnknownPass {
        location,
        node,
        kind,
        known,
    } = &e
    else {
        panic!("expected UnknownPass, got {e}");
    };
    assert_eq!(location.to_string(), position_of(&text, "Bogus"));
    assert_eq!((&**node, &**kind), ("bogus", "Bogus"));
    let expected: Vec<&str> = registry().kinds().iter().map(|k| k.0).collect();
    let known: Vec<&str> = known.iter().map(|k| &**k).collect();
    assert_eq!(known, expected);
    for kind in ["Frame", "Slice", "SliceLoop", "Seed", "AddOne", "Resolve"] {
        assert!(known.contains(&kind), "{kind} is known: {known:?}");
    }
    assert_mentions(
        &e,
        &[
            &position_of(&text, "Bogus"),
            "`Bogus`",
            "`bogus`",
            &expected.join(", "),
        ],
    );
}

#[test]
fn unknown_pass_kind_inside_the_loop() {
    let text = pipeline(
        "",
        r#"                Node(name: "inner", pass: Blur(radius: 2)),"#,
    );
    let e = error(&text, &[]);
    assert!(matches!(e, GraphError::UnknownPass { .. }), "{e}");
    assert_mentions(
        &e,
        &[
            &position_of(&text, "Blur"),
            "`Blur`",
            "`inner`",
            "Slice, SliceLoop",
        ],
    );
}

#[test]
fn parse_unknown_field_is_located_at_the_field() {
    let text = pipeline(
        r#"        Node(name: "typo", pass: Frame(reeds: ["gbuf"])),"#,
        "",
    );
    let e = error(&text, &[]);
    assert!(matches!(e, GraphError::Parse { .. }), "{e}");
    let field = position_of(&text, "reeds");
    assert_ne!(field, at(&text, "typo"));
    assert_mentions(&e, &[&format!("{field}: "), "reeds", "`typo`"]);
}

#[test]
fn parse_unknown_field_in_a_multi_line_call_is_located_at_the_field() {
    let text = pipeline(
        "",
        r#"                Node(
                    name: "typo",
                    pass: Slice(
                        reads: ["light_buffer"],
                        sinks: ["eye_out"],
                          acumulates: ["eye_buffer"],
                    ),
                ),"#,
    );
    let e = error(&text, &[]);
    let GraphError::Parse { location, node, .. } = &e else {
        panic!("expected Parse, got {e}");
    };
    assert_eq!(location.to_string(), position_of(&text, "acumulates"));
    assert_eq!(node.as_deref(), Some("typo"));
    assert_mentions(&e, &["acumulates", "`typo`"]);
}

#[test]
fn parse_removed_slice_loop_spacing() {
    // `spacing` is gone: how many slices run is frame data (`SliceCount`) now.
    let text = pipeline("", "").replace(
        "            carry:",
        "            spacing: Count(8),\n            carry:",
    );
    let e = error(&text, &[]);
    assert!(matches!(e, GraphError::Parse { .. }), "{e}");
    assert_mentions(&e, &[&position_of(&text, "spacing"), "spacing", "`slices`"]);
}

#[test]
fn parse_wrong_type() {
    let text = pipeline(
        r#"        Node(name: "typed", pass: Frame(samples: "four")),"#,
        "",
    );
    let e = error(&text, &[]);
    assert!(matches!(e, GraphError::Parse { .. }), "{e}");
    assert_mentions(&e, &[&line_of(&text, "typed"), "`typed`"]);
}

#[test]
fn invalid_param() {
    let text = pipeline(
        r#"        Node(name: "noisy", pass: Frame(reads: ["light_next"], samples: 0)),"#,
        "",
    );
    let e = error(&text, &[]);
    assert!(matches!(e, GraphError::InvalidParam { .. }), "{e}");
    assert_mentions(
        &e,
        &[&at(&text, "noisy"), "`noisy`", "`samples`", "at least 1"],
    );
}

#[test]
fn invalid_buffer_class_setting() {
    let text = pipeline("", "").replace(
        "    frame: [",
        "    buffers: {\"light\": (scale: 0.5, size: (8, 8))},\n    frame: [",
    );
    let e = error(&text, &[]);
    assert!(matches!(e, GraphError::InvalidParam { .. }), "{e}");
    assert_mentions(
        &e,
        &["test.ron:3:5", "buffers.light", "either `scale` or `size`"],
    );
}

#[test]
fn unused_buffer_class() {
    let light = pipeline("", "").replace(
        r#"Frame(writes: ["light_buffer"])"#,
        r#"Frame(writes: ["light_buffer"], light: true)"#,
    );
    let text = light.replace(
        "    frame: [",
        "    buffers: {\"light\": (scale: 1.0), \"shadow\": (scale: 0.25)},\n    frame: [",
    );
    let e = error(&text, &[]);
    let GraphError::InvalidParam { field, .. } = &e else {
        panic!("expected InvalidParam, got {e}");
    };
    assert_eq!(&**field, "buffers.shadow");
    assert_mentions(
        &e,
        &[
            "test.ron:3:5",
            "`pipeline`",
            "no node uses buffer class `shadow`; the classes this pipeline's nodes use are: light",
        ],
    );
    // Without a node using it, `light` is unused too; with one, listing it is fine.
    let unused = pipeline("", "").replace(
        "    frame: [",
        "    buffers: {\"light\": (scale: 1.0)},\n    frame: [",
    );
    let e = error(&unused, &[]);
    assert_mentions(&e, &["buffers.light", "are: none"]);
    let used = light.replace(
        "    frame: [",
        "    buffers: {\"light\": (scale: 1.0)},\n    frame: [",
    );
    compile_text(&used, &[]).expect("a used class compiles");
}

#[test]
fn unknown_slot() {
    let text = pipeline(
        r#"        Node(name: "extra", pass: Frame(reads: ["light_next"], sinks: ["debug"]), bind: {"nope": "gbuf"}),"#,
        "",
    );
    let e = error(&text, &[]);
    assert!(matches!(e, GraphError::UnknownSlot { .. }), "{e}");
    assert_mentions(
        &e,
        &[
            &at(&text, "extra"),
            "`extra`",
            "`nope`",
            "`gbuf`",
            "light_next, debug",
        ],
    );
}

#[test]
fn external_write() {
    let text = pipeline(
        r#"        Node(name: "leaky", pass: Frame(reads: ["light_next"], external_writes: ["scene"])),"#,
        "",
    );
    let e = error(&text, &[]);
    assert!(matches!(e, GraphError::ExternalWrite { .. }), "{e}");
    assert_mentions(
        &e,
        &[&at(&text, "leaky"), "`leaky`", "`scene`", "only read"],
    );
}

#[test]
fn unwritten_resource() {
    let text = pipeline(
        "",
        r#"                Node(name: "eye", pass: Slice(reads: ["ghost"], sinks: ["eye_out"])),"#,
    );
    let e = error(&text, &[]);
    assert!(matches!(e, GraphError::UnwrittenResource { .. }), "{e}");
    assert_mentions(
        &e,
        &[&at(&text, "eye"), "`eye`", "`ghost`", "no node writes it"],
    );
}

#[test]
fn pruning_a_needed_writer_is_an_error() {
    let text = pipeline(
        r#"        Node(name: "gbuffer", pass: Frame(writes: ["gbuf"])),"#,
        r#"                Node(name: "eye", pass: Slice(reads: ["gbuf"], sinks: ["eye_out"])),"#,
    );
    let e = error(&text, &[("gbuffer", "scene has no meshes")]);
    assert!(matches!(e, GraphError::UnwrittenResource { .. }), "{e}");
    assert_mentions(
        &e,
        &[
            &at(&text, "eye"),
            "`eye`",
            "`gbuf`",
            "`gbuffer` was pruned by request (scene has no meshes)",
        ],
    );
}

#[test]
fn duplicate_writer() {
    let text = pipeline(
        r#"        Node(name: "again", pass: Frame(writes: ["light_buffer"])),"#,
        "",
    );
    let e = error(&text, &[]);
    assert!(matches!(e, GraphError::DuplicateWriter { .. }), "{e}");
    assert_mentions(
        &e,
        &[&at(&text, "again"), "`seed`", "`again`", "`light_buffer`"],
    );
}

#[test]
fn cycle() {
    let text = pipeline(
        r#"        Node(name: "ping", pass: Frame(reads: ["pong_out"], writes: ["ping_out"])),
        Node(name: "pong", pass: Frame(reads: ["ping_out"], writes: ["pong_out"], sinks: ["debug"])),"#,
        "",
    );
    let e = error(&text, &[]);
    assert!(matches!(e, GraphError::Cycle { .. }), "{e}");
    assert_mentions(
        &e,
        &[
            &at(&text, "ping"),
            "ping -> pong -> ping",
            "ping_out",
            "pong_out",
        ],
    );
}

#[test]
fn format_mismatch() {
    let text = pipeline(
        r#"        Node(name: "probe", pass: Frame(reads: ["light_next"], sinks: ["debug"], formats: {"light_next": R32Float})),"#,
        "",
    );
    let e = error(&text, &[]);
    assert!(matches!(e, GraphError::FormatMismatch { .. }), "{e}");
    assert_mentions(
        &e,
        &[
            &at(&text, "probe"),
            "`probe`",
            "`light`",
            "`light_next`",
            "R32Float",
            "Rgba16Float",
        ],
    );
}

#[test]
fn size_mismatch() {
    let text = pipeline(
        r#"        Node(name: "probe", pass: Frame(reads: ["light_next"], sinks: ["debug"], sizes: {"light_next": (16, 16)})),"#,
        "",
    );
    let e = error(&text, &[]);
    assert!(matches!(e, GraphError::SizeMismatch { .. }), "{e}");
    assert_mentions(
        &e,
        &[
            &at(&text, "probe"),
            "`probe`",
            "`light`",
            "`light_next`",
            "16x16",
            "64x64",
        ],
    );
}

#[test]
fn wrong_scope_per_slice_pass_at_frame_level() {
    let text = pipeline(
        r#"        Node(name: "stray", pass: Slice(reads: ["light_next"])),"#,
        "",
    );
    let e = error(&text, &[]);
    assert!(matches!(e, GraphError::WrongScope { .. }), "{e}");
    assert_mentions(&e, &[&at(&text, "stray"), "`stray`", "per_slice"]);
}

#[test]
fn wrong_scope_frame_pass_in_loop() {
    let text = pipeline(
        "",
        r#"                Node(name: "stray", pass: Frame(reads: ["light_buffer"])),"#,
    );
    let e = error(&text, &[]);
    assert!(matches!(e, GraphError::WrongScope { .. }), "{e}");
    assert_mentions(
        &e,
        &[&at(&text, "stray"), "`stray`", "inside slice loop `slices`"],
    );
}

#[test]
fn wrong_scope_nested_loop() {
    let text = pipeline(
        "",
        r#"                Node(name: "inner", pass: SliceLoop(per_slice: [])),"#,
    );
    let e = error(&text, &[]);
    assert!(matches!(e, GraphError::WrongScope { .. }), "{e}");
    assert_mentions(&e, &[&at(&text, "inner"), "`inner`", "do not nest"]);
}

#[test]
fn duplicate_node() {
    let text = pipeline(
        r#"        Node(name: "seed", pass: Frame(writes: ["other"])),"#,
        "",
    );
    let e = error(&text, &[]);
    assert!(matches!(e, GraphError::DuplicateNode { .. }), "{e}");
    let second = text
        .rfind(r#"name: "seed""#)
        .map(|o| text[..o].matches('\n').count() + 1);
    let second = format!("test.ron:{}:", second.unwrap_or_default());
    assert_mentions(&e, &[&second, &at(&text, "seed"), "`seed`"]);
}

#[test]
fn carry_next_never_written() {
    let text = pipeline("", "").replace(
        r#"writes: ["light_next"]"#,
        r#"writes: ["light_other"], sinks: ["eye_out"]"#,
    );
    let text = text.replace(r#"reads: ["light_next"]"#, r#"reads: ["light_other"]"#);
    let e = error(&text, &[]);
    assert!(matches!(e, GraphError::Carry { .. }), "{e}");
    assert_mentions(
        &e,
        &[
            &at(&text, "slices"),
            "`slices`",
            "`light_buffer`",
            "`light_next`",
            "never written",
        ],
    );
}

#[test]
fn carry_state_written_inside_loop() {
    let text = pipeline(
        "",
        r#"                Node(name: "clobber", pass: Slice(writes: ["light_buffer"]))"#,
    )
    .replace(
        r#"Node(name: "seed", pass: Frame(writes: ["light_buffer"])),"#,
        "",
    );
    let e = error(&text, &[]);
    assert!(matches!(e, GraphError::Carry { .. }), "{e}");
    assert_mentions(
        &e,
        &[
            &at(&text, "clobber"),
            "`slices`",
            "`clobber`",
            "`light_buffer`",
            "read-only",
        ],
    );
}

#[test]
fn carry_descriptors_differ() {
    let text = pipeline("", "").replace(
        r#"writes: ["light_next"]"#,
        r#"writes: ["light_next"], formats: {"light_next": Rgba32Float}"#,
    );
    let text = text.replace(
        r#"reads: ["light_next"], sinks"#,
        r#"reads: ["light_next"], formats: {"light_next": Rgba32Float}, sinks"#,
    );
    let e = error(&text, &[]);
    assert!(matches!(e, GraphError::Carry { .. }), "{e}");
    assert_mentions(
        &e,
        &[
            &at(&text, "light"),
            "`seed`",
            "`light`",
            "Rgba32Float",
            "Rgba16Float",
            "identical",
        ],
    );
}

#[test]
fn no_sink() {
    let text = pipeline("", "").replace(r#"sinks: ["output"]"#, r#"writes: ["output"]"#);
    let e = error(&text, &[]);
    assert!(matches!(e, GraphError::NoSink { .. }), "{e}");
    assert_mentions(&e, &["test.ron:3:5", "sink", "Resolve"]);
}

#[test]
fn unknown_prune() {
    let e = error(&pipeline("", ""), &[("meshes", "no meshes")]);
    assert!(matches!(e, GraphError::UnknownPrune { .. }), "{e}");
    assert_mentions(
        &e,
        &["test.ron", "`meshes`", "seed, light, resolve, slices"],
    );
}

#[test]
fn modify_without_a_writer() {
    let text = pipeline(
        r#"        Node(name: "grade", pass: Frame(modifies: ["ghost"], sinks: ["debug"])),"#,
        "",
    );
    let e = error(&text, &[]);
    let GraphError::UnwrittenResource { slot, resource, .. } = &e else {
        panic!("expected UnwrittenResource, got {e}");
    };
    assert_eq!((&**slot, &**resource), ("ghost", "ghost"));
    assert_mentions(
        &e,
        &[
            &at(&text, "grade"),
            "`grade`",
            "`ghost`",
            "no node writes it first: add a node that writes it",
        ],
    );
}

#[test]
fn consume_without_a_producer_names_the_producer() {
    let text = pipeline(
        r#"        Node(name: "user", pass: Frame(consumes: ["plan"], sinks: ["debug"])),"#,
        "",
    );
    let e = error(&text, &[]);
    assert!(matches!(e, GraphError::UnwrittenResource { .. }), "{e}");
    assert_mentions(
        &e,
        &[
            &at(&text, "user"),
            "`user`",
            "`plan`",
            "Plan",
            <crate::mock::Plan as lightprop_frame_graph::Datum>::PRODUCER,
        ],
    );
    // An input is the caller's: it needs no producer at compile time.
    let input = text.replace(r#"consumes: ["plan"]"#, r#"inputs: ["budget"]"#);
    compile_text(&input, &[]).expect("inputs need no writer");
}

#[test]
fn data_read_as_another_kind_is_a_format_mismatch() {
    for (read, reader_desc) in [
        (r#"inputs: ["plan"]"#, "input Budget"),
        (r#"reads: ["plan"]"#, "2D Rgba16Float"),
    ] {
        let text = pipeline(
            &format!(
                r#"        Node(name: "planner", pass: Frame(produces: ["plan"])),
        Node(name: "user", pass: Frame({read}, sinks: ["debug"])),"#
            ),
            "",
        );
        let e = error(&text, &[]);
        assert!(matches!(e, GraphError::FormatMismatch { .. }), "{e}");
        assert_mentions(
            &e,
            &[
                &at(&text, "user"),
                "`plan`",
                "`planner` as data Plan",
                reader_desc,
            ],
        );
    }
}

#[test]
fn buffer_class_scaled_of_an_unknown_class() {
    let text = pipeline("", "").replace(
        "    frame: [",
        "    buffers: {\"light\": (scale: 0.5, of: \"shadow\")},\n    frame: [",
    );
    let e = error(&text, &[]);
    assert_mentions(
        &e,
        &[
            "test.ron:3:5",
            "buffers.light",
            "`of: \"shadow\"` names no buffer class",
        ],
    );
}

#[test]
fn buffer_classes_scaled_of_each_other() {
    let text = pipeline("", "").replace(
        "    frame: [",
        "    buffers: {\"a\": (scale: 0.5, of: \"b\"), \"b\": (scale: 2.0, of: \"a\")},\n    frame: [",
    );
    let e = error(&text, &[]);
    assert_mentions(&e, &["buffers.a", "in a cycle"]);
}

/// A node outside the light loop that reads what the loop writes and writes what it reads:
/// the loop's nodes run together, so this is a cycle through the loop.
#[test]
fn a_cycle_through_the_light_loop() {
    let text = r#"Pipeline(
    name: "errors",
    frame: [
        Node(name: "lights", pass: LightLoop(
            per_light: [
                Node(name: "first", pass: Frame(writes: ["a"])),
                Node(name: "second", pass: Frame(reads: ["b"], sinks: ["output"])),
            ],
        )),
        Node(name: "between", pass: Frame(reads: ["a"], writes: ["b"])),
    ],
)
"#;
    let e = error(text, &[]);
    assert!(matches!(e, GraphError::Cycle { .. }), "{e}");
    assert_mentions(
        &e,
        &["test.ron:10:", "between -> lights -> between", "b, a"],
    );
    // Inside the loop the same three nodes are in order.
    let inside = text
        .replace(
            "        Node(name: \"between\", pass: Frame(reads: [\"a\"], writes: [\"b\"])),\n",
            "",
        )
        .replace(
            "                Node(name: \"second\"",
            "                Node(name: \"between\", pass: Frame(reads: [\"a\"], writes: [\"b\"])),\n                Node(name: \"second\"",
        );
    let graph = compile_text(&inside, &[]).expect("compiles");
    let order: Vec<&str> = graph.nodes().iter().map(|n| n.name.as_str()).collect();
    assert_eq!(order, ["first", "between", "second"]);
}

/// A node that reads the light loop's `SweepStep` outside it would find none at execute, and a
/// loop with no nodes is a mistake: both are refused at compile, where they stand.
#[test]
fn a_sweep_reader_outside_the_light_loop_and_an_empty_loop() {
    let outside = r#"Pipeline(
    name: "errors",
    buffers: {"light": (size: (4, 4), format: Rgba16Float)},
    frame: [
        Node(name: "seed", pass: Seed()),
        Node(name: "sum", pass: WeightedSum(), bind: {"light_next": "light_buffer"}),
        Node(name: "resolve", pass: Frame(reads: ["total"], sinks: ["output"])),
    ],
)
"#;
    let e = error(outside, &[]);
    assert!(matches!(e, GraphError::WrongScope { .. }), "{e}");
    assert_mentions(
        &e,
        &[&at(outside, "sum"), "SweepStep", "LightLoop(per_light"],
    );
    let empty = pipeline(
        "        Node(name: \"lights\", pass: LightLoop(per_light: [])),",
        "",
    );
    let e = error(&empty, &[]);
    assert!(matches!(e, GraphError::WrongScope { .. }), "{e}");
    assert_mentions(&e, &[&at(&empty, "lights"), "has no nodes", "per_light"]);
}
