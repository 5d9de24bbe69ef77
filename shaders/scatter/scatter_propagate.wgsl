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
#include "kit/frame.wgsl"
#include "kit/fullscreen.wgsl"
#include "kit/surface.wgsl"

struct Propagate {
    fractions: vec4f, // x = forward-cone share f_A, y = back-cone share f_B, z = tan^2(cone), w = longest free path
    params: vec4f,    // x = back window W (steps, 1: none), y = kernel (0 Gaussian, 1 box), z = most taps per side, w = 1 with occluders
    back: vec4f,      // x = window depth along the light (world units), y = 1 for the two energy-keeping streams, z, w = the streams' mean cosines mu_F, mu_B
    bounce: vec4f,    // x = 1 with light bounced off surfaces (a SurfaceBounce node), y = medium samples from the window's end to the surface
}

@group(2) @binding(0) var scatter_src: texture_2d<f32>;
@group(2) @binding(1) var light_in: texture_2d<f32>;
// With occluders: the prepass's light-depth map (else the light buffer, not read).
@group(2) @binding(2) var light_depth: texture_2d<f32>;
// The back channel B reaching this slab.
@group(2) @binding(3) var back_in: texture_2d<f32>;
// With a SurfaceBounce node: the prepass's light-albedo map, the first opaque hit's albedo
// times its cosine to the light (else the light buffer, not read).
@group(2) @binding(4) var light_albedo: texture_2d<f32>;
// With a SurfaceBounce node: the summed-area table of the first hits' exitance under the
// direct light (scatter/surface_bounce.wgsl; else the light buffer, not read).
@group(2) @binding(5) var bounce_exitance: texture_2d<f32>;
// Read-only storage, not uniform, like every parameter buffer (see kit/frame.wgsl).
@group(2) @binding(6) var<storage, read> model: Propagate;

struct Propagated {
    @location(0) scattered: vec4f,
    @location(1) back: vec4f,
}

// World size of one scatter texel along x and y on this slice's plane.
fn texel_world() -> vec2f {
    let size = vec2f(textureDimensions(scatter_src));
    return max(light_spread_at(slice.z) / (frame.light_rect.zw * size), vec2f(1e-12));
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
    albedo: vec3f,
}

fn slab_at(uv: vec2f, z: f32, thickness: f32) -> Slab {
    let m = sample_medium(light_ray_at(uv, z));
    let tau = exp(-m.x * thickness);
    return Slab(tau, m.yzw * (1.0 - tau), m.x, m.yzw);
}

// (1 - e^(-k L)) / k: the integral of e^(-k s) over a step of length L (L where k is 0).
fn over_step(k: vec3f, l: f32) -> vec3f {
    let kl = k * l;
    return select((1.0 - exp(-kl)) / max(k, vec3f(1e-12)), vec3f(l) * (1.0 - 0.5 * kl), kl < vec3f(1e-4));
}

// The two energy-keeping streams' back channel B' arriving at the next slab from the window
// beyond it: two-stream (Kubelka-Munk) transport along the light, one homogeneous step at a
// time, integrated in closed form. f_F and f_B are the HG masses of the forward and backward
// hemispheres, mu_F and mu_B their light's mean cosines to the light, sigma_s = a sigma_t,
// and z runs along the light:
//   - the direct light T decays at sigma_t and scatters f_F of what it loses into S, f_B back;
//   - the forward stream S (fluence S / mu_F) loses a_S = sigma_t (1 - a f_F) / mu_F and sends
//     b_S = sigma_s f_B / mu_F of itself back; the returning stream B loses
//     a_B = sigma_t (1 - a f_F) / mu_B (its forward share keeps it going) and turns
//     b_B = sigma_s f_B / mu_B of itself forward. With B = r S in the medium's depth, S decays
//     at the positive root k of k^2 + (a_B - a_S) k - (a_S a_B - b_S b_B) = 0 (for mu_F = mu_B:
//     sqrt(sigma_a (sigma_a + 2 sigma_s f_B)), Kubelka-Munk's rate);
//   - what each step sends back returns through the steps before it, decaying at a_B.
// `t` and `s` are the direct light and S reaching the next slab.
//
// With a SurfaceBounce node the window ends at the light ray's first opaque hit, and when
// that lies beyond the window, `model.bounce.y` more steps reach it. The hit reflects the
// direct light and S reaching it (Lambertian, albedo rho, cosine cos_n to the light): its
// exitance is M = rho cos_n (T + S) per unit area across the ray. The returning stream is
// given the diffuse field's fluence there, 2 M, so B = 2 mu_B M (the eye shades fluence
// B / mu_B), and decays at a_B on its way back like the medium's own back-scattered light.
// The direct light's part, rho cos_n T, is the exitance table's mean over a box of half-width
// 1.5 times the hit's distance: a point at height h over a diffuse floor gathers half its
// fluence from within sqrt(3) h, so the lit floor around a shadow lights what is above it.
fn streams_returned(uv: vec2f, t: vec3f, s: vec3f, step: f32, cos_l: f32, window: u32) -> vec3f {
    let f_f = model.fractions.x;
    let f_b = model.fractions.y;
    let mu_f = model.back.z;
    let mu_b = model.back.w;
    let z0 = slice.z + frame.axis.w * 0.5;
    let reach = f32(window - 1u) * step;
    var steps = window - 1u;
    // Distance along the ray from the next slab to the surface (-1: none) and its rho cos_n.
    var surface = -1.0;
    var reflectance = vec3f(0.0);
    var tail = step;
    if (model.bounce.x > 0.5) {
        let hit = first_hit(uv);
        let d = (hit.w - z0) / cos_l;
        if (hit.w < 1e37 && d > 0.0) {
            surface = d;
            reflectance = hit.rgb;
            if (d > reach) {
                tail = (d - reach) / model.bounce.y;
                steps += u32(model.bounce.y);
            }
        }
    }
    var tj = t;
    var sj = s;
    var up = vec3f(1.0);
    var returned = vec3f(0.0);
    for (var j = 0u; j < steps; j++) {
        var a = f32(j) * step;
        var l = step;
        if (j >= window - 1u) {
            a = reach + f32(j - (window - 1u)) * tail;
            l = tail;
        }
        if (surface >= 0.0) {
            l = min(l, surface - a);
            if (l <= 0.0) {
                break;
            }
        }
        let z = z0 + (a + 0.5 * l) * cos_l;
        let m = sample_medium(light_ray_at(uv, z));
        let sigma_t = m.x;
        let sigma_s = sigma_t * m.yzw;
        let kept = sigma_t - sigma_s * f_f;
        let a_s = kept / mu_f;
        let a_b = kept / mu_b;
        let b_s = sigma_s * f_b / mu_f;
        let b_b = sigma_s * f_b / mu_b;
        let d = a_b - a_s;
        let k = 0.5 * (sqrt(max(d * d + 4.0 * (a_s * a_b - b_s * b_b), vec3f(0.0))) - d);
        returned += up * (sigma_s * f_b * tj * over_step(vec3f(sigma_t) + a_b, l) + b_s * sj * over_step(k + a_b, l));
        let tau = exp(-sigma_t * l);
        sj = sj * exp(-k * l) + tj * (1.0 - tau) * m.yzw * f_f;
        tj = tj * tau;
        up *= exp(-a_b * l);
    }
    // The steps end at the surface where there is one.
    if (surface >= 0.0) {
        let hit_z = z0 + surface * cos_l;
        // The table holds exitance under the light's irradiance at each hit; the channels
        // hold light in units of the irradiance where the eye shades them.
        let e = light_at(light_ray_at(uv, z0)).irradiance;
        let mean = box_exitance(depth_uv_of_light_uv(uv), 1.5 * surface / table_texel_world(hit_z));
        let direct = select(vec3f(0.0), mean / max(e, vec3f(1e-30)), e > vec3f(1e-20));
        returned += up * (2.0 * mu_b) * (direct + reflectance * sj);
    }
    return returned;
}

// The exitance table's mean over the box of half-width r texels around uv (light-depth map
// coordinates, at least the texel itself); texels outside the table count as no surface.
fn box_exitance(uv: vec2f, r: f32) -> vec3f {
    let size = vec2i(textureDimensions(bounce_exitance));
    let c = uv * vec2f(size) - 0.5;
    let half = max(r, 0.5);
    let lo = vec2i(floor(c - half));
    let hi = vec2i(floor(c + half));
    let area = f32((hi.x - lo.x) * (hi.y - lo.y));
    let a = clamp(lo, vec2i(-1), size - vec2i(1));
    let b = clamp(hi, vec2i(-1), size - vec2i(1));
    let sum = table_at(b) - table_at(vec2i(a.x, b.y)) - table_at(vec2i(b.x, a.y)) + table_at(a);
    return max(sum, vec3f(0.0)) / max(area, 1.0);
}

// The table's sum over [0, p.x] x [0, p.y]; 0 left of or above the table.
fn table_at(p: vec2i) -> vec3f {
    if (p.x < 0 || p.y < 0) {
        return vec3f(0.0);
    }
    return textureLoad(bounce_exitance, p, 0).rgb;
}

// World size of one exitance-table texel on the plane at s.x = z (the table spans the
// light-depth map's rectangle, which widens with depth for a point light): the mean of the
// two axes.
fn table_texel_world(z: f32) -> f32 {
    let size = vec2f(textureDimensions(bounce_exitance));
    let t = light_spread_at(z) / (polygons.depth_rect.zw * size);
    return max(0.5 * (t.x + t.y), 1e-12);
}

// The light ray of uv's first opaque hit (the light-depth map's nearest texel): rgb = its
// albedo times its cosine to the light, w = its s.x (3.0e38 where none).
fn first_hit(uv: vec2f) -> vec4f {
    let d = depth_uv_of_light_uv(uv);
    if (any(d < vec2f(0.0)) || any(d > vec2f(1.0))) {
        return vec4f(0.0, 0.0, 0.0, 3.0e38);
    }
    let texel = depth_texel(light_depth, d);
    return vec4f(textureLoad(light_albedo, texel, 0).rgb, textureLoad(light_depth, texel, 0).x);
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
    // The forward stream crosses the slab on paths 1 / mu_F longer than the direct light's
    // (mu_F = 1 for the cones).
    let tau_s = exp(-here.sigma * thickness / model.back.z);
    let albedo = here.albedo;
    var s_out = s_in * tau_s + (direct * (1.0 - here.tau) + s_in * (1.0 - tau_s)) * albedo * model.fractions.x;
    let window = u32(model.params.x);
    var b_out = vec3f(0.0);
    if (window > 1u) {
        // Back light arriving here turns forward by its own back-cone share.
        let b_in = textureLoad(back_in, vec2i(pos.xy), 0).rgb;
        let tau_b = exp(-here.sigma * thickness / model.back.w);
        s_out += b_in * albedo * (1.0 - tau_b) * model.fractions.y;
        let step = model.back.x / f32(window - 1u);
        if (model.back.y > 0.5) {
            b_out = streams_returned(uv, direct * here.tau, s_out, step, cos_l, window);
        } else {
            // What reaches the next slab, sent back from the window beyond it.
            let next = direct * here.tau + s_out;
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
