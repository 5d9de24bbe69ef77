//! One test per error kind: each message names the file, line:col, the node and the resource.

use lightprop_frame_graph::GraphError;

use crate::mock::compile_text;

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

#[test]
fn parse_unknown_pass_kind() {
    let text = pipeline(r#"        Node(name: "bogus", pass: Bogus()),"#, "");
    let e = error(&text, &[]);
    assert!(matches!(e, GraphError::Parse { .. }), "{e}");
    let line = at(&text, "bogus");
    let line = line
        .rsplit_once(':')
        .map_or(line.as_str(), |(l, _)| l)
        .to_owned();
    assert_mentions(&e, &[&line, "Bogus", "`bogus`"]);
}

#[test]
fn parse_unknown_field() {
    let text = pipeline(
        r#"        Node(name: "typo", pass: Frame(reeds: ["gbuf"])),"#,
        "",
    );
    let e = error(&text, &[]);
    assert!(matches!(e, GraphError::Parse { .. }), "{e}");
    let line = at(&text, "typo");
    let line = line
        .rsplit_once(':')
        .map_or(line.as_str(), |(l, _)| l)
        .to_owned();
    assert_mentions(&e, &[&line, "reeds", "`typo`"]);
}

#[test]
fn parse_wrong_type() {
    let text = pipeline(
        r#"        Node(name: "typed", pass: Frame(samples: "four")),"#,
        "",
    );
    let e = error(&text, &[]);
    let line = at(&text, "typed");
    let line = line
        .rsplit_once(':')
        .map_or(line.as_str(), |(l, _)| l)
        .to_owned();
    assert_mentions(&e, &[&line, "`typed`"]);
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
fn invalid_light_buffer_setting() {
    let text = pipeline("", "").replace(
        "    frame: [",
        "    light_buffer: (scale: 0.5, size: (8, 8)),\n    frame: [",
    );
    let e = error(&text, &[]);
    assert!(matches!(e, GraphError::InvalidParam { .. }), "{e}");
    assert_mentions(
        &e,
        &["test.ron:3:5", "light_buffer", "either `scale` or `size`"],
    );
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
