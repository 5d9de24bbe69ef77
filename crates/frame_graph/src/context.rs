//! What a pass sees: `PrepareContext` once per prepared graph, `RecordContext` per invocation,
//! and the caller-supplied externals (bind groups and buffers) with their layouts.

use std::any::Any;
use std::collections::BTreeMap;

use crate::compiled::{CompiledGraph, Phase};
use crate::prepare::GpuResource;
use crate::resource::PhysicalDesc;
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
/// layouts need them before any bind group exists.
#[derive(Clone, Debug, Default)]
pub struct ExternalLayouts {
    entries: BTreeMap<String, wgpu::BindGroupLayout>,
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
}

/// Which slice an invocation is, inside the slice loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SliceIndex {
    /// 0-based slice index, in light order.
    pub index: u32,
    /// Slices this frame.
    pub count: u32,
}

/// A slot of the pass being prepared, resolved.
pub(crate) struct SlotInfo {
    pub slot: &'static str,
    pub resource: String,
    pub resolved: Option<PhysicalDesc>,
}

/// Given to `Pass::prepare`: the device, and the resolved format and size of each slot.
pub struct PrepareContext<'a> {
    pub(crate) device: &'a wgpu::Device,
    pub(crate) queue: &'a wgpu::Queue,
    pub(crate) node: &'a str,
    pub(crate) slots: &'a [SlotInfo],
    pub(crate) layouts: &'a ExternalLayouts,
}

impl<'a> PrepareContext<'a> {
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

    /// The bind group layout of the external bound to `slot`, if the caller supplied one.
    pub fn external_layout(&self, slot: &str) -> Option<&'a wgpu::BindGroupLayout> {
        self.layouts.get(&self.slot(slot)?.resource)
    }

    fn slot(&self, slot: &str) -> Option<&'a SlotInfo> {
        self.slots.iter().find(|s| s.slot == slot)
    }
}

/// Given to `Pass::record` for one invocation: the encoder, the views of the node's bound
/// resources (ping-pong aware), externals, the slice, per-frame data and timestamp writes.
///
/// Accessors return references that outlive the borrow of the context, so a pass can collect
/// views first and then call `encoder()`. They panic when the pass asks for a slot it did not
/// declare (or of the wrong kind): that is a bug in the pass, never a consequence of user input.
pub struct RecordContext<'a> {
    pub(crate) device: &'a wgpu::Device,
    pub(crate) queue: &'a wgpu::Queue,
    pub(crate) encoder: &'a mut wgpu::CommandEncoder,
    pub(crate) graph: &'a CompiledGraph,
    pub(crate) node: usize,
    pub(crate) gpu: &'a [GpuResource],
    pub(crate) phase: Phase,
    pub(crate) slice: Option<SliceIndex>,
    pub(crate) data: &'a dyn Any,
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
        &self.graph.nodes[self.node].name
    }

    /// The view of the texture bound to `slot`. For a carried state this is the texture holding
    /// the state at the start of this slice; for its next, the other one.
    ///
    /// # Panics
    /// If the pass declares no texture slot `slot`.
    pub fn view(&self, slot: &str) -> &'a wgpu::TextureView {
        match self.resource(slot) {
            GpuResource::Texture { view, .. } => view,
            GpuResource::Buffer(_) => self.wrong_kind(slot, "a buffer; use buffer()"),
        }
    }

    /// The texture bound to `slot` (ping-pong aware, like `view`).
    ///
    /// # Panics
    /// If the pass declares no texture slot `slot`.
    pub fn texture(&self, slot: &str) -> &'a wgpu::Texture {
        match self.resource(slot) {
            GpuResource::Texture { texture, .. } => texture,
            GpuResource::Buffer(_) => self.wrong_kind(slot, "a buffer; use buffer()"),
        }
    }

    /// The graph-owned buffer bound to `slot`.
    ///
    /// # Panics
    /// If the pass declares no buffer slot `slot`.
    pub fn buffer(&self, slot: &str) -> &'a wgpu::Buffer {
        match self.resource(slot) {
            GpuResource::Buffer(buffer) => buffer,
            GpuResource::Texture { .. } => self.wrong_kind(slot, "a texture; use view()"),
        }
    }

    /// The size of the texture bound to `slot`.
    ///
    /// # Panics
    /// If the pass declares no texture slot `slot`.
    pub fn size(&self, slot: &str) -> wgpu::Extent3d {
        self.texture(slot).size()
    }

    /// The caller-supplied external bound to `slot`.
    ///
    /// # Panics
    /// If the pass declares no external slot `slot` (`execute` checks that the caller supplied
    /// every external before recording).
    pub fn external(&self, slot: &str) -> &'a External {
        let resource = &self.graph.resources[self.binding(slot)];
        self.externals.get(&resource.name).unwrap_or_else(|| {
            self.wrong_kind(slot, "not an External supplied in FrameInputs::externals")
        })
    }

    /// The slice of this invocation; `None` for frame-level nodes.
    pub fn slice(&self) -> Option<SliceIndex> {
        self.slice
    }

    /// The caller's per-frame data (`FrameInputs::data`).
    ///
    /// # Panics
    /// If the caller passed data of another type than `T`.
    pub fn frame_data<T: 'static>(&self) -> &'a T {
        self.data.downcast_ref::<T>().unwrap_or_else(|| {
            panic!(
                "node `{}` expects frame data of type {}, but the caller passed another type",
                self.node(),
                std::any::type_name::<T>()
            )
        })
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

    fn binding(&self, slot: &str) -> usize {
        let node = &self.graph.nodes[self.node];
        match node.binding(slot) {
            Some(binding) => binding.resource,
            None => panic!(
                "node `{}` ({}) declares no slot `{slot}`",
                node.name, node.kind
            ),
        }
    }

    fn resource(&self, slot: &str) -> &'a GpuResource {
        let graph: &'a CompiledGraph = self.graph;
        match graph.physical_for(self.binding(slot), self.phase) {
            Some(physical) => &self.gpu[physical],
            None => self.wrong_kind(slot, "an External; use external()"),
        }
    }

    fn wrong_kind(&self, slot: &str, what: &str) -> ! {
        panic!("slot `{slot}` of node `{}` is {what}", self.node())
    }
}
