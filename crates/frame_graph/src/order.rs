//! Ordering: petgraph `DiGraph`s at frame level (the loop is one node there) and per slice, with
//! edges from resource writes to reads only, topologically sorted; a cycle names its nodes.

use std::collections::{BTreeMap, HashMap, VecDeque};

use petgraph::algo::{tarjan_scc, toposort};
use petgraph::graph::{DiGraph, NodeIndex};
use petgraph::visit::EdgeRef;

use crate::draft::{Draft, NodeLevel};
use crate::error::{GraphError, Location};
use crate::spec::Source;

/// A node of the frame-level graph: a frame node or the whole slice loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Unit {
    Node(usize),
    Loop,
}

impl Unit {
    /// Whether the unit is inside the light loop (a node of its list, or the slice loop there).
    pub(crate) fn in_sweep(&self, draft: &Draft) -> bool {
        match *self {
            Unit::Node(i) => draft.nodes[i].sweep,
            Unit::Loop => draft.live_loop().is_some_and(|lp| lp.sweep),
        }
    }
}

/// Topological orders of the live nodes.
pub(crate) struct Order {
    pub frame: Vec<Unit>,
    pub per_slice: Vec<usize>,
}

/// Orders the live nodes. Graph nodes are inserted sorted by name so that the order depends only
/// on the reads and writes, never on the order of the lists in the file.
pub(crate) fn order(
    draft: &Draft,
    writers: &BTreeMap<String, usize>,
    carries: &[(String, String)],
    source: &Source,
) -> Result<Order, GraphError> {
    let unit_of = |i: usize| match draft.nodes[i].level {
        NodeLevel::Frame => Unit::Node(i),
        NodeLevel::PerSlice => Unit::Loop,
    };
    let mut live: Vec<usize> = draft.live().collect();
    live.sort_by(|&a, &b| draft.nodes[a].name.cmp(&draft.nodes[b].name));

    let mut frame_units: Vec<(&str, Unit)> = live
        .iter()
        .filter(|&&i| draft.nodes[i].level == NodeLevel::Frame)
        .map(|&i| (draft.nodes[i].name.as_str(), Unit::Node(i)))
        .collect();
    frame_units.extend(draft.live_loop().map(|lp| (lp.name.as_str(), Unit::Loop)));
    frame_units.sort_by_key(|&(name, _)| name);

    let mut frame: DiGraph<Unit, String> = DiGraph::new();
    let frame_index: HashMap<Unit, NodeIndex> = frame_units
        .iter()
        .map(|&(_, unit)| (unit, frame.add_node(unit)))
        .collect();
    let mut slice: DiGraph<usize, String> = DiGraph::new();
    let slice_index: HashMap<usize, NodeIndex> = live
        .iter()
        .filter(|&&i| draft.nodes[i].level == NodeLevel::PerSlice)
        .map(|&i| (i, slice.add_node(i)))
        .collect();

    for &reader in &live {
        for read in draft.nodes[reader].reads() {
            let Some(&writer) = writers.get(&read.resource) else {
                continue;
            };
            match (unit_of(writer), unit_of(reader)) {
                (Unit::Loop, Unit::Loop) => {
                    slice.add_edge(
                        slice_index[&writer],
                        slice_index[&reader],
                        read.resource.clone(),
                    );
                }
                (from, to) => {
                    frame.add_edge(frame_index[&from], frame_index[&to], read.resource.clone());
                }
            }
        }
    }
    // The loop overwrites its carried states: frame readers of a state's initial value go first.
    if let Some(&loop_index) = frame_index.get(&Unit::Loop) {
        for (state, _) in carries {
            for &reader in &live {
                let node = &draft.nodes[reader];
                if node.level == NodeLevel::Frame && node.reads().any(|b| &b.resource == state) {
                    frame.add_edge(frame_index[&Unit::Node(reader)], loop_index, state.clone());
                }
            }
        }
    }

    let loop_name = draft
        .live_loop()
        .map(|lp| (lp.name.clone(), lp.location.clone()));
    let unit_name = |unit: &Unit| match *unit {
        Unit::Node(i) => (draft.nodes[i].name.clone(), draft.nodes[i].location.clone()),
        Unit::Loop => loop_name
            .clone()
            .unwrap_or_else(|| ("slice loop".into(), source.file_location())),
    };
    let node_name = |&i: &usize| (draft.nodes[i].name.clone(), draft.nodes[i].location.clone());
    let frame_order = match draft.live_lights() {
        None => toposort(&frame, None).map_err(|_| cycle_error(&frame, unit_name, source))?,
        Some(ll) => {
            let in_sweep = |unit: &Unit| unit.in_sweep(draft);
            let group_name = |group: &Group| match group {
                Group::Sweep => (ll.name.clone(), ll.location.clone()),
                Group::Unit(n) => unit_name(&frame[*n]),
            };
            sweep_order(&frame, in_sweep, group_name, unit_name, source)?
        }
    };
    let slice_order = toposort(&slice, None).map_err(|_| cycle_error(&slice, node_name, source))?;
    Ok(Order {
        frame: frame_order.into_iter().map(|n| frame[n]).collect(),
        per_slice: slice_order.into_iter().map(|n| slice[n]).collect(),
    })
}

/// A unit of the frame graph with the light loop's body contracted to one node.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Group {
    Unit(NodeIndex),
    Sweep,
}

/// The frame order with the light loop's units (`in_sweep`) kept together: the frame graph
/// with the body contracted to one node is sorted, then the body is sorted and put in its
/// place. A node outside that both feeds the body and reads from it is a cycle through the
/// loop.
fn sweep_order(
    frame: &DiGraph<Unit, String>,
    in_sweep: impl Fn(&Unit) -> bool,
    group_name: impl Fn(&Group) -> (String, Location),
    unit_name: impl Fn(&Unit) -> (String, Location),
    source: &Source,
) -> Result<Vec<NodeIndex>, GraphError> {
    let group = |n: NodeIndex| {
        if in_sweep(&frame[n]) {
            Group::Sweep
        } else {
            Group::Unit(n)
        }
    };
    // Insert in name order (the frame graph's nodes already are), the body where its first
    // unit is.
    let mut outer: DiGraph<Group, String> = DiGraph::new();
    let mut outer_index: HashMap<Group, NodeIndex> = HashMap::new();
    let mut body: DiGraph<NodeIndex, String> = DiGraph::new();
    let mut body_index: HashMap<NodeIndex, NodeIndex> = HashMap::new();
    for n in frame.node_indices() {
        let g = group(n);
        outer_index.entry(g).or_insert_with(|| outer.add_node(g));
        if g == Group::Sweep {
            body_index.insert(n, body.add_node(n));
        }
    }
    for edge in frame.edge_references() {
        let (from, to) = (group(edge.source()), group(edge.target()));
        if from == Group::Sweep && to == Group::Sweep {
            body.add_edge(
                body_index[&edge.source()],
                body_index[&edge.target()],
                edge.weight().clone(),
            );
        } else {
            outer.add_edge(outer_index[&from], outer_index[&to], edge.weight().clone());
        }
    }
    let outer_order =
        toposort(&outer, None).map_err(|_| cycle_error(&outer, &group_name, source))?;
    let describe_body = |n: &NodeIndex| unit_name(&frame[*n]);
    let body_order =
        toposort(&body, None).map_err(|_| cycle_error(&body, describe_body, source))?;
    let mut order = Vec::with_capacity(frame.node_count());
    for g in outer_order {
        match outer[g] {
            Group::Unit(n) => order.push(n),
            Group::Sweep => order.extend(body_order.iter().map(|&b| body[b])),
        }
    }
    Ok(order)
}

/// A `Cycle` error naming the nodes and resources of one cycle, starting at its first name.
fn cycle_error<N>(
    graph: &DiGraph<N, String>,
    describe: impl Fn(&N) -> (String, Location),
    source: &Source,
) -> GraphError {
    let component = tarjan_scc(graph)
        .into_iter()
        .find(|c| c.len() > 1 || graph.contains_edge(c[0], c[0]))
        .unwrap_or_default();
    let Some(&start) = component.iter().min_by_key(|&&n| describe(&graph[n]).0) else {
        return GraphError::Cycle {
            location: source.file_location(),
            nodes: Vec::new(),
            resources: Vec::new(),
        };
    };
    // Breadth-first search inside the component for the shortest way back to `start`.
    let mut previous: HashMap<NodeIndex, (NodeIndex, String)> = HashMap::new();
    let mut queue = VecDeque::from([start]);
    let mut closing: Option<(NodeIndex, String)> = None;
    while let Some(node) = queue.pop_front() {
        for edge in graph.edges(node) {
            let target = edge.target();
            if target == start {
                closing = Some((node, edge.weight().clone()));
                break;
            }
            if component.contains(&target) && !previous.contains_key(&target) {
                previous.insert(target, (node, edge.weight().clone()));
                queue.push_back(target);
            }
        }
        if closing.is_some() {
            break;
        }
    }
    let mut nodes = Vec::new();
    let mut resources = Vec::new();
    if let Some((mut node, resource)) = closing {
        resources.push(resource);
        while node != start {
            nodes.push(describe(&graph[node]).0);
            let (before, resource) = previous[&node].clone();
            resources.push(resource);
            node = before;
        }
    }
    let (start_name, location) = describe(&graph[start]);
    nodes.push(start_name.clone());
    nodes.reverse();
    resources.reverse();
    nodes.push(start_name);
    GraphError::Cycle {
        location,
        nodes: nodes.into_iter().map(String::into_boxed_str).collect(),
        resources: resources.into_iter().map(String::into_boxed_str).collect(),
    }
}
