// Polygon helpers every pass that draws or shades meshes shares: eye and light projections
// of world points, the shadow-map visibility test, and Lambertian surface shading (the
// reference renderer's surface model). The soft-shadow feature's module
// (`feature/soft_shadows.wgsl`) supplies soft_on and soft_visibility.
#include "kit/frame.wgsl"
#include "feature/soft_shadows.wgsl"

// Clip position of world point x for the eye (the inverse of eye_ray): depth 0 at the
// prepass near plane, 1 at its far plane.
fn eye_clip(x: vec3f) -> vec4f {
    let d = x - frame.cam_pos.xyz;
    let r = frame.cam_right.xyz;
    let u = frame.cam_up.xyz;
    let z = dot(d, frame.cam_fwd.xyz);
    let near = polygons.surface_range.z;
    let far = polygons.surface_range.w;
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
// prepass stored per light ray. Under an area light with the soft-shadow feature
// (soft_shadow/feature_soft_shadows.wgsl) its soft shadow instead, which also reads the exit
// map `exits` (kept with a SoftShadows node; any texture otherwise).
fn shadow_visibility(depth: texture_2d<f32>, exits: texture_2d<f32>, x: vec3f, n: vec3f) -> f32 {
    if (polygons.depth_params.w < 0.5) {
        return 1.0;
    }
    let texel = polygons.depth_params.x * light_spread(x);
    var xo = x;
    if (dot(n, n) > 0.0) {
        let l = light_at(x).dir;
        var nl = normalize(n);
        if (dot(nl, l) > 0.0) {
            nl = -nl;
        }
        xo = x + nl * (texel * polygons.depth_params.z);
    }
    if (!is_directional() && dot(frame.axis.xyz, xo - frame.light_pos.xyz) <= 0.0) {
        return 1.0;
    }
    let uv = depth_uv(xo);
    if (any(uv < vec2f(0.0)) || any(uv > vec2f(1.0))) {
        return 1.0;
    }
    if (soft_on()) {
        let samples = soft_samples();
        return soft_visibility(depth, exits, xo, n, texel * polygons.depth_params.y, samples.x, samples.y, vec2f(0.5));
    }
    let zs = dot(frame.axis.xyz, xo) - texel * polygons.depth_params.y;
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

// The share of light-plane point q's 2x2 texels of occluder layer `layer` that a ray toward x
// passes (their depth at or beyond x's receiver depth); 1 outside the map.
fn layer_open(layer: texture_2d<f32>, x: vec3f, n: vec3f, q: vec2f, bias: f32) -> f32 {
    let uv = (q - polygons.depth_rect.xy) * polygons.depth_rect.zw;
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
// light.rs): (0, 1) over the slice loop's surface range (polygons.surface_range.xy), monotonic,
// so a depth test of a slice's end against it compares s.x.
fn window_depth(z: f32) -> f32 {
    let r = polygons.surface_range;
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
// The texel of a light-space map (the light-depth map's size) nearest light-depth
// coordinate d, clamped to the map.
fn depth_texel(depth: texture_2d<f32>, d: vec2f) -> vec2i {
    let size = vec2i(textureDimensions(depth));
    return clamp(vec2i(d * vec2f(size)), vec2i(0), size - vec2i(1));
}

fn occluded_between(depth: texture_2d<f32>, uv: vec2f, lo: f32, hi: f32) -> f32 {
    if (polygons.depth_params.w < 0.5) {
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
