// Per slice: attenuate every light ray (one texel each) by the slab it crosses:
// T_next = T * exp(-sigma_t D / |l.s|), sampled where the ray meets this slice.
// With occluders (mixed scenes) the opaque-polygon channel (a) is the part of the light ray
// not blocked by an opaque polygon up to this slice's interval end (hard_open, drawn by the
// occluder window's fs_occluder_window); vs_polygon/fs_polygon then multiply in the
// semi-transparent polygons the interval holds (blend: dst * src).
#include "kit/frame.wgsl"
#include "kit/fullscreen.wgsl"
#include "kit/surface.wgsl"

@group(2) @binding(0) var light_in: texture_2d<f32>;
@group(2) @binding(1) var light_depth: texture_2d<f32>;
// fs_soft only: the exit map (PolygonPrepass(exits: true)), the second occluder layer.
@group(2) @binding(2) var light_exit: texture_2d<f32>;

// The transmittance through this slab of the light ray of fragment `pos`: T * exp(-sigma_t D /
// |l.s|), sampled where the ray meets this slice.
fn attenuated(pos: vec4f) -> vec3f {
    let t = textureLoad(light_in, vec2i(pos.xy), 0).rgb;
    let uv = pos.xy * frame.light_size.zw;
    let m = light_slab_medium(uv, pos.xy);
    let cos_l = max(abs(dot(light_ray_dir(uv), frame.axis.xyz)), 1e-3);
    return t * exp(-m.x * frame.axis.w / cos_l);
}

// The polygon channel of the hard pipelines: the fraction of the ray's footprint whose first
// opaque hit lies at or before this slice's interval end, taken whole from the light-depth
// map, not multiplied slice by slice (partial coverages in several slices would not multiply
// to the coverage of their union).
fn hard_open(pos: vec4f) -> f32 {
    return 1.0 - occluded_between(light_depth, pos.xy * frame.light_size.zw, -3.0e38, slice.hi);
}

@fragment
fn fs(@builtin(position) pos: vec4f) -> @location(0) vec4f {
    return vec4f(attenuated(pos), 1.0);
}


// The hard pipelines draw the buffer in parts: fs_copy over all of it, which passes the light
// and the polygon channel on where the slice meets no medium (what fs gives there, exp(0) = 1,
// without sampling the medium), then vs_light_slab with fs (rgb only, with occluders) over the slice's
// polygon inside the medium's non-empty bounds (slice.polygon); with occluders, the occluder
// window then recomputes the polygon channel where it can change (fs_occluder_window, see
// crates/compositor/src/light.rs, OccluderWindow). lavapipe runs every fragment of a draw
// through all of its shader, so each draw covers only where its work can matter.
@fragment
fn fs_copy(@builtin(position) pos: vec4f) -> @location(0) vec4f {
    return textureLoad(light_in, vec2i(pos.xy), 0);
}

// At the frame's first slice: the nearest first hit of the texel's 2x2 light-depth footprint
// (as occluded_between reads it); 1 where hard_open stays 1 at every slice.
@fragment
fn fs_occluder_window_depth(@builtin(position) pos: vec4f) -> @builtin(frag_depth) f32 {
    if (polygons.depth_params.w < 0.5) {
        return 1.0;
    }
    let d = depth_uv_of_light_uv(pos.xy * frame.light_size.zw);
    if (any(d < vec2f(0.0)) || any(d > vec2f(1.0))) {
        return 1.0;
    }
    let h = depth_footprint(light_depth, footprint(vec2i(textureDimensions(light_depth)), d));
    let nearest = min(min(h.x, h.y), min(h.z, h.w));
    if (nearest >= 1.0e37) {
        return 1.0;
    }
    return window_depth(nearest);
}

// The polygon channel alone (the pipeline writes alpha only).
@fragment
fn fs_occluder_window(@builtin(position) pos: vec4f) -> @location(0) vec4f {
    return vec4f(0.0, 0.0, 0.0, hard_open(pos));
}

// The slice's polygon in the light buffer as a fan of up to 4 triangles (12 vertices; those
// past slice.corners degenerate). Where a corner lies on or behind the light's plane (a point
// light between the slices), or with jittered slab offsets, the first triangle covers the
// whole buffer instead.
@vertex
fn vs_light_slab(@builtin(vertex_index) vi: u32) -> FullscreenOut {
    // Jittered slab offsets (frame.cam_fwd.w = 1) move samples off the plane: all texels.
    var behind = frame.cam_fwd.w > 0.5;
    if (!is_directional()) {
        for (var i = 0u; i < slice.corners; i++) {
            behind = behind || dot(frame.axis.xyz, slice.polygon[i].xyz - frame.light_pos.xyz) <= 1e-6;
        }
    }
    if (behind) {
        return slab_whole_target(vi);
    }
    let k = slab_fan_corner(vi);
    if (k < 0) {
        return slab_degenerate();
    }
    let c = light_clip(slice.polygon[k].xyz, frame.light_rect, 0.0, 1.0);
    return FullscreenOut(vec4f(c.xy, 0.5 * c.w, c.w));
}

// Soft pipelines (fs_soft, with a SoftShadows node): the polygon channel is the
// percentage-closer soft shadow of the opaque polygons (kit/surface.wgsl) where the ray
// meets the next slice's plane, where the eye next reads it: blocker search and filter over
// the light's shape in the light-depth and exit maps, so a closed mesh shadows as a solid and
// region-1 polygons are included.
// The filter takes 3/8 of the surfaces' samples per axis (3 of 8) and the blocker search 3/4
// (3 of 4), at least 2: it runs per light texel and slice, where the ray meets medium.
@fragment
fn fs_soft(@builtin(position) pos: vec4f) -> @location(0) vec4f {
    if (!soft_on()) {
        // A point, spot or directional light: the hard channel.
        return vec4f(attenuated(pos), hard_open(pos));
    }
    var open = 1.0;
    let next = light_ray_at(pos.xy * frame.light_size.zw, slice.next);
    // Only medium samples read this channel (surfaces filter their own), so where the ray
    // meets no medium at the next plane it stays open and costs nothing.
    if (polygons.depth_params.w > 0.5 && sample_medium(next).x > 0.0) {
        let texel_world = polygons.depth_params.x * light_spread(next);
        let samples = max(soft_samples().x * 3 / 8, 2);
        let search = max(soft_samples().y * 3 / 4, 2);
        // A few samples per texel, at an offset in their cells that changes from texel to
        // texel (interleaved gradient noise) and from slice to slice (a 2D golden-ratio
        // sequence): the eye's bilinear lookups and its many slices average the light's shape
        // more finely than one texel samples it (fixed cell centres would shrink the light to
        // (n - 1) / n of its size and darken the penumbrae; one offset per slice bands).
        let p = pos.xy + vec2f(5.588, 4.123) * f32(slice.index % 64u);
        let ign = fract(52.9829189 * fract(dot(p, vec2f(0.06711056, 0.00583715))));
        let jitter = fract(vec2f(ign, fract(ign * 1.618034 + 0.5)) + f32(slice.index) * vec2f(0.7548777, 0.5698403));
        open = soft_visibility(light_depth, light_exit, next, vec3f(0.0), texel_world * polygons.depth_params.y, samples, search, jitter);
    }
    return vec4f(attenuated(pos), open);
}

@vertex
fn vs_polygon(@builtin(vertex_index) vi: u32) -> PolygonOut {
    let v = mesh_vertices[vi];
    let x = v.position.xyz;
    return PolygonOut(light_clip(x, frame.light_rect, polygons.depth_range.x, polygons.depth_range.y), x, v.normal.xyz, u32(v.position.w));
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
