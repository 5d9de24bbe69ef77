// Per slice: attenuate every light ray (one texel each) by the slab it crosses:
// T_next = T * exp(-sigma_t D / |l.s|), sampled where the ray meets this slice.
#include "slicing/frame.wgsl"

@group(2) @binding(0) var light_in: texture_2d<f32>;

@vertex
fn vs(@builtin(vertex_index) vi: u32) -> FullscreenOut {
    return FullscreenOut(fullscreen_position(vi));
}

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
