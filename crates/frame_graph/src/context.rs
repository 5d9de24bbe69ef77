//! What a pass sees: `PrepareContext` once per prepared graph, `UpdateContext` once per frame,
//! `RecordContext` per invocation,
//! and the caller-supplied externals (bind groups and buffers) with their layouts.

use std::collections::BTreeMap;

use crate::compiled::{CompiledGraph, Phase};
use crate::data::FrameData;
use crate::pass::PassErrorKind;
use crate::pass::{Datum, PassError};
use crate::prepare::GpuResource;
use crate::resource::{PhysicalDesc, ResourceDesc, short_type_name};
use crate::timing::QueryAllocator;

/// A caller-supplied resource (scene uniforms, volume textures): a bind group and/or a buffer.
#[derive(Clone, Debug, Default)]
pub struct External {
    /// Bind group to set as is.
    pub bind_group: Option<wgpu::BindGroup>,
    /// Buffer to bind or copy from.
    pub buffer: Option<wgpu::Buffer>,
}

impl External {
    /// An external that is a bind group.
    pub fn bind_group(bind_group: wgpu::BindGroup) -> Self {
        External {
            bind_group: Some(bind_group),
            buffer: None,
        }
    }

    /// An external that is a buffer.
    pub fn buffer(buffer: wgpu::Buffer) -> Self {
        External {
            bind_group: None,
            buffer: Some(buffer),
        }
    }
}

/// Externals by resource name, given to every `execute`.
#[derive(Clone, Debug, Default)]
pub struct Externals {
    entries: BTreeMap<String, External>,
}

impl Externals {
    /// No externals.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds (or replaces) the external `name`.
    pub fn insert(&mut self, name: impl Into<String>, external: External) -> &mut Self {
        self.entries.insert(name.into(), external);
        self
    }

    /// The external `name`.
    pub fn get(&self, name: &str) -> Option<&External> {
        self.entries.get(name)
    }
}

/// Bind group layouts of the externals by resource name, given to `prepare` because pipeline
/// layouts need them before any bind group exists; and the caller's pipeline constants, fixed
/// for the graph's life (what the externals hold that shaders may specialise on, such as how
/// many volumes a scene has).
#[derive(Clone, Debug, Default)]
pub struct ExternalLayouts {
    entries: BTreeMap<String, wgpu::BindGroupLayout>,
    constants: Vec<(String, f64)>,
}

impl ExternalLayouts {
    /// No layouts.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds (or replaces) the layout of external `name`.
    pub fn insert(&mut self, name: impl Into<String>, layout: wgpu::BindGroupLayout) -> &mut Self {
        self.entries.insert(name.into(), layout);
        self
    }

    /// The layout of external `name`.
    pub fn get(&self, name: &str) -> Option<&wgpu::BindGroupLayout> {
        self.entries.get(name)
    }

    /// Sets (or replaces) pipeline constant `name` (a WGSL `override`) for every pipeline
    /// whose shader declares it; see [`PrepareContext::constants`].
    pub fn constant(&mut self, name: impl Into<String>, value: f64) -> &mut Self {
        let name = name.into();
        self.constants.retain(|(n, _)| *n != name);
        self.constants.push((name, value));
        self
    }

    /// The pipeline constants, in the order set.
    pub fn constants(&self) -> &[(String, f64)] {
        &self.constants
    }
}

/// Which slice an invocation is, inside the slice loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SliceIndex {
    /// 0-based slice index, in light order.
    pub index: u32,
    /// Slices this frame.
    pub count: u32,
}

/// A slot of the pass being prepared, resolved (parallel to the node's bindings).
pub(crate) struct SlotInfo {
    pub slot: &'static str,
    pub modify: Option<bool>,
    pub desc: ResourceDesc,
    pub resource: String,
    pub resolved: Option<PhysicalDesc>,
}

/// A texture slot of a pass, resolved at prepare time (`PrepareContext::texture`); record with
/// `RecordContext::view`. Ping-pong aware: a carried resource's handle gives this slice's side.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TextureHandle {
    binding: usize,
}

/// A graph-owned buffer slot, resolved at prepare time (`PrepareContext::buffer`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BufferHandle {
    binding: usize,
}

/// An external slot, resolved at prepare time (`PrepareContext::external`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ExternalHandle {
    binding: usize,
}

/// Which half of a slot a handle names.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Half {
    /// The read of a `Modify` slot (its current version).
    Input,
    /// Any other slot, or the write of a `Modify` slot.
    Output,
}

fn find_slot(slots: &[SlotInfo], slot: &str, half: Half) -> Option<usize> {
    slots.iter().position(|s| {
        s.slot == slot
            && match (half, s.modify) {
                (Half::Input, Some(write)) => !write,
                (Half::Output, Some(write)) => write,
                (_, None) => true,
            }
    })
}

/// Given to `Pass::prepare`: the device, the resolved format and size of each slot, and the
/// handles record uses.
pub struct PrepareContext<'a> {
    pub(crate) device: &'a wgpu::Device,
    pub(crate) queue: &'a wgpu::Queue,
    pub(crate) node: &'a str,
    pub(crate) slots: &'a [SlotInfo],
    pub(crate) layouts: &'a ExternalLayouts,
    pub(crate) shaders: &'a [(&'static str, &'static str)],
}

impl<'a> PrepareContext<'a> {
    /// The features' shader modules as this pipeline composes them
    /// (`CompiledGraph::feature_shaders`): add them to the library a shader is composed from.
    pub fn feature_shaders(&self) -> &'a [(&'static str, &'static str)] {
        self.shaders
    }

    /// The device.
    pub fn device(&self) -> &'a wgpu::Device {
        self.device
    }

    /// The queue (e.g. to upload lookup tables once).
    pub fn queue(&self) -> &'a wgpu::Queue {
        self.queue
    }

    /// The node's name, for labels.
    pub fn node(&self) -> &'a str {
        self.node
    }

    /// The caller's pipeline constants ([`ExternalLayouts::constant`]): WGSL `override`
    /// values a pass gives every pipeline whose shader declares them.
    pub fn constants(&self) -> &'a [(String, f64)] {
        self.layouts.constants()
    }

    fn undeclared(&self, slot: &str, what: &str) -> PassError {
        PassError::of(
            PassErrorKind::Binding,
            format!(
                "node `{}` asks for {what} slot `{slot}`, which its pass does not declare as one \
             (a bug in the pass: declare it in slots())",
                self.node
            ),
        )
    }

    fn texture_half(&self, slot: &str, half: Half) -> Result<TextureHandle, PassError> {
        match find_slot(self.slots, slot, half) {
            Some(i) if matches!(self.slots[i].resolved, Some(PhysicalDesc::Texture { .. })) => {
                Ok(TextureHandle { binding: i })
            }
            _ => Err(self.undeclared(slot, "texture")),
        }
    }

    /// The handle of texture slot `slot` (the written version of a `Modify` slot).
    pub fn texture(&self, slot: &str) -> Result<TextureHandle, PassError> {
        self.texture_half(slot, Half::Output)
    }

    /// The handle of the version a `Modify` slot reads (for other slots, as `texture`).
    pub fn input_texture(&self, slot: &str) -> Result<TextureHandle, PassError> {
        self.texture_half(slot, Half::Input)
    }

    /// The handle of buffer slot `slot`.
    pub fn buffer(&self, slot: &str) -> Result<BufferHandle, PassError> {
        match find_slot(self.slots, slot, Half::Output) {
            Some(i) if matches!(self.slots[i].resolved, Some(PhysicalDesc::Buffer { .. })) => {
                Ok(BufferHandle { binding: i })
            }
            _ => Err(self.undeclared(slot, "buffer")),
        }
    }

    /// The handle of external slot `slot`.
    pub fn external(&self, slot: &str) -> Result<ExternalHandle, PassError> {
        match find_slot(self.slots, slot, Half::Output) {
            Some(i) if self.slots[i].desc == ResourceDesc::External => {
                Ok(ExternalHandle { binding: i })
            }
            _ => Err(self.undeclared(slot, "external")),
        }
    }

    /// The texture format of `slot` (`None` for buffers, externals and undeclared slots).
    pub fn format(&self, slot: &str) -> Option<wgpu::TextureFormat> {
        match self.slot(slot)?.resolved? {
            PhysicalDesc::Texture { format, .. } => Some(format),
            PhysicalDesc::Buffer { .. } => None,
        }
    }

    /// The resolved size of `slot`'s texture (`None` for buffers, externals, undeclared slots).
    pub fn size(&self, slot: &str) -> Option<wgpu::Extent3d> {
        match self.slot(slot)?.resolved? {
            PhysicalDesc::Texture { size, .. } => Some(size),
            PhysicalDesc::Buffer { .. } => None,
        }
    }

    /// The bind group layout of the external bound to `slot`, or an error saying the caller
    /// supplied none.
    pub fn external_layout(&self, slot: &str) -> Result<&'a wgpu::BindGroupLayout, PassError> {
        let info = self
            .slot(slot)
            .ok_or_else(|| self.undeclared(slot, "external"))?;
        self.layouts.get(&info.resource).ok_or_else(|| {
            PassError::of(
                PassErrorKind::Binding,
                format!(
                    "the caller supplied no bind group layout for external `{}` (slot `{slot}` of \
                 node `{}`)",
                    info.resource, self.node
                ),
            )
        })
    }

    fn slot(&self, slot: &str) -> Option<&'a SlotInfo> {
        let slots: &'a [SlotInfo] = self.slots;
        find_slot(slots, slot, Half::Output).map(|i| &slots[i])
    }
}

/// Checks that `node` declares a data slot of type `T` (written if `write`).
fn declared<T: Datum>(graph: &CompiledGraph, node: usize, write: bool) -> Result<usize, PassError> {
    let n = &graph.nodes[node];
    let id = std::any::TypeId::of::<T>();
    n.bindings
        .iter()
        .find(|b| {
            b.access.writes() == write
                && match graph.resources[b.resource].desc {
                    ResourceDesc::Data(d) | ResourceDesc::Input(d) => d.type_id == id,
                    _ => false,
                }
        })
        .map(|b| b.resource)
        .ok_or_else(|| {
            PassError::of(PassErrorKind::Binding, format!(
                "node `{}` {} {} without declaring it (a bug in the pass: add Slot::{}::<{}>(...) \
                 to its slots())",
                n.name,
                if write { "produces" } else { "reads" },
                short_type_name(std::any::type_name::<T>()),
                if write { "produce" } else { "consume" },
                short_type_name(std::any::type_name::<T>()),
            ))
        })
}

/// The value of `T` that `node` reads, or an error naming who should have produced it.
fn read_datum<'d, T: Datum>(
    graph: &CompiledGraph,
    node: usize,
    data: &'d FrameData,
) -> Result<&'d T, PassError> {
    let resource = declared::<T>(graph, node, false)?;
    data.get::<T>().ok_or_else(|| {
        let res = &graph.resources[resource];
        let by = match res.writer {
            Some(w) => format!("node `{}`", graph.nodes[w].name),
            None => T::PRODUCER.to_owned(),
        };
        PassError::of(
            PassErrorKind::MissingDatum,
            format!(
                "node `{}` reads `{}` ({}), which is not on the frame data: {by} should have \
             produced it",
                graph.nodes[node].name,
                res.name,
                short_type_name(std::any::type_name::<T>()),
            ),
        )
    })
}

/// Given to `Pass::update` once per frame, before anything is recorded: read and produce
/// frame data, write uniforms through the queue.
pub struct UpdateContext<'a> {
    pub(crate) device: &'a wgpu::Device,
    pub(crate) queue: &'a wgpu::Queue,
    pub(crate) graph: &'a CompiledGraph,
    pub(crate) node: usize,
    pub(crate) data: &'a mut FrameData,
}

impl<'a> UpdateContext<'a> {
    /// The device.
    pub fn device(&self) -> &'a wgpu::Device {
        self.device
    }

    /// The queue (uniform writes land before this frame's work).
    pub fn queue(&self) -> &'a wgpu::Queue {
        self.queue
    }

    /// The node's name, for labels and messages.
    pub fn node(&self) -> &'a str {
        &self.graph.nodes[self.node].name
    }

    /// The image size the graph was compiled for.
    pub fn image_size(&self) -> (u32, u32) {
        self.graph.image_size()
    }

    /// The resolved size of buffer class `class`.
    pub fn buffer_size(&self, class: &str) -> (u32, u32) {
        self.graph.buffer_size(class)
    }

    /// The value of `T` the node declared it reads (`Slot::consume` / `Slot::input`).
    pub fn get<T: Datum>(&self) -> Result<&T, PassError> {
        read_datum::<T>(self.graph, self.node, self.data)
    }

    /// Puts the value of `T` the node declared it produces (`Slot::produce`).
    pub fn put<T: Datum>(&mut self, value: T) -> Result<(), PassError> {
        declared::<T>(self.graph, self.node, true)?;
        self.data.insert(value);
        Ok(())
    }
}

/// Given to `Pass::record` for one invocation: the encoder, the views of the node's bound
/// resources (ping-pong aware) by handle, externals, the slice, frame data and timestamp
/// writes.
///
/// Accessors return references that outlive the borrow of the context, so a pass can collect
/// views first and then call `encoder()`.
pub struct RecordContext<'a> {
    pub(crate) device: &'a wgpu::Device,
    pub(crate) queue: &'a wgpu::Queue,
    pub(crate) encoder: &'a mut wgpu::CommandEncoder,
    pub(crate) graph: &'a CompiledGraph,
    pub(crate) node: usize,
    pub(crate) gpu: &'a [GpuResource],
    pub(crate) phase: Phase,
    pub(crate) slice: Option<SliceIndex>,
    pub(crate) data: &'a FrameData,
    pub(crate) externals: &'a crate::context::Externals,
    pub(crate) queries: Option<&'a QueryAllocator<'a>>,
}

impl<'a> RecordContext<'a> {
    /// The device (e.g. to create per-invocation bind groups).
    pub fn device(&self) -> &'a wgpu::Device {
        self.device
    }

    /// The queue.
    pub fn queue(&self) -> &'a wgpu::Queue {
        self.queue
    }

    /// The command encoder to record into.
    pub fn encoder(&mut self) -> &mut wgpu::CommandEncoder {
        self.encoder
    }

    /// The node's name, for labels.
    pub fn node(&self) -> &'a str {
        let graph: &'a CompiledGraph = self.graph;
        &graph.nodes[self.node].name
    }

    /// The view of the texture behind `handle`. For a carried state this is the texture
    /// holding the state at the start of this slice; for its next, the other one.
    pub fn view(&self, handle: TextureHandle) -> Result<&'a wgpu::TextureView, PassError> {
        match self.resource(handle.binding)? {
            GpuResource::Texture { view, .. } => Ok(view),
            GpuResource::Buffer(_) => Err(self.wrong_kind(handle.binding)),
        }
    }

    /// The texture behind `handle` (ping-pong aware, like `view`).
    pub fn texture(&self, handle: TextureHandle) -> Result<&'a wgpu::Texture, PassError> {
        match self.resource(handle.binding)? {
            GpuResource::Texture { texture, .. } => Ok(texture),
            GpuResource::Buffer(_) => Err(self.wrong_kind(handle.binding)),
        }
    }

    /// The graph-owned buffer behind `handle`.
    pub fn buffer(&self, handle: BufferHandle) -> Result<&'a wgpu::Buffer, PassError> {
        match self.resource(handle.binding)? {
            GpuResource::Buffer(buffer) => Ok(buffer),
            GpuResource::Texture { .. } => Err(self.wrong_kind(handle.binding)),
        }
    }

    /// The caller-supplied external behind `handle`.
    pub fn external(&self, handle: ExternalHandle) -> Result<&'a External, PassError> {
        let graph: &'a CompiledGraph = self.graph;
        let binding = self.binding(handle.binding)?;
        let resource = &graph.resources[binding];
        self.externals.get(&resource.name).ok_or_else(|| {
            PassError::of(
                PassErrorKind::Binding,
                format!(
                    "the caller supplied no external `{}` in the externals given to execute",
                    resource.name
                ),
            )
        })
    }

    /// The bind group of the external behind `handle`.
    pub fn external_group(&self, handle: ExternalHandle) -> Result<&'a wgpu::BindGroup, PassError> {
        let external = self.external(handle)?;
        external.bind_group.as_ref().ok_or_else(|| {
            PassError::of(
                PassErrorKind::Binding,
                format!(
                    "external slot of node `{}` has no bind group (the caller supplied a buffer)",
                    self.node()
                ),
            )
        })
    }

    /// The slice of this invocation; `None` for frame-level nodes.
    pub fn slice(&self) -> Option<SliceIndex> {
        self.slice
    }

    /// The value of `T` the node declared it reads.
    pub fn get<T: Datum>(&self) -> Result<&'a T, PassError> {
        read_datum::<T>(self.graph, self.node, self.data)
    }

    /// Timestamp writes for the pass's single render pass, so the executor gets its GPU time;
    /// `None` without `Features::TIMESTAMP_QUERY` (the executor then times by wall clock).
    /// Every call reserves a query pair that the executor resolves, so only call it for a pass
    /// you then begin with it.
    pub fn timestamp_writes(&self) -> Option<wgpu::RenderPassTimestampWrites<'a>> {
        let (query_set, index) = self.queries?.allocate(self.node)?;
        Some(wgpu::RenderPassTimestampWrites {
            query_set,
            beginning_of_pass_write_index: Some(index),
            end_of_pass_write_index: Some(index + 1),
        })
    }

    /// Timestamp writes for the pass's single compute pass (see `timestamp_writes`).
    pub fn compute_timestamp_writes(&self) -> Option<wgpu::ComputePassTimestampWrites<'a>> {
        let (query_set, index) = self.queries?.allocate(self.node)?;
        Some(wgpu::ComputePassTimestampWrites {
            query_set,
            beginning_of_pass_write_index: Some(index),
            end_of_pass_write_index: Some(index + 1),
        })
    }

    fn binding(&self, binding: usize) -> Result<usize, PassError> {
        let node = &self.graph.nodes[self.node];
        node.bindings
            .get(binding)
            .map(|b| b.resource)
            .ok_or_else(|| {
                PassError::of(
                    PassErrorKind::Binding,
                    format!(
                        "node `{}` used a handle of another node (binding {binding})",
                        node.name
                    ),
                )
            })
    }

    fn resource(&self, binding: usize) -> Result<&'a GpuResource, PassError> {
        let graph: &'a CompiledGraph = self.graph;
        let gpu: &'a [GpuResource] = self.gpu;
        let resource = self.binding(binding)?;
        graph
            .physical_for(resource, self.phase)
            .and_then(|p| gpu.get(p))
            .ok_or_else(|| self.wrong_kind(binding))
    }

    fn wrong_kind(&self, binding: usize) -> PassError {
        let node = &self.graph.nodes[self.node];
        let slot = node.bindings.get(binding).map_or("?", |b| b.slot);
        PassError::of(
            PassErrorKind::Binding,
            format!(
                "slot `{slot}` of node `{}` has no texture or buffer of the kind asked for",
                node.name
            ),
        )
    }
}
