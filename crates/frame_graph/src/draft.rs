//! The first step of compiling: a flat list of instantiated nodes with resolved bindings, built
//! from a parsed pipeline with scope, name and slot checks, and the caller's requested prunes.

use std::collections::BTreeMap;

use crate::error::{GraphError, Location};
use std::cell::RefCell;
use std::collections::BTreeSet;

use crate::pass::{BuildContext, Features, Pass, PassRegistry, PassScope};
use crate::prune::PruneReason;
use crate::resource::{Access, BaseSizes, PhysicalDesc, ResourceDesc, SizeRule};
use crate::spec::{
    LIGHT_LOOP, LightLoopSpec, NodeSpec, PassBody, PipelineSpec, SLICE_LOOP, SliceLoopSpec, Source,
};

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
    /// For a `Modify` slot, which half this binding is: the read of the current version
    /// (`false`) or the write of the next (`true`); `None` for other slots.
    pub modify: Option<bool>,
    pub access: Access,
    pub desc: ResourceDesc,
    pub resolved: Option<PhysicalDesc>,
    pub resource: String,
    pub sink: bool,
}

pub(crate) struct DraftNode {
    pub name: String,
    pub kind: Box<str>,
    pub location: Location,
    pub level: NodeLevel,
    /// Whether it is inside the light loop (runs once per light sweep).
    pub sweep: bool,
    pub pass: Box<dyn Pass>,
    pub bindings: Vec<DraftBinding>,
    /// The reason of a requested prune that removed it.
    pub removed: Option<String>,
}

impl DraftBinding {
    /// Whether this binding is half `half` of a `Modify` slot on `resource` (`Some(false)` its
    /// read, `Some(true)` its write) or, with `None`, a plain write of `resource`.
    fn writes_half(&self, resource: &str, half: Option<bool>) -> bool {
        self.resource == resource && self.modify == half && (half.is_some() || self.access.writes())
    }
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
    pub carry: Vec<(String, String)>,
    /// Whether the slice loop is inside the light loop.
    pub sweep: bool,
    pub removed: Option<String>,
}

/// The light loop: its nodes are the draft nodes with `sweep` set.
pub(crate) struct DraftLights {
    pub name: String,
    pub location: Location,
    pub removed: Option<String>,
}

/// All nodes of a pipeline (frame and per-slice), in file order.
pub(crate) struct Draft {
    pub nodes: Vec<DraftNode>,
    pub slice_loop: Option<DraftLoop>,
    pub light_loop: Option<DraftLights>,
    /// Formats replaced because the adapter cannot render them: target -> (asked, used).
    pub substituted: BTreeMap<String, (wgpu::TextureFormat, wgpu::TextureFormat)>,
    /// The features the nodes provide.
    pub features: Features,
    /// How often each name was seen while building (to locate the n-th `name: "x"`).
    seen: BTreeMap<String, usize>,
}

/// What building a node needs besides its spec.
struct Inputs<'a> {
    source: &'a Source,
    registry: &'a PassRegistry,
    build: BuildContext<'a>,
    sizes: &'a BaseSizes,
}

impl Draft {
    /// Instantiates every node through `registry`, checking scopes, unique names, `bind` keys
    /// and that every buffer class the file lists is used; then chains `Modify` slots.
    pub fn build(
        spec: &PipelineSpec,
        source: &Source,
        registry: &PassRegistry,
        sizes: &BaseSizes,
        cannot_render: &[wgpu::TextureFormat],
    ) -> Result<Self, GraphError> {
        let used = RefCell::new(BTreeSet::new());
        let substituted = RefCell::new(BTreeMap::new());
        let features = features(spec, source, registry);
        let inputs = Inputs {
            source,
            registry,
            build: BuildContext {
                features: &features,
                buffers: &spec.buffers,
                used: &used,
                cannot_render,
                substituted: &substituted,
            },
            sizes,
        };
        let mut draft = Draft {
            nodes: Vec::new(),
            slice_loop: None,
            light_loop: None,
            substituted: BTreeMap::new(),
            features: features.clone(),
            seen: BTreeMap::new(),
        };
        for node in &spec.frame {
            let location = draft.locate(source, &node.name)?;
            match &node.pass {
                PassBody::Loop(lp) => draft.add_loop(node, lp, location, false, &inputs)?,
                PassBody::Lights(ll) => draft.add_lights(node, ll, location, &inputs)?,
                PassBody::Call(_) => {
                    check_scope(node, &location, None, registry)?;
                    let built = instantiate(node, location, NodeLevel::Frame, false, &inputs)?;
                    draft.nodes.push(built);
                }
            }
        }
        let used = used.into_inner();
        if let Some(unused) = spec.buffers.keys().find(|k| !used.contains(*k)) {
            let known: Vec<&str> = used.iter().map(String::as_str).collect();
            return Err(GraphError::InvalidParam {
                location: source.key_location("buffers"),
                node: "pipeline".into(),
                field: format!("buffers.{unused}").into(),
                message: format!(
                    "no node uses buffer class `{unused}`; the classes this pipeline's nodes use \
                     are: {}",
                    if known.is_empty() {
                        "none".to_owned()
                    } else {
                        known.join(", ")
                    }
                )
                .into(),
            });
        }
        // The eye and light buffers hold colour and transmittance (RGBA): a format with fewer
        // channels would drop transmittance and render garbage, so it is refused here.
        for (class, b) in &spec.buffers {
            let Some(format) = b.format else { continue };
            let channels = wgpu::TextureFormat::from(format).components();
            if matches!(class.as_str(), "eye" | "light") && channels < 4 {
                return Err(GraphError::InvalidParam {
                    location: source.key_location("buffers"),
                    node: "pipeline".into(),
                    field: format!("buffers.{class}.format").into(),
                    message: format!(
                        "{format:?} has {channels} channel(s); the `{class}` buffer holds RGB \
                         and transmittance, so it needs an RGBA format: Rgba32Float, \
                         Rgba16Float, Rgba16Unorm or Rgba8Unorm"
                    )
                    .into(),
                });
            }
        }
        draft.chain_modifies()?;
        draft.substituted = substituted.into_inner();
        Ok(draft)
    }

    /// Gives every resource that `Modify` slots touch one name per version: its writer writes
    /// `r~0`, the i-th modifier (in file order) reads `r~(i-1)` and writes `r~i`, the last
    /// writes `r` itself, so readers, carries and sinks see the final version. Order then
    /// follows versions, and the usual one-writer-per-resource check covers each version.
    fn chain_modifies(&mut self) -> Result<(), GraphError> {
        let mut modified: Vec<String> = Vec::new();
        for b in self.nodes.iter().flat_map(|n| &n.bindings) {
            if b.modify == Some(true) && !modified.contains(&b.resource) {
                modified.push(b.resource.clone());
            }
        }
        for resource in modified {
            let touches = |i: usize, half| {
                self.nodes[i]
                    .bindings
                    .iter()
                    .any(|b| b.writes_half(&resource, half))
            };
            let modifiers: Vec<usize> = (0..self.nodes.len())
                .filter(|&i| touches(i, Some(true)))
                .collect();
            let writer = (0..self.nodes.len()).find(|&i| touches(i, None));
            let Some(writer) = writer else {
                let first = &self.nodes[modifiers[0]];
                return Err(GraphError::UnwrittenResource {
                    location: first.location.clone(),
                    node: first.name.as_str().into(),
                    slot: first
                        .bindings
                        .iter()
                        .find(|b| b.writes_half(&resource, Some(true)))
                        .map_or("", |b| b.slot)
                        .into(),
                    resource: resource.as_str().into(),
                    reason: "it is modified (read and rewritten) but no node writes it first: add \
                             a node that writes it, or bind the slot to a written resource"
                        .into(),
                });
            };
            // A sink is the final version: the writer's sink flag moves to the last modifier.
            let mut sink = false;
            for b in self.nodes[writer]
                .bindings
                .iter_mut()
                .filter(|b| b.writes_half(&resource, None))
            {
                sink |= std::mem::replace(&mut b.sink, false);
            }
            let version = |v: usize| format!("{resource}~{v}");
            rename(&mut self.nodes[writer], &resource, None, &version(0));
            let last = modifiers.len() - 1;
            for (v, &m) in modifiers.iter().enumerate() {
                let out = if v == last {
                    resource.clone()
                } else {
                    version(v + 1)
                };
                rename(&mut self.nodes[m], &resource, Some(false), &version(v));
                rename(&mut self.nodes[m], &resource, Some(true), &out);
            }
            for b in self.nodes[modifiers[last]]
                .bindings
                .iter_mut()
                .filter(|b| b.writes_half(&resource, Some(true)))
            {
                b.sink |= sink;
            }
        }
        Ok(())
    }

    /// Adds the light loop `node` and the nodes it runs per sweep (frame nodes and a
    /// `SliceLoop`).
    fn add_lights(
        &mut self,
        node: &NodeSpec,
        ll: &LightLoopSpec,
        location: Location,
        inputs: &Inputs<'_>,
    ) -> Result<(), GraphError> {
        let first = self.light_loop.as_ref().map(|l| l.name.as_str());
        check_loop(node, &location, (LIGHT_LOOP, "light", "per_light"), first)?;
        if ll.per_light.is_empty() {
            return Err(GraphError::WrongScope {
                location,
                node: node.name.as_str().into(),
                kind: LIGHT_LOOP.into(),
                message: "has no nodes: put the nodes that run once per light in its \
                          `per_light` list, or remove it"
                    .into(),
            });
        }
        self.light_loop = Some(DraftLights {
            name: node.name.clone(),
            location,
            removed: None,
        });
        for child in &ll.per_light {
            let location = self.locate(inputs.source, &child.name)?;
            match &child.pass {
                PassBody::Loop(lp) => self.add_loop(child, lp, location, true, inputs)?,
                PassBody::Lights(_) => {
                    return Err(GraphError::WrongScope {
                        location,
                        node: child.name.as_str().into(),
                        kind: LIGHT_LOOP.into(),
                        message: format!(
                            "is a LightLoop inside light loop `{}`; light loops do not nest: \
                             move its per_light nodes into `{}`",
                            node.name, node.name
                        )
                        .into(),
                    });
                }
                PassBody::Call(_) => {
                    check_scope(child, &location, None, inputs.registry)?;
                    let built = instantiate(child, location, NodeLevel::Frame, true, inputs)?;
                    self.nodes.push(built);
                }
            }
        }
        Ok(())
    }

    /// Adds the slice loop `node` and its per-slice nodes (`sweep`: inside the light loop).
    fn add_loop(
        &mut self,
        node: &NodeSpec,
        lp: &SliceLoopSpec,
        location: Location,
        sweep: bool,
        inputs: &Inputs<'_>,
    ) -> Result<(), GraphError> {
        let first = self.slice_loop.as_ref().map(|l| l.name.as_str());
        check_loop(node, &location, (SLICE_LOOP, "slice", "per_slice"), first)?;
        self.slice_loop = Some(DraftLoop {
            name: node.name.clone(),
            location,
            carry: lp
                .carry
                .iter()
                .map(|(s, n)| (s.clone(), n.clone()))
                .collect(),
            sweep,
            removed: None,
        });
        for child in &lp.per_slice {
            let location = self.locate(inputs.source, &child.name)?;
            check_scope(child, &location, Some(&node.name), inputs.registry)?;
            let built = instantiate(child, location, NodeLevel::PerSlice, sweep, inputs)?;
            self.add_carries(&built)?;
            self.nodes.push(built);
        }
        // Carries in name order, whoever declared them (the file's map is ordered so too).
        if let Some(lp) = self.slice_loop.as_mut() {
            lp.carry.sort();
        }
        Ok(())
    }

    /// Adds the carries per-slice node `node` declares (`Pass::carries`, pairs of its slots)
    /// to the loop's, as the resources its slots are bound to. The same carry declared twice
    /// (by the file and a node, or by two nodes) is one; one state carried to two nexts is
    /// refused.
    fn add_carries(&mut self, node: &DraftNode) -> Result<(), GraphError> {
        let lp = self
            .slice_loop
            .as_mut()
            .expect("per-slice nodes are added inside their loop");
        for (state_slot, next_slot) in node.pass.carries() {
            let resource = |slot: &str| {
                node.bindings
                    .iter()
                    .find(|b| b.slot == slot)
                    .map(|b| b.resource.clone())
            };
            let (Some(state), Some(next)) = (resource(state_slot), resource(next_slot)) else {
                return Err(GraphError::Carry {
                    location: node.location.clone(),
                    node: lp.name.as_str().into(),
                    state: state_slot.into(),
                    next: next_slot.into(),
                    message: format!(
                        "node `{}` declares a carry between slots it does not have (a bug in \
                         its pass kind `{}`)",
                        node.name, node.kind
                    )
                    .into(),
                });
            };
            match lp.carry.iter().find(|(s, _)| *s == state) {
                Some((_, n)) if *n == next => {}
                Some((_, other)) => {
                    return Err(GraphError::Carry {
                        location: node.location.clone(),
                        node: lp.name.as_str().into(),
                        state: state.as_str().into(),
                        next: next.as_str().into(),
                        message: format!(
                            "node `{}` carries `{state}` to `{next}`, and the loop already \
                             carries it to `{other}`: a state has one next; remove the \
                             loop's `carry` entry or bind the node's `{next_slot}` to \
                             `{other}`",
                            node.name
                        )
                        .into(),
                    });
                }
                None => lp.carry.push((state, next)),
            }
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
            if let Some(ll) = self.light_loop.as_mut().filter(|ll| &ll.name == name) {
                if ll.removed.is_none() {
                    ll.removed = Some(reason.clone());
                    pruned.push((name.clone(), requested(reason)));
                    let inner = format!("inside pruned light loop `{name}`: {reason}");
                    if let Some(lp) = self
                        .slice_loop
                        .as_mut()
                        .filter(|lp| lp.sweep && lp.removed.is_none())
                    {
                        lp.removed = Some(inner.clone());
                        pruned.push((lp.name.clone(), requested(&inner)));
                    }
                    for node in self.nodes.iter_mut().filter(|n| n.sweep) {
                        if node.removed.is_none() {
                            node.removed = Some(inner.clone());
                            pruned.push((node.name.clone(), requested(&inner)));
                        }
                    }
                }
            } else if let Some(lp) = self.slice_loop.as_mut().filter(|lp| &lp.name == name) {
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
                nodes.extend(self.light_loop.iter().map(|ll| ll.name.as_str().into()));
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

    /// The light loop, unless a requested prune removed it.
    pub fn live_lights(&self) -> Option<&DraftLights> {
        self.light_loop.as_ref().filter(|ll| ll.removed.is_none())
    }
}

/// The features the pipeline's nodes provide, each with its first provider, in file order.
fn features(spec: &PipelineSpec, source: &Source, registry: &PassRegistry) -> Features {
    let mut features = Features::default();
    let mut add = |node: &NodeSpec| {
        if let PassBody::Call(call) = &node.pass {
            for f in registry.provides(call, &source.file) {
                features.insert(f, &node.name);
            }
        }
    };
    fn walk(nodes: &[NodeSpec], add: &mut dyn FnMut(&NodeSpec)) {
        for node in nodes {
            match &node.pass {
                PassBody::Loop(lp) => walk(&lp.per_slice, add),
                PassBody::Lights(ll) => walk(&ll.per_light, add),
                PassBody::Call(_) => add(node),
            }
        }
    }
    walk(&spec.frame, &mut add);
    features
}

/// A loop node of kind `what.0` (`what.1` its level, `what.2` its list) is refused when the
/// pipeline has one already (`first`) or when it binds slots (a loop has none).
fn check_loop(
    node: &NodeSpec,
    location: &Location,
    what: (&str, &str, &str),
    first: Option<&str>,
) -> Result<(), GraphError> {
    let (kind, level, list) = what;
    if let Some(first) = first {
        return Err(GraphError::WrongScope {
            location: location.clone(),
            node: node.name.as_str().into(),
            kind: kind.into(),
            message: format!(
                "is a second {kind} (the first is `{first}`); a pipeline has one {level} loop: \
                 merge their {list} lists"
            )
            .into(),
        });
    }
    if let Some((slot, resource)) = node.bind.iter().next() {
        return Err(GraphError::UnknownSlot {
            location: location.clone(),
            node: node.name.as_str().into(),
            slot: slot.as_str().into(),
            resource: resource.as_str().into(),
            slots: vec![
                format!(
                    "(none: a {kind} has no slots; bind its {} nodes)",
                    list.replace('_', "-")
                )
                .into(),
            ],
        });
    }
    Ok(())
}

/// Renames the bindings of `node` to `resource` of modify half `half` (`None`: the plain
/// writer) to `to`.
fn rename(node: &mut DraftNode, resource: &str, half: Option<bool>, to: &str) {
    for b in node
        .bindings
        .iter_mut()
        .filter(|b| b.writes_half(resource, half))
    {
        b.resource = to.to_owned();
    }
}

/// A `WrongScope` error when `node` is misplaced: in the frame list (`in_loop` is `None`) or in
/// the per-slice list of loop `in_loop`.
fn check_scope(
    node: &NodeSpec,
    location: &Location,
    in_loop: Option<&str>,
    registry: &PassRegistry,
) -> Result<(), GraphError> {
    let scope = match &node.pass {
        PassBody::Loop(_) => None,
        PassBody::Lights(_) => {
            let Some(outer) = in_loop else { return Ok(()) };
            return Err(GraphError::WrongScope {
                location: location.clone(),
                node: node.name.as_str().into(),
                kind: LIGHT_LOOP.into(),
                message: format!(
                    "is a LightLoop inside slice loop `{outer}`; the SliceLoop goes inside the \
                     LightLoop's `per_light` list, not around it"
                )
                .into(),
            });
        }
        PassBody::Call(call) => match registry.scope(&call.kind) {
            Some(scope) => Some(scope),
            // Unknown kinds are reported when the node is built.
            None => return Ok(()),
        },
    };
    let message = match (in_loop, scope) {
        (Some(outer), None) => format!(
            "is a SliceLoop inside slice loop `{outer}`; slice loops do not nest: move its \
             per_slice nodes into `{outer}`"
        ),
        (None, Some(PassScope::PerSlice)) => "runs once per slice but is in the `frame` list: \
                                              move it into the SliceLoop's `per_slice` list"
            .to_owned(),
        (Some(outer), Some(PassScope::Frame)) => format!(
            "runs once per frame but is inside slice loop `{outer}`: move it to the `frame` list"
        ),
        (None, None | Some(PassScope::Frame)) | (Some(_), Some(PassScope::PerSlice)) => {
            return Ok(());
        }
    };
    Err(GraphError::WrongScope {
        location: location.clone(),
        node: node.name.as_str().into(),
        kind: node.pass.kind().into(),
        message: message.into(),
    })
}

/// Builds one node's pass and binds its slots.
fn instantiate(
    node: &NodeSpec,
    location: Location,
    level: NodeLevel,
    sweep: bool,
    inputs: &Inputs<'_>,
) -> Result<DraftNode, GraphError> {
    let PassBody::Call(call) = &node.pass else {
        // Nested loops are rejected by check_scope before this.
        return Err(GraphError::WrongScope {
            location,
            node: node.name.as_str().into(),
            kind: node.pass.kind().into(),
            message: "loops do not nest this way: a SliceLoop may sit in a LightLoop's \
                      `per_light` list, and nothing else nests"
                .into(),
        });
    };
    let kind: Box<str> = call.kind.as_str().into();
    let pass = inputs.registry.build(
        &node.name,
        call,
        &inputs.source.file,
        &inputs.build,
        &location,
    )?;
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
        let caller_supplied = matches!(slot.desc, ResourceDesc::External | ResourceDesc::Input(_));
        if caller_supplied && slot.access.writes() {
            return Err(GraphError::ExternalWrite {
                location,
                node: node.name.as_str().into(),
                slot: slot.name.into(),
                resource: resource.into(),
            });
        }
        if let ResourceDesc::Texture2d {
            size: SizeRule::Buffer { class, .. },
            ..
        } = slot.desc
        {
            inputs.build.uses(class);
        }
        let resolved = PhysicalDesc::resolve(&slot.desc, inputs.sizes);
        let binding = |access, modify| DraftBinding {
            slot: slot.name,
            modify,
            access,
            desc: slot.desc,
            resolved,
            resource: resource.to_owned(),
            sink: slot.sink && access != Access::Read,
        };
        if slot.access == Access::Modify {
            bindings.push(binding(Access::Read, Some(false)));
            bindings.push(binding(Access::Write, Some(true)));
        } else {
            bindings.push(binding(slot.access, None));
        }
    }
    Ok(DraftNode {
        name: node.name.clone(),
        kind,
        location,
        level,
        sweep,
        pass,
        bindings,
        removed: None,
    })
}
