//! Compile: order from reads and writes, pruning, lifetime aliasing, loop carries.

use lightprop_frame_graph::{
    Access, CarryRole, CompiledGraph, DataDesc, GraphError, PhysicalDesc, PruneReason,
    ResourceDesc, ResourceScope, compile, load_pipeline,
};

use crate::mock::{Budget, Plan, compile_text, config, registry};

/// A pipeline with two frame nodes before the loop, a chain inside it and a resolve after it.
const ORDERED: &str = r#"
Pipeline(
    name: "order",
    frame: [
        Node(name: "seed", pass: Frame(writes: ["light_buffer"])),
        Node(name: "gbuffer", pass: Frame(writes: ["gbuf"])),
        Node(name: "slices", pass: SliceLoop(
            carry: {"light_buffer": "light_next"},
            per_slice: [
                Node(name: "eye", pass: Slice(reads: ["gbuf", "light_buffer"], accumulates: ["eye_buffer"])),
                Node(name: "light", pass: Slice(reads: ["light_buffer"], writes: ["light_raw"])),
                Node(name: "soft", pass: Slice(reads: ["light_raw"], writes: ["light_next"])),
            ],
        )),
        Node(name: "resolve", pass: Frame(reads: ["eye_buffer", "light_next"], sinks: ["output"])),
    ],
)
"#;

/// The same nodes, every list reversed.
const SHUFFLED: &str = r#"
Pipeline(
    name: "order",
    frame: [
        Node(name: "resolve", pass: Frame(reads: ["eye_buffer", "light_next"], sinks: ["output"])),
        Node(name: "slices", pass: SliceLoop(
            carry: {"light_buffer": "light_next"},
            per_slice: [
                Node(name: "soft", pass: Slice(reads: ["light_raw"], writes: ["light_next"])),
                Node(name: "light", pass: Slice(reads: ["light_buffer"], writes: ["light_raw"])),
                Node(name: "eye", pass: Slice(reads: ["gbuf", "light_buffer"], accumulates: ["eye_buffer"])),
            ],
        )),
        Node(name: "gbuffer", pass: Frame(writes: ["gbuf"])),
        Node(name: "seed", pass: Frame(writes: ["light_buffer"])),
    ],
)
"#;

fn position(order: &[&str], name: &str) -> usize {
    order
        .iter()
        .position(|n| *n == name)
        .unwrap_or_else(|| panic!("{name} not in {order:?}"))
}

#[test]
fn order_comes_from_reads_and_writes_not_list_order() {
    let a = compile_text(ORDERED, &[]).expect("compiles");
    let b = compile_text(SHUFFLED, &[]).expect("compiles");
    assert_eq!(a.frame_order(), b.frame_order());
    assert_eq!(a.per_slice_order(), b.per_slice_order());
    let frame = a.frame_order();
    assert!(position(&frame, "seed") < position(&frame, "slices"));
    assert!(position(&frame, "gbuffer") < position(&frame, "slices"));
    assert!(position(&frame, "slices") < position(&frame, "resolve"));
    let slice = a.per_slice_order();
    assert_eq!(slice.len(), 3);
    assert!(position(&slice, "light") < position(&slice, "soft"));
    // Steps follow the linearized order: frame nodes, per-slice nodes, frame nodes.
    let steps: Vec<usize> = a.nodes().iter().map(|n| n.step).collect();
    assert_eq!(steps, (0..6).collect::<Vec<_>>());
    let text = a.to_string();
    for part in ["pipeline \"order\"", "slices", "light_next", "memory:"] {
        assert!(
            text.contains(part),
            "Display should mention {part}:\n{text}"
        );
    }
}

/// `debug` and the per-slice `stats` feed nothing; `gbuffer` feeds only `debug`.
const PRUNABLE: &str = r#"
Pipeline(
    name: "prune",
    frame: [
        Node(name: "seed", pass: Frame(writes: ["light_buffer"])),
        Node(name: "gbuffer", pass: Frame(writes: ["gbuf"])),
        Node(name: "debug", pass: Frame(reads: ["gbuf"], writes: ["debug_view"])),
        Node(name: "slices", pass: SliceLoop(
            carry: {"light_buffer": "light_next"},
            per_slice: [
                Node(name: "light", pass: Slice(reads: ["light_buffer"], writes: ["light_next"])),
                Node(name: "stats", pass: Slice(reads: ["light_buffer"], writes: ["histogram"])),
            ],
        )),
        Node(name: "resolve", pass: Frame(reads: ["light_next"], sinks: ["output"])),
    ],
)
"#;

fn reason<'g>(graph: &'g CompiledGraph, node: &str) -> &'g PruneReason {
    let found = graph.pruned().iter().find(|(n, _)| n == node);
    &found
        .unwrap_or_else(|| panic!("{node} not pruned: {:?}", graph.pruned()))
        .1
}

#[test]
fn prunes_unread_nodes_with_their_outputs() {
    let graph = compile_text(PRUNABLE, &[]).expect("compiles");
    assert_eq!(graph.frame_order(), ["seed", "slices", "resolve"]);
    assert_eq!(graph.per_slice_order(), ["light"]);
    let unread = |outputs: &[&str]| PruneReason::Unread {
        outputs: outputs.iter().map(|s| s.to_string()).collect(),
    };
    assert_eq!(reason(&graph, "debug"), &unread(&["debug_view"]));
    assert_eq!(reason(&graph, "gbuffer"), &unread(&["gbuf"]));
    assert_eq!(reason(&graph, "stats"), &unread(&["histogram"]));
    assert!(graph.resource("histogram").is_none());
}

#[test]
fn requested_prune_is_listed_and_unneeded_readers_follow() {
    let prunes = [("gbuffer", "scene has no meshes")];
    let graph = compile_text(PRUNABLE, &prunes).expect("compiles");
    assert_eq!(
        reason(&graph, "gbuffer"),
        &PruneReason::Requested {
            reason: "scene has no meshes".to_owned()
        }
    );
    assert!(matches!(
        reason(&graph, "debug"),
        PruneReason::Unread { .. }
    ));
    assert!(graph.node("gbuffer").is_none());
    assert!(graph.to_string().contains("requested: scene has no meshes"));
}

/// A per-slice chain of equal transients `ta`, `tb`, `tc`, then an R32Float transient `td`.
const ALIASED: &str = r#"
Pipeline(
    name: "alias",
    buffers: {"light": (scale: 0.5)},
    frame: [
        Node(name: "seed", pass: Frame(writes: ["light_buffer"], light: true)),
        Node(name: "slices", pass: SliceLoop(
            carry: {"light_buffer": "light_next"},
            per_slice: [
                Node(name: "a", pass: Slice(reads: ["light_buffer"], writes: ["ta"], light: true)),
                Node(name: "b", pass: Slice(reads: ["ta"], writes: ["tb"], light: true)),
                Node(name: "c", pass: Slice(reads: ["tb"], writes: ["tc"], light: true)),
                Node(name: "d", pass: Slice(reads: ["tc"], writes: ["light_next"], light: true)),
                Node(name: "e", pass: Slice(reads: ["light_next"], writes: ["td"], light: true, formats: {"td": R32Float})),
                Node(name: "f", pass: Slice(reads: ["td"], accumulates: ["eye_buffer"], light: true, formats: {"td": R32Float})),
            ],
        )),
        Node(name: "resolve", pass: Frame(reads: ["eye_buffer", "light_next"], sinks: ["output"], light: true)),
    ],
)
"#;

#[test]
fn equal_transients_with_disjoint_lifetimes_share_a_texture() {
    let graph = compile_text(ALIASED, &[]).expect("compiles");
    assert_eq!(graph.per_slice_order(), ["a", "b", "c", "d", "e", "f"]);
    let res = |name: &str| graph.resource(name).unwrap_or_else(|| panic!("no {name}"));
    for name in ["ta", "tb", "tc", "td"] {
        assert_eq!(res(name).scope, ResourceScope::PerSlice, "{name}");
    }
    let lifetime = |name: &str| res(name).lifetime.map(|l| (l.first, l.last));
    assert_eq!(lifetime("ta"), Some((1, 2)));
    assert_eq!(lifetime("tc"), Some((3, 4)));
    assert_eq!(
        lifetime("eye_buffer"),
        Some((1, 7)),
        "accumulated over the slices, read after"
    );
    assert_eq!(
        res("ta").physical,
        res("tc").physical,
        "equal and disjoint: shared"
    );
    assert_ne!(
        res("ta").physical,
        res("tb").physical,
        "overlapping at step 2: not shared"
    );
    let others: Vec<_> = [
        "light_buffer",
        "light_next",
        "ta",
        "tb",
        "eye_buffer",
        "output",
    ]
    .iter()
    .map(|n| res(n).physical)
    .collect();
    assert!(
        !others.contains(&res("td").physical),
        "R32Float never shares with Rgba16Float"
    );
    // Five 32x32 Rgba16Float textures (8 KiB each) and one 32x32 R32Float (4 KiB).
    assert_eq!(graph.physical().len(), 6);
    assert_eq!(graph.memory_bytes(), 5 * 32 * 32 * 8 + 32 * 32 * 4);
}

#[test]
fn carried_resources_ping_pong_between_two_textures() {
    let renamed = ALIASED
        .replace("light_buffer", "shadow")
        .replace("light_next", "shadow_next");
    let graph = compile_text(&renamed, &[]).expect("compiles");
    let state = graph.resource("shadow").expect("state");
    let next = graph.resource("shadow_next").expect("next");
    let (sc, nc) = (
        state.carried.as_ref().expect("carried"),
        next.carried.as_ref().expect("carried"),
    );
    assert_eq!((sc.role, nc.role), (CarryRole::State, CarryRole::Next));
    assert_eq!(sc.physical, nc.physical);
    assert_ne!(sc.physical[0], sc.physical[1], "two physical textures");
    assert_eq!(
        graph.physical()[sc.physical[0]].desc,
        graph.physical()[sc.physical[1]].desc
    );
    let lp = graph.slice_loop().expect("loop");
    assert_eq!(lp.carries.len(), 1);
    for res in [state, next] {
        let l = res.lifetime.expect("lifetime");
        assert!(
            l.first <= lp.steps.first && l.last >= lp.steps.last,
            "{} spans the loop",
            res.name
        );
    }
    let reads: Vec<&str> = lp
        .reads
        .iter()
        .map(|&r| graph.resources()[r].name.as_str())
        .collect();
    let writes: Vec<&str> = lp
        .writes
        .iter()
        .map(|&r| graph.resources()[r].name.as_str())
        .collect();
    assert_eq!(reads, ["shadow"]);
    assert_eq!(writes, ["shadow_next", "eye_buffer"]);
}

#[test]
fn loads_pipeline_files_and_reports_missing_ones() {
    let name = format!("lightprop-frame-graph-{}.ron", std::process::id());
    let path = std::env::temp_dir().join(name);
    std::fs::write(&path, ORDERED).expect("temp file");
    let loaded = load_pipeline(&path);
    std::fs::remove_file(&path).expect("remove temp file");
    let (spec, source) = loaded.expect("loads");
    assert_eq!(spec.name, "order");
    assert_eq!(source.file, path.display().to_string());
    let graph = compile(&spec, &source, &registry(), &config(), &[]).expect("compiles");
    assert_eq!(graph.file(), source.file);
    match load_pipeline(&path) {
        Err(e @ GraphError::Io { .. }) => assert!(e.to_string().contains(&source.file), "{e}"),
        other => panic!("expected an Io error, got {:?}", other.err()),
    }
}

#[test]
fn kept_resources_outlive_their_readers_and_are_not_aliased() {
    let spec = lightprop_frame_graph::parse_pipeline("test.ron", ALIASED).unwrap();
    let source = lightprop_frame_graph::Source::new("test.ron", ALIASED);
    let graph = lightprop_frame_graph::compile_keeping(
        &spec,
        &source,
        &registry(),
        &config(),
        &[],
        &["ta"],
    )
    .unwrap();
    let res = |name: &str| graph.resource(name).unwrap_or_else(|| panic!("no {name}"));
    let last = graph
        .resources()
        .iter()
        .filter_map(|r| r.lifetime)
        .map(|l| l.last)
        .max()
        .unwrap();
    assert_eq!(
        res("ta").lifetime.map(|l| l.last),
        Some(last),
        "kept to the frame's end"
    );
    assert_ne!(
        res("ta").physical,
        res("tc").physical,
        "a kept resource's texture is not reused"
    );
}

#[test]
fn slice_loop_carries_nothing_by_default() {
    // The old default carry `{"light_buffer": "light_next"}` is gone: without `carry`, the loop
    // reads `light_buffer` as a frame resource and `light_next` is a plain loop output.
    let uncarried = ORDERED.replace(
        "            carry: {\"light_buffer\": \"light_next\"},\n",
        "",
    );
    assert!(!uncarried.contains("carry"));
    let graph = compile_text(&uncarried, &[]).expect("compiles");
    let lp = graph.slice_loop().expect("loop");
    assert!(lp.carries.is_empty(), "{:?}", lp.carries);
    for name in ["light_buffer", "light_next"] {
        let res = graph.resource(name).expect(name);
        assert!(res.carried.is_none(), "{name} is not carried");
    }
    let carried = compile_text(ORDERED, &[]).expect("compiles");
    assert_eq!(carried.slice_loop().expect("loop").carries.len(), 1);
    let state = carried.resource("light_buffer").expect("state");
    assert_eq!(
        state.carried.as_ref().map(|c| (c.role, c.partner.as_str())),
        Some((CarryRole::State, "light_next"))
    );
}

/// The resource `node`'s slot `slot` is bound to (for a `Modify` slot, `write` picks the
/// written or the read half).
fn bound<'g>(graph: &'g CompiledGraph, node: &str, slot: &str, write: bool) -> &'g str {
    let node = graph.node(node).unwrap_or_else(|| panic!("no node {node}"));
    let binding = node
        .bindings
        .iter()
        .find(|b| b.slot == slot && b.modify.is_none_or(|w| w == write))
        .unwrap_or_else(|| panic!("no slot {slot} on {}", node.name));
    &graph.resources()[binding.resource].name
}

fn writer<'g>(graph: &'g CompiledGraph, resource: &str) -> &'g str {
    let res = graph
        .resource(resource)
        .unwrap_or_else(|| panic!("no {resource}"));
    let w = res
        .writer
        .unwrap_or_else(|| panic!("{resource} has no writer"));
    &graph.nodes()[w].name
}

/// Two modifiers of `color`, listed before its writer and in an order that names alone
/// would not give (`grade` sorts before `tone`).
const MODIFIED: &str = r#"
Pipeline(
    name: "modify",
    frame: [
        Node(name: "tone", pass: Frame(modifies: ["color"])),
        Node(name: "show", pass: Frame(reads: ["color"], sinks: ["output"])),
        Node(name: "grade", pass: Frame(modifies: ["color"])),
        Node(name: "base", pass: Frame(writes: ["color"])),
    ],
)
"#;

#[test]
fn modifiers_chain_in_file_order_after_the_writer() {
    let graph = compile_text(MODIFIED, &[]).expect("compiles");
    assert_eq!(graph.frame_order(), ["base", "tone", "grade", "show"]);
    assert_eq!(bound(&graph, "base", "color", true), "color~0");
    assert_eq!(bound(&graph, "tone", "color", false), "color~0");
    assert_eq!(bound(&graph, "tone", "color", true), "color~1");
    assert_eq!(bound(&graph, "grade", "color", false), "color~1");
    assert_eq!(bound(&graph, "grade", "color", true), "color");
    assert_eq!(
        bound(&graph, "show", "color", false),
        "color",
        "the reader sees the last"
    );
    assert_eq!(writer(&graph, "color~0"), "base");
    assert_eq!(writer(&graph, "color~1"), "tone");
    assert_eq!(writer(&graph, "color"), "grade");
    let tone = graph.node("tone").expect("tone");
    assert_eq!(
        tone.bindings
            .iter()
            .map(|b| (b.access, b.modify))
            .collect::<Vec<_>>(),
        [(Access::Read, Some(false)), (Access::Write, Some(true))],
        "a Modify slot is a read and a write"
    );
    // Each version is its own texture; the first two are dead by the time the last is
    // written, so they may share one.
    let physical = |r: &str| graph.resource(r).and_then(|r| r.physical);
    assert_ne!(physical("color~0"), physical("color~1"));
    assert_ne!(physical("color~1"), physical("color"));

    // File order decides the chain: swapping the modifiers swaps their places.
    let swapped = MODIFIED
        .replace("\"tone\"", "\"TMP\"")
        .replace("\"grade\"", "\"tone\"")
        .replace("\"TMP\"", "\"grade\"");
    let graph = compile_text(&swapped, &[]).expect("compiles");
    assert_eq!(graph.frame_order(), ["base", "grade", "tone", "show"]);
    assert_eq!(writer(&graph, "color"), "tone");
}

#[test]
fn a_single_modifier_writes_the_resource_itself() {
    let one = MODIFIED.replace(
        "        Node(name: \"grade\", pass: Frame(modifies: [\"color\"])),\n",
        "",
    );
    let graph = compile_text(&one, &[]).expect("compiles");
    assert_eq!(graph.frame_order(), ["base", "tone", "show"]);
    assert_eq!(bound(&graph, "tone", "color", false), "color~0");
    assert_eq!(writer(&graph, "color"), "tone");
    assert!(graph.resource("color~1").is_none());
}

#[test]
fn a_modified_sink_keeps_its_last_modifier() {
    // The writer declares the sink; the modifier does not: the final version is the output.
    let text = r#"
Pipeline(
    name: "modified sink",
    frame: [
        Node(name: "tone", pass: Frame(modifies: ["output"])),
        Node(name: "resolve", pass: Frame(sinks: ["output"])),
    ],
)
"#;
    let graph = compile_text(text, &[]).expect("compiles");
    assert_eq!(graph.frame_order(), ["resolve", "tone"]);
    assert_eq!(writer(&graph, "output"), "tone");
    assert!(graph.resource("output").expect("output").sink);
    assert!(!graph.resource("output~0").expect("first version").sink);
}

/// A per-slice modifier of the carry's next, listed before the writer of the next.
const MODIFIED_CARRY: &str = r#"
Pipeline(
    name: "modified carry",
    frame: [
        Node(name: "seed", pass: Frame(writes: ["light_buffer"])),
        Node(name: "slices", pass: SliceLoop(
            carry: {"light_buffer": "light_next"},
            per_slice: [
                Node(name: "blur", pass: Slice(modifies: ["light_next"])),
                Node(name: "light", pass: Slice(reads: ["light_buffer"], writes: ["light_next"])),
            ],
        )),
        Node(name: "resolve", pass: Frame(reads: ["light_next"], sinks: ["output"])),
    ],
)
"#;

#[test]
fn the_carry_and_readers_see_the_last_modified_version() {
    let graph = compile_text(MODIFIED_CARRY, &[]).expect("compiles");
    assert_eq!(graph.per_slice_order(), ["light", "blur"]);
    assert_eq!(writer(&graph, "light_next~0"), "light");
    assert_eq!(writer(&graph, "light_next"), "blur");
    let raw = graph.resource("light_next~0").expect("first version");
    assert_eq!(raw.scope, ResourceScope::PerSlice);
    assert!(
        raw.carried.is_none(),
        "the intermediate version is not carried"
    );
    let next = graph.resource("light_next").expect("next");
    assert_eq!(
        next.carried.as_ref().map(|c| (c.role, c.partner.as_str())),
        Some((CarryRole::Next, "light_buffer"))
    );
    assert_eq!(bound(&graph, "resolve", "light_next", false), "light_next");
}

/// A producer and a consumer of frame data, listed (and named) consumer first.
const DATA: &str = r#"
Pipeline(
    name: "data",
    frame: [
        Node(name: "a_user", pass: Frame(consumes: ["plan"], inputs: ["budget"], sinks: ["output"])),
        Node(name: "b_unused", pass: Frame(produces: ["other_plan"])),
        Node(name: "z_planner", pass: Frame(produces: ["plan"], inputs: ["budget"])),
    ],
)
"#;

#[test]
fn data_slots_order_nodes_and_take_no_memory() {
    let graph = compile_text(DATA, &[]).expect("compiles");
    assert_eq!(graph.frame_order(), ["z_planner", "a_user"]);
    assert!(matches!(
        reason(&graph, "b_unused"),
        PruneReason::Unread { outputs } if outputs == &["other_plan".to_owned()]
    ));
    let plan = graph.resource("plan").expect("plan");
    assert_eq!(plan.desc, ResourceDesc::Data(DataDesc::of::<Plan>()));
    assert_eq!((plan.resolved, plan.physical, plan.bytes), (None, None, 0));
    assert_eq!(writer(&graph, "plan"), "z_planner");
    let budget = graph.resource("budget").expect("budget");
    assert_eq!(budget.desc, ResourceDesc::Input(DataDesc::of::<Budget>()));
    assert_eq!(budget.writer, None);
    assert_eq!(budget.readers.len(), 2);
    assert_eq!(graph.physical().len(), 1, "only the output texture");
    assert_eq!(graph.memory_bytes(), 64 * 64 * 8);
}

#[test]
fn buffer_classes_give_sizes_and_formats() {
    let text = r#"
Pipeline(
    name: "buffers",
    buffers: {"light": (size: (4, 2), format: Rgba32Float), "eye": (format: Rgba8Unorm)},
    frame: [
        Node(name: "seed", pass: Seed()),
        Node(name: "slices", pass: SliceLoop(
            carry: {"light_buffer": "light_next"},
            per_slice: [
                Node(name: "eye", pass: Accum()),
                Node(name: "add", pass: AddOne()),
            ],
        )),
        Node(name: "resolve", pass: Resolve()),
    ],
)
"#;
    let graph = compile_text(text, &[]).expect("compiles");
    let texture = |name: &str| match graph.resource(name).and_then(|r| r.resolved) {
        Some(PhysicalDesc::Texture { format, size, .. }) => (format, (size.width, size.height)),
        other => panic!("{name}: {other:?}"),
    };
    use wgpu::TextureFormat as F;
    assert_eq!(texture("light_buffer"), (F::Rgba32Float, (4, 2)));
    assert_eq!(texture("output"), (F::Rgba32Float, (4, 2)));
    assert_eq!(texture("eye_buffer"), (F::Rgba8Unorm, (64, 64)));
    assert_eq!(graph.buffer_size("light"), (4, 2));
    assert_eq!(graph.buffer_size("eye"), (64, 64), "no size: the image's");

    // A scale of the image size; formats default to the passes' own.
    let scaled = text.replace(
        r#"{"light": (size: (4, 2), format: Rgba32Float), "eye": (format: Rgba8Unorm)}"#,
        r#"{"light": (scale: 0.25)}"#,
    );
    let graph = compile_text(&scaled, &[]).expect("compiles");
    let light = graph.resource("light_next").and_then(|r| r.resolved);
    assert_eq!(light.map(|d| d.size_text()).as_deref(), Some("16x16"));
    assert!(
        matches!(
            light,
            Some(PhysicalDesc::Texture {
                format: F::Rgba16Float,
                ..
            })
        ),
        "{light:?}"
    );
}

/// A pipeline whose feature node (`fog`) provides `fog`, and whose eye reads the fog's
/// channel only because the graph has that feature; the light pass and the fog's per-slice
/// node declare their own carries.
const FEATURED: &str = r#"
Pipeline(
    name: "features",
    frame: [
        Node(name: "seed", pass: Frame(writes: ["light_buffer"])),
        Node(name: "fog", pass: Frame(writes: ["fog_buffer"], provides: ["fog"])),
        Node(name: "slices", pass: SliceLoop(
            per_slice: [
                Node(name: "eye", pass: Slice(reads: ["light_buffer"], accumulates: ["eye_buffer"], with_feature: {"fog": ["fog_buffer"]})),
                Node(name: "light", pass: Slice(reads: ["light_buffer"], writes: ["light_next"], carries: [("light_buffer", "light_next")])),
                Node(name: "fog_step", pass: Slice(reads: ["fog_buffer"], writes: ["fog_next"], carries: [("fog_buffer", "fog_next")])),
            ],
        )),
        Node(name: "resolve", pass: Frame(reads: ["eye_buffer", "light_next"], sinks: ["output"])),
    ],
)
"#;

#[test]
fn consuming_passes_learn_the_features_from_the_graph() {
    let graph = compile_text(FEATURED, &[]).expect("compiles");
    assert_eq!(graph.features().provider("fog"), Some("fog"));
    assert!(!graph.features().has("smoke"));
    let eye = graph.node("eye").expect("eye");
    assert!(
        eye.bindings.iter().any(|b| b.slot == "fog_buffer"),
        "the eye reads the fog channel because the fog node is there"
    );
    assert!(graph.to_string().contains("features: fog (`fog`)"));
    // Without the feature's nodes, the eye has no fog slot and nothing is left half on.
    let plain = FEATURED
        .replace(
            "        Node(name: \"fog\", pass: Frame(writes: [\"fog_buffer\"], provides: [\"fog\"])),\n",
            "",
        )
        .replace(
            "                Node(name: \"fog_step\", pass: Slice(reads: [\"fog_buffer\"], writes: [\"fog_next\"], carries: [(\"fog_buffer\", \"fog_next\")])),\n",
            "",
        );
    assert_ne!(plain, FEATURED);
    let graph = compile_text(&plain, &[]).expect("compiles");
    assert!(!graph.features().has("fog"));
    let eye = graph.node("eye").expect("eye");
    assert!(!eye.bindings.iter().any(|b| b.slot == "fog_buffer"));
    assert!(!graph.to_string().contains("features:"));
}

#[test]
fn per_slice_nodes_bring_their_carries() {
    let graph = compile_text(FEATURED, &[]).expect("compiles");
    let lp = graph.slice_loop().expect("loop");
    assert_eq!(lp.carries.len(), 2, "the light's and the fog's");
    for (state, next) in [("light_buffer", "light_next"), ("fog_buffer", "fog_next")] {
        let res = graph.resource(state).expect(state);
        assert_eq!(
            res.carried.as_ref().map(|c| (c.role, c.partner.as_str())),
            Some((CarryRole::State, next)),
            "{state}"
        );
    }
    // The same carry in the file too is one carry.
    let both = FEATURED.replace(
        "SliceLoop(\n",
        "SliceLoop(\n            carry: {\"light_buffer\": \"light_next\"},\n",
    );
    assert_ne!(both, FEATURED);
    let graph = compile_text(&both, &[]).expect("compiles");
    assert_eq!(graph.slice_loop().expect("loop").carries.len(), 2);
    // One state carried to two nexts is refused, naming the node and both nexts.
    let clash = FEATURED.replace(
        "SliceLoop(\n",
        "SliceLoop(\n            carry: {\"light_buffer\": \"light_raw\"},\n",
    );
    let e = compile_text(&clash, &[]).expect_err("two nexts");
    let text = e.to_string();
    assert!(matches!(e, GraphError::Carry { .. }), "{text}");
    assert!(
        text.contains("`light`") && text.contains("light_next") && text.contains("light_raw"),
        "{text}"
    );
}
