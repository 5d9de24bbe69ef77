// Per slice: the soft-shadow convolution between slices (paper section 5), after the light
// buffer's attenuation (LightAttenuate wrote light_next~0; this pass writes light_next). It
// blurs the transmittance (rgb) that the medium and semi-transparent polygons leave; the
// polygon channel (a), opaque polygons' soft shadow, LightAttenuate filters afresh at each
// slice and it passes through unblurred.
//
// Every texel keeps a blocker channel beside the light (the `soft` buffer; feature_soft_shadows.wgsl):
// W, the luminance the ray has lost, M = sum of W zeta (where it was lost), P = sum of W V
// (the zeta^2 variance each lost share's shadow has been blurred by) and, in w, the variance
// the channel itself has been spread by. The light leaving this
// slice is next read at the next running slice's plane, where a shadow from mean blocker depth
// zeta_b should have been blurred by (zeta_b - zeta_next)^2 in all; it has had V = P / W. So
// the blur grows the variance by the difference, never the box width: the accumulated blur
// does not depend on the slice count, and a slab skipped between two slices is paid for in
// one step. fs_x blurs the attenuated light and the blocker channel along the buffer's x by
// that owed variance (times the projected light's variance along e1) into scratch textures;
// fs_y blurs them along y, adds what this slab removed to the blocker channel, and writes
// both outputs. The
// blocker channel itself is blurred wider, by how far the widest shadow (from the nearest
// possible blocker) has grown, which its w records.
#include "kit/frame.wgsl"
#include "kit/fullscreen.wgsl"
#include "kit/surface.wgsl"

// fs_x: the attenuated light (light_next~0) and the blocker channel at this slice's start;
// fs_y: the two scratch textures fs_x wrote.
@group(2) @binding(0) var light_src: texture_2d<f32>;
@group(2) @binding(1) var aux_src: texture_2d<f32>;
// fs_y only: the light buffer before this slice's attenuation, after it, and the blocker
// channel at this slice's start (its w: how far it has been spread).
@group(2) @binding(2) var light_before: texture_2d<f32>;
@group(2) @binding(3) var light_after: texture_2d<f32>;
@group(2) @binding(4) var aux_start: texture_2d<f32>;

struct Blurred {
    @location(0) light: vec4f,
    @location(1) aux: vec4f,
}

// Most taps per side of the blocker channel's blur: it only has to carry a smooth estimate of
// where and how deep the blockers are.
const AUX_TAPS: f32 = 4.0;

// The taps of a kernel of standard deviation sigma (frame.wgsl's blur_taps), none below
// 0.05 texels.
fn soft_taps(sigma: f32, most: f32) -> BlurTaps {
    if (sigma < 0.05) {
        return BlurTaps(1, 0);
    }
    return blur_taps(sigma, soft_box(), most);
}

fn soft_box() -> bool {
    return soft.soft_params.y > 0.5;
}

fn at(texel: vec2i, step: vec2i, i: i32) -> vec2i {
    return clamp(texel + step * i, vec2i(0), vec2i(textureDimensions(light_src)) - vec2i(1));
}

// The light at texel blurred along `step` by sigma_light (what its shadows owe), and the
// blocker channel blurred by sigma_aux (the widest any shadow can have grown to by now, so
// that a texel beside a shadow learns of its blockers before the shadow reaches it: then
// both sides of a shadow's edge blur alike). w passes on unchanged.
fn blur_along(texel: vec2i, step: vec2i, sigma_light: f32, sigma_aux: f32) -> Blurred {
    let centre = Blurred(textureLoad(light_src, texel, 0), textureLoad(aux_src, texel, 0));
    var out = centre;
    let tl = soft_taps(sigma_light, soft.soft_extra.w);
    if (tl.count > 0) {
        var light = vec4f(0.0);
        var weights = 0.0;
        for (var k = -tl.count; k <= tl.count; k++) {
            let i = k * tl.stride;
            let w = blur_weight(f32(i), sigma_light, f32(tl.stride), soft_box());
            light += w * textureLoad(light_src, at(texel, step, i), 0);
            weights += w;
        }
        out.light = vec4f(light.rgb / max(weights, 1e-12), centre.light.a);
    }
    let ta = soft_taps(sigma_aux, AUX_TAPS);
    if (ta.count > 0) {
        var aux = vec3f(0.0);
        var weights = 0.0;
        for (var k = -ta.count; k <= ta.count; k++) {
            let i = k * ta.stride;
            let w = blur_weight(f32(i), sigma_aux, f32(ta.stride), soft_box());
            aux += w * textureLoad(aux_src, at(texel, step, i), 0).xyz;
            weights += w;
        }
        out.aux = vec4f(aux / max(weights, 1e-12), centre.aux.w);
    }
    return out;
}

// The zeta^2 variance the blocker channel is blurred by this step: the widest shadow (from
// the nearest possible blocker) grows from `spread` (what the channel has had, its w) to its
// width at the next slice.
// The channel only has to stay ahead of the shadows, and what it has had is recorded, so it
// is spread every AUX_EVERY-th slice (by all it owes then): a quarter of its taps.
const AUX_EVERY: u32 = 4u;

fn aux_spreads() -> bool {
    return slice.index % AUX_EVERY == 0u;
}

fn aux_increment(spread: f32) -> f32 {
    if (!aux_spreads()) {
        return 0.0;
    }
    return max(soft_widest(slice.next) - spread, 0.0);
}

@fragment
fn fs_x(@builtin(position) pos: vec4f) -> Blurred {
    let texel = vec2i(pos.xy);
    if (!soft_on()) {
        // A point, spot or directional light: nothing to blur.
        return Blurred(textureLoad(light_src, texel, 0), vec4f(0.0));
    }
    let aux = textureLoad(aux_src, texel, 0);
    let owed = soft_owed(aux, slice.next);
    let texel_var = soft_texel_variance(vec2f(textureDimensions(light_src)));
    let b = blur_along(texel, vec2i(1, 0), sqrt(owed * texel_var.x), sqrt(aux_increment(aux.w) * texel_var.x));
    // The owed variance rides in the scratch's w, so fs_y blurs by the same amount.
    return Blurred(b.light, vec4f(b.aux.xyz, owed));
}

const LUMINANCE: vec3f = vec3f(0.2126, 0.7152, 0.0722);

@fragment
fn fs_y(@builtin(position) pos: vec4f) -> Blurred {
    let texel = vec2i(pos.xy);
    if (!soft_on()) {
        return Blurred(textureLoad(light_src, texel, 0), vec4f(0.0));
    }
    let owed = textureLoad(aux_src, texel, 0).w;
    let spread = textureLoad(aux_start, texel, 0).w;
    let texel_var = soft_texel_variance(vec2f(textureDimensions(light_src)));
    let b = blur_along(texel, vec2i(0, 1), sqrt(owed * texel_var.y), sqrt(aux_increment(spread) * texel_var.y));
    var aux = b.aux.xyz;
    // What this slab removed from the transmittance, unblurred: the medium and the
    // semi-transparent polygons at this slice's plane (opaque polygons' shadows are the
    // polygon channel's, filtered from the light-depth map by LightAttenuate).
    let before = dot(textureLoad(light_before, texel, 0).rgb, LUMINANCE);
    let after = dot(textureLoad(light_after, texel, 0).rgb, LUMINANCE);
    let lost = max(before - after, 0.0);
    // The blur just paid `owed` for the shadows already there and for this slab's, which it
    // blurred too.
    aux.z += (aux.x + lost) * owed;
    aux.x += lost;
    aux.y += lost * soft_zeta(slice.z);
    var spread_now = spread;
    if (aux_spreads()) {
        spread_now = max(soft_widest(slice.next), spread);
    }
    return Blurred(b.light, vec4f(aux, spread_now));
}
