//! What every lightprop pass shares on the GPU and knows no feature: the scene's upload
//! ([`gpu::SceneGpu`]: volume textures, in bricks past the texture limit ([`bricks`]), the
//! transfer-function table, meshes, the frame, medium and slice constants), the common WGSL
//! (shaders/kit/: frame.wgsl mirrors [`gpu::FrameUniforms`]), and the pass kit: pipelines,
//! bind-group layouts, per-slice draws and the separable blur that pass crates build on.
//!
//! The slicing geometry that fills the frame constants is lightprop-slicing, above this crate.

pub mod bricks;
pub mod gpu;
mod pass;

pub use pass::*;

/// The most slices a plan may have: the slice buffer holds this many records.
pub const MAX_SLICES: u32 = 8192;

/// The shader library of a pass crate: the kit's shared WGSL and the crate's own files.
pub fn shader_library(own: &[(&'static str, &'static str)]) -> lightprop_gpu::ShaderLibrary {
    lightprop_gpu::ShaderLibrary::new(&[SHADERS, own])
}

/// WGSL files this crate owns, for [`lightprop_gpu::ShaderLibrary`].
pub const SHADERS: &[(&str, &str)] = &[
    (
        "kit/frame.wgsl",
        include_str!("../../../shaders/kit/frame.wgsl"),
    ),
    (
        "kit/surface.wgsl",
        include_str!("../../../shaders/kit/surface.wgsl"),
    ),
    (
        "kit/fullscreen.wgsl",
        include_str!("../../../shaders/kit/fullscreen.wgsl"),
    ),
];
