//! lightprop: renders scenes that mix volumes and polygon meshes with light transport between
//! them, by half-angle slicing with a light buffer. The root crate is the `lightprop` CLI
//! (`src/main.rs`); this library only gathers the workspace's crates under one name for the
//! CLI, the integration tests and scripts: the renderer ([`Renderer`], from
//! `lightprop-renderer`), the planner, the stability and accuracy suites and the pass crates.

pub use lightprop_renderer::{
    Bricking, EMBEDDED_PIPELINES, GpuBackend, PipelineFile, RenderOptions, RenderOutput, Renderer,
    RendererError, check_graph, check_supported, compile_pipeline, registry, unrenderable_formats,
};

pub use lightprop_ablation as ablation;
pub use lightprop_accuracy as accuracy;
pub use lightprop_frame_graph as frame_graph;
pub use lightprop_gpu as gpu;
pub use lightprop_kit as kit;
pub use lightprop_metrics as metrics;
pub use lightprop_planner as planner;
pub use lightprop_prepass as prepass;
pub use lightprop_regions as regions;
pub use lightprop_scatter as scatter;
pub use lightprop_scene as scene;
pub use lightprop_slicing as slicing;
pub use lightprop_soft_shadow as soft_shadow;
pub use lightprop_stability as stability;
