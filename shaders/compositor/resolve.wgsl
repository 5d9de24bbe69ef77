// Resolve: eye buffer over the background, exposure, tonemap, sRGB encode. A supersampled eye
// buffer (the eye class's scale, `eye_per_pixel` of its texels per image pixel) is box-filtered
// down first: each texel weighs what of its area the pixel covers.
// Keep the tonemaps in sync with lightprop_metrics::tonemap_pixel.
#include "kit/frame.wgsl"
#include "kit/fullscreen.wgsl"

struct ResolveParams {
    exposure_scale: f32,
    tonemap: u32,        // 0 linear, 1 Reinhard, 2 ACES
    eye_per_pixel: vec2f,
}

// Whether the eye buffer's size differs from the image's (set by the pass).
override SUPERSAMPLED: bool = false;

@group(2) @binding(0) var eye_in: texture_2d<f32>;
// Storage, not uniform: see the note on `frame` in kit/frame.wgsl (lavapipe).
@group(2) @binding(1) var<storage, read> params: ResolveParams;

struct ResolveOut {
    @location(0) display: vec4f,
    @location(1) hdr: vec4f,
}

fn srgb_encode(c: vec3f) -> vec3f {
    let lo = c * 12.92;
    let hi = 1.055 * pow(c, vec3f(1.0 / 2.4)) - 0.055;
    return select(hi, lo, c <= vec3f(0.0031308));
}

fn tonemap(c: vec3f) -> vec3f {
    if (params.tonemap == 1u) {
        return c / (1.0 + c);
    }
    if (params.tonemap == 2u) {
        return clamp((c * (2.51 * c + 0.03)) / (c * (2.43 * c + 0.59) + 0.14), vec3f(0.0), vec3f(1.0));
    }
    return clamp(c, vec3f(0.0), vec3f(1.0));
}

// The eye buffer's premultiplied radiance and alpha over image pixel `pixel`.
fn eye_over(pixel: vec2f) -> vec4f {
    if (!SUPERSAMPLED) {
        return textureLoad(eye_in, vec2i(pixel), 0);
    }
    let k = params.eye_per_pixel;
    let a = pixel * k;
    let b = a + k;
    let first = vec2i(floor(a));
    let n = vec2i(ceil(b)) - first;
    let last = vec2i(textureDimensions(eye_in)) - 1;
    var sum = vec4f(0.0);
    for (var j = 0; j < n.y; j++) {
        let y = f32(first.y + j);
        let wy = min(b.y, y + 1.0) - max(a.y, y);
        for (var i = 0; i < n.x; i++) {
            let x = f32(first.x + i);
            let wx = min(b.x, x + 1.0) - max(a.x, x);
            let texel = min(vec2i(first.x + i, first.y + j), last);
            sum += textureLoad(eye_in, texel, 0) * (wx * wy);
        }
    }
    return sum / (k.x * k.y);
}

@fragment
fn fs(@builtin(position) pos: vec4f) -> ResolveOut {
    let e = eye_over(floor(pos.xy));
    let radiance = e.rgb + (1.0 - e.a) * frame.background.rgb;
    let display = srgb_encode(clamp(tonemap(max(radiance, vec3f(0.0)) * params.exposure_scale), vec3f(0.0), vec3f(1.0)));
    return ResolveOut(vec4f(display, 1.0), vec4f(radiance, 1.0));
}
