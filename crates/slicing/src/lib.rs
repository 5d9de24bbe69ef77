//! Half-angle slicing geometry (Kniss et al., as used by the paper) and the GPU-side frame
//! constants every lightprop pass shares.
//!
//! `slicing` is a geometry crate, not a pass crate: it owns no frame-graph passes. Pass
//! crates read its [`SlicePlan`] (through the frame data) and include its WGSL
//! (`shaders/slicing/frame.wgsl`), which mirrors [`gpu::FrameUniforms`].

pub mod gpu;
mod plan;

pub use plan::{
    LightBufferFrame, MAX_SLICES, PlanInputs, SliceOrder, SlicePlan, SlicePlanError, SliceSpacing,
    SliceWarning,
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
];
