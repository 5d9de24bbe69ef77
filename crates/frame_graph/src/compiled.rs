//! The compiled graph: ordered nodes, the resource table with lifetimes and physical assignment,
//! and what was pruned. Device-free, so `lightprop graph` can print it without a GPU.

use std::fmt;

use crate::draft::NodeLevel;
use crate::error::Location;
use crate::pass::Pass;
use crate::prune::PruneReason;
use crate::resource::{Access, PhysicalDesc, ResourceDesc};

/// A node's slot bound to a resource of the compiled graph.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Binding {
    /// The pass's slot name.
    pub slot: &'static str,
    /// How the pass uses it (a `Modify` slot has a `Read` and a `Write` binding).
    pub access: Access,
    /// For the halves of a `Modify` slot: `Some(false)` reads, `Some(true)` writes.
    pub modify: Option<bool>,
    /// Index into `CompiledGraph::resources()`.
    pub resource: usize,
}

/// A kept pass node, in execution order (its index equals its step).
pub struct CompiledNode {
    /// Node name from the file.
    pub name: String,
    /// Pass kind name.
    pub kind: Box<str>,
    /// Its `name:` in the pipeline file.
    pub location: Location,
    /// Frame or per-slice.
    pub level: NodeLevel,
    /// Position in the linearized order (frame nodes, per-slice nodes, frame nodes).
    pub step: usize,
    /// Its slots with resolved resources.
    pub bindings: Vec<Binding>,
    pub(crate) pass: Box<dyn Pass>,
}

impl fmt::Debug for CompiledNode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("CompiledNode")
            .field("name", &self.name)
            .field("kind", &self.kind)
            .field("location", &self.location)
            .field("level", &self.level)
            .field("step", &self.step)
            .field("bindings", &self.bindings)
            .finish_non_exhaustive()
    }
}

impl CompiledNode {
    /// The binding of `slot`, if the pass declares it (for a `Modify` slot, its write).
    pub fn binding(&self, slot: &str) -> Option<&Binding> {
        self.bindings
            .iter()
            .find(|b| b.slot == slot && b.modify != Some(false))
    }
}

/// An inclusive range of steps during which a resource's value must survive.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Lifetime {
    /// First step that uses it.
    pub first: usize,
    /// Last step that uses it.
    pub last: usize,
}

impl Lifetime {
    /// Whether `step` lies in it.
    pub fn contains(self, step: usize) -> bool {
        (self.first..=self.last).contains(&step)
    }

    /// The smallest lifetime covering both.
    pub fn union(self, other: Lifetime) -> Lifetime {
        Lifetime {
            first: self.first.min(other.first),
            last: self.last.max(other.last),
        }
    }
}

/// Where a resource lives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ResourceScope {
    /// Written at frame level, or written per slice and read at frame level (or a sink).
    Frame,
    /// Written and read only per slice: a transient reused every slice.
    PerSlice,
    /// Supplied by the caller.
    External,
}

/// Which end of a loop carry a resource is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CarryRole {
    /// The state: read-only in a slice (its value at the slice's start).
    State,
    /// The next state: written by one per-slice node, swapped with the state after each slice.
    Next,
}

/// A loop-carried resource: two physical textures that swap roles after every slice.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Carried {
    /// State or next.
    pub role: CarryRole,
    /// The other end of the carry.
    pub partner: String,
    /// The ping-pong pair: `[holds the state in even slices, holds it in odd slices]`.
    pub physical: [usize; 2],
}

/// One logical resource of the compiled graph.
#[derive(Clone, Debug, PartialEq)]
pub struct CompiledResource {
    /// Resource name.
    pub name: String,
    /// Descriptor as the writer declares it (`External` for externals).
    pub desc: ResourceDesc,
    /// Descriptor with its size resolved (`None` for externals).
    pub resolved: Option<PhysicalDesc>,
    /// Bytes of one texture/buffer of this descriptor (0 for externals).
    pub bytes: u64,
    /// Index into `CompiledGraph::physical()` (the state's pair member for carried resources).
    pub physical: Option<usize>,
    /// Steps during which its value must survive (`None` for externals).
    pub lifetime: Option<Lifetime>,
    /// Frame, per-slice transient, or external.
    pub scope: ResourceScope,
    /// Set for the two ends of a loop carry.
    pub carried: Option<Carried>,
    /// Index of the writing node.
    pub writer: Option<usize>,
    /// Indices of the reading nodes.
    pub readers: Vec<usize>,
    /// Whether it is a graph output.
    pub sink: bool,
}

/// One physical texture or buffer, shared by logical resources with disjoint lifetimes.
#[derive(Clone, Debug, PartialEq)]
pub struct PhysicalResource {
    /// What to create.
    pub desc: PhysicalDesc,
    /// Its memory.
    pub bytes: u64,
    /// Logical resources it holds, by index.
    pub residents: Vec<usize>,
}

/// The slice loop of a compiled graph.
#[derive(Clone, Debug, PartialEq)]
pub struct CompiledLoop {
    /// Loop node name.
    pub name: String,
    /// Its `name:` in the pipeline file.
    pub location: Location,
    /// Per-slice nodes in order, by index.
    pub nodes: Vec<usize>,
    /// The steps of one slice.
    pub steps: Lifetime,
    /// Active carries as (state, next) resource indices.
    pub carries: Vec<(usize, usize)>,
    /// Frame-level interface: resources read from outside the loop.
    pub reads: Vec<usize>,
    /// Frame-level interface: resources the loop produces for frame nodes (and carry nexts).
    pub writes: Vec<usize>,
}

/// The light loop of a compiled graph: a run of frame-level entries executed once per sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct CompiledLights {
    /// Loop node name.
    pub name: String,
    /// Its `name:` in the pipeline file.
    pub location: Location,
    /// The entries of `CompiledGraph::order()` it runs, `first..end`.
    pub entries: std::ops::Range<usize>,
    /// The steps of one sweep.
    pub steps: Lifetime,
    /// Resources accumulated over the sweeps (written inside with `Accumulate`, read after):
    /// cleared once, before the first sweep.
    pub sums: Vec<usize>,
}

/// One entry of the frame-level order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OrderEntry {
    /// A frame node, by index.
    Node(usize),
    /// The slice loop (see `CompiledGraph::slice_loop`).
    SliceLoop,
}

/// Which copy of a carried resource is current, for the executor.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Phase {
    BeforeLoop,
    Slice(u32),
    AfterLoop(u32),
}

/// A validated, ordered, pruned and allocated frame graph, ready to `prepare` on a device.
#[derive(Debug)]
pub struct CompiledGraph {
    pub(crate) name: String,
    pub(crate) file: String,
    pub(crate) buffers: std::collections::BTreeMap<String, (u32, u32)>,
    pub(crate) image_size: (u32, u32),
    pub(crate) format_fallbacks:
        std::collections::BTreeMap<String, (wgpu::TextureFormat, wgpu::TextureFormat)>,
    pub(crate) nodes: Vec<CompiledNode>,
    pub(crate) order: Vec<OrderEntry>,
    pub(crate) slice_loop: Option<CompiledLoop>,
    pub(crate) light_loop: Option<CompiledLights>,
    pub(crate) resources: Vec<CompiledResource>,
    pub(crate) physical: Vec<PhysicalResource>,
    pub(crate) pruned: Vec<(String, PruneReason)>,
    pub(crate) features: crate::pass::Features,
    pub(crate) shaders: Vec<(&'static str, &'static str)>,
}

impl CompiledGraph {
    /// The features the pipeline's nodes provide (`PassType::provides`), with their nodes.
    pub fn features(&self) -> &crate::pass::Features {
        &self.features
    }

    /// The features' shader modules as this pipeline composes them (include name, text: the
    /// feature's own where a node provides it, its off version where none does).
    pub fn feature_shaders(&self) -> &[(&'static str, &'static str)] {
        &self.shaders
    }

    /// The pipeline's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The pipeline file's name.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// The resolved size of buffer class `class` (the image size for classes the pipeline
    /// does not list).
    pub fn buffer_size(&self, class: &str) -> (u32, u32) {
        self.buffers.get(class).copied().unwrap_or(self.image_size)
    }

    /// Render targets whose format the adapter cannot render, with the format asked for and
    /// the one used instead.
    pub fn format_fallbacks(
        &self,
    ) -> &std::collections::BTreeMap<String, (wgpu::TextureFormat, wgpu::TextureFormat)> {
        &self.format_fallbacks
    }

    /// The image size the graph was compiled for.
    pub fn image_size(&self) -> (u32, u32) {
        self.image_size
    }

    /// Kept pass nodes (frame and per-slice), indexed by step.
    pub fn nodes(&self) -> &[CompiledNode] {
        &self.nodes
    }

    /// The node named `name`.
    pub fn node(&self, name: &str) -> Option<&CompiledNode> {
        self.nodes.iter().find(|n| n.name == name)
    }

    /// Frame-level order; the loop's per-slice order is in `slice_loop()`.
    pub fn order(&self) -> &[OrderEntry] {
        &self.order
    }

    /// Frame-level order by name, the loop by its node name.
    pub fn frame_order(&self) -> Vec<&str> {
        self.order
            .iter()
            .map(|entry| self.entry_name(*entry))
            .collect()
    }

    /// Per-slice order by name (empty without a loop).
    pub fn per_slice_order(&self) -> Vec<&str> {
        self.slice_loop
            .iter()
            .flat_map(|lp| lp.nodes.iter().map(|&i| self.nodes[i].name.as_str()))
            .collect()
    }

    /// The light loop, if the pipeline has one.
    pub fn light_loop(&self) -> Option<&CompiledLights> {
        self.light_loop.as_ref()
    }

    /// The slice loop, if the pipeline has one that was kept.
    pub fn slice_loop(&self) -> Option<&CompiledLoop> {
        self.slice_loop.as_ref()
    }

    /// Logical resources used by kept nodes.
    pub fn resources(&self) -> &[CompiledResource] {
        &self.resources
    }

    /// The resource named `name`.
    pub fn resource(&self, name: &str) -> Option<&CompiledResource> {
        self.resources.iter().find(|r| r.name == name)
    }

    /// Physical textures and buffers after aliasing.
    pub fn physical(&self) -> &[PhysicalResource] {
        &self.physical
    }

    /// Nodes removed, with the reason (requested ones first).
    pub fn pruned(&self) -> &[(String, PruneReason)] {
        &self.pruned
    }

    /// Memory of all physical resources in bytes.
    pub fn memory_bytes(&self) -> u64 {
        self.physical.iter().map(|p| p.bytes).sum()
    }

    /// The physical resource holding `resource` in `phase` (ping-pong aware).
    pub(crate) fn physical_for(&self, resource: usize, phase: Phase) -> Option<usize> {
        let res = &self.resources[resource];
        let Some(carried) = &res.carried else {
            return res.physical;
        };
        let parity = match (carried.role, phase) {
            (CarryRole::State, Phase::BeforeLoop) => 0,
            (CarryRole::Next, Phase::BeforeLoop) => 1,
            (CarryRole::State, Phase::Slice(k)) => k % 2,
            (CarryRole::Next, Phase::Slice(k)) => (k + 1) % 2,
            (_, Phase::AfterLoop(count)) => count % 2,
        };
        Some(carried.physical[parity as usize])
    }

    fn entry_name(&self, entry: OrderEntry) -> &str {
        match entry {
            OrderEntry::Node(i) => &self.nodes[i].name,
            OrderEntry::SliceLoop => self.slice_loop.as_ref().map_or("", |lp| lp.name.as_str()),
        }
    }
}

/// `bytes` as B, KiB or MiB.
pub(crate) fn human_bytes(bytes: u64) -> String {
    const KIB: f64 = 1024.0;
    let b = bytes as f64;
    if b >= KIB * KIB {
        format!("{:.1} MiB", b / (KIB * KIB))
    } else if b >= KIB {
        format!("{:.1} KiB", b / KIB)
    } else {
        format!("{bytes} B")
    }
}

impl fmt::Display for CompiledGraph {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "pipeline \"{}\" ({})", self.name, self.file)?;
        let features: Vec<String> = self
            .features
            .iter()
            .map(|(feature, node)| format!("{feature} (`{node}`)"))
            .collect();
        if !features.is_empty() {
            writeln!(f, "features: {}", features.join(", "))?;
        }
        writeln!(f, "order:")?;
        for (e, entry) in self.order.iter().enumerate() {
            if let Some(ll) = self.light_loop.as_ref().filter(|ll| ll.entries.start == e) {
                let sums: Vec<&str> = ll
                    .sums
                    .iter()
                    .map(|&r| self.resources[r].name.as_str())
                    .collect();
                writeln!(
                    f,
                    "    -  {:<24} LightLoop (steps {}..={} once per light sweep; sums {})",
                    ll.name,
                    ll.steps.first,
                    ll.steps.last,
                    if sums.is_empty() {
                        "none".to_owned()
                    } else {
                        sums.join(", ")
                    }
                )?;
            }
            match *entry {
                OrderEntry::Node(i) => {
                    let node = &self.nodes[i];
                    writeln!(f, "  {:>3}  {:<24} {}", node.step, node.name, node.kind)?;
                }
                OrderEntry::SliceLoop => {
                    let Some(lp) = &self.slice_loop else { continue };
                    let carries: Vec<String> = lp
                        .carries
                        .iter()
                        .map(|&(s, n)| {
                            format!("{} -> {}", self.resources[s].name, self.resources[n].name)
                        })
                        .collect();
                    writeln!(
                        f,
                        "    -  {:<24} SliceLoop (carry {})",
                        lp.name,
                        if carries.is_empty() {
                            "none".to_owned()
                        } else {
                            carries.join(", ")
                        }
                    )?;
                    for &i in &lp.nodes {
                        let node = &self.nodes[i];
                        writeln!(f, "  {:>3}    {:<22} {}", node.step, node.name, node.kind)?;
                    }
                }
            }
        }
        writeln!(f, "resources:")?;
        writeln!(
            f,
            "  {:<20} {:<24} {:>10} {:>10} {:>5} {:>7}  scope",
            "name", "format", "size", "bytes", "phys", "steps"
        )?;
        for res in &self.resources {
            let (format, size) = match (&res.resolved, &res.desc) {
                (
                    Some(PhysicalDesc::Texture {
                        format, dimension, ..
                    }),
                    _,
                ) => {
                    let dim = if *dimension == wgpu::TextureDimension::D3 {
                        "3D"
                    } else {
                        "2D"
                    };
                    (
                        format!("{dim} {format:?}"),
                        res.resolved.map(|d| d.size_text()),
                    )
                }
                (Some(desc @ PhysicalDesc::Buffer { .. }), _) => {
                    ("buffer".to_owned(), Some(desc.size_text()))
                }
                (None, desc) => (desc.to_string(), None),
            };
            let physical = match (&res.carried, res.physical) {
                (Some(c), _) => format!("{}/{}", c.physical[0], c.physical[1]),
                (None, Some(p)) => p.to_string(),
                (None, None) => "-".to_owned(),
            };
            let steps = res
                .lifetime
                .map_or("-".to_owned(), |l| format!("{}..{}", l.first, l.last));
            let mut scope = match res.scope {
                ResourceScope::Frame => "frame",
                ResourceScope::PerSlice => "per-slice transient",
                ResourceScope::External => "external",
            }
            .to_owned();
            if let Some(c) = &res.carried {
                let role = match c.role {
                    CarryRole::State => "state",
                    CarryRole::Next => "next",
                };
                scope += &format!(", carried {role} of {}", c.partner);
            }
            if res.sink {
                scope += ", sink";
            }
            writeln!(
                f,
                "  {:<20} {:<24} {:>10} {:>10} {:>5} {:>7}  {scope}",
                res.name,
                format,
                size.unwrap_or_else(|| "-".to_owned()),
                human_bytes(res.bytes),
                physical,
                steps
            )?;
        }
        if !self.pruned.is_empty() {
            writeln!(f, "pruned:")?;
            for (node, reason) in &self.pruned {
                writeln!(f, "  {node}: {reason}")?;
            }
        }
        let logical: u64 = self
            .resources
            .iter()
            .filter(|r| r.physical.is_some())
            .map(|r| r.bytes)
            .sum();
        writeln!(
            f,
            "memory: {} in {} physical resources ({} without aliasing)",
            human_bytes(self.memory_bytes()),
            self.physical.len(),
            human_bytes(logical)
        )
    }
}
