// Per slice: a separable Gaussian blur of chosen light-buffer channels. fs_h blurs along the
// light buffer's x into the scratch texture, fs_v along y into the next light buffer. The
// standard deviation is `blur.params.x` world units on this slice's plane: the light plane's
// texel size scaled by the slice's distance from a point-like light over the plane's.
#include "kit/frame.wgsl"
#include "kit/fullscreen.wgsl"

struct Blur {
    mask: vec4f,   // 1 for the channels blurred, 0 for those copied
    params: vec4f, // x = sigma in world units, y = most taps on each side
}

@group(2) @binding(0) var source: texture_2d<f32>;
// Read-only storage, not uniform, like every parameter buffer (see kit/frame.wgsl).
@group(2) @binding(1) var<storage, read> blur: Blur;

// Sigma in texels along x and y at this slice.
fn sigma_texels() -> vec2f {
    let texel_world = 1.0 / (frame.light_rect.zw * frame.light_size.xy);
    var scale = 1.0;
    if (light_kind() > 0.5) {
        let sp = dot(frame.axis.xyz, frame.light_pos.xyz);
        scale = abs((slice.z - sp) / (frame.slices.w - sp));
    }
    return blur.params.x / max(texel_world * scale, vec2f(1e-12));
}

fn blurred(texel: vec2i, step: vec2i, sigma: f32) -> vec4f {
    let centre = textureLoad(source, texel, 0);
    if (sigma < 1e-3) {
        return centre;
    }
    let size = vec2i(textureDimensions(source));
    let taps = i32(min(ceil(3.0 * sigma), blur.params.y));
    var sum = vec4f(0.0);
    var weights = 0.0;
    for (var i = -taps; i <= taps; i++) {
        let w = exp(-0.5 * f32(i * i) / (sigma * sigma));
        let at = clamp(texel + step * i, vec2i(0), size - vec2i(1));
        sum += w * textureLoad(source, at, 0);
        weights += w;
    }
    return mix(centre, sum / weights, blur.mask);
}

@fragment
fn fs_h(@builtin(position) pos: vec4f) -> @location(0) vec4f {
    return blurred(vec2i(pos.xy), vec2i(1, 0), sigma_texels().x);
}

@fragment
fn fs_v(@builtin(position) pos: vec4f) -> @location(0) vec4f {
    return blurred(vec2i(pos.xy), vec2i(0, 1), sigma_texels().y);
}
