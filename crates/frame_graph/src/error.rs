//! The one error type of the frame graph; every message names the file and position, the node and
//! the resource involved, and says what would fix it.

use crate::pass::PassErrorKind;
use std::fmt;
use std::sync::Arc;

/// A place in a pipeline file, printed `file:line:col` (or `file` when no position is known,
/// e.g. for a pipeline built in code).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    /// The pipeline file's name as given to the parser.
    pub file: Arc<str>,
    /// 1-based line and column, when known.
    pub position: Option<(u32, u32)>,
}

impl Location {
    /// The file `file` with no position.
    pub fn in_file(file: &str) -> Self {
        Location {
            file: file.into(),
            position: None,
        }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.position {
            Some((line, col)) => write!(f, "{}:{line}:{col}", self.file),
            None => write!(f, "{}", self.file),
        }
    }
}

/// Everything that can go wrong from parsing a pipeline file to executing a frame.
#[derive(Debug, thiserror::Error)]
pub enum GraphError {
    /// A node is part of a feature whose providing node the pipeline lacks (a per-slice
    /// scattering node without its model, say).
    #[error(
        "{location}: node `{node}` ({kind}) is part of the `{feature}` feature, which no node \
         of the pipeline provides: {fix}"
    )]
    MissingFeature {
        /// The node's `name:` in the file.
        location: Location,
        /// The node.
        node: Box<str>,
        /// Its pass kind.
        kind: Box<str>,
        /// The feature it needs.
        feature: Box<str>,
        /// What to add (the providing node, with an example).
        fix: Box<str>,
    },

    /// The pipeline file could not be read.
    #[error("{file}: cannot read the pipeline file: {message}")]
    Io {
        /// The path that was opened.
        file: Box<str>,
        /// The operating system's reason.
        message: Box<str>,
    },

    /// RON syntax error, unknown pass kind, unknown/missing/ill-typed parameter.
    #[error(
        "{location}: {message}{}; fix the pipeline file at this position",
        .node.as_ref().map(|n| format!(" (in node `{n}`)")).unwrap_or_default()
    )]
    Parse {
        /// Where the parser stopped.
        location: Location,
        /// The node whose `name:` is the last one before that position, if any.
        node: Option<Box<str>>,
        /// The parser's (serde's) message.
        message: Box<str>,
    },

    /// A pass parameter (or pipeline setting) that parses but is out of range.
    #[error("{location}: node `{node}`: invalid parameter `{field}`: {message}")]
    InvalidParam {
        /// The node's `name:` in the file.
        location: Location,
        /// The node (or `pipeline` for pipeline-level settings).
        node: Box<str>,
        /// The parameter.
        field: Box<str>,
        /// What is wrong and what values are accepted.
        message: Box<str>,
    },

    /// A `bind` key that is not a slot of the pass.
    #[error(
        "{location}: node `{node}` has no slot `{slot}` (bound to resource `{resource}` in \
         `bind`); its slots are: {}; rename the key to one of them",
        .slots.join(", ")
    )]
    UnknownSlot {
        /// The node's `name:` in the file.
        location: Location,
        /// The node.
        node: Box<str>,
        /// The unknown key.
        slot: Box<str>,
        /// The resource it was bound to.
        resource: Box<str>,
        /// The pass's slots.
        slots: Vec<Box<str>>,
    },

    /// A read of a resource that no node writes (in its scope, or before the loop at frame level).
    #[error("{location}: node `{node}` reads resource `{resource}` (slot `{slot}`), but {reason}")]
    UnwrittenResource {
        /// The reader's `name:` in the file.
        location: Location,
        /// The reader.
        node: Box<str>,
        /// The reader's slot.
        slot: Box<str>,
        /// The resource.
        resource: Box<str>,
        /// Why nothing writes it, and the fix.
        reason: Box<str>,
    },

    /// Two nodes write one resource.
    #[error(
        "{location}: resource `{resource}` is written by two nodes, `{first}` and `{second}`; \
         a resource has exactly one writer: bind one of them to another resource \
         (e.g. `bind: {{\"{slot}\": \"{resource}_2\"}}` on `{second}`)"
    )]
    DuplicateWriter {
        /// The second writer's `name:` in the file.
        location: Location,
        /// The resource.
        resource: Box<str>,
        /// The first writer.
        first: Box<str>,
        /// The second writer.
        second: Box<str>,
        /// The second writer's slot.
        slot: Box<str>,
    },

    /// The read/write dependencies form a cycle.
    #[error(
        "{location}: nodes {} form a cycle through resources {}; every node must only read \
         what nodes before it write: break the cycle by binding one of these reads to another resource",
        .nodes.join(" -> "), .resources.join(", ")
    )]
    Cycle {
        /// The first node's `name:` in the file.
        location: Location,
        /// The nodes on the cycle.
        nodes: Vec<Box<str>>,
        /// The resources that link them.
        resources: Vec<Box<str>>,
    },

    /// A reader declares another format (or kind) than the writer of a resource.
    #[error(
        "{location}: resource `{resource}` is written by `{writer}` as {writer_desc} but read by \
         `{reader}` as {reader_desc}; bind the reader to a resource of the right format or change \
         the writer's format"
    )]
    FormatMismatch {
        /// The reader's `name:` in the file.
        location: Location,
        /// The resource.
        resource: Box<str>,
        /// The writer.
        writer: Box<str>,
        /// What the writer declares.
        writer_desc: Box<str>,
        /// The reader.
        reader: Box<str>,
        /// What the reader declares.
        reader_desc: Box<str>,
    },

    /// A reader declares another size than the writer of a resource.
    #[error(
        "{location}: resource `{resource}` is written by `{writer}` at {writer_size} but read by \
         `{reader}` at {reader_size}; make both sizes agree (e.g. the `buffers` class / pass size \
         parameters) or bind the reader to a resource of its size"
    )]
    SizeMismatch {
        /// The reader's `name:` in the file.
        location: Location,
        /// The resource.
        resource: Box<str>,
        /// The writer.
        writer: Box<str>,
        /// The writer's resolved size.
        writer_size: Box<str>,
        /// The reader.
        reader: Box<str>,
        /// The reader's resolved size.
        reader_size: Box<str>,
    },

    /// A pass in the wrong list: per-slice at frame level, frame inside the loop, nested loops.
    #[error("{location}: node `{node}` ({kind}) {message}")]
    WrongScope {
        /// The node's `name:` in the file.
        location: Location,
        /// The node.
        node: Box<str>,
        /// The pass kind.
        kind: Box<str>,
        /// What is wrong and where the node belongs.
        message: Box<str>,
    },

    /// Two nodes share a name.
    #[error(
        "{location}: node name `{node}` is used twice (first at {first}); node names must be \
         unique in a pipeline: rename one"
    )]
    DuplicateNode {
        /// The second node's `name:` in the file.
        location: Location,
        /// The name.
        node: Box<str>,
        /// The first node's `name:`.
        first: Location,
    },

    /// A loop-carried resource pair that cannot ping-pong.
    #[error("{location}: slice loop `{node}`: carry `{state}` -> `{next}`: {message}")]
    Carry {
        /// The loop's (or offending node's) `name:` in the file.
        location: Location,
        /// The loop node.
        node: Box<str>,
        /// The carried state resource.
        state: Box<str>,
        /// Its next-slice resource.
        next: Box<str>,
        /// What is wrong and the fix.
        message: Box<str>,
    },

    /// No node writes a sink slot, so the graph produces nothing.
    #[error("{location}: {message}")]
    NoSink {
        /// The pipeline's `frame:` list.
        location: Location,
        /// Why, and the fix.
        message: Box<str>,
    },

    /// A pass writes a resource that it declares `External` (supplied by the caller).
    #[error(
        "{location}: node `{node}` writes resource `{resource}` (slot `{slot}`) which it declares \
         External; externals are supplied by the caller and only read: bind the slot to a graph resource"
    )]
    ExternalWrite {
        /// The node's `name:` in the file.
        location: Location,
        /// The node.
        node: Box<str>,
        /// The slot.
        slot: Box<str>,
        /// The resource.
        resource: Box<str>,
    },

    /// A requested prune names a node that the pipeline does not have.
    #[error(
        "{location}: cannot prune node `{node}` (reason: {reason}): the pipeline has no such node; \
         its nodes are: {}",
        .nodes.join(", ")
    )]
    UnknownPrune {
        /// The pipeline file.
        location: Location,
        /// The requested node.
        node: Box<str>,
        /// The requested reason.
        reason: Box<str>,
        /// The pipeline's nodes.
        nodes: Vec<Box<str>>,
    },

    /// `Pass::prepare` failed.
    #[error("{location}: node `{node}` ({kind}): prepare failed: {message}")]
    Prepare {
        /// The node's `name:` in the file.
        location: Location,
        /// The node.
        node: Box<str>,
        /// The pass kind.
        kind: Box<str>,
        /// What kind of failure.
        failure: PassErrorKind,
        /// The pass's message.
        message: Box<str>,
    },

    /// A wgpu validation or out-of-memory error captured while preparing or executing.
    #[error("{location}: {context}: wgpu error: {message}")]
    Device {
        /// The node's `name:` in the file (or the file when the whole frame is concerned).
        location: Location,
        /// What was being done (node name, resource creation, frame submission).
        context: Box<str>,
        /// wgpu's message.
        message: Box<str>,
    },

    /// An `External` resource that the caller did not supply in the externals given to `execute`.
    #[error(
        "{location}: resource `{resource}` is External (read by {}) but the caller supplied no \
         `{resource}` in the externals given to execute; insert it there",
        .readers.join(", ")
    )]
    MissingExternal {
        /// The first reader's `name:` in the file.
        location: Location,
        /// The resource.
        resource: Box<str>,
        /// The nodes that read it.
        readers: Vec<Box<str>>,
    },

    /// A pass kind the registry does not know.
    #[error(
        "{location}: node `{node}`: unknown pass `{kind}`; the known passes are: {}",
        .known.join(", ")
    )]
    UnknownPass {
        /// The kind's position in the file.
        location: Location,
        /// The node.
        node: Box<str>,
        /// The kind as written.
        kind: Box<str>,
        /// Every registered kind.
        known: Vec<Box<str>>,
    },

    /// A pass failed while updating or recording a frame (missing frame data, say).
    #[error("{location}: node `{node}` ({kind}): {stage} failed: {message}")]
    Pass {
        /// The node's `name:` in the file.
        location: Location,
        /// The node.
        node: Box<str>,
        /// The pass kind.
        kind: Box<str>,
        /// `update` or `record`.
        stage: &'static str,
        /// What kind of failure.
        failure: PassErrorKind,
        /// The pass's message.
        message: Box<str>,
    },

    /// A blackboard input (`Slot::input`) that the caller did not put on the frame data.
    #[error(
        "{location}: resource `{resource}` is an input of type {type_name} (read by {}) but \
         the caller put no {type_name} on the frame data; insert it there",
        .readers.join(", ")
    )]
    MissingInput {
        /// The first reader's `name:` in the file.
        location: Location,
        /// The resource.
        resource: Box<str>,
        /// The value's type.
        type_name: Box<str>,
        /// The nodes that read it.
        readers: Vec<Box<str>>,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stays_small_enough_for_results() {
        // clippy::result_large_err fires at 128 bytes in every crate returning it.
        assert!(
            std::mem::size_of::<GraphError>() < 128,
            "{}",
            std::mem::size_of::<GraphError>()
        );
    }
}
