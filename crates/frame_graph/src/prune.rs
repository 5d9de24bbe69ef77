//! Pruning, rend3 style: walk back from the sinks through the writers of everything read; nodes
//! not reached produce nothing anyone reads. Requested prunes (by the caller) come before.

use std::collections::BTreeMap;
use std::fmt;

use crate::draft::{Draft, NodeLevel};
use crate::error::GraphError;
use crate::spec::Source;

/// Why a node is not in the compiled graph.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PruneReason {
    /// Nobody (transitively) reads what it writes on the way to a sink.
    Unread {
        /// The resources it would have written.
        outputs: Vec<String>,
    },
    /// The caller asked for it (e.g. a scene planner: "scene has no meshes").
    Requested {
        /// The caller's reason.
        reason: String,
    },
}

impl fmt::Display for PruneReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PruneReason::Unread { outputs } if outputs.is_empty() => {
                write!(f, "it writes nothing")
            }
            PruneReason::Unread { outputs } => {
                write!(
                    f,
                    "nothing on the way to a sink reads its outputs ({})",
                    outputs.join(", ")
                )
            }
            PruneReason::Requested { reason } => write!(f, "requested: {reason}"),
        }
    }
}

/// Which live nodes a sink needs, transitively. A per-slice reader of a carried state also needs
/// the writer of its next (the state of slice k > 0 is slice k-1's next).
pub(crate) fn keep_set(
    draft: &Draft,
    writers: &BTreeMap<String, usize>,
    carries: &[(String, String)],
    source: &Source,
) -> Result<Vec<bool>, GraphError> {
    // Sinks, and (with a live loop) the producer of the loop's SliceCount, which the loop
    // reads although no slot says so.
    let count = std::any::TypeId::of::<crate::data::SliceCount>();
    let counts_slices = |b: &crate::draft::DraftBinding| {
        draft.live_loop().is_some()
            && matches!(b.desc, crate::resource::ResourceDesc::Data(d) if d.type_id == count)
    };
    let mut stack: Vec<usize> = draft
        .live()
        .filter(|&i| draft.nodes[i].writes().any(|b| b.sink))
        .collect();
    if stack.is_empty() {
        let pruned_sinks: Vec<&str> = draft
            .nodes
            .iter()
            .filter(|n| n.removed.is_some() && n.writes().any(|b| b.sink))
            .map(|n| n.name.as_str())
            .collect();
        let message = if pruned_sinks.is_empty() {
            "no node writes a sink (a graph output), so the pipeline renders nothing: add an \
             output pass (e.g. `Resolve`) to the `frame` list"
                .to_owned()
        } else {
            format!(
                "no node writes a sink (a graph output): its writers ({}) were pruned by request; \
                 do not prune them",
                pruned_sinks.join(", ")
            )
        };
        let location = source.key_location("frame");
        return Err(GraphError::NoSink {
            location,
            message: message.into(),
        });
    }
    stack.extend(
        draft
            .live()
            .filter(|&i| draft.nodes[i].writes().any(counts_slices)),
    );
    let mut kept = vec![false; draft.nodes.len()];
    while let Some(i) = stack.pop() {
        if std::mem::replace(&mut kept[i], true) {
            continue;
        }
        let node = &draft.nodes[i];
        for read in node.reads() {
            stack.extend(writers.get(&read.resource));
            if node.level == NodeLevel::PerSlice {
                let next = carries.iter().find(|(state, _)| *state == read.resource);
                stack.extend(next.and_then(|(_, next)| writers.get(next)));
            }
        }
    }
    Ok(kept)
}

/// The live nodes that `kept` leaves out, with their outputs; the loop too when none of its
/// per-slice nodes is kept.
pub(crate) fn unread(draft: &Draft, kept: &[bool]) -> Vec<(String, PruneReason)> {
    let outputs = |i: usize| {
        draft.nodes[i]
            .writes()
            .map(|b| b.resource.clone())
            .collect::<Vec<_>>()
    };
    let mut pruned: Vec<(String, PruneReason)> = draft
        .live()
        .filter(|&i| !kept[i])
        .map(|i| {
            (
                draft.nodes[i].name.clone(),
                PruneReason::Unread {
                    outputs: outputs(i),
                },
            )
        })
        .collect();
    if let Some(lp) = draft.live_loop() {
        let per_slice: Vec<usize> = draft
            .live()
            .filter(|&i| draft.nodes[i].level == NodeLevel::PerSlice)
            .collect();
        if !per_slice.iter().any(|&i| kept[i]) {
            let mut all: Vec<String> = per_slice.into_iter().flat_map(outputs).collect();
            all.sort();
            all.dedup();
            pruned.push((lp.name.clone(), PruneReason::Unread { outputs: all }));
        }
    }
    pruned
}
