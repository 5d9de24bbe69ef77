//! lightprop: renders scenes that mix volumes and polygon meshes with light transport between
//! them, by half-angle slicing with a light buffer. Every render goes through a frame graph read
//! from a RON pipeline file; this crate lists the pass crates ([`registry`]), loads scenes and
//! runs frames ([`Renderer`]).

#[cfg(feature = "bench")]
pub mod bench;
mod passes;
pub mod planner;
mod renderer;
pub mod stability;
mod sweep;

pub use passes::{EMBEDDED_PIPELINES, PipelineFile, registry};
pub use renderer::{
    RenderOptions, RenderOutput, Renderer, RendererError, check_graph, check_supported,
    compile_pipeline, unrenderable_formats,
};
pub use sweep::GpuBackend;

pub use lightprop_ablation as ablation;
pub use lightprop_frame_graph as frame_graph;
pub use lightprop_gpu as gpu;
pub use lightprop_metrics as metrics;
pub use lightprop_prepass as prepass;
pub use lightprop_regions as regions;
pub use lightprop_scatter as scatter;
pub use lightprop_scene as scene;
pub use lightprop_slicing as slicing;
pub use lightprop_soft_shadow as soft_shadow;
