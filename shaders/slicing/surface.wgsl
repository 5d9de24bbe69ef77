// Polygon helpers every pass that draws or shades meshes shares: eye and light projections
// of world points, the shadow-map visibility test, and Lambertian surface shading (the
// reference renderer's surface model). Include after slicing/frame.wgsl.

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
    if (frame.cam_pos.w > 0.5) {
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
// prepass stored per light ray.
fn shadow_visibility(depth: texture_2d<f32>, x: vec3f, n: vec3f) -> f32 {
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
    let zs = dot(frame.axis.xyz, xo) - texel * frame.depth_params.y;
    let fp = footprint(vec2i(textureDimensions(depth)), uv);
    let lit = select(vec4f(0.0), vec4f(1.0), vec4f(zs) <= depth_footprint(depth, fp));
    return dot(bilinear_weights(fp), lit);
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
