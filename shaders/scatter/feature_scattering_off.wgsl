// The scattering feature's off version: what `#include "feature/scattering.wgsl"` resolves to
// where no Scattering node is in the pipeline (feature_scattering.wgsl is the on version):
// single scattering, p(g) * T, and no scattered or back channel.

fn light_phase_sum(t: vec3f, scattered: vec3f, back: vec3f, cos_theta: f32) -> vec3f {
    let g = frame.ambient.w;
    return phase_hg(g, cos_theta) * t;
}

fn scattered_lookup(tex: texture_2d<f32>, uv: vec2f) -> vec3f {
    return vec3f(0.0);
}

fn back_lookup(tex: texture_2d<f32>, uv: vec2f) -> vec3f {
    return vec3f(0.0);
}
