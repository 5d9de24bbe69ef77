// The vertex stages of the slice passes: `vs` draws one triangle covering the viewport;
// `vs_eye_slab` the slice's polygon inside the medium's non-empty bounds (slice.polygon) on
// the image, as a fan of up to 4 triangles (12 vertices; those past slice.corners
// degenerate). lavapipe runs every fragment of a draw through all of its shader, so the medium
// passes draw only where a pixel's ray can meet medium on the slice's plane.
#include "kit/frame.wgsl"

@vertex
fn vs(@builtin(vertex_index) vi: u32) -> FullscreenOut {
    return FullscreenOut(fullscreen_position(vi));
}

// With jittered slab offsets (frame.cam_fwd.w = 1) samples leave the plane by up to half a
// slab, so the first triangle covers the viewport instead (the scissor rectangle still holds).
@vertex
fn vs_eye_slab(@builtin(vertex_index) vi: u32) -> FullscreenOut {
    if (frame.cam_fwd.w > 0.5) {
        return slab_whole_target(vi);
    }
    let k = slab_fan_corner(vi);
    if (k < 0) {
        return slab_degenerate();
    }
    return FullscreenOut(eye_slab_clip(slice.polygon[k].xyz));
}

// Vertex vi of a slab draw (12 vertices) that covers the whole target instead of the slice's
// polygon: the first triangle covers the viewport, the other three degenerate.
fn slab_whole_target(vi: u32) -> FullscreenOut {
    if (vi / 3u == 0u) {
        return FullscreenOut(fullscreen_position(vi % 3u));
    }
    return slab_degenerate();
}

// A vertex of a slab draw's triangle that draws nothing.
fn slab_degenerate() -> FullscreenOut {
    return FullscreenOut(vec4f(0.0, 0.0, 0.5, 1.0));
}

// The corner of slice.polygon that vertex vi of its fan of up to 4 triangles (12 vertices)
// stands at; -1 for the vertices of triangles past slice.corners (drawn degenerate).
fn slab_fan_corner(vi: u32) -> i32 {
    let tri = vi / 3u;
    let corner = vi % 3u;
    if (slice.corners < 3u || tri + 2u >= slice.corners) {
        return -1;
    }
    return i32(select(0u, tri + corner, corner > 0u));
}

// The depth of plane offset q in the slice loop's order, for empty-space skipping: slice k
// (q = slices.x + k D) at (k + 1) / (count + 2), increasing along the loop in either slice
// order, so every plane the loop's slabs cover maps inside (0, 1).
fn skip_depth(q: f32) -> f32 {
    return ((q - frame.slices.x) / frame.axis.w + 1.0) / (frame.slices.y + 2.0);
}

// Clip position of world point x for the eye (the inverse of eye_ray) with z = w / 2: the
// slab draws use no depth, and a corner behind the eye (w < 0) is clipped.
fn eye_slab_clip(x: vec3f) -> vec4f {
    let d = x - frame.cam_pos.xyz;
    let r = frame.cam_right.xyz;
    let u = frame.cam_up.xyz;
    var w = 1.0;
    if (!is_orthographic()) {
        w = dot(d, frame.cam_fwd.xyz);
    }
    return vec4f(dot(d, r) / dot(r, r), dot(d, u) / dot(u, u), 0.5 * w, w);
}
