// Frame, after the slices: shade the opaque surfaces no slice composited, in one step
// (paper section 4.1). Region 1 (s.x at or before the first slice's interval) sees only
// polygon shadows: the shadow z-buffer. Region 3 (after the last interval) sees the final
// light buffer's medium and semi-transparent transmittance (rgb) and the shadow z-buffer.
// The paper takes max(accumulated polygon opacity, z-buffer) there; the accumulated opacity
// (the light buffer's a) records the same opaque occluders at the light buffer's coarser
// resolution, and its bilinear lookup would let a surface's own region-2 part darken its
// region-3 part next to the boundary, so opaque occluders come from the z-buffer alone.
// Each surface goes in front of or behind the slices' result by the slice order.
#include "kit/frame.wgsl"
#include "kit/fullscreen.wgsl"
#include "kit/surface.wgsl"

@group(2) @binding(0) var light_final: texture_2d<f32>;
@group(2) @binding(1) var gbuffer_position: texture_2d<f32>;
@group(2) @binding(2) var gbuffer_normal: texture_2d<f32>;
@group(2) @binding(3) var gbuffer_albedo: texture_2d<f32>;
@group(2) @binding(4) var light_depth: texture_2d<f32>;
@group(2) @binding(5) var eye_in: texture_2d<f32>;
// The scattering model's final scattered light (read only when frame.scatter.x is 1).
@group(2) @binding(6) var scatter_final: texture_2d<f32>;
// The final soft-shadow blocker channel (read only with the soft-shadow feature, feature/soft_shadows.wgsl).
@group(2) @binding(7) var soft_final: texture_2d<f32>;
// Soft shadows: the exit map (the light-depth map in its place otherwise).
@group(2) @binding(8) var light_exit: texture_2d<f32>;

@fragment
fn fs(@builtin(position) pos: vec4f) -> @location(0) vec4f {
    let texel = vec2i(pos.xy);
    let slices = textureLoad(eye_in, texel, 0);
    let g = textureLoad(gbuffer_position, texel, 0);
    if (g.w < 0.5) {
        return slices;
    }
    let zs = dot(frame.axis.xyz, g.xyz);
    let before = zs <= polygons.surface_range.x;
    let after = zs > polygons.surface_range.y;
    if (!(before || after)) {
        return slices;
    }
    let ray = eye_ray(pos.xy);
    let n = textureLoad(gbuffer_normal, texel, 0).xyz;
    let albedo = textureLoad(gbuffer_albedo, texel, 0).rgb;
    let z = shadow_visibility(light_depth, light_exit, g.xyz, n);
    var tr = vec3f(z);
    if (after) {
        let uv = light_uv(g.xyz);
        let lb = soft_light_lookup(light_final, soft_final, uv, zs);
        tr = (lb.rgb + scattered_lookup(scatter_final, uv)) * z;
    }
    let c = vec4f(shade_surface(g.xyz, n, albedo, ray.dir, tr), 1.0);
    // Front to back, region 1 lies in front of the slices and region 3 behind them; back to
    // front, the other way round.
    let surface_in_front = (frame.slices.z > 0.0) == before;
    if (surface_in_front) {
        return c;
    }
    return slices + (1.0 - slices.a) * c;
}
