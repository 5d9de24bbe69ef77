// Per slice, mixed scenes: composite the slab's in-scattered light and the polygon fragments
// of this slice's interval (lo, hi] into the eye buffer (paper section 4.1, region 2).
// fs_medium: the medium sample on this slice's plane, only in front of the pixel's opaque
// surface (the z-test); fs_surface: that surface if its s.x falls in the interval, with
// opacity 1 (the surface window's depth and stencil tests pick those pixels).
// vs_polygon/fs_polygon: semi-transparent triangles clipped to the interval, in front of
// the opaque surface, with alpha = opacity.
// Light at a point: medium and semi-transparent transmittance from the light buffer (rgb);
// opaque polygons from the light buffer's polygon channel (a) for medium samples and from
// the shadow z-buffer for surfaces.
#include "kit/frame.wgsl"
#include "kit/fullscreen.wgsl"
#include "kit/surface.wgsl"

@group(2) @binding(0) var light_in: texture_2d<f32>;
@group(2) @binding(1) var gbuffer_position: texture_2d<f32>;
@group(2) @binding(2) var gbuffer_normal: texture_2d<f32>;
@group(2) @binding(3) var gbuffer_albedo: texture_2d<f32>;
@group(2) @binding(4) var light_depth: texture_2d<f32>;
// The scattering model's scattered light (read only when frame.scatter.x is 1).
@group(2) @binding(5) var scatter_in: texture_2d<f32>;
// Its back channel (read only when frame.scatter.w is 1).
@group(2) @binding(6) var back_in: texture_2d<f32>;
// The soft-shadow blocker channel (read only with the soft-shadow feature, feature/soft_shadows.wgsl).
@group(2) @binding(7) var soft_in: texture_2d<f32>;
// Soft shadows: the exit map (the light-depth map in its place otherwise).
@group(2) @binding(8) var light_exit: texture_2d<f32>;

// The slab is drawn in two parts that blend to the same result as one: fs_medium over the
// slice's polygon in the medium (vs_eye_slab), the medium sample in front of the pixel's
// opaque surface; fs_surface over the slice's rectangle, the surface where its s.x falls in
// the interval, with opacity 1 (after fs_medium front to back, before it back to front).
@fragment
fn fs_medium(@builtin(position) pos: vec4f) -> @location(0) vec4f {
    let ray = eye_ray(pos.xy);
    let g = textureLoad(gbuffer_position, vec2i(pos.xy), 0);
    var t_surface = 3.0e38;
    if (g.w > 0.5) {
        t_surface = eye_t(ray, g.xyz);
    }
    let s = frame.axis.xyz;
    let ds = dot(s, ray.dir);
    if (abs(ds) <= 1e-6) {
        discard;
    }
    // The slab [z - D/2, z + D/2] along the ray, and the fraction f of it in front of the
    // surface: a surface inside the slab lets only that part composite in front of it (it
    // composites at this slice), so the medium in front of it grows smoothly as the surface
    // moves through the slab instead of a whole slab at once as it crosses the plane.
    let o = dot(s, ray.origin);
    // Where the ray enters the slab (its eye-near face), and f over the slab's D / |ds|.
    let t_near = (slice.z - sign(ds) * 0.5 * frame.axis.w - o) / ds;
    let f = clamp((t_surface - t_near) * abs(ds) / frame.axis.w, 0.0, 1.0);
    if (f <= 0.0) {
        discard;
    }
    // That part, which the eye enters at the light-near face front to back (at the far face
    // back to front): its centre along s and its thickness.
    let centre = slice.z - sign(ds) * 0.5 * frame.axis.w * (1.0 - f);
    let len = frame.axis.w * f;
    let t = (slab_point_s(centre, len, pos.xy) - o) / ds;
    if (t <= 0.0) {
        discard;
    }
    let x = ray.origin + ray.dir * t;
    let m = eye_slab_medium(ray, ds, centre, len, pos.xy);
    if (m.x <= 0.0) {
        discard;
    }
    let alpha = 1.0 - exp(-m.x * frame.axis.w * f / abs(ds));
    let light = light_at(x);
    let uv = light_uv(x);
    let lb = light_buffer_lookup4(light_in, uv);
    // Scattered light is not masked by the polygon channel: opaque polygons stop it where
    // they stand (ScatterPropagate), and it spreads behind them.
    let scattered = scattered_lookup(scatter_in, uv);
    let direct = lb.rgb * lb.a;
    let back = back_lookup(back_in, uv);
    let phased = light_phase_sum(direct, scattered, back, dot(light.dir, -ray.dir));
    let lit = slab_lit_part(alpha, m.x, ds, abs(dot(light.dir, s)), f);
    var colour = m.yzw * (lit * light.irradiance * phased + alpha * frame.ambient.rgb);
    if (GRADIENT && medium.count.y != 0u) {
        let reaching = light.irradiance * (direct + scattered);
        colour += lit * gradient_term(x, m.x, -light.dir, -ray.dir) * reaching;
    }
    return vec4f(colour, alpha);
}

// At the frame's first slice: each pixel's opaque surface s.x, where the loop composites it.
@fragment
fn fs_window_depth(@builtin(position) pos: vec4f) -> @builtin(frag_depth) f32 {
    let g = textureLoad(gbuffer_position, vec2i(pos.xy), 0);
    let zs = dot(frame.axis.xyz, g.xyz);
    let r = polygons.surface_range;
    if (g.w > 0.5 && zs > r.x && zs <= r.y) {
        return window_depth(zs);
    }
    return 1.0;
}

// The light's attenuation between this slab's light-near face and a surface at x (s.x = zs)
// inside it, through the slab's medium sampled halfway along that stretch of the light ray
// (at the centres of slab_samples() strata of it).
fn surface_in_slab(x: vec3f, zs: f32) -> f32 {
    if (!IN_SLAB) {
        return 1.0;
    }
    let depth = zs - (slice.z - 0.5 * frame.axis.w);
    if (depth <= 0.0) {
        return 1.0;
    }
    let l = light_at(x).dir;
    let cos_l = max(abs(dot(l, frame.axis.xyz)), 1e-3);
    let path = depth / cos_l;
    let k = slab_samples();
    var sigma = 0.0;
    for (var i = 0u; i < k; i++) {
        sigma += sample_medium(x - l * ((f32(i) + 0.5) / f32(k) * path)).x;
    }
    return exp(-sigma / f32(k) * path);
}

// Drawn with vs_window: the window's tests (this slice's hi >= the surface's s.x, stencil not
// yet set) pass only pixels whose surface composites at this slice.
@fragment
fn fs_surface(@builtin(position) pos: vec4f) -> @location(0) vec4f {
    let texel = vec2i(pos.xy);
    let g = textureLoad(gbuffer_position, texel, 0);
    let zs = dot(frame.axis.xyz, g.xyz);
    let ray = eye_ray(pos.xy);
    let n = textureLoad(gbuffer_normal, texel, 0).xyz;
    let albedo = textureLoad(gbuffer_albedo, texel, 0).rgb;
    let uv = light_uv(g.xyz);
    let lb = soft_light_lookup(light_in, soft_in, uv, zs);
    let arriving = (lb.rgb + scattered_lookup(scatter_in, uv)) * surface_in_slab(g.xyz, zs);
    let tr = arriving * shadow_visibility(light_depth, light_exit, g.xyz, n);
    return vec4f(shade_surface(g.xyz, n, albedo, ray.dir, tr), 1.0);
}

@vertex
fn vs_polygon(@builtin(vertex_index) vi: u32) -> PolygonOut {
    let v = mesh_vertices[vi];
    let x = v.position.xyz;
    return PolygonOut(eye_clip(x), x, v.normal.xyz, u32(v.position.w));
}

@fragment
fn fs_polygon(in: PolygonOut) -> @location(0) vec4f {
    let zs = dot(frame.axis.xyz, in.world);
    if (!(zs > slice.lo && zs <= slice.hi)) {
        discard;
    }
    let ray = eye_ray(in.clip.xy);
    let g = textureLoad(gbuffer_position, vec2i(in.clip.xy), 0);
    if (g.w > 0.5 && eye_t(ray, g.xyz) < eye_t(ray, in.world)) {
        discard;
    }
    let m = mesh_materials[in.material];
    let uv = light_uv(in.world);
    let lb = soft_light_lookup(light_in, soft_in, uv, zs);
    let arriving = (lb.rgb + scattered_lookup(scatter_in, uv)) * surface_in_slab(in.world, zs);
    let tr = arriving * shadow_visibility(light_depth, light_exit, in.world, in.normal);
    let c = shade_surface(in.world, in.normal, m.rgb, ray.dir, tr);
    return vec4f(c * m.a, m.a);
}
