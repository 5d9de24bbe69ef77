// Polygon helpers every pass that draws or shades meshes shares: eye and light projections
// of world points, the shadow-map visibility test, and Lambertian surface shading (the
// reference renderer's surface model). Include after slicing/frame.wgsl.
#include "slicing/soft.wgsl"

// Clip position of world point x for the eye (the inverse of eye_ray): depth 0 at the
// prepass near plane, 1 at its far plane.
fn eye_clip(x: vec3f) -> vec4f {
    let d = x - frame.cam_pos.xyz;
    let r = frame.cam_right.xyz;
    let u = frame.cam_up.xyz;
    let z = dot(d, frame.cam_fwd.xyz);
    let near = frame.surface_range.z;
    let far = frame.surface_range.w;
    let px = dot(d, r) / dot(r, r);
    let py = dot(d, u) / dot(u, u);
    if (is_orthographic()) {
        return vec4f(px, py, (z - near) / (far - near), 1.0);
    }
    return vec4f(px, py, (z - near) * far / (far - near), z);
}

// Clip position of world point x in a light-plane rectangle `rect` (uv_min.xy, 1/extent.xy),
// depth from s.x mapped by [zlo, zhi]. Linear in x (homogeneous for point lights), so the
// rasterizer clips and interpolates correctly.
fn light_clip(x: vec3f, rect: vec4f, zlo: f32, zhi: f32) -> vec4f {
    let s = frame.axis.xyz;
    let e1 = frame.light_e1.xyz;
    let e2 = frame.light_e2.xyz;
    var w = 1.0;
    var qw: vec2f;
    if (is_directional()) {
        let l = frame.light_dir.xyz;
        let y = x - l * ((dot(s, x) - frame.slices.w) / dot(s, l));
        qw = vec2f(dot(e1, y), dot(e2, y));
    } else {
        let p = frame.light_pos.xyz;
        w = dot(s, x - p);
        let k = frame.slices.w - dot(s, p);
        qw = vec2f(dot(e1, p), dot(e2, p)) * w + vec2f(dot(e1, x - p), dot(e2, x - p)) * k;
    }
    let uvw = (qw - rect.xy * w) * rect.zw;
    let z01 = (dot(s, x) - zlo) / (zhi - zlo);
    return vec4f(uvw.x * 2.0 - w, w - uvw.y * 2.0, z01 * w, w);
}

// Fraction of the key light reaching surface point x (normal n, zero for volume samples)
// past opaque polygons: 2x2 bilinear percentage-closer test against the first-hit s.x the
// prepass stored per light ray. Under an area light (soft.wgsl) the soft shadow instead, which
// also reads the exit map `exits` (`PolygonPrepass(exits: true)`; any texture otherwise).
fn shadow_visibility(depth: texture_2d<f32>, exits: texture_2d<f32>, x: vec3f, n: vec3f) -> f32 {
    if (frame.depth_params.w < 0.5) {
        return 1.0;
    }
    let texel = frame.depth_params.x * light_spread(x);
    var xo = x;
    if (dot(n, n) > 0.0) {
        let l = light_at(x).dir;
        var nl = normalize(n);
        if (dot(nl, l) > 0.0) {
            nl = -nl;
        }
        xo = x + nl * (texel * frame.depth_params.z);
    }
    if (!is_directional() && dot(frame.axis.xyz, xo - frame.light_pos.xyz) <= 0.0) {
        return 1.0;
    }
    let uv = depth_uv(xo);
    if (any(uv < vec2f(0.0)) || any(uv > vec2f(1.0))) {
        return 1.0;
    }
    if (soft_on()) {
        return soft_visibility(depth, exits, xo, n, texel * frame.depth_params.y, i32(frame.soft_extra.y), i32(frame.soft_extra.z), vec2f(0.5));
    }
    let zs = dot(frame.axis.xyz, xo) - texel * frame.depth_params.y;
    let fp = footprint(vec2i(textureDimensions(depth)), uv);
    let lit = select(vec4f(0.0), vec4f(1.0), vec4f(zs) <= depth_footprint(depth, fp));
    return dot(bilinear_weights(fp), lit);
}

// The s.x a hit along the light-centre ray through light-plane point q must lie before to
// shadow x: where that ray meets the receiver's tangent plane at x (normal n; zero: the plane
// s.x = const through x), so that a sloped receiver is not shadowed by itself away from x,
// but never beyond x's own s.x (the tangent plane extended past the surface would put a
// floor in front of a wall between the wall and the light).
fn receiver_depth(x: vec3f, n: vec3f, q: vec2f) -> f32 {
    return min(tangent_depth(x, n, q), dot(frame.axis.xyz, x));
}

fn tangent_depth(x: vec3f, n: vec3f, q: vec2f) -> f32 {
    let s = frame.axis.xyz;
    let zx = dot(s, x);
    if (dot(n, n) == 0.0) {
        return zx;
    }
    let p = frame.light_pos.xyz;
    let y = s * frame.slices.w + frame.light_e1.xyz * q.x + frame.light_e2.xyz * q.y;
    let d = y - p;
    let nd = dot(n, d);
    if (abs(nd) < 1e-6 * length(n) * length(d)) {
        return zx;
    }
    let t = dot(n, x - p) / nd;
    if (t <= 0.0) {
        return zx;
    }
    return dot(s, p + d * t);
}

// Percentage-closer soft shadow of opaque polygons at point x (normal n; zero for a medium
// sample) from the area light (soft.wgsl), `samples` per axis (`search_samples` for the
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
    let a = frame.soft_shape.xy;
    let b = frame.soft_shape.zw;
    let zref = soft_zref();
    // The search covers blockers from the nearest mesh on, but none nearer the light plane
    // than a quarter of x's distance from it: meshes reach behind the light plane when the
    // slices are tilted against the light (half-angle slicing), and their depth there made
    // the search so wide that its samples missed the blockers and lit x fully (a sphere's
    // shadow on the floor vanished). Blockers nearer than that, whose penumbra would exceed 3
    // times the light's size, are found only within that reach.
    let sp = frame.soft_extra.x;
    let near = max(frame.depth_range.x, sp + 0.25 * (zx - sp));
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
            let uv = (q - frame.depth_rect.xy) * frame.depth_rect.zw;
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
            let delta = dot(y, frame.soft_depth.xy);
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
    let sample = offset + frame.soft_depth.zw * delta;
    let lambda = clamp((z_b - delta) / max(z_x - delta, 1e-6), 0.0, 1.0);
    let crossing = (1.0 - lambda) * sample + lambda * (q_r - ep) * (z_x / zref);
    return ep + crossing * (zref / max(z_b, 1e-6));
}

// The share of light-plane point q's 2x2 texels of occluder layer `layer` that a ray toward x
// passes (their depth at or beyond x's receiver depth); 1 outside the map.
fn layer_open(layer: texture_2d<f32>, x: vec3f, n: vec3f, q: vec2f, bias: f32) -> f32 {
    let uv = (q - frame.depth_rect.xy) * frame.depth_rect.zw;
    if (any(uv < vec2f(0.0)) || any(uv > vec2f(1.0))) {
        return 1.0;
    }
    let zs = receiver_depth(x, n, q) - bias;
    let fp = footprint(vec2i(textureDimensions(layer)), uv);
    let open = select(vec4f(0.0), vec4f(1.0), vec4f(zs) <= depth_footprint(layer, fp));
    return dot(bilinear_weights(fp), open);
}

// First-hit s.x of a footprint's four texels, in bilinear4's order.
fn depth_footprint(depth: texture_2d<f32>, fp: Footprint) -> vec4f {
    return vec4f(
        textureLoad(depth, fp.i0, 0).r,
        textureLoad(depth, vec2i(fp.i1.x, fp.i0.y), 0).r,
        textureLoad(depth, vec2i(fp.i0.x, fp.i1.y), 0).r,
        textureLoad(depth, fp.i1, 0).r,
    );
}

// The bilinear weights of a footprint's four texels, in bilinear4's order.
fn bilinear_weights(fp: Footprint) -> vec4f {
    let w = fp.w;
    return vec4f((1.0 - w.x) * (1.0 - w.y), w.x * (1.0 - w.y), (1.0 - w.x) * w.y, w.x * w.y);
}

// Lambertian surface radiance toward the eye: albedo / pi * cos * E * T + albedo * ambient,
// two-sided (the normal is turned to face the viewer, as the reference does).
fn shade_surface(x: vec3f, n_in: vec3f, albedo: vec3f, view_dir: vec3f, transmittance: vec3f) -> vec3f {
    var n = normalize(n_in);
    if (dot(n, view_dir) > 0.0) {
        n = -n;
    }
    let light = light_at(x);
    let c = max(dot(n, -light.dir), 0.0);
    return albedo * (light.irradiance * transmittance * (c / PI) + frame.ambient.rgb);
}

// Eye-ray parameter of world point x on the ray through its pixel.
// The depth of s.x in the windows of the eye and light passes (crates/compositor/src/eye.rs,
// light.rs): (0, 1) over the slice loop's surface range (frame.surface_range.xy), monotonic,
// so a depth test of a slice's end against it compares s.x.
fn window_depth(z: f32) -> f32 {
    let r = frame.surface_range;
    return 0.001 + 0.998 * clamp((z - r.x) / max(r.y - r.x, 1e-30), 0.0, 1.0);
}

// A window's test draw (kit::WindowTest::Test): the full-screen triangle at the depth of this
// slice's interval end, so the depth test passes where the window holds s.x <= slice.hi.
// Its fragment shaders must not discard, so that lavapipe tests depth before it shades.
@vertex
fn vs_window(@builtin(vertex_index) vi: u32) -> FullscreenOut {
    let p = fullscreen_position(vi);
    return FullscreenOut(vec4f(p.xy, window_depth(slice.hi), 1.0));
}

fn eye_t(ray: Ray, x: vec3f) -> f32 {
    return dot(x - ray.origin, ray.dir);
}

// Fraction of the light ray through light-buffer coordinate uv whose first opaque hit lies
// in (lo, hi]: 2x2 bilinear coverage of the light-depth map.
fn occluded_between(depth: texture_2d<f32>, uv: vec2f, lo: f32, hi: f32) -> f32 {
    if (frame.depth_params.w < 0.5) {
        return 0.0;
    }
    let d = depth_uv_of_light_uv(uv);
    if (any(d < vec2f(0.0)) || any(d > vec2f(1.0))) {
        return 0.0;
    }
    let fp = footprint(vec2i(textureDimensions(depth)), d);
    let h = depth_footprint(depth, fp);
    let inside = select(vec4f(0.0), vec4f(1.0), (h > vec4f(lo)) & (h <= vec4f(hi)));
    return dot(bilinear_weights(fp), inside);
}

// A mesh triangle corner for the slice passes: clip position and what the fragment needs.
struct PolygonOut {
    @builtin(position) clip: vec4f,
    @location(0) world: vec3f,
    @location(1) normal: vec3f,
    @location(2) @interpolate(flat) material: u32,
}
