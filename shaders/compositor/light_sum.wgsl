// LightSum: adds one light sweep's eye-buffer radiance into the light loop's sum. The pipeline
// blends `sum += constant * radiance`, the blend constant holding the sweep's weight (and, in
// alpha, the weight of its transmittance: the first sweep's only, as Resolve puts the
// background behind the sum once).

@group(0) @binding(0) var radiance: texture_2d<f32>;

struct SumOut {
    @builtin(position) pos: vec4f,
}

@vertex
fn vs(@builtin(vertex_index) vi: u32) -> SumOut {
    let x = f32((vi << 1u) & 2u) * 2.0 - 1.0;
    let y = f32(vi & 2u) * 2.0 - 1.0;
    return SumOut(vec4f(x, y, 0.0, 1.0));
}

@fragment
fn fs(@builtin(position) pos: vec4f) -> @location(0) vec4f {
    return textureLoad(radiance, vec2i(floor(pos.xy)), 0);
}
