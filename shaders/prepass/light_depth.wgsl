// Polygon prepass, light view: rasterize opaque meshes along the light rays of the
// light-depth map and keep the first hit's s.x (exact, from the interpolated world position;
// the depth attachment only picks the nearest fragment).
#include "slicing/frame.wgsl"
#include "slicing/surface.wgsl"

struct VertexOut {
    @builtin(position) clip: vec4f,
    @location(0) world: vec3f,
}

@vertex
fn vs(@builtin(vertex_index) vi: u32) -> VertexOut {
    let x = mesh_vertices[vi].position.xyz;
    return VertexOut(light_clip(x, frame.depth_rect, frame.depth_range.x, frame.depth_range.y), x);
}

@fragment
fn fs(in: VertexOut) -> @location(0) vec4f {
    return vec4f(dot(frame.axis.xyz, in.world), 0.0, 0.0, 1.0);
}
