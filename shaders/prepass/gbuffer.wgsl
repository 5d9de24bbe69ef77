// Polygon prepass, eye view: rasterize opaque meshes into the G-buffer (world position with
// coverage in w, shading normal, albedo). The surfaces are lit later, once the light that
// reaches them is known (region 1 and 3 in one step, region 2 slice by slice).
#include "kit/frame.wgsl"
#include "kit/surface.wgsl"

struct VertexOut {
    @builtin(position) clip: vec4f,
    @location(0) world: vec3f,
    @location(1) normal: vec3f,
    @location(2) @interpolate(flat) material: u32,
}

@vertex
fn vs(@builtin(vertex_index) vi: u32) -> VertexOut {
    let v = mesh_vertices[vi];
    return VertexOut(eye_clip(v.position.xyz), v.position.xyz, v.normal.xyz, u32(v.position.w));
}

struct GBuffer {
    @location(0) position: vec4f,
    @location(1) normal: vec4f,
    @location(2) albedo: vec4f,
}

@fragment
fn fs(in: VertexOut) -> GBuffer {
    let m = mesh_materials[in.material];
    var n = in.normal;
    if (dot(n, n) < 1e-12) {
        n = vec3f(0.0, 1.0, 0.0);
    }
    return GBuffer(vec4f(in.world, 1.0), vec4f(normalize(n), m.a), vec4f(m.rgb, 1.0));
}
