// Empty-space skipping (EyeComposite(skip_empty)), at the frame's first slice: the medium's
// occupied boxes (SliceDraws::occupied, widened by a voxel, so every point of non-zero
// extinction lies in one) drawn into the eye pass's depth with test `<`, at the depth of
// their points in the slice loop's order (skip_depth of s.x). Each pixel keeps where its ray
// first meets an occupied box, in the order the slices reach it; a slab drawn before that
// (vs_eye_slab_skip) fails the depth test early and its shader never runs. The renderer draws
// them only when every box lies in front of the camera's plane, so no ray starts inside one.
#include "kit/frame.wgsl"
#include "kit/fullscreen.wgsl"

struct OccupiedBox {
    lo: vec4f,
    hi: vec4f,
}

@group(2) @binding(0) var<storage, read> boxes: array<OccupiedBox>;

// The 36 corners (12 triangles) of a box: corner bits x = 1, y = 2, z = 4.
const BOX_CORNERS = array<u32, 36>(
    0u, 2u, 1u, 1u, 2u, 3u, // z = lo
    4u, 5u, 6u, 5u, 7u, 6u, // z = hi
    0u, 1u, 4u, 1u, 5u, 4u, // y = lo
    2u, 6u, 3u, 3u, 6u, 7u, // y = hi
    0u, 4u, 2u, 2u, 4u, 6u, // x = lo
    1u, 3u, 5u, 3u, 7u, 5u, // x = hi
);

struct BoxOut {
    @builtin(position) pos: vec4f,
    @location(0) world: vec3f,
}

@vertex
fn vs_box(@builtin(vertex_index) vi: u32, @builtin(instance_index) ii: u32) -> BoxOut {
    let b = boxes[ii];
    let c = BOX_CORNERS[vi];
    let x = select(b.lo.xyz, b.hi.xyz, vec3<bool>((c & 1u) != 0u, (c & 2u) != 0u, (c & 4u) != 0u));
    return BoxOut(eye_slab_clip(x), x);
}

// The depth of the face's point in the loop's order, from its world position (perspective
// correct): skip_depth is affine in the world, not in the image, so it cannot be the
// interpolated clip depth of a face. Writing the depth costs this pass its early tests only.
@fragment
fn fs_box(in: BoxOut) -> @builtin(frag_depth) f32 {
    return clamp(skip_depth(dot(frame.axis.xyz, in.world)), 0.0, 1.0);
}
