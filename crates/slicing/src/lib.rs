//! Half-angle slicing geometry (Kniss et al., as used by the paper), the GPU-side frame
//! constants every lightprop pass shares, the `SlicePlanner` node that plans each frame, and
//! the pass kit ([`kit`]) every pass crate builds on.
//!
//! Pass crates read its [`SlicePlan`] from the frame data and include its WGSL
//! (`shaders/slicing/frame.wgsl`, which mirrors [`gpu::FrameUniforms`]).

pub mod bricks;
pub mod gpu;
pub mod kit;
mod plan;
mod planner;

/// The features a pipeline's nodes provide to the passes that consume them
/// (`PassType::provides`, `BuildContext::has_feature`). A consuming pass (the eye, light and
/// surface passes) builds a feature's contribution in exactly when the feature's node is in
/// the pipeline, so a feature is its nodes: no consuming pass has a flag for it, and half a
/// feature cannot be written.
pub mod features {
    /// Meshes: a `PolygonPrepass` node rasterizes them (the eye G-buffer, the light-depth
    /// map); the eye pass composites their fragments and `SurfaceShade` shades regions 1
    /// and 3.
    pub const POLYGONS: &str = "polygons";
    /// Polygon shadows (`PolygonPrepass(shadows: true)`, the default): the light passes cut
    /// the light buffer where opaque polygons block it.
    pub const POLYGON_SHADOWS: &str = "polygon_shadows";
    /// Multiple scattering (a `Scattering` node): the eye and surface passes shade with its
    /// model and read its scattered and back channels.
    pub const SCATTERING: &str = "scattering";
    /// Soft shadows from area lights (a `SoftShadows` node): surfaces read the blocker
    /// channel, polygon shadows are percentage-closer over the light's shape, and the
    /// prepass keeps each light ray's exit from the first closed mesh.
    pub const SOFT_SHADOWS: &str = "soft_shadows";
    /// Light bounced off opaque surfaces (a `SurfaceBounce` node): the prepass keeps each
    /// light ray's first opaque hit's reflectance (`light_albedo`), and the scattering
    /// propagation returns the light those surfaces reflect into the back stream.
    pub const SURFACE_BOUNCE: &str = "surface_bounce";

    /// The polygon feature's uniform block (crates/prepass's `PolygonUniforms`), read by every
    /// pass that draws or shades meshes or their shadows.
    pub const POLYGONS_BLOCK: crate::kit::FeatureBlock = crate::kit::FeatureBlock {
        feature: POLYGONS,
        resource: "polygons_uniforms",
        binding: 2,
    };

    /// Every feature's block, by binding.
    pub const BLOCKS: &[crate::kit::FeatureBlock] =
        &[SOFT_SHADOWS_BLOCK, SCATTERING_BLOCK, POLYGONS_BLOCK];

    /// The scattering feature's uniform block (crates/scatter's `ScatterUniforms`), read by
    /// the eye and surface passes.
    pub const SCATTERING_BLOCK: crate::kit::FeatureBlock = crate::kit::FeatureBlock {
        feature: SCATTERING,
        resource: "scattering_uniforms",
        binding: 1,
    };

    /// The soft-shadow feature's uniform block (crates/soft_shadow's `SoftUniforms`), read by
    /// the passes that filter shadows over the light's shape.
    pub const SOFT_SHADOWS_BLOCK: crate::kit::FeatureBlock = crate::kit::FeatureBlock {
        feature: SOFT_SHADOWS,
        resource: "soft_shadows_uniforms",
        binding: 0,
    };
}

pub use planner::{
    EYE_BUFFER, FlipBlend, FlipBlendParams, FlipWeight, LIGHT_BUFFER, SCATTER_BUFFER, SceneInputs,
    SlicePlanner, SlicePlannerParams, SlicedMeshes, eye_texture,
};

/// Adds this crate's passes to `registry`.
pub fn register(registry: &mut lightprop_frame_graph::PassRegistry) {
    registry.add::<SlicePlanner>().add::<FlipBlend>();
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
        "slicing/fullscreen.wgsl",
        include_str!("../../../shaders/slicing/fullscreen.wgsl"),
    ),
];
