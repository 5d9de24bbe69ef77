// Frame, before the first slice: the light buffer starts at full transmittance through the
// medium (rgb), and its opaque-polygon channel (a) is cut where a region-1 polygon (first hit
// at or before the first slice's interval) blocks the light ray.
#include "kit/frame.wgsl"
#include "kit/fullscreen.wgsl"
#include "kit/surface.wgsl"

@group(2) @binding(0) var light_depth: texture_2d<f32>;

@fragment
fn fs(@builtin(position) pos: vec4f) -> @location(0) vec4f {
    let uv = pos.xy * frame.light_size.zw;
    let blocked = occluded_between(light_depth, uv, -3.0e38, polygons.surface_range.x);
    return vec4f(1.0, 1.0, 1.0, 1.0 - blocked);
}
