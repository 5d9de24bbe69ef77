// Per slice: carries the scattered-light channel S (the `scatter` buffer) one slab on, beside
// the direct light T of the light buffer (paper section 3; Kniss et al. 2003).
//
// fs_blur_x blurs S along the buffer's x into a scratch texture, fs_update blurs that along y
// and then takes slab k: of the light it removes, 1 - tau, the albedo share scatters;
// `forward` of that stays in the forward cone and joins S, `back` of it leaves toward the
// light (the back cone), and the rest leaves the model. S itself is attenuated and
// re-scattered the same way:
//   S' = S tau + (T + S) a (1 - tau) f_A [+ back-scattered light that returns, below].
// The blur is the lateral spread of the light in the cone: each slab owes the Gaussian a
// variance of (slab thickness along the light) * (free path) * tan^2(cone), written to S.a
// by fs_update and paid by the next slice's blur. Variances add, so the accumulated spread at
// a depth does not depend on the slice count.
//
// Back scattering (window W > 1): the light reaching the next slab, T' + S', goes on through
// W - 1 window steps of `back_depth / (W - 1)` beyond it; each step sends its back-cone share
// f_B toward the light, which comes back through the steps before it. What arrives at the next
// slab is the back channel B' (a second target): the eye pass shades it as light travelling
// toward the light, and at that slab its own back-cone share turns forward again and joins S.
// What is not seen or turned leaves the model, so forward + back + out of model is exactly
// what was scattered. The window is world-sized, so it does not shrink with finer slices.
#include "slicing/frame.wgsl"
#include "slicing/fullscreen.wgsl"
#include "slicing/surface.wgsl"

struct Propagate {
    fractions: vec4f, // x = forward-cone share f_A, y = back-cone share f_B, z = tan^2(cone), w = longest free path
    params: vec4f,    // x = back window W (steps, 1: none), y = kernel (0 Gaussian, 1 box), z = most taps per side, w = 1 with occluders
    back: vec4f,      // x = window depth along the light (world units)
}

@group(2) @binding(0) var scatter_src: texture_2d<f32>;
@group(2) @binding(1) var light_in: texture_2d<f32>;
// With occluders: the prepass's light-depth map (else the light buffer, not read).
@group(2) @binding(2) var light_depth: texture_2d<f32>;
// The back channel B reaching this slab.
@group(2) @binding(3) var back_in: texture_2d<f32>;
// Read-only storage, not uniform, like every parameter buffer (see slicing/frame.wgsl).
@group(2) @binding(4) var<storage, read> model: Propagate;

struct Propagated {
    @location(0) scattered: vec4f,
    @location(1) back: vec4f,
}

// World size of one scatter texel along x and y on this slice's plane.
fn texel_world() -> vec2f {
    let size = vec2f(textureDimensions(scatter_src));
    var scale = 1.0;
    if (light_kind() > 0.5) {
        let sp = dot(frame.axis.xyz, frame.light_pos.xyz);
        scale = abs((slice.z - sp) / (frame.slices.w - sp));
    }
    return max(scale / (frame.light_rect.zw * size), vec2f(1e-12));
}

// S at texel blurred along `step` by the variance it owes (its alpha, world units squared);
// alpha is passed on unchanged for the other axis. Wide kernels take every `stride`-th texel
// (at most 2/3 sigma apart, so at most 11 Gaussian taps): the cost per texel stays bounded
// as the channel's resolution grows, and the sum stays normalized.
fn blurred(texel: vec2i, step: vec2i, texel_size: f32) -> vec4f {
    let centre = textureLoad(scatter_src, texel, 0);
    let sigma = sqrt(max(centre.a, 0.0)) / texel_size;
    if (sigma < 1e-2) {
        return centre;
    }
    let size = vec2i(textureDimensions(scatter_src));
    let box = model.params.y > 0.5;
    let taps = blur_taps(sigma, box, model.params.z);
    let stride = taps.stride;
    var sum = vec3f(0.0);
    var weights = 0.0;
    for (var k = -taps.count; k <= taps.count; k++) {
        let i = k * stride;
        let w = blur_weight(f32(i), sigma, f32(stride), box);
        let at = clamp(texel + step * i, vec2i(0), size - vec2i(1));
        sum += w * textureLoad(scatter_src, at, 0).rgb;
        weights += w;
    }
    return vec4f(sum / max(weights, 1e-12), centre.a);
}

@fragment
fn fs_blur_x(@builtin(position) pos: vec4f) -> @location(0) vec4f {
    return blurred(vec2i(pos.xy), vec2i(1, 0), texel_world().x);
}

// Extinction (x) and albedo-weighted scattered share (yzw) of the slab at plane z along the
// light ray of uv.
struct Slab {
    tau: f32,
    scattered: vec3f,
    sigma: f32,
}

fn slab_at(uv: vec2f, z: f32, thickness: f32) -> Slab {
    let m = sample_medium(light_ray_at(uv, z));
    let tau = exp(-m.x * thickness);
    return Slab(tau, m.yzw * (1.0 - tau), m.x);
}

@fragment
fn fs_update(@builtin(position) pos: vec4f) -> Propagated {
    let s_in = blurred(vec2i(pos.xy), vec2i(0, 1), texel_world().y).rgb;
    let size = vec2f(textureDimensions(scatter_src));
    let uv = pos.xy / size;
    let lb = light_buffer_lookup4(light_in, uv);
    // The direct light reaching this slab: the medium's transmittance times the share of
    // the ray no opaque polygon has blocked yet (1 without occluders).
    let direct = lb.rgb * lb.a;
    let dir = light_ray_dir(uv);
    let cos_l = max(abs(dot(dir, frame.axis.xyz)), 1e-3);
    let thickness = frame.axis.w / cos_l;
    let here = slab_at(uv, slice.z, thickness);
    let incoming = direct + s_in;
    var s_out = s_in * here.tau + incoming * here.scattered * model.fractions.x;
    let window = u32(model.params.x);
    var b_out = vec3f(0.0);
    if (window > 1u) {
        // Back light arriving here turns forward by its own back-cone share.
        let b_in = textureLoad(back_in, vec2i(pos.xy), 0).rgb;
        s_out += b_in * here.scattered * model.fractions.y;
        // What reaches the next slab, sent back from the window beyond it.
        let next = direct * here.tau + s_out;
        let step = model.back.x / f32(window - 1u);
        var path = vec3f(1.0);
        var returned = vec3f(0.0);
        for (var j = 1u; j < window; j++) {
            let z = slice.z + frame.axis.w * 0.5 + (f32(j) - 0.5) * step * cos_l;
            let deeper = slab_at(uv, z, step);
            returned += path * path * deeper.scattered;
            path *= deeper.tau;
        }
        b_out = next * returned * model.fractions.y;
    }
    if (model.params.w > 0.5) {
        // Opaque polygons whose first hit lies in this slice's interval stop S there.
        let open = 1.0 - occluded_between(light_depth, uv, slice.lo, slice.hi);
        s_out *= open;
        b_out *= open;
    }
    // The variance the next slice's blur owes: this stretch's length along the light (the
    // slab, widened over skipped empty slabs before it) times the free path, capped in
    // thin or empty medium.
    let stretch = max(slice.hi - slice.lo, frame.axis.w) / cos_l;
    let free_path = min(1.0 / max(here.sigma, 1e-12), model.fractions.w);
    return Propagated(vec4f(s_out, stretch * free_path * model.fractions.z), vec4f(b_out, 0.0));
}
