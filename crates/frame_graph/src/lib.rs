//! The lightprop frame graph: every render goes through it.
//!
//! A RON pipeline file (`parse_pipeline`, `load_pipeline`) names buffer classes and lists
//! frame-level nodes and one `SliceLoop` node whose per-slice subgraph runs once per slice.
//! Each node is a call `Kind(params)` resolved through a [`PassRegistry`] that the pass
//! crates fill (`registry.add::<EyeComposite>()`); the parameters parse into the kind's own
//! serde type, with errors located in the file. A pass declares the resources it reads and
//! writes ([`Slot`]s: textures, buffers, externals, and typed frame data on the blackboard);
//! `compile` derives the order from those reads and writes, validates, prunes what no sink
//! needs, and aliases textures with disjoint lifetimes, all without a device. `prepare`
//! creates the textures and pipelines; `PreparedGraph::execute` runs frames (every node's
//! `update`, then recording) and times every node.
//!
//! The graph knows nothing about volumes or lights: concrete passes live in other crates.
//! See `docs/ARCHITECTURE.md` for a worked example of adding a pass.

#![warn(missing_docs)]

mod alloc;
mod compile;
mod compiled;
mod context;
mod data;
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
    Binding, Carried, CarryRole, CompiledGraph, CompiledLights, CompiledLoop, CompiledNode,
    CompiledResource, Lifetime, OrderEntry, PhysicalResource, ResourceScope,
};
pub use context::{
    BufferHandle, External, ExternalHandle, ExternalLayouts, Externals, PrepareContext,
    RecordContext, SliceIndex, TextureHandle, UpdateContext,
};
pub use data::{FrameData, SliceCount, SweepSource, SweepSplit, SweepStep, Sweeps};
pub use draft::NodeLevel;
pub use error::{GraphError, Location};
pub use execute::PreparedGraph;
pub use pass::{
    BuildContext, Datum, FeatureShader, Features, Idle, ParamError, Pass, PassError, PassErrorKind,
    PassRegistry, PassScope, PassType, PreparedPass,
};
pub use prune::PruneReason;
pub use resource::{
    Access, DataDesc, GraphConfig, PhysicalDesc, ResourceDesc, SizeRule, Slot, fallback_format,
};
pub use spec::{
    BufferSpec, LIGHT_LOOP, LightLoopSpec, NodeSpec, PassBody, PassCall, PipelineSpec, SLICE_LOOP,
    SliceLoopSpec, Source, TextureFormatSpec, load_pipeline, parse_pipeline,
};
pub use timing::{FrameReport, NodeTiming, SweepTiming, TimingSource};
