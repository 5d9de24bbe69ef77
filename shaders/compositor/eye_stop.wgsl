// Early ray termination for front-to-back slicing (EyeComposite's `stop`): every few slices
// this pass marks, in the eye pass's stencil (bit STOP_BIT of kit::WindowTest), each pixel
// whose eye-buffer opacity has reached STOP_ALPHA. The medium and polygon draws of later
// slices test that bit, so early stencil tests drop those pixels before their shader runs.
// What a marked pixel loses is at most (1 - STOP_ALPHA) of the light behind it.
override STOP_ALPHA: f32 = 0.998;

@group(0) @binding(0) var eye_in: texture_2d<f32>;

@vertex
fn vs_stop(@builtin(vertex_index) vi: u32) -> @builtin(position) vec4f {
    let x = f32((vi << 1u) & 2u) * 2.0 - 1.0;
    let y = f32(vi & 2u) * 2.0 - 1.0;
    return vec4f(x, y, 0.0, 1.0);
}

@fragment
fn fs_stop(@builtin(position) pos: vec4f) {
    if (textureLoad(eye_in, vec2i(pos.xy), 0).a < STOP_ALPHA) {
        discard;
    }
}
