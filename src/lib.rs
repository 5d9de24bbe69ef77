//! lightprop: renders scenes that mix volumes and polygon meshes with light transport between
//! them, by half-angle slicing with a light buffer. Every render goes through a frame graph read
//! from a RON pipeline file; this crate names the pass kinds ([`PassKind`]) and drives a frame
//! ([`Renderer`]).

mod passes;
mod renderer;

pub use passes::{EMBEDDED_PIPELINES, PassKind, PipelineFile};
pub use renderer::{RenderOptions, RenderOutput, Renderer, RendererError};

pub use lightprop_frame_graph as frame_graph;
pub use lightprop_gpu as gpu;
pub use lightprop_metrics as metrics;
pub use lightprop_prepass as prepass;
pub use lightprop_regions as regions;
pub use lightprop_scene as scene;
pub use lightprop_slicing as slicing;
