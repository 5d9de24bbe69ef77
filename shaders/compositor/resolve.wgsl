// Resolve: eye buffer over the background, exposure, tonemap, sRGB encode.
// Keep the tonemaps in sync with lightprop_metrics::tonemap_pixel.
#include "slicing/frame.wgsl"
#include "slicing/fullscreen.wgsl"

struct ResolveParams {
    exposure_scale: f32,
    tonemap: u32,        // 0 linear, 1 Reinhard, 2 ACES
    pad0: u32,
    pad1: u32,
}

@group(2) @binding(0) var eye_in: texture_2d<f32>;
// Storage, not uniform: see the note on `frame` in slicing/frame.wgsl (lavapipe).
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

@fragment
fn fs(@builtin(position) pos: vec4f) -> ResolveOut {
    let e = textureLoad(eye_in, vec2i(pos.xy), 0);
    let radiance = e.rgb + (1.0 - e.a) * frame.background.rgb;
    let display = srgb_encode(clamp(tonemap(max(radiance, vec3f(0.0)) * params.exposure_scale), vec3f(0.0), vec3f(1.0)));
    return ResolveOut(vec4f(display, 1.0), vec4f(radiance, 1.0));
}
