//! `compile`: from a parsed pipeline to a `CompiledGraph` without a device: instantiate passes,
//! resolve bindings, validate, order, prune, compute lifetimes and physical allocation.

use std::collections::BTreeMap;

use crate::alloc::{StepInfo, assign_physical, set_lifetimes};
use crate::compiled::{
    Binding, Carried, CarryRole, CompiledGraph, CompiledLights, CompiledLoop, CompiledNode,
    CompiledResource, Lifetime, OrderEntry, ResourceScope,
};
use crate::draft::{Draft, DraftNode, NodeLevel};
use crate::error::GraphError;
use crate::order::{Order, Unit, order};
use crate::pass::PassRegistry;
use crate::prune::{keep_set, unread};
use crate::resource::{Access, BaseSizes, GraphConfig, PhysicalDesc, ResourceDesc};
use crate::spec::{PipelineSpec, Source};
use crate::validate::{check_carries, check_reads, writers};

/// Compiles a parsed pipeline: `source` is the file it came from (for error positions),
/// `registry` resolves pass kinds, `requested_prunes` are `(node, reason)` pairs the caller
/// removes before validation.
pub fn compile(
    spec: &PipelineSpec,
    source: &Source,
    registry: &PassRegistry,
    config: &GraphConfig,
    requested_prunes: &[(String, String)],
) -> Result<CompiledGraph, GraphError> {
    compile_keeping(spec, source, registry, config, requested_prunes, &[])
}

/// Every buffer class's size: classes relative to the image first, then those scaled `of`
/// another class, in dependency order.
fn class_sizes(
    spec: &PipelineSpec,
    source: &Source,
    image: (u32, u32),
) -> Result<BTreeMap<String, (u32, u32)>, GraphError> {
    let invalid = |class: &str, message: String| GraphError::InvalidParam {
        location: source.key_location("buffers"),
        node: "pipeline".into(),
        field: format!("buffers.{class}").into(),
        message: message.into(),
    };
    let mut classes = BTreeMap::new();
    let mut pending: Vec<_> = spec.buffers.iter().collect();
    while !pending.is_empty() {
        let before = pending.len();
        let mut rest = Vec::new();
        for (class, buffer) in pending {
            let base = match &buffer.of {
                None => Some(image),
                Some(of) if !spec.buffers.contains_key(of) => {
                    return Err(invalid(
                        class,
                        format!(
                            "`of: \"{of}\"` names no buffer class of this pipeline (it has: {})",
                            spec.buffers.keys().cloned().collect::<Vec<_>>().join(", ")
                        ),
                    ));
                }
                Some(of) => classes.get(of).copied(),
            };
            match base {
                Some(base) => {
                    let size = buffer.resolve(base).map_err(|m| invalid(class, m))?;
                    classes.insert(class.clone(), size);
                }
                None => rest.push((class, buffer)),
            }
        }
        if rest.len() == before {
            let names: Vec<_> = rest.iter().map(|(c, _)| c.as_str()).collect();
            return Err(invalid(
                names[0],
                format!(
                    "classes {} are each scaled `of` another in a cycle: let one scale the image",
                    names.join(", ")
                ),
            ));
        }
        pending = rest;
    }
    Ok(classes)
}

/// Like [`compile`], and the resources named in `keep_alive` live to the frame's end, so their
/// final values can be read back after `execute` (tests and debugging read the light buffer);
/// names that are not resources of the graph are ignored.
pub fn compile_keeping(
    spec: &PipelineSpec,
    source: &Source,
    registry: &PassRegistry,
    config: &GraphConfig,
    requested_prunes: &[(String, String)],
    keep_alive: &[&str],
) -> Result<CompiledGraph, GraphError> {
    let classes = class_sizes(spec, source, config.image_size)?;
    let sizes = BaseSizes {
        image: config.image_size,
        classes,
    };
    let mut draft = Draft::build(spec, source, registry, &sizes, &config.cannot_render)?;
    let substituted = std::mem::take(&mut draft.substituted);
    let features = std::mem::take(&mut draft.features);
    let shaders = registry.shaders_for(&features);
    let mut pruned = draft.apply_prunes(requested_prunes, source)?;
    check_sweep_splits(&draft)?;
    let writers = writers(&draft)?;
    let carries = check_carries(&draft, &writers)?;
    check_sweep_carries(&draft, &writers, &carries)?;
    let kept = keep_set(&draft, &writers, &carries, source)?;
    check_reads(&draft, &writers, &kept)?;
    let order = order(&draft, &writers, &carries, source)?;
    pruned.extend(unread(&draft, &kept));
    for (node, reason) in &pruned {
        log::info!("{}: pruned node `{node}`: {reason}", source.file);
    }
    let mut graph = CompiledGraph {
        name: spec.name.clone(),
        file: source.file.clone(),
        buffers: sizes.classes.clone(),
        image_size: config.image_size,
        format_fallbacks: substituted,
        nodes: Vec::new(),
        order: Vec::new(),
        slice_loop: None,
        light_loop: None,
        resources: Vec::new(),
        physical: Vec::new(),
        pruned,
        features,
        shaders,
    };
    assemble(&mut graph, draft, &kept, &order, &carries, keep_alive);
    Ok(graph)
}

/// A node that splits light sweeps ([`crate::SweepSplit`]) outside the light loop would be
/// ignored, and one that reads the loop's [`crate::SweepStep`] (`LightSum`) would find none:
/// refused, with where they belong.
fn check_sweep_splits(draft: &Draft) -> Result<(), GraphError> {
    let splits = std::any::TypeId::of::<crate::data::SweepSplit>();
    let step = std::any::TypeId::of::<crate::data::SweepStep>();
    for i in draft.live() {
        let node = &draft.nodes[i];
        if node.sweep && draft.live_lights().is_some() {
            continue;
        }
        let produces = node
            .writes()
            .any(|b| matches!(b.desc, ResourceDesc::Data(d) if d.type_id == splits));
        let reads_step = node
            .reads()
            .any(|b| matches!(b.desc, ResourceDesc::Input(d) if d.type_id == step));
        let what = match (produces, reads_step) {
            (true, _) => "splits each light's sweep in two runs, which only a LightLoop runs",
            (_, true) => "works on one light's sweep of a LightLoop (it reads its SweepStep)",
            _ => continue,
        };
        return Err(GraphError::WrongScope {
            location: node.location.clone(),
            node: node.name.as_str().into(),
            kind: node.kind.clone(),
            message: format!(
                "{what}: move it into the pipeline's `LightLoop(per_light: [...])` list"
            )
            .into(),
        });
    }
    Ok(())
}

/// A slice loop inside the light loop consumes its carried states every sweep: a state
/// written outside the light loop would reach the second sweep as the first one left it.
fn check_sweep_carries(
    draft: &Draft,
    writers: &BTreeMap<String, usize>,
    carries: &[(String, String)],
) -> Result<(), GraphError> {
    if draft.live_lights().is_none() || !Unit::Loop.in_sweep(draft) {
        return Ok(());
    }
    for (state, _) in carries {
        let Some(&w) = writers.get(state) else {
            continue;
        };
        let node = &draft.nodes[w];
        if !node.sweep {
            return Err(GraphError::WrongScope {
                location: node.location.clone(),
                node: node.name.as_str().into(),
                kind: node.kind.clone(),
                message: format!(
                    "writes `{state}`, which the slice loop inside the light loop carries and \
                     so uses up in every sweep; written once before the loop, the second sweep \
                     would start from what the first left: move this node into the \
                     LightLoop's `per_light` list"
                )
                .into(),
            });
        }
    }
    Ok(())
}

/// Fills `graph` with the kept nodes in order, their resources, lifetimes and physical
/// allocation, and the loop.
fn assemble(
    graph: &mut CompiledGraph,
    draft: Draft,
    kept: &[bool],
    order: &Order,
    carries: &[(String, String)],
    keep_alive: &[&str],
) {
    // Linearize: frame nodes and the loop's per-slice nodes, one step each.
    let mut steps: Vec<usize> = Vec::new();
    let mut entries: Vec<OrderEntry> = Vec::new();
    let mut loop_steps: Option<Lifetime> = None;
    // The light loop's entries and steps (its units are contiguous in `order.frame`).
    let mut sweep_entries: Option<std::ops::Range<usize>> = None;
    let mut sweep_steps: Option<Lifetime> = None;
    for unit in &order.frame {
        let (entries_before, steps_before) = (entries.len(), steps.len());
        match *unit {
            Unit::Node(i) if kept[i] => {
                entries.push(OrderEntry::Node(steps.len()));
                steps.push(i);
            }
            Unit::Node(_) => {}
            Unit::Loop => {
                let first = steps.len();
                steps.extend(order.per_slice.iter().copied().filter(|&i| kept[i]));
                if steps.len() > first {
                    loop_steps = Some(Lifetime {
                        first,
                        last: steps.len() - 1,
                    });
                    entries.push(OrderEntry::SliceLoop);
                }
            }
        }
        if draft.live_lights().is_some() && unit.in_sweep(&draft) && entries.len() > entries_before
        {
            let e = sweep_entries.get_or_insert(entries_before..entries_before);
            e.end = entries.len();
            let s = sweep_steps.get_or_insert(Lifetime {
                first: steps_before,
                last: steps_before,
            });
            s.last = steps.len() - 1;
        }
    }

    // Resources in order of first use.
    let mut index: BTreeMap<String, usize> = BTreeMap::new();
    let mut resources: Vec<CompiledResource> = Vec::new();
    let mut accumulated: Vec<bool> = Vec::new();
    for (step, &i) in steps.iter().enumerate() {
        for binding in &draft.nodes[i].bindings {
            let r = *index.entry(binding.resource.clone()).or_insert_with(|| {
                resources.push(CompiledResource {
                    name: binding.resource.clone(),
                    desc: ResourceDesc::External,
                    resolved: None,
                    bytes: 0,
                    physical: None,
                    lifetime: None,
                    scope: ResourceScope::External,
                    carried: None,
                    writer: None,
                    readers: Vec::new(),
                    sink: false,
                });
                accumulated.push(false);
                resources.len() - 1
            });
            let res = &mut resources[r];
            if let ResourceDesc::Input(_) = binding.desc {
                res.desc = binding.desc;
            }
            if binding.access.writes() {
                res.writer = Some(step);
                res.desc = binding.desc;
                res.sink |= binding.sink;
                accumulated[r] = matches!(binding.access, Access::Accumulate { .. });
            } else if !res.readers.contains(&step) {
                res.readers.push(step);
            }
            res.resolved = merge_resolved(res.resolved, binding.resolved);
        }
    }

    let levels: Vec<NodeLevel> = steps.iter().map(|&i| draft.nodes[i].level).collect();
    let carry_pairs: Vec<(usize, usize)> = carries
        .iter()
        .filter_map(|(state, next)| Some((*index.get(state)?, *index.get(next)?)))
        .collect();
    for (r, res) in resources.iter_mut().enumerate() {
        res.bytes = res.resolved.map_or(0, |d| d.bytes());
        let carried = carry_pairs.iter().any(|&(s, n)| s == r || n == r);
        res.scope = match res.writer.map(|w| levels[w]) {
            None => ResourceScope::External,
            Some(NodeLevel::Frame) => ResourceScope::Frame,
            Some(NodeLevel::PerSlice)
                if res.sink
                    || carried
                    || res.readers.iter().any(|&s| levels[s] == NodeLevel::Frame) =>
            {
                ResourceScope::Frame
            }
            Some(NodeLevel::PerSlice) => ResourceScope::PerSlice,
        };
    }
    for &(state, next) in &carry_pairs {
        let role = |role, partner: &CompiledResource| Carried {
            role,
            partner: partner.name.clone(),
            physical: [0, 0],
        };
        resources[state].carried = Some(role(CarryRole::State, &resources[next]));
        resources[next].carried = Some(role(CarryRole::Next, &resources[state]));
    }

    let info = StepInfo {
        levels: &levels,
        loop_steps,
        sweep_steps,
        last_step: steps.len().saturating_sub(1),
    };
    set_lifetimes(&mut resources, &accumulated, &carry_pairs, &info);
    // A carried resource's final value sits in either of its pair's textures: keep both.
    let partners: Vec<String> = resources
        .iter()
        .filter(|r| keep_alive.contains(&r.name.as_ref()))
        .filter_map(|r| r.carried.as_ref().map(|c| c.partner.to_string()))
        .collect();
    for res in resources
        .iter_mut()
        .filter(|r| keep_alive.contains(&r.name.as_ref()) || partners.iter().any(|p| *p == *r.name))
    {
        if let Some(l) = &mut res.lifetime {
            l.last = info.last_step;
        }
    }
    let physical = assign_physical(&mut resources);
    for &(state, next) in &carry_pairs {
        let pair = [
            resources[state].physical.unwrap_or(0),
            resources[next].physical.unwrap_or(0),
        ];
        for r in [state, next] {
            if let Some(carried) = resources[r].carried.as_mut() {
                carried.physical = pair;
            }
        }
    }

    let slice_loop = match (draft.live_loop(), loop_steps) {
        (Some(lp), Some(range)) => {
            let in_loop = |s: usize| levels[s] == NodeLevel::PerSlice;
            let reads = (0..resources.len())
                .filter(|&r| {
                    let res = &resources[r];
                    res.readers.iter().any(|&s| in_loop(s)) && !res.writer.is_some_and(in_loop)
                })
                .collect();
            let writes = (0..resources.len())
                .filter(|&r| {
                    let res = &resources[r];
                    res.writer.is_some_and(in_loop) && res.scope == ResourceScope::Frame
                })
                .collect();
            Some(CompiledLoop {
                name: lp.name.clone(),
                location: lp.location.clone(),
                nodes: (range.first..=range.last).collect(),
                steps: range,
                carries: carry_pairs.clone(),
                reads,
                writes,
            })
        }
        _ => None,
    };

    let light_loop = match (draft.live_lights(), sweep_entries, sweep_steps) {
        (Some(ll), Some(entries), Some(range)) => Some(CompiledLights {
            name: ll.name.clone(),
            location: ll.location.clone(),
            entries,
            steps: range,
            sums: (0..resources.len())
                .filter(|&r| {
                    let res = &resources[r];
                    res.writer.is_some_and(|w| range.contains(w))
                        && accumulated[r]
                        && (res.sink || res.readers.iter().any(|&s| !range.contains(s)))
                })
                .collect(),
        }),
        _ => None,
    };

    let mut slots: Vec<Option<DraftNode>> = draft.nodes.into_iter().map(Some).collect();
    let nodes = steps
        .iter()
        .enumerate()
        .filter_map(|(step, &i)| {
            let node = slots[i].take()?;
            let bindings = node
                .bindings
                .iter()
                .map(|b| Binding {
                    slot: b.slot,
                    access: b.access,
                    modify: b.modify,
                    resource: index[&b.resource],
                })
                .collect();
            Some(CompiledNode {
                name: node.name,
                kind: node.kind,
                location: node.location,
                level: node.level,
                step,
                bindings,
                pass: node.pass,
            })
        })
        .collect();

    graph.nodes = nodes;
    graph.order = entries;
    graph.slice_loop = slice_loop;
    graph.light_loop = light_loop;
    graph.resources = resources;
    graph.physical = physical;
}

/// The descriptor of a resource over all its bindings: buffers take the union of usages.
fn merge_resolved(have: Option<PhysicalDesc>, add: Option<PhysicalDesc>) -> Option<PhysicalDesc> {
    match (have, add) {
        (
            Some(PhysicalDesc::Buffer { size, usage }),
            Some(PhysicalDesc::Buffer { usage: more, .. }),
        ) => Some(PhysicalDesc::Buffer {
            size,
            usage: usage | more,
        }),
        (Some(have), _) => Some(have),
        (None, add) => add,
    }
}
