//! Compile: order from reads and writes, pruning, lifetime aliasing, loop carries.

use lightprop_frame_graph::{
    CarryRole, CompiledGraph, GraphError, PruneReason, ResourceScope, compile, load_pipeline,
};

use crate::mock::{CONFIG, MockKind, compile_text};

/// A pipeline with two frame nodes before the loop, a chain inside it and a resolve after it.
const ORDERED: &str = r#"
Pipeline(
    name: "order",
    frame: [
        Node(name: "seed", pass: Frame(writes: ["light_buffer"])),
        Node(name: "gbuffer", pass: Frame(writes: ["gbuf"])),
        Node(name: "slices", pass: SliceLoop(
            spacing: Count(8),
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
            spacing: Count(8),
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
    frame: [
        Node(name: "seed", pass: Frame(writes: ["light_buffer"], light: true)),
        Node(name: "slices", pass: SliceLoop(
            spacing: VoxelSpacing(1.0),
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
    let loaded = load_pipeline::<MockKind>(&path);
    std::fs::remove_file(&path).expect("remove temp file");
    let (spec, source) = loaded.expect("loads");
    assert_eq!(spec.name, "order");
    assert_eq!(source.file, path.display().to_string());
    let graph = compile(&spec, &source, &CONFIG, &[]).expect("compiles");
    assert_eq!(graph.file(), source.file);
    match load_pipeline::<MockKind>(&path) {
        Err(e @ GraphError::Io { .. }) => assert!(e.to_string().contains(&source.file), "{e}"),
        other => panic!("expected an Io error, got {:?}", other.err()),
    }
}

#[test]
fn kept_resources_outlive_their_readers_and_are_not_aliased() {
    let spec = lightprop_frame_graph::parse_pipeline::<MockKind>("test.ron", ALIASED).unwrap();
    let source = lightprop_frame_graph::Source::new("test.ron", ALIASED);
    let graph =
        lightprop_frame_graph::compile_keeping(&spec, &source, &CONFIG, &[], &["ta"]).unwrap();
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
