// The multiple-scattering feature (crates/scatter; the paper's section 3) as the eye and
// surface passes see it: `#include "feature/scattering.wgsl"` (kit/frame.wgsl does)
// resolves to this module where a Scattering node is in the pipeline, and to
// feature_scattering_off.wgsl, single scattering, where none is. The Scattering node writes
// the uniforms into its own buffer (`scattering_uniforms`), which the reading passes bind at
// group 3, binding 1 (`lightprop_kit::FeatureGroup`).

// The Scattering node's uniforms (crates/scatter's ScatterUniforms).
struct ScatterUniforms {
    scatter: vec4f,      // x = 1 with a scattered-light channel, y = its phase g, z = octave count, w = 1 with a back channel
    octaves: vec4f,      // octave constants a (extinction), b (scattering), c (phase g); w = back channel's phase g
    fluence: vec4f,      // the eye's weights of the scattered (x) and back (y) channels: fluence per unit flux
}

@group(3) @binding(1) var<storage, read> scattering: ScatterUniforms;

// t^e for transmittances t in [0, 1] and e > 0 (0 where t is 0; pow is undefined there).
fn pow_transmittance(t: vec3f, e: f32) -> vec3f {
    return select(exp2(e * log2(max(t, vec3f(1e-38)))), vec3f(0.0), t <= vec3f(0.0));
}

// The phase-weighted fraction of the key light's irradiance that a medium sample scatters
// toward the eye, per unit albedo: p(g) * T for single scattering. With octaves (Wrenninge et
// al.), octave i scatters b^i of it with transmittance T^(a^i) and phase g c^i. `scattered`
// is the scattered-light channel's value there (the model's forward-scattered light, taken as
// travelling along the light; zero without one), shaded with the phase g scattering.scatter.y;
// `back` the back channel's (light travelling toward the light), with g scattering.octaves.w.
fn light_phase_sum(t: vec3f, scattered: vec3f, back: vec3f, cos_theta: f32) -> vec3f {
    let g = frame.ambient.w;
    var sum = phase_hg(g, cos_theta) * t;
    let octaves = u32(scattering.scatter.z);
    var ai = 1.0;
    var bi = 1.0;
    var ci = 1.0;
    for (var i = 1u; i < octaves; i++) {
        ai *= scattering.octaves.x;
        bi *= scattering.octaves.y;
        ci *= scattering.octaves.z;
        sum += bi * phase_hg(g * ci, cos_theta) * pow_transmittance(t, ai);
    }
    if (scattering.scatter.x > 0.5) {
        sum += phase_hg(scattering.scatter.y, cos_theta) * scattered * scattering.fluence.x;
    }
    if (scattering.scatter.w > 0.5) {
        sum += phase_hg(scattering.octaves.w, -cos_theta) * back * scattering.fluence.y;
    }
    return sum;
}

// The scattered-light channel's rgb at light-buffer coordinate uv (bilinear, any size); zero
// outside it and without a scattering model that keeps one.
fn scattered_lookup(tex: texture_2d<f32>, uv: vec2f) -> vec3f {
    if (scattering.scatter.x < 0.5) {
        return vec3f(0.0);
    }
    return channel_lookup(tex, uv);
}

// The back channel's rgb at uv; zero without one.
fn back_lookup(tex: texture_2d<f32>, uv: vec2f) -> vec3f {
    if (scattering.scatter.w < 0.5) {
        return vec3f(0.0);
    }
    return channel_lookup(tex, uv);
}
