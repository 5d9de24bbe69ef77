// Per slice: composite the slab's in-scattered light into the eye buffer.
// alpha = 1 - exp(-sigma_t D / |d.s|); colour = albedo * alpha * (p * E * T_light + ambient),
// premultiplied (with a scattering model, p * T becomes light_phase_sum: octaves and the
// scattered channel); the blend state gives front-to-back or back-to-front "over".
#include "kit/frame.wgsl"
#include "kit/fullscreen.wgsl"

@group(2) @binding(0) var light_in: texture_2d<f32>;
// The scattering model's scattered light (read only when frame.scatter.x is 1).
@group(2) @binding(1) var scatter_in: texture_2d<f32>;
// Its back channel (read only when frame.scatter.w is 1).
@group(2) @binding(2) var back_in: texture_2d<f32>;

@fragment
fn fs(@builtin(position) pos: vec4f) -> @location(0) vec4f {
    let ray = eye_ray(pos.xy);
    let s = frame.axis.xyz;
    let ds = dot(s, ray.dir);
    if (abs(ds) < 1e-6) {
        discard;
    }
    let t = (slab_point_s(slice.z, frame.axis.w, pos.xy) - dot(s, ray.origin)) / ds;
    if (t <= 0.0) {
        discard;
    }
    let x = ray.origin + ray.dir * t;
    let m = eye_slab_medium(ray, ds, slice.z, frame.axis.w, pos.xy);
    if (m.x <= 0.0) {
        discard;
    }
    let alpha = 1.0 - exp(-m.x * frame.axis.w / abs(ds));
    let light = light_at(x);
    let uv = light_uv(x);
    let transmittance = light_buffer_lookup(light_in, uv);
    let scattered = scattered_lookup(scatter_in, uv);
    let back = back_lookup(back_in, uv);
    let phased = light_phase_sum(transmittance, scattered, back, dot(light.dir, -ray.dir));
    let lit = slab_lit(alpha, m.x, ds, abs(dot(light.dir, s)));
    let colour = m.yzw * (lit * light.irradiance * phased + alpha * frame.ambient.rgb);
    if (!GRADIENT || medium.count.y == 0u) {
        return vec4f(colour, alpha);
    }
    let shade = gradient_term(x, m.x, -light.dir, -ray.dir);
    return vec4f(colour + lit * shade * light.irradiance * (transmittance + scattered), alpha);
}

// Empty-space skipping (EyeComposite(skip_empty), compositor/eye_skip.wgsl): the slab drawn
// at the depth of its plane in the loop's order, skip_depth(slice.z) plus half a slab, so a
// depth test `>=` against the pixel's first occupied depth drops the pixels whose ray has not
// yet reached an occupied brick. With jittered offsets (samples off the plane) at depth 1,
// which every stored depth passes.
@vertex
fn vs_eye_slab_skip(@builtin(vertex_index) vi: u32) -> FullscreenOut {
    let d = min(skip_depth(slice.z) + 0.5 / (frame.slices.y + 2.0), 1.0);
    if (frame.cam_fwd.w > 0.5) {
        var o = slab_whole_target(vi);
        o.pos.z = o.pos.w;
        return o;
    }
    let k = slab_fan_corner(vi);
    if (k < 0) {
        return slab_degenerate();
    }
    var c = eye_slab_clip(slice.polygon[k].xyz);
    c.z = d * c.w;
    return FullscreenOut(c);
}
