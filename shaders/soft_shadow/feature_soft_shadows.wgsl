// The soft-shadow feature (crates/soft_shadow; the paper's section 5) as the passes that read
// it see it: `#include "feature/soft_shadows.wgsl"` (kit/surface.wgsl does) resolves to
// this module where a SoftShadows node is in the pipeline, and to feature_soft_shadows_off.wgsl,
// the same functions without soft shadows, where none is. The SoftShadows node writes the
// uniforms into its own buffer (`soft_shadows_uniforms`), which the reading passes bind at
// group 3, binding 0 (`lightprop_kit::FeatureGroup`).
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

// The SoftShadows node's uniforms (crates/soft_shadow's SoftUniforms).
struct SoftUniforms {
    soft_shape: vec4f,   // the projected area light's half axes A (xy) and B (zw) on the light plane
    soft_params: vec4f,  // x = shape (0 none, 1 rectangle, 2 disk), y = kernel (0 Gaussian, 1 box), zw = light variance along e1, e2
    soft_extra: vec4f,   // x = s.p of the light plane, y = surface samples per axis, z = blocker samples per axis, w = most blur taps per side
    soft_depth: vec4f,   // xy = the true light's offset along s per unit of each half axis, zw = the propagation direction's in-plane lean per unit of s
}

@group(3) @binding(0) var<storage, read> soft: SoftUniforms;

// Whether the light has a shape (a rect or disk light; a point-like one renders hard).
fn soft_on() -> bool {
    return soft.soft_params.x > 0.5;
}

// Percentage-closer samples per axis for surfaces (x) and for the blocker search (y).
fn soft_samples() -> vec2i {
    return vec2i(i32(soft.soft_extra.y), i32(soft.soft_extra.z));
}

// Inverse distance from the light plane along s of plane offset z.
fn soft_zeta(z: f32) -> f32 {
    return 1.0 / max(z - soft.soft_extra.x, 1e-6);
}

// Distance of the light-buffer plane from the light plane.
fn soft_zref() -> f32 {
    return frame.slices.w - soft.soft_extra.x;
}

// Light-buffer texels squared per unit of zeta^2 variance, along x and y of a texture with
// `size` texels over the light-buffer rectangle.
fn soft_texel_variance(size: vec2f) -> vec2f {
    let zr = soft_zref();
    let per = frame.light_rect.zw * size;
    return soft.soft_params.zw * zr * zr * per * per;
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
    return max(frame.slices.x - 0.5 * frame.axis.w, soft.soft_extra.x + 1e-4 * max(soft_zref(), 1e-6));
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
    if (!soft_on()) {
        return base;
    }
    let size = vec2f(textureDimensions(light));
    let owed = soft_owed(soft_spread_blockers(aux_tex, uv, z), z);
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
            if (soft.soft_params.y > 0.5) {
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

// The blocker channel at uv as a receiver at plane offset z sees it: spread further by how
// much the widest shadow grows from where the channel was last spread (its w) to z. The
// per-slice blur spreads the channel only up to the last slice; a surface behind it
// (region 3) lies in penumbrae reaching past the medium's footprint, where no light was lost
// at the surface's own texel (W = 0, nothing owed) and the shadow would stay sharp. The
// channel's W, M and P are linear, so their mean over a Gaussian of the extra spread keeps
// the mean blocker (M / W) and its variance (P / W). Outside the buffer the channel is its
// nearest edge's.
fn soft_spread_blockers(aux_tex: texture_2d<f32>, uv: vec2f, z: f32) -> vec4f {
    let at = clamp(uv, vec2f(0.0), vec2f(1.0));
    let centre = bilinear_load(aux_tex, at);
    let size = vec2f(textureDimensions(aux_tex));
    let sigma = sqrt(max(soft_widest(z) - centre.w, 0.0) * soft_texel_variance(size));
    if (max(sigma.x, sigma.y) < 0.35) {
        return centre;
    }
    var sum = vec4f(0.0);
    var weights = 0.0;
    for (var j = -2; j <= 2; j++) {
        for (var i = -2; i <= 2; i++) {
            let f = vec2f(f32(i), f32(j));
            let w = exp(-0.5 * dot(f, f));
            sum += w * bilinear_load(aux_tex, clamp(at + f * sigma / size, vec2f(0.0), vec2f(1.0)));
            weights += w;
        }
    }
    return sum / weights;
}

// Point f in [-1, 1]^2 mapped onto the light's shape in units of its half axes: the square
// itself for a rectangle, the unit disk (concentric map, area preserving) for a disk.
fn soft_shape_point(f: vec2f) -> vec2f {
    if (soft.soft_params.x < 1.5) {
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

// Percentage-closer soft shadow of opaque polygons at point x (normal n; zero for a medium
// sample) from the area light, `samples` per axis (`search_samples` for the
// blocker search) at `jitter` in their cells (0.5: the centres), `bias` in s.x units. Two
// occluder layers: the first hits (`depth`) and the back faces where rays leave the first
// closed mesh (`exits`), so a closed mesh also blocks the oblique rays that pass its first
// surface's edge and leave through its side. For each layer, search its map for blockers
// over the light's shape scaled to the nearest mesh and take their mean zeta_b (from the
// blockers' mean ratio of receiver to blocker distance along their rays); then each
// light sample is open where its ray passes both layers, each at the texel the sample sees
// through it, shifted by Z_ref (zeta_b - zeta_r) times the sample's offset on the light. Exact
// for one planar occluder parallel to the slices.
fn soft_visibility(depth: texture_2d<f32>, exits: texture_2d<f32>, x: vec3f, n: vec3f, bias: f32, samples: i32, search_samples: i32, jitter: vec2f) -> f32 {
    let zx = dot(frame.axis.xyz, x);
    let zeta_r = soft_zeta(zx);
    let q_r = light_plane_coords(x);
    let a = soft.soft_shape.xy;
    let b = soft.soft_shape.zw;
    let zref = soft_zref();
    // The search covers blockers from the nearest mesh on, but none nearer the light plane
    // than a quarter of x's distance from it: meshes reach behind the light plane when the
    // slices are tilted against the light (half-angle slicing), and their depth there made
    // the search so wide that its samples missed the blockers and lit x fully (a sphere's
    // shadow on the floor vanished). Blockers nearer than that, whose penumbra would exceed 3
    // times the light's size, are found only within that reach.
    let sp = soft.soft_extra.x;
    let near = max(polygons.depth_range.x, sp + 0.25 * (zx - sp));
    let search = zref * max(soft_zeta(near) - zeta_r, 0.0);
    let nb = max(search_samples, 1);
    let size = vec2i(textureDimensions(depth));
    // Each blocker as Z_r / Z_o along its own ray (the receiver's tangent plane over the
    // blocker's depth): distances along s differ from ray to ray by the ray's cosine to s,
    // their ratio along one ray does not, so a blocker plane tilted against the slices
    // averages to its ratio at the edge, not to a mean depth. The tangent plane is held within
    // 20% of x's own distance: a receiver the light grazes would put it far off (the desk in
    // smoke: FLIP 0.124 unclamped, 0.100).
    let reach = 0.2 * (zx - sp);
    var zeta_sum = vec2f(0.0);
    var found = vec2f(0.0);
    for (var j = 0; j < nb; j++) {
        for (var i = 0; i < nb; i++) {
            let f = (vec2f(f32(i), f32(j)) + jitter) / f32(nb) * 2.0 - 1.0;
            let y = soft_shape_point(f);
            let q = q_r + search * (y.x * a + y.y * b);
            let uv = (q - polygons.depth_rect.xy) * polygons.depth_rect.zw;
            if (any(uv < vec2f(0.0)) || any(uv > vec2f(1.0))) {
                continue;
            }
            let t = clamp(vec2i(uv * vec2f(size)), vec2i(0), size - 1);
            // receiver_depth(x, n, q), from the tangent depth the ratio needs too.
            let zt = tangent_depth(x, n, q);
            let limit = min(zt, zx) - bias;
            let zeta_t = soft_zeta(clamp(zt, zx - reach, zx + reach));
            let first = textureLoad(depth, t, 0).r;
            let leave = textureLoad(exits, t, 0).r;
            if (first < limit) {
                zeta_sum.x += soft_zeta(first) / zeta_t;
                found.x += 1.0;
            }
            if (leave < limit) {
                zeta_sum.y += soft_zeta(leave) / zeta_t;
                found.y += 1.0;
            }
        }
    }
    if (found.x == 0.0) {
        return 1.0;
    }
    // zeta_b = (mean ratio) zeta_r, as a distance Z_b from the light plane per layer.
    let z_x = 1.0 / zeta_r;
    let z_b = z_x / max(zeta_sum / max(found, vec2f(1.0)), vec2f(1.0));
    let p = frame.light_pos.xyz;
    let ep = vec2f(dot(frame.light_e1.xyz, p), dot(frame.light_e2.xyz, p));
    let np = max(samples, 1);
    var lit = 0.0;
    for (var j = 0; j < np; j++) {
        for (var i = 0; i < np; i++) {
            let f = (vec2f(f32(i), f32(j)) + jitter) / f32(np) * 2.0 - 1.0;
            let y = soft_shape_point(f);
            let offset = y.x * a + y.y * b;
            let delta = dot(y, soft.soft_depth.xy);
            var open = layer_open(depth, x, n, soft_sample_q(ep, zref, q_r, z_x, z_b.x, offset, delta), bias);
            if (found.y > 0.0) {
                open *= layer_open(exits, x, n, soft_sample_q(ep, zref, q_r, z_x, z_b.y, offset, delta), bias);
            }
            lit += open;
        }
    }
    return lit / f32(np * np);
}

// The light-plane point through which light sample (virtual offset `offset`, true depth
// `delta` off the light plane along s) reaches x (light-plane point q_r, distance z_x from the
// light plane) past a blocker at distance z_b: where the segment from the sample's true
// position to x crosses z_b, seen from the light's centre. With delta = 0 it is
// q_r + Z_ref (1/z_b - 1/z_x) offset, the virtual light's shift; delta places a light tilted
// against the slices at its true depth. `ep` is the light centre's light-plane point, `zref`
// the light-buffer plane's distance from the light plane.
fn soft_sample_q(ep: vec2f, zref: f32, q_r: vec2f, z_x: f32, z_b: f32, offset: vec2f, delta: f32) -> vec2f {
    let sample = offset + soft.soft_depth.zw * delta;
    let lambda = clamp((z_b - delta) / max(z_x - delta, 1e-6), 0.0, 1.0);
    let crossing = (1.0 - lambda) * sample + lambda * (q_r - ep) * (z_x / zref);
    return ep + crossing * (zref / max(z_b, 1e-6));
}
