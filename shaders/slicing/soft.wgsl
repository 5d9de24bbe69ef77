// Soft shadows from area lights (crates/soft_shadow; the paper's section 5): the geometry
// every pass that reads them shares.
#include "slicing/frame.wgsl"
//
// The virtual light is the area light projected along the slice axis s onto the plane through
// its centre p parallel to the slices. Distances are taken from that plane along s,
// Z(x) = s.x - s.p, and depths are written as zeta = 1 / Z. A light point at offset y sees an
// occluder at Z_o through the light-buffer plane (at Z_ref) shifted by Z_ref y (zeta_o -
// zeta_r) for a receiver at Z_r: the penumbra is the light's shape scaled by the difference
// of inverse distances.
//
// Opaque polygons shadow surfaces and the medium by percentage-closer soft shadows from the
// light-depth map (soft_visibility in surface.wgsl). The medium's (and semi-transparent
// polygons') shadows are blurred between slices (SoftShadow), which keeps beside the light
// buffer a blocker channel (the `soft` buffer): W (rgb luminance the ray has lost to them), M
// (W times the zeta of where it was lost) and P (W times the zeta^2 variance the lost light's
// shadow has been blurred by), so each texel knows its mean blocker zeta_b = M / W and the
// blur it has had, V = P / W. A shadow seen at zeta_r owes (zeta_b - zeta_r)^2 - V more;
// every quantity is linear, so the blur carries them too.

// Set by passes that bind the blocker channel (EyeComposite and SurfaceShade with `soft`).
override SOFT_SHADOWS: bool = false;

fn soft_on() -> bool {
    return frame.soft_params.x > 0.5;
}

// Inverse distance from the light plane along s of plane offset z.
fn soft_zeta(z: f32) -> f32 {
    return 1.0 / max(z - frame.soft_extra.x, 1e-6);
}

// Distance of the light-buffer plane from the light plane.
fn soft_zref() -> f32 {
    return frame.slices.w - frame.soft_extra.x;
}

// Light-buffer texels squared per unit of zeta^2 variance, along x and y of a texture with
// `size` texels over the light-buffer rectangle.
fn soft_texel_variance(size: vec2f) -> vec2f {
    let zr = soft_zref();
    let per = frame.light_rect.zw * size;
    return frame.soft_params.zw * zr * zr * per * per;
}

// The zeta^2 variance a shadow in blocker state `aux` (W, M, P) still owes at plane offset z.
fn soft_owed(aux: vec4f, z: f32) -> f32 {
    if (aux.x < 1e-6) {
        return 0.0;
    }
    let d = aux.y / aux.x - soft_zeta(z);
    if (d <= 0.0) {
        return 0.0;
    }
    return max(d * d - aux.z / aux.x, 0.0);
}

// s.x of the nearest place the medium can block light: the first slice's slab.
fn soft_nearest() -> f32 {
    return max(frame.slices.x - 0.5 * frame.axis.w, frame.soft_extra.x + 1e-4 * max(soft_zref(), 1e-6));
}

// The zeta^2 variance of the widest shadow at plane offset z: one cast from the nearest
// possible blocker.
fn soft_widest(z: f32) -> f32 {
    let d = max(soft_zeta(soft_nearest()) - soft_zeta(z), 0.0);
    return d * d;
}

// The light buffer at uv for a surface at plane offset z: blurred by the variance its shadows
// still owe there (the buffer was blurred up to the plane it was written for; a region-3
// surface lies behind the last slice). A 5x5 grid of bilinear taps over +-2 sigma.
fn soft_light_lookup(light: texture_2d<f32>, aux_tex: texture_2d<f32>, uv: vec2f, z: f32) -> vec4f {
    let base = light_buffer_lookup4(light, uv);
    if (!SOFT_SHADOWS || !soft_on()) {
        return base;
    }
    // Outside the buffer the blocker channel is its nearest edge's: a penumbra reaches past
    // the medium's footprint, where the buffer itself reads as unshadowed.
    let owed = soft_owed(bilinear_load(aux_tex, clamp(uv, vec2f(0.0), vec2f(1.0))), z);
    let size = vec2f(textureDimensions(light));
    let sigma = sqrt(owed * soft_texel_variance(size));
    if (max(sigma.x, sigma.y) < 0.35) {
        return base;
    }
    var sum = vec4f(0.0);
    var weights = 0.0;
    for (var j = -2; j <= 2; j++) {
        for (var i = -2; i <= 2; i++) {
            let f = vec2f(f32(i), f32(j));
            var w = exp(-0.5 * dot(f, f));
            var offset = f * sigma;
            if (frame.soft_params.y > 0.5) {
                // A box of the same variance: half width sqrt(3) sigma, evenly sampled.
                w = 1.0;
                offset = f * 0.4 * sqrt(3.0) * sigma;
            }
            sum += w * light_buffer_lookup4(light, uv + offset / size);
            weights += w;
        }
    }
    return sum / weights;
}

// Point f in [-1, 1]^2 mapped onto the light's shape in units of its half axes: the square
// itself for a rectangle, the unit disk (concentric map, area preserving) for a disk.
fn soft_shape_point(f: vec2f) -> vec2f {
    if (frame.soft_params.x < 1.5) {
        return f;
    }
    if (f.x == 0.0 && f.y == 0.0) {
        return vec2f(0.0);
    }
    var r: f32;
    var phi: f32;
    if (abs(f.x) > abs(f.y)) {
        r = f.x;
        phi = 0.25 * PI * f.y / f.x;
    } else {
        r = f.y;
        phi = 0.5 * PI - 0.25 * PI * f.x / f.y;
    }
    return r * vec2f(cos(phi), sin(phi));
}
