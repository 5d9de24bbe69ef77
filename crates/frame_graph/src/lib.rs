//! The lightprop frame graph: every render goes through it.
//!
//! A RON pipeline file (`parse_pipeline`, `load_pipeline`) lists frame-level nodes and one
//! `SliceLoop` node whose per-slice subgraph runs once per slice. Nodes are instances of the
//! caller's `PassKind` enum; each builds a `Pass` that declares the resources it reads and writes
//! (`Slot`s). `compile` derives the order from those reads and writes, validates, prunes what no
//! sink needs, and aliases textures with disjoint lifetimes, all without a device. `prepare`
//! creates the textures and pipelines; `PreparedGraph::execute` runs frames and times every node.
//!
//! The graph knows nothing about volumes or lights: concrete passes live in other crates.
//!
//! # Writing a pass
//!
//! A per-slice pass that reads the loop-carried light buffer (the state: its value at the start of
//! the slice), writes the next state, and reads a caller-supplied external bind group. The graph
//! swaps the two light textures after every slice, so `view("light_buffer")` and
//! `view("light_out")` are the two ping-pong textures in turn.
//!
//! ```
//! use lightprop_frame_graph::{
//!     Pass, PassError, PrepareContext, RecordContext, ResourceDesc, SizeRule, Slot,
//! };
//!
//! /// Per-frame data the caller passes as `FrameInputs::data`.
//! struct SliceParams {
//!     slab_thickness: f32,
//! }
//!
//! struct LightAttenuate {
//!     light_format: wgpu::TextureFormat,
//!     gpu: Option<(wgpu::RenderPipeline, wgpu::BindGroupLayout)>,
//! }
//!
//! impl Pass for LightAttenuate {
//!     fn slots(&self) -> Vec<Slot> {
//!         let light = ResourceDesc::Texture2d {
//!             format: self.light_format,
//!             size: SizeRule::LightBuffer { scale: 1.0 },
//!         };
//!         vec![
//!             Slot::read("light_buffer", light), // the carried state
//!             Slot::write("light_out", light).resource("light_next"), // its next
//!             Slot::external("volume"), // the caller's bind group (group 1)
//!         ]
//!     }
//!
//!     fn prepare(&mut self, ctx: &PrepareContext<'_>) -> Result<(), PassError> {
//!         let volume = ctx
//!             .external_layout("volume")
//!             .ok_or_else(|| PassError::new("supply the `volume` layout in ExternalLayouts"))?;
//!         let format = ctx.format("light_out").ok_or_else(|| PassError::new("no light_out"))?;
//!         // Build the bind group layout of `light_buffer` (group 0) and a pipeline rendering
//!         // to `format` with layouts [group 0, volume] here; store them in `self.gpu`.
//!         let _ = (volume, format);
//!         Ok(())
//!     }
//!
//!     fn record(&self, ctx: &mut RecordContext<'_>) {
//!         let Some((pipeline, state_layout)) = &self.gpu else { return };
//!         let params: &SliceParams = ctx.frame_data();
//!         let slice = ctx.slice(); // Some(SliceIndex { index, count }) inside the loop
//!         let state = ctx.device().create_bind_group(&wgpu::BindGroupDescriptor {
//!             label: Some("light state"),
//!             layout: state_layout,
//!             entries: &[wgpu::BindGroupEntry {
//!                 binding: 0,
//!                 resource: wgpu::BindingResource::TextureView(ctx.view("light_buffer")),
//!             }],
//!         });
//!         let volume = ctx.external("volume").bind_group.as_ref();
//!         let next = ctx.view("light_out");
//!         let timestamp_writes = ctx.timestamp_writes();
//!         let mut pass = ctx.encoder().begin_render_pass(&wgpu::RenderPassDescriptor {
//!             label: Some("light attenuate"),
//!             color_attachments: &[Some(wgpu::RenderPassColorAttachment {
//!                 view: next,
//!                 depth_slice: None,
//!                 resolve_target: None,
//!                 ops: wgpu::Operations {
//!                     load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
//!                     store: wgpu::StoreOp::Store,
//!                 },
//!             })],
//!             timestamp_writes,
//!             ..Default::default()
//!         });
//!         pass.set_pipeline(pipeline);
//!         pass.set_bind_group(0, &state, &[]);
//!         pass.set_bind_group(1, volume, &[]);
//!         let _ = (params.slab_thickness, slice); // would go into immediates / a uniform
//!         pass.draw(0..3, 0..1);
//!     }
//! }
//! ```

#![warn(missing_docs)]

mod alloc;
mod compile;
mod compiled;
mod context;
mod dot;
mod draft;
mod error;
mod execute;
mod order;
mod pass;
mod prepare;
mod prune;
mod resource;
mod spec;
mod timing;
mod validate;

pub use compile::{compile, compile_keeping};
pub use compiled::{
    Binding, Carried, CarryRole, CompiledGraph, CompiledLoop, CompiledNode, CompiledResource,
    Lifetime, OrderEntry, PhysicalResource, ResourceScope,
};
pub use context::{
    External, ExternalLayouts, Externals, PrepareContext, RecordContext, SliceIndex,
};
pub use draft::NodeLevel;
pub use error::{GraphError, Location};
pub use execute::{FrameInputs, PreparedGraph};
pub use pass::{ParamError, Pass, PassError, PassKind, PassScope, PipelineSettings};
pub use prune::PruneReason;
pub use resource::{Access, GraphConfig, PhysicalDesc, ResourceDesc, SizeRule, Slot};
pub use spec::{
    EyeBufferSpec, LightBufferSpec, NodeSpec, PipelineSpec, SliceLoopSpec, Source, SpacingSpec,
    TextureFormatSpec, default_carry, load_pipeline, parse_pipeline,
};
pub use timing::{FrameReport, NodeTiming, TimingSource};
