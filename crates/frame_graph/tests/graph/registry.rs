//! The pass registry: kinds by name with scope and summary, parameters parsed per kind at
//! compile time with errors located in the file.

use lightprop_frame_graph::{
    GraphConfig, GraphError, PassBody, PassRegistry, Source, compile, parse_pipeline,
};

use crate::mock::{FramePass, Seed, config, registry};

#[test]
fn lists_every_kind_with_scope_and_summary() {
    let registry = registry();
    let kinds = registry.kinds();
    let names: Vec<&str> = kinds.iter().map(|k| k.0).collect();
    let mut sorted = names.clone();
    sorted.sort();
    assert_eq!(names, sorted, "sorted by name");
    let find = |name: &str| {
        *kinds
            .iter()
            .find(|k| k.0 == name)
            .unwrap_or_else(|| panic!("{name} not in {names:?}"))
    };
    assert_eq!(
        find("Frame"),
        ("Frame", "frame", "a frame pass with parameterized slots")
    );
    assert_eq!(find("Slice").1, "per slice");
    assert_eq!(find("AddOne").1, "per slice");
    assert_eq!(find("SliceLoop").1, "frame", "the built-in loop is listed");
    assert_eq!(find("LightLoop").1, "frame", "the light loop is listed");
    assert_eq!(
        kinds.len(),
        14,
        "twelve mock kinds and the two loops: {names:?}"
    );
    assert!(registry.contains("SliceLoop") && registry.contains("Resolve"));
    assert!(!registry.contains("Bogus"));
    assert!(format!("{registry:?}").contains("\"Seed\""));
}

#[test]
#[should_panic(expected = "pass kind `Frame` is registered twice")]
fn registering_a_kind_twice_panics() {
    let mut registry = PassRegistry::new();
    registry.add::<FramePass>().add::<Seed>().add::<FramePass>();
}

#[test]
fn an_empty_registry_knows_only_the_loops() {
    let text = r#"Pipeline(
    name: "empty",
    frame: [
        Node(name: "seed", pass: Seed()),
    ],
)
"#;
    let spec = parse_pipeline("test.ron", text).expect("parses without a registry");
    let error = compile(
        &spec,
        &Source::new("test.ron", text),
        &PassRegistry::new(),
        &config(),
        &[],
    )
    .expect_err("Seed is not registered");
    assert!(matches!(error, GraphError::UnknownPass { .. }), "{error}");
    let message = error.to_string();
    assert!(
        message.starts_with("test.ron:4:34:")
            && message.ends_with("known passes are: LightLoop, SliceLoop"),
        "{message}"
    );
}

#[test]
fn parameters_stay_text_until_compile() {
    let text = r#"Pipeline(
    name: "calls",
    frame: [
        Node(name: "seed", pass: Seed),
        Node(name: "probe", pass: Frame(
            reads: ["light_buffer"],
            sinks: ["debug"],
        ), bind: {"debug": "output"}),
    ],
)
"#;
    let spec = parse_pipeline("test.ron", text).expect("parses");
    let PassBody::Call(seed) = &spec.frame[0].pass else {
        panic!("a call");
    };
    assert_eq!(
        (seed.kind.as_str(), seed.params.as_str(), seed.kind_position),
        ("Seed", "()", (4, 34))
    );
    let PassBody::Call(probe) = &spec.frame[1].pass else {
        panic!("a call");
    };
    assert_eq!(probe.kind, "Frame");
    assert_eq!(probe.params_position, (5, 40));
    assert!(probe.params.starts_with("(\n") && probe.params.ends_with(')'));
    assert_eq!(spec.frame[1].bind["debug"], "output");
    let config = GraphConfig::new((8, 4));
    let graph = compile(
        &spec,
        &Source::new("test.ron", text),
        &registry(),
        &config,
        &[],
    )
    .expect("compiles");
    assert_eq!(graph.frame_order(), ["seed", "probe"]);
    assert_eq!(&*graph.node("probe").expect("probe").kind, "Frame");
    assert_eq!(graph.image_size(), (8, 4));
    assert_eq!(
        graph
            .resource("output")
            .and_then(|r| r.resolved)
            .map(|d| d.size_text()),
        Some("8x4".to_owned())
    );
}

#[test]
fn a_pass_call_must_be_a_call() {
    let text = r#"Pipeline(
    name: "calls",
    frame: [
        Node(name: "seed", pass: "Seed"),
    ],
)
"#;
    let error = parse_pipeline("test.ron", text).expect_err("a string is not a call");
    assert!(matches!(error, GraphError::Parse { .. }), "{error}");
    let message = error.to_string();
    assert!(message.starts_with("test.ron:4:34:"), "{message}");
    assert!(message.contains("pass call"), "{message}");
}
