//! The first step of compiling: a flat list of instantiated nodes with resolved bindings, built
//! from a parsed pipeline with scope, name and slot checks, and the caller's requested prunes.

use std::collections::BTreeMap;

use crate::error::{GraphError, Location};
use crate::pass::{Pass, PassKind, PassScope, PipelineSettings};
use crate::prune::PruneReason;
use crate::resource::{Access, BaseSizes, PhysicalDesc, ResourceDesc};
use crate::spec::{NodeSpec, PipelineSpec, SliceLoopSpec, Source, SpacingSpec};

/// Which list a node is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NodeLevel {
    /// The frame list.
    Frame,
    /// The slice loop's per-slice list.
    PerSlice,
}

/// A node's slot, bound to a resource name.
pub(crate) struct DraftBinding {
    pub slot: &'static str,
    pub access: Access,
    pub desc: ResourceDesc,
    pub resolved: Option<PhysicalDesc>,
    pub resource: String,
    pub sink: bool,
}

pub(crate) struct DraftNode {
    pub name: String,
    pub kind: &'static str,
    pub location: Location,
    pub level: NodeLevel,
    pub pass: Box<dyn Pass>,
    pub bindings: Vec<DraftBinding>,
    /// The reason of a requested prune that removed it.
    pub removed: Option<String>,
}

impl DraftNode {
    pub fn reads(&self) -> impl Iterator<Item = &DraftBinding> {
        self.bindings.iter().filter(|b| !b.access.writes())
    }

    pub fn writes(&self) -> impl Iterator<Item = &DraftBinding> {
        self.bindings.iter().filter(|b| b.access.writes())
    }
}

pub(crate) struct DraftLoop {
    pub name: String,
    pub location: Location,
    pub spacing: SpacingSpec,
    pub carry: Vec<(String, String)>,
    pub removed: Option<String>,
}

/// All nodes of a pipeline (frame and per-slice), in file order.
pub(crate) struct Draft {
    pub nodes: Vec<DraftNode>,
    pub slice_loop: Option<DraftLoop>,
    /// How often each name was seen while building (to locate the n-th `name: "x"`).
    seen: BTreeMap<String, usize>,
}

/// What building a node needs besides its spec.
struct Inputs<'a> {
    source: &'a Source,
    settings: &'a PipelineSettings,
    sizes: &'a BaseSizes,
}

impl Draft {
    /// Instantiates every node, checking scopes, unique names and `bind` keys.
    pub fn build<K: PassKind>(
        spec: &PipelineSpec<K>,
        source: &Source,
        settings: &PipelineSettings,
        sizes: &BaseSizes,
    ) -> Result<Self, GraphError> {
        let inputs = Inputs {
            source,
            settings,
            sizes,
        };
        let mut draft = Draft {
            nodes: Vec::new(),
            slice_loop: None,
            seen: BTreeMap::new(),
        };
        for node in &spec.frame {
            let location = draft.locate(source, &node.name)?;
            check_scope(node, &location, None)?;
            match node.pass.slice_loop() {
                Some(lp) => draft.add_loop(node, lp, location, &inputs)?,
                None => {
                    let built = instantiate(node, location, NodeLevel::Frame, &inputs)?;
                    draft.nodes.push(built);
                }
            }
        }
        Ok(draft)
    }

    /// Adds the slice loop `node` and its per-slice nodes.
    fn add_loop<K: PassKind>(
        &mut self,
        node: &NodeSpec<K>,
        lp: &SliceLoopSpec<K>,
        location: Location,
        inputs: &Inputs<'_>,
    ) -> Result<(), GraphError> {
        if let Some(first) = &self.slice_loop {
            return Err(GraphError::WrongScope {
                location,
                node: node.name.as_str().into(),
                kind: node.pass.kind_name(),
                message: format!(
                    "is a second SliceLoop (the first is `{}`); a pipeline has one slice loop: \
                     merge their per_slice lists",
                    first.name
                )
                .into(),
            });
        }
        if let Some((slot, resource)) = node.bind.iter().next() {
            return Err(GraphError::UnknownSlot {
                location,
                node: node.name.as_str().into(),
                slot: slot.as_str().into(),
                resource: resource.as_str().into(),
                slots: vec!["(none: a SliceLoop has no slots; bind its per-slice nodes)".into()],
            });
        }
        self.slice_loop = Some(DraftLoop {
            name: node.name.clone(),
            location,
            spacing: lp.spacing,
            carry: lp
                .carry
                .iter()
                .map(|(s, n)| (s.clone(), n.clone()))
                .collect(),
            removed: None,
        });
        for child in &lp.per_slice {
            let location = self.locate(inputs.source, &child.name)?;
            check_scope(child, &location, Some(&node.name))?;
            let built = instantiate(child, location, NodeLevel::PerSlice, inputs)?;
            self.nodes.push(built);
        }
        Ok(())
    }

    /// The location of the next node named `name`, or a `DuplicateNode` error.
    fn locate(&mut self, source: &Source, name: &str) -> Result<Location, GraphError> {
        let count = self.seen.entry(name.to_owned()).or_insert(0);
        let location = source.node_location(name, *count);
        *count += 1;
        if *count > 1 {
            return Err(GraphError::DuplicateNode {
                location,
                node: name.into(),
                first: source.node_location(name, 0),
            });
        }
        Ok(location)
    }

    /// Applies the caller's requested prunes; returns them as pruned entries.
    pub fn apply_prunes(
        &mut self,
        requested: &[(String, String)],
        source: &Source,
    ) -> Result<Vec<(String, PruneReason)>, GraphError> {
        let mut pruned = Vec::new();
        for (name, reason) in requested {
            let requested = |reason: &str| PruneReason::Requested {
                reason: reason.to_owned(),
            };
            if let Some(lp) = self.slice_loop.as_mut().filter(|lp| &lp.name == name) {
                if lp.removed.is_none() {
                    lp.removed = Some(reason.clone());
                    pruned.push((name.clone(), requested(reason)));
                    let inner = format!("inside pruned slice loop `{name}`: {reason}");
                    for node in self
                        .nodes
                        .iter_mut()
                        .filter(|n| n.level == NodeLevel::PerSlice)
                    {
                        if node.removed.is_none() {
                            node.removed = Some(inner.clone());
                            pruned.push((node.name.clone(), requested(&inner)));
                        }
                    }
                }
            } else if let Some(node) = self.nodes.iter_mut().find(|n| &n.name == name) {
                if node.removed.is_none() {
                    node.removed = Some(reason.clone());
                    pruned.push((name.clone(), requested(reason)));
                }
            } else {
                let mut nodes: Vec<Box<str>> =
                    self.nodes.iter().map(|n| n.name.as_str().into()).collect();
                nodes.extend(self.slice_loop.iter().map(|lp| lp.name.as_str().into()));
                return Err(GraphError::UnknownPrune {
                    location: source.file_location(),
                    node: name.as_str().into(),
                    reason: reason.as_str().into(),
                    nodes,
                });
            }
        }
        Ok(pruned)
    }

    /// Indices of nodes not removed by a requested prune.
    pub fn live(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.nodes.len()).filter(|&i| self.nodes[i].removed.is_none())
    }

    /// The loop, unless a requested prune removed it.
    pub fn live_loop(&self) -> Option<&DraftLoop> {
        self.slice_loop.as_ref().filter(|lp| lp.removed.is_none())
    }
}

/// A `WrongScope` error when `node` is misplaced: in the frame list (`in_loop` is `None`) or in
/// the per-slice list of loop `in_loop`.
fn check_scope<K: PassKind>(
    node: &NodeSpec<K>,
    location: &Location,
    in_loop: Option<&str>,
) -> Result<(), GraphError> {
    let is_loop = node.pass.slice_loop().is_some();
    let message = match (in_loop, is_loop, node.pass.scope()) {
        (Some(outer), true, _) => format!(
            "is a SliceLoop inside slice loop `{outer}`; slice loops do not nest: move its \
             per_slice nodes into `{outer}`"
        ),
        (_, false, PassScope::Loop) => "reports scope Loop but has no SliceLoop parameters; fix \
                                        its PassKind implementation"
            .to_owned(),
        (None, false, PassScope::PerSlice) => "runs once per slice but is in the `frame` list: \
                                               move it into the SliceLoop's `per_slice` list"
            .to_owned(),
        (Some(outer), false, PassScope::Frame) => format!(
            "runs once per frame but is inside slice loop `{outer}`: move it to the `frame` list"
        ),
        (None, true, _)
        | (None, false, PassScope::Frame)
        | (Some(_), false, PassScope::PerSlice) => {
            return Ok(());
        }
    };
    Err(GraphError::WrongScope {
        location: location.clone(),
        node: node.name.as_str().into(),
        kind: node.pass.kind_name(),
        message: message.into(),
    })
}

/// Builds one node's pass and binds its slots.
fn instantiate<K: PassKind>(
    node: &NodeSpec<K>,
    location: Location,
    level: NodeLevel,
    inputs: &Inputs<'_>,
) -> Result<DraftNode, GraphError> {
    let kind = node.pass.kind_name();
    let pass =
        node.pass
            .instantiate(inputs.settings)
            .map_err(|error| GraphError::InvalidParam {
                location: location.clone(),
                node: node.name.as_str().into(),
                field: error.field.into(),
                message: error.message.into(),
            })?;
    let slots = pass.slots();
    if let Some((slot, resource)) = node
        .bind
        .iter()
        .find(|(slot, _)| !slots.iter().any(|s| s.name == slot.as_str()))
    {
        return Err(GraphError::UnknownSlot {
            location,
            node: node.name.as_str().into(),
            slot: slot.as_str().into(),
            resource: resource.as_str().into(),
            slots: slots.iter().map(|s| s.name.into()).collect(),
        });
    }
    let mut bindings = Vec::with_capacity(slots.len());
    for slot in slots {
        let resource = node
            .bind
            .get(slot.name)
            .map_or(slot.default_resource, String::as_str);
        if slot.desc == ResourceDesc::External && slot.access.writes() {
            return Err(GraphError::ExternalWrite {
                location,
                node: node.name.as_str().into(),
                slot: slot.name.into(),
                resource: resource.into(),
            });
        }
        bindings.push(DraftBinding {
            slot: slot.name,
            access: slot.access,
            desc: slot.desc,
            resolved: PhysicalDesc::resolve(&slot.desc, inputs.sizes),
            resource: resource.to_owned(),
            sink: slot.sink && slot.access.writes(),
        });
    }
    Ok(DraftNode {
        name: node.name.clone(),
        kind,
        location,
        level,
        pass,
        bindings,
        removed: None,
    })
}
