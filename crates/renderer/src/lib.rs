//! lightprop's renderer: the registry of every pass crate's kinds ([`registry`]), the pipelines
//! compiled into the binary ([`EMBEDDED_PIPELINES`]), the scene upload and frames through the
//! compiled graph ([`Renderer`]), and the sweeps' backend ([`GpuBackend`]).

mod passes;
mod renderer;
mod sweep;

pub use lightprop_kit::bricks::Bricking;
pub use passes::{EMBEDDED_PIPELINES, PipelineFile, registry};
pub use renderer::{
    RenderOptions, RenderOutput, Renderer, RendererError, check_graph, check_supported,
    compile_pipeline, unrenderable_formats,
};
pub use sweep::GpuBackend;
