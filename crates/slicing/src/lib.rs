//! Half-angle slicing geometry (Kniss et al., as used by the paper), the GPU-side frame
//! constants every lightprop pass shares, the `SlicePlanner` node that plans each frame, and
//! the pass kit ([`kit`]) every pass crate builds on.
//!
//! Pass crates read its [`SlicePlan`] from the frame data and include its WGSL
//! (`shaders/slicing/frame.wgsl`, which mirrors [`gpu::FrameUniforms`]).

pub mod gpu;
pub mod kit;
mod plan;
mod planner;

pub use planner::{
    EYE_BUFFER, LIGHT_BUFFER, SCATTER_BUFFER, SceneInputs, SlicePlanner, SlicePlannerParams,
    SlicedMeshes, eye_texture,
};

/// Adds this crate's passes to `registry`.
pub fn register(registry: &mut lightprop_frame_graph::PassRegistry) {
    registry.add::<SlicePlanner>();
}

/// The shader library of a pass crate: this crate's shared WGSL and the crate's own files.
pub fn shader_library(own: &[(&'static str, &'static str)]) -> lightprop_gpu::ShaderLibrary {
    lightprop_gpu::ShaderLibrary::new(&[SHADERS, own])
}

pub use plan::{
    LightBufferFrame, MAX_SLICES, PlanInputs, SliceOrder, SlicePlan, SlicePlanError, SliceSpacing,
    SliceWarning, flip_blend_weight,
};

/// WGSL files this crate owns, for [`lightprop_gpu::ShaderLibrary`].
pub const SHADERS: &[(&str, &str)] = &[
    (
        "slicing/frame.wgsl",
        include_str!("../../../shaders/slicing/frame.wgsl"),
    ),
    (
        "slicing/surface.wgsl",
        include_str!("../../../shaders/slicing/surface.wgsl"),
    ),
    (
        "slicing/soft.wgsl",
        include_str!("../../../shaders/slicing/soft.wgsl"),
    ),
    (
        "slicing/fullscreen.wgsl",
        include_str!("../../../shaders/slicing/fullscreen.wgsl"),
    ),
];
