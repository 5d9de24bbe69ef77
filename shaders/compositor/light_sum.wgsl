// LightSum: adds one light sweep's eye-buffer radiance into the light loop's sum. The pipeline
// blends `sum += constant * radiance`, the blend constant holding the sweep's weight (and, in
// alpha, the weight of its transmittance: the first sweep's only, as Resolve puts the
// background behind the sum once). The kit's `vs` draws the one full-screen triangle.
#include "kit/frame.wgsl"
#include "kit/fullscreen.wgsl"

@group(2) @binding(0) var radiance: texture_2d<f32>;

@fragment
fn fs(@builtin(position) pos: vec4f) -> @location(0) vec4f {
    return textureLoad(radiance, vec2i(floor(pos.xy)), 0);
}
