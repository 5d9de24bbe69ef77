//! Half-angle slicing geometry (Kniss et al., as used by the paper): the slice axis, order,
//! planes and light-buffer frame ([`SlicePlan`]), the `SlicePlanner` node that plans each
//! frame and packs it into the frame constants ([`frame_uniforms`]), and the names of the
//! features a pipeline's nodes provide ([`features`]).
//!
//! Pass crates read its [`SlicePlan`] from the frame data. The GPU side every pass shares (the
//! scene upload, the frame constants' layout, the pass kit, shaders/kit/) is lightprop-kit.

mod frame;
mod plan;
mod planner;

pub use frame::frame_uniforms;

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
    pub const POLYGONS_BLOCK: lightprop_kit::FeatureBlock = lightprop_kit::FeatureBlock {
        feature: POLYGONS,
        resource: "polygons_uniforms",
        binding: 2,
    };

    /// The polygon prepass's G-buffer attachments, in attachment order, as every pass that reads
    /// them names them: world position (w = coverage), shading normal (w = opacity), albedo; with
    /// their preferred formats (`BuildContext::renderable` gives the one used on an adapter).
    pub const GBUFFER: [(&str, wgpu::TextureFormat); 3] = [
        ("gbuffer_position", wgpu::TextureFormat::Rgba32Float),
        ("gbuffer_normal", wgpu::TextureFormat::Rgba16Float),
        ("gbuffer_albedo", wgpu::TextureFormat::Rgba8Unorm),
    ];

    /// The polygon prepass's light-depth map (the s.x of the first opaque hit per light ray) and
    /// its preferred format.
    pub const LIGHT_DEPTH: (&str, wgpu::TextureFormat) =
        ("light_depth", wgpu::TextureFormat::R32Float);

    /// The soft-shadow blocker channel beside the light buffer (same size), carried by the slice
    /// loop (`soft_buffer` -> `soft_next`): per light ray W (luminance lost), M (W times the
    /// inverse distance where it was lost), P (W times the variance its shadow has been blurred
    /// by); see shaders/soft_shadow/feature_soft_shadows.wgsl.
    pub const SOFT_BUFFER: (&str, wgpu::TextureFormat) =
        ("soft_buffer", wgpu::TextureFormat::Rgba32Float);

    /// The polygon prepass's light-exit map (kept with a `SoftShadows` node): the s.x of the
    /// nearest back-facing opaque hit per light ray (where it leaves the first closed mesh it
    /// meets), 3.0e38 where none; soft shadows take it as a second occluder layer.
    pub const LIGHT_EXIT: (&str, wgpu::TextureFormat) =
        ("light_exit", wgpu::TextureFormat::R32Float);

    /// The polygon prepass's light-albedo map (kept with a `SurfaceBounce` node), beside the
    /// light-depth map (same size): per light ray, the first opaque hit's albedo times the cosine
    /// between its shading normal and the light (rgb), 0 where none.
    pub const LIGHT_ALBEDO: (&str, wgpu::TextureFormat) =
        ("light_albedo", wgpu::TextureFormat::Rgba16Float);

    /// Every feature's block, by binding.
    pub const BLOCKS: &[lightprop_kit::FeatureBlock] =
        &[SOFT_SHADOWS_BLOCK, SCATTERING_BLOCK, POLYGONS_BLOCK];

    /// The scattering feature's uniform block (crates/scatter's `ScatterUniforms`), read by
    /// the eye and surface passes.
    pub const SCATTERING_BLOCK: lightprop_kit::FeatureBlock = lightprop_kit::FeatureBlock {
        feature: SCATTERING,
        resource: "scattering_uniforms",
        binding: 1,
    };

    /// The soft-shadow feature's uniform block (crates/soft_shadow's `SoftUniforms`), read by
    /// the passes that filter shadows over the light's shape.
    pub const SOFT_SHADOWS_BLOCK: lightprop_kit::FeatureBlock = lightprop_kit::FeatureBlock {
        feature: SOFT_SHADOWS,
        resource: "soft_shadows_uniforms",
        binding: 0,
    };
}

pub use planner::{
    EYE_BUFFER, FlipBlend, FlipBlendParams, LIGHT_BUFFER, SCATTER_BUFFER, SceneInputs,
    SlicePlanner, SlicePlannerParams, SlicedMeshes, eye_texture,
};

/// Adds this crate's passes to `registry`.
pub fn register(registry: &mut lightprop_frame_graph::PassRegistry) {
    registry.add::<SlicePlanner>().add::<FlipBlend>();
}

pub use lightprop_kit::MAX_SLICES;
pub use plan::{
    LightBufferFrame, PlanInputs, SliceOrder, SlicePlan, SlicePlanError, SliceSpacing,
    SliceWarning, flip_blend_weight,
};
