//! Validation after requested prunes: one writer per resource, loop carries, and that every
//! read has a writer (or is External) whose descriptor matches the reader's.

use std::collections::BTreeMap;

use crate::draft::{Draft, DraftBinding, DraftNode, NodeLevel};
use crate::error::{GraphError, Location};
use crate::resource::{Access, PhysicalDesc, ResourceDesc, SizeRule};

/// The writer of every resource among live nodes; two writers are an error.
pub(crate) fn writers(draft: &Draft) -> Result<BTreeMap<String, usize>, GraphError> {
    let mut writers: BTreeMap<String, usize> = BTreeMap::new();
    for i in draft.live() {
        let node = &draft.nodes[i];
        for write in node.writes() {
            if let Some(&first) = writers.get(&write.resource) {
                return Err(GraphError::DuplicateWriter {
                    location: node.location.clone(),
                    resource: write.resource.as_str().into(),
                    first: draft.nodes[first].name.as_str().into(),
                    second: node.name.as_str().into(),
                    slot: write.slot.into(),
                });
            }
            writers.insert(write.resource.clone(), i);
        }
    }
    Ok(writers)
}

/// The binding through which `node` writes `resource`.
fn write_binding<'d>(node: &'d DraftNode, resource: &str) -> Option<&'d DraftBinding> {
    node.writes().find(|b| b.resource == resource)
}

/// A note when the only writer of `resource` was removed by a requested prune.
fn pruned_writer_note(draft: &Draft, resource: &str) -> Option<String> {
    draft.nodes.iter().find_map(|n| {
        let reason = n
            .removed
            .as_ref()
            .filter(|_| write_binding(n, resource).is_some())?;
        Some(format!(
            " (its writer `{}` was pruned by request ({reason}))",
            n.name
        ))
    })
}

/// Validates the loop's carries; returns the active ones (used by some per-slice node).
pub(crate) fn check_carries(
    draft: &Draft,
    writers: &BTreeMap<String, usize>,
) -> Result<Vec<(String, String)>, GraphError> {
    let Some(lp) = draft.live_loop() else {
        return Ok(Vec::new());
    };
    let per_slice: Vec<&DraftNode> = draft
        .live()
        .map(|i| &draft.nodes[i])
        .filter(|n| n.level == NodeLevel::PerSlice)
        .collect();
    let mut active = Vec::new();
    for (state, next) in &lp.carry {
        let used = per_slice.iter().any(|n| {
            n.reads().any(|b| &b.resource == state)
                || n.bindings.iter().any(|b| &b.resource == next)
        });
        let error = |location: &Location, message: String| GraphError::Carry {
            location: location.clone(),
            node: lp.name.as_str().into(),
            state: state.as_str().into(),
            next: next.as_str().into(),
            message: message.into(),
        };
        if !used {
            // A carry whose resources no node knows is a typo, not an unused option.
            // Pruned nodes count: their carries are unused, not unknown.
            let known = |r: &str| {
                draft
                    .nodes
                    .iter()
                    .any(|n| n.bindings.iter().any(|b| b.resource == r))
            };
            if let Some(unknown) = [state, next].into_iter().find(|r| !known(r)) {
                let mut names: Vec<&str> = draft
                    .nodes
                    .iter()
                    .flat_map(|n| n.bindings.iter())
                    .map(|b| b.resource.as_str())
                    .filter(|r| !r.contains('~'))
                    .collect();
                names.sort();
                names.dedup();
                return Err(error(
                    &lp.location,
                    format!(
                        "no node reads or writes `{unknown}`; carry a resource of the graph \
                         (they are: {})",
                        names.join(", ")
                    ),
                ));
            }
            log::debug!(
                "slice loop `{}`: carry `{state}` -> `{next}` is unused",
                lp.name
            );
            continue;
        }
        if state == next {
            return Err(error(
                &lp.location,
                "state and next must be two resources".to_owned(),
            ));
        }
        let state_writer = writers.get(state).map(|&w| &draft.nodes[w]);
        let next_writer = writers.get(next).map(|&w| &draft.nodes[w]);
        let state_writer = match state_writer {
            Some(w) if w.level == NodeLevel::PerSlice => {
                return Err(error(
                    &w.location,
                    format!(
                        "`{state}` is written inside the loop by `{}`; in a slice the state is \
                         read-only (its value at the slice's start): bind that output to `{next}` \
                         instead",
                        w.name
                    ),
                ));
            }
            Some(w) => w,
            None => {
                let note = pruned_writer_note(draft, state).unwrap_or_default();
                return Err(error(
                    &lp.location,
                    format!(
                        "`{state}` has no initial value{note}: add a frame node that writes \
                         `{state}` before the loop (e.g. a LightSeed pass)"
                    ),
                ));
            }
        };
        let next_writer = match next_writer {
            None => {
                let note = pruned_writer_note(draft, next).unwrap_or_default();
                return Err(error(
                    &lp.location,
                    format!(
                        "`{next}` is never written inside the loop{note}: bind exactly one \
                         per-slice node's output to it (e.g. `bind: {{\"light_out\": \"{next}\"}}`)"
                    ),
                ));
            }
            Some(w) if w.level == NodeLevel::Frame => {
                return Err(error(
                    &w.location,
                    format!(
                        "`{next}` is written at frame level by `{}`; only one per-slice node may \
                         write it: move that node into the loop or bind it to another resource",
                        w.name
                    ),
                ));
            }
            Some(w) => w,
        };
        let state_binding = write_binding(state_writer, state);
        let next_binding = write_binding(next_writer, next);
        if let Some(b) = next_binding.filter(|b| matches!(b.access, Access::Accumulate { .. })) {
            return Err(error(
                &next_writer.location,
                format!(
                    "`{}` accumulates into `{next}` (slot `{}`); the next state must be \
                     overwritten every slice: use Access::Write",
                    next_writer.name, b.slot
                ),
            ));
        }
        let describe = |b: Option<&DraftBinding>| {
            b.and_then(|b| b.resolved)
                .map_or("External".to_owned(), |d| d.to_string())
        };
        let (state_desc, next_desc) = (describe(state_binding), describe(next_binding));
        if state_desc != next_desc {
            return Err(error(
                &next_writer.location,
                format!(
                    "ping-pong needs two identical textures, but `{state}` is {state_desc} \
                     (written by `{}`) and `{next}` is {next_desc} (written by `{}`): make both \
                     writers declare the same format and size",
                    state_writer.name, next_writer.name
                ),
            ));
        }
        active.push((state.clone(), next.clone()));
    }
    Ok(active)
}

/// Every read needs a writer (or an External declaration) with a matching descriptor. A read
/// whose writer was pruned by request is an error only when the reader is still needed.
pub(crate) fn check_reads(
    draft: &Draft,
    writers: &BTreeMap<String, usize>,
    kept: &[bool],
) -> Result<(), GraphError> {
    for i in draft.live() {
        let node = &draft.nodes[i];
        for read in node.reads() {
            let Some(&w) = writers.get(&read.resource) else {
                if matches!(read.desc, ResourceDesc::External | ResourceDesc::Input(_)) {
                    continue;
                }
                let reason = match pruned_writer_note(draft, &read.resource) {
                    Some(_) if !kept[i] => continue,
                    Some(note) => format!(
                        "nothing writes it{note} and `{}` is still needed: keep that writer, \
                         or prune `{}` too",
                        node.name, node.name
                    ),
                    None => unwritten_reason(writers, node, read),
                };
                return Err(GraphError::UnwrittenResource {
                    location: node.location.clone(),
                    node: node.name.as_str().into(),
                    slot: read.slot.into(),
                    resource: read.resource.as_str().into(),
                    reason: reason.into(),
                });
            };
            check_match(&draft.nodes[w], node, read)?;
        }
    }
    Ok(())
}

fn unwritten_reason(
    writers: &BTreeMap<String, usize>,
    node: &DraftNode,
    read: &DraftBinding,
) -> String {
    let scope = match node.level {
        NodeLevel::Frame => "no node writes it",
        NodeLevel::PerSlice => "no node writes it, neither in the slice loop nor at frame level",
    };
    if let ResourceDesc::Data(d) = read.desc {
        return format!(
            "{scope}: it is frame data of type {}, made by {}: add that node",
            d.short_name(),
            d.producer
        );
    }
    let written: Vec<&str> = writers
        .keys()
        .map(String::as_str)
        .filter(|r| !r.contains('~'))
        .collect();
    format!(
        "{scope}: add a node that writes `{}`, or bind slot `{}` to a written resource ({})",
        read.resource,
        read.slot,
        if written.is_empty() {
            "none yet".to_owned()
        } else {
            written.join(", ")
        }
    )
}

/// The reader's declared descriptor must equal the writer's (format and kind, then size).
fn check_match(
    writer: &DraftNode,
    reader: &DraftNode,
    read: &DraftBinding,
) -> Result<(), GraphError> {
    let Some(write) = write_binding(writer, &read.resource) else {
        return Ok(());
    };
    let sized = |b: &DraftBinding| {
        let size = b.resolved.map_or("-".to_owned(), |d| d.size_text());
        format!("{size} ({})", b.desc)
    };
    let format_error = || GraphError::FormatMismatch {
        location: reader.location.clone(),
        resource: read.resource.as_str().into(),
        writer: writer.name.as_str().into(),
        writer_desc: write.desc.to_string().into(),
        reader: reader.name.as_str().into(),
        reader_desc: read.desc.to_string().into(),
    };
    let size_error = || GraphError::SizeMismatch {
        location: reader.location.clone(),
        resource: read.resource.as_str().into(),
        writer: writer.name.as_str().into(),
        writer_size: sized(write).into(),
        reader: reader.name.as_str().into(),
        reader_size: sized(read).into(),
    };
    if let (ResourceDesc::Data(a), ResourceDesc::Data(b)) = (write.desc, read.desc) {
        return if a.type_id == b.type_id {
            Ok(())
        } else {
            Err(format_error())
        };
    }
    match (write.resolved, read.resolved) {
        (
            Some(PhysicalDesc::Texture {
                format: fa,
                dimension: da,
                size: sa,
            }),
            Some(PhysicalDesc::Texture {
                format: fb,
                dimension: db,
                size: sb,
            }),
        ) if fa == fb && da == db => {
            let any_size = matches!(
                read.desc,
                ResourceDesc::Texture2d {
                    size: SizeRule::AsWritten,
                    ..
                }
            );
            if sa == sb || any_size {
                Ok(())
            } else {
                Err(size_error())
            }
        }
        (
            Some(PhysicalDesc::Buffer { size: sa, .. }),
            Some(PhysicalDesc::Buffer { size: sb, .. }),
        ) => {
            if sa == sb {
                Ok(())
            } else {
                Err(size_error())
            }
        }
        _ => Err(format_error()),
    }
}
