// Polygon prepass, light view: rasterize opaque meshes along the light rays of the
// light-depth map and keep the first hit's s.x (exact, from the interpolated world position;
// the depth attachment only picks the nearest fragment).
#include "kit/frame.wgsl"
#include "kit/surface.wgsl"

struct VertexOut {
    @builtin(position) clip: vec4f,
    @location(0) world: vec3f,
}

@vertex
fn vs(@builtin(vertex_index) vi: u32) -> VertexOut {
    let x = mesh_vertices[vi].position.xyz;
    return VertexOut(light_clip(x, polygons.depth_rect, polygons.depth_range.x, polygons.depth_range.y), x);
}

@fragment
fn fs(in: VertexOut) -> @location(0) vec4f {
    return vec4f(dot(frame.axis.xyz, in.world), 0.0, 0.0, 1.0);
}

// The exit map (PolygonPrepass(exits: true)): the nearest back-facing hit (a face whose
// geometric normal points along the light: where the ray leaves a mesh wound outward).
// Soft shadows take it as a second occluder layer, so a closed mesh blocks the oblique rays
// that pass its first surface's edge and leave through its side; NO_HIT where none.
struct FaceOut {
    @builtin(position) clip: vec4f,
    @location(0) world: vec3f,
    @location(1) @interpolate(flat) normal: vec3f,
}

@vertex
fn vs_faces(@builtin(vertex_index) vi: u32) -> FaceOut {
    let first = vi - vi % 3u;
    let a = mesh_vertices[first].position.xyz;
    let b = mesh_vertices[first + 1u].position.xyz;
    let c = mesh_vertices[first + 2u].position.xyz;
    let x = mesh_vertices[vi].position.xyz;
    let clip = light_clip(x, polygons.depth_rect, polygons.depth_range.x, polygons.depth_range.y);
    return FaceOut(clip, x, cross(b - a, c - a));
}

@fragment
fn fs_exit(in: FaceOut) -> @location(0) vec4f {
    var l = frame.light_dir.xyz;
    if (!is_directional()) {
        l = in.world - frame.light_pos.xyz;
    }
    if (dot(in.normal, l) <= 0.0) {
        discard;
    }
    return vec4f(dot(frame.axis.xyz, in.world), 0.0, 0.0, 1.0);
}

// The albedo map (kept with a SurfaceBounce node): beside the first hit's s.x, its albedo
// times |cos| between its shading normal and the light ray, what the surface reflects of the
// light reaching it per unit area across the ray (crates/scatter's surface bounce).
struct ShadedOut {
    @builtin(position) clip: vec4f,
    @location(0) world: vec3f,
    @location(1) normal: vec3f,
    @location(2) @interpolate(flat) material: u32,
}

@vertex
fn vs_albedo(@builtin(vertex_index) vi: u32) -> ShadedOut {
    let v = mesh_vertices[vi];
    let clip = light_clip(v.position.xyz, polygons.depth_rect, polygons.depth_range.x, polygons.depth_range.y);
    return ShadedOut(clip, v.position.xyz, v.normal.xyz, u32(v.position.w));
}

struct FirstHit {
    @location(0) depth: vec4f,
    @location(1) albedo: vec4f,
}

@fragment
fn fs_albedo(in: ShadedOut) -> FirstHit {
    var l = frame.light_dir.xyz;
    if (!is_directional()) {
        l = in.world - frame.light_pos.xyz;
    }
    var cos_n = 0.0;
    if (dot(in.normal, in.normal) > 1e-12 && dot(l, l) > 1e-12) {
        cos_n = abs(dot(normalize(in.normal), normalize(l)));
    }
    let m = mesh_materials[in.material];
    return FirstHit(vec4f(dot(frame.axis.xyz, in.world), 0.0, 0.0, 1.0), vec4f(m.rgb * cos_n, 1.0));
}
