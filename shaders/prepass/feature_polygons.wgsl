// The polygon feature (crates/prepass; the paper's section 4.1) as the passes that draw or
// shade meshes see it: `#include "feature/polygons.wgsl"` (kit/frame.wgsl does) resolves
// to this module where a PolygonPrepass node is in the pipeline, and to
// feature_polygons_off.wgsl, the same uniforms as constants of a scene without meshes, where
// none is. The prepass writes them into its own buffer (`polygons_uniforms`), which the
// reading passes bind at group 3, binding 2 (`lightprop_kit::FeatureGroup`).

// The PolygonPrepass node's uniforms (crates/prepass's PolygonUniforms).
struct PolygonUniforms {
    depth_rect: vec4f,   // light-depth map: plane uv_min.xy, 1 / extent.xy
    depth_size: vec4f,   // w, h, 1/w, 1/h
    depth_params: vec4f, // texel world size on the light plane, bias and normal offset (texels), has meshes
    surface_range: vec4f, // region 1 if s.x <= x, region 3 if s.x > y; eye near z, far w
    depth_range: vec4f,  // s.x range of the light-depth attachment (x, y)
}

@group(3) @binding(2) var<storage, read> polygons: PolygonUniforms;
