// The soft-shadow feature's off version: what `#include "feature/soft_shadows.wgsl"` resolves
// to where no SoftShadows node is in the pipeline (feature_soft_shadows.wgsl is the on
// version). Every function the passes outside crates/soft_shadow call, with hard shadows: no
// light shape, the light buffer read as it is.

fn soft_on() -> bool {
    return false;
}

fn soft_samples() -> vec2i {
    return vec2i(1, 1);
}

fn soft_light_lookup(light: texture_2d<f32>, aux_tex: texture_2d<f32>, uv: vec2f, z: f32) -> vec4f {
    return light_buffer_lookup4(light, uv);
}

fn soft_visibility(depth: texture_2d<f32>, exits: texture_2d<f32>, x: vec3f, n: vec3f, bias: f32, samples: i32, search_samples: i32, jitter: vec2f) -> f32 {
    return 1.0;
}
