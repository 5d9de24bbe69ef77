// The polygon feature's off version: what `#include "feature/polygons.wgsl"` resolves to where
// no PolygonPrepass node is in the pipeline (feature_polygons.wgsl is the on version): the
// uniforms of a scene without meshes (crates/prepass's PolygonUniforms::NONE) as constants, no
// depth map and every surface range empty.

struct PolygonUniforms {
    depth_rect: vec4f,   // light-depth map: plane uv_min.xy, 1 / extent.xy
    depth_size: vec4f,   // w, h, 1/w, 1/h
    depth_params: vec4f, // texel world size on the light plane, bias and normal offset (texels), has meshes
    surface_range: vec4f, // region 1 if s.x <= x, region 3 if s.x > y; eye near z, far w
    depth_range: vec4f,  // s.x range of the light-depth attachment (x, y)
}

const polygons = PolygonUniforms(
    vec4f(0.0, 0.0, 1.0, 1.0),
    vec4f(1.0, 1.0, 1.0, 1.0),
    vec4f(0.0, 0.0, 0.0, 0.0),
    vec4f(3.40282347e38, 3.40282347e38, 0.01, 100.0),
    vec4f(0.0, 1.0, 0.0, 0.0),
);
