// Per slice: attenuate every light ray (one texel each) by the slab it crosses:
// T_next = T * exp(-sigma_t D / |l.s|), sampled where the ray meets this slice.
// fs_occluders (mixed scenes) also sets the opaque-polygon channel (a): the part of the light
// ray not blocked by an opaque polygon up to this slice's interval end; vs_polygon/fs_polygon then multiply in the
// semi-transparent polygons the interval holds (blend: dst * src).
#include "slicing/frame.wgsl"
#include "slicing/fullscreen.wgsl"
#include "slicing/surface.wgsl"

@group(2) @binding(0) var light_in: texture_2d<f32>;
@group(2) @binding(1) var light_depth: texture_2d<f32>;

@fragment
fn fs(@builtin(position) pos: vec4f) -> @location(0) vec4f {
    let texel = vec2i(pos.xy);
    let t = textureLoad(light_in, texel, 0);
    let uv = pos.xy * frame.light_size.zw;
    let x = light_ray_at(uv, slice.z);
    let m = sample_medium(x);
    let cos_l = max(abs(dot(light_ray_dir(uv), frame.axis.xyz)), 1e-3);
    return vec4f(t.rgb * exp(-m.x * frame.axis.w / cos_l), 1.0);
}

@fragment
fn fs_occluders(@builtin(position) pos: vec4f) -> @location(0) vec4f {
    let texel = vec2i(pos.xy);
    let t = textureLoad(light_in, texel, 0);
    let uv = pos.xy * frame.light_size.zw;
    let x = light_ray_at(uv, slice.z);
    let m = sample_medium(x);
    let cos_l = max(abs(dot(light_ray_dir(uv), frame.axis.xyz)), 1e-3);
    // The polygon channel is the fraction of the ray's footprint whose first opaque hit
    // lies at or before this slice's interval end: taken whole from the light-depth map, not
    // multiplied slice by slice (partial coverages in several slices would not multiply to
    // the coverage of their union).
    let blocked = occluded_between(light_depth, uv, -3.0e38, slice.hi);
    return vec4f(t.rgb * exp(-m.x * frame.axis.w / cos_l), 1.0 - blocked);
}

@vertex
fn vs_polygon(@builtin(vertex_index) vi: u32) -> PolygonOut {
    let v = mesh_vertices[vi];
    let x = v.position.xyz;
    return PolygonOut(light_clip(x, frame.light_rect, frame.depth_range.x, frame.depth_range.y), x, v.normal.xyz, u32(v.position.w));
}

@fragment
fn fs_polygon(in: PolygonOut) -> @location(0) vec4f {
    let zs = dot(frame.axis.xyz, in.world);
    if (!(zs > slice.lo && zs <= slice.hi)) {
        discard;
    }
    let opacity = mesh_materials[in.material].a;
    return vec4f(vec3f(1.0 - opacity), 1.0);
}
