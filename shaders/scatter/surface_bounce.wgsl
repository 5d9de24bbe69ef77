// SurfaceBounce (crates/scatter): the exitance of each light ray's first opaque hit, and its
// summed-area table, from which the back window reads the bounce averaged over any box.
//
// fs_exitance: per texel of the table, which spans the light-depth map's rectangle (every
// mesh, also beyond the medium, so that the lit floor around a medium's shadow is in it), the
// first hit's albedo times its cosine to the light (the prepass's light-albedo map) times the
// direct light reaching it: the light's unoccluded irradiance at the hit times the seeded
// light buffer's transmittance (1 outside the light buffer) through the medium, marched
// along the light ray from the first slab to the hit.
// fs_rows and fs_cols then sum it along x and along y: texel (x, y) of the table holds the
// sum over [0, x] x [0, y].
#include "kit/frame.wgsl"
#include "kit/fullscreen.wgsl"
#include "kit/surface.wgsl"

struct Bounce {
    params: vec4f, // x = medium samples per ray of the exitance march
}

@group(2) @binding(0) var light_in: texture_2d<f32>;
@group(2) @binding(1) var light_depth: texture_2d<f32>;
@group(2) @binding(2) var light_albedo: texture_2d<f32>;
// What fs_rows and fs_cols sum (the exitance, then its row sums).
@group(2) @binding(3) var source: texture_2d<f32>;
@group(2) @binding(4) var<storage, read> bounce: Bounce;

@fragment
fn fs_exitance(@builtin(position) pos: vec4f) -> @location(0) vec4f {
    let d = pos.xy / vec2f(textureDimensions(source));
    // The light-buffer coordinate of the same light ray.
    let q = polygons.depth_rect.xy + d / polygons.depth_rect.zw;
    let uv = (q - frame.light_rect.xy) * frame.light_rect.zw;
    let texel = depth_texel(light_depth, d);
    let hit = textureLoad(light_depth, texel, 0).x;
    if (hit >= 1e37) {
        return vec4f(0.0);
    }
    let reflectance = textureLoad(light_albedo, texel, 0).rgb;
    let lb = light_buffer_lookup4(light_in, uv);
    let cos_l = max(abs(dot(light_ray_dir(uv), frame.axis.xyz)), 1e-3);
    let z0 = frame.slices.x - 0.5 * frame.axis.w;
    let z1 = min(hit, z0 + frame.slices.y * frame.axis.w);
    var depth = 0.0;
    if (z1 > z0) {
        let n = max(u32(bounce.params.x), 1u);
        let dz = (z1 - z0) / f32(n);
        for (var i = 0u; i < n; i++) {
            depth += sample_medium(light_ray_at(uv, z0 + (f32(i) + 0.5) * dz)).x;
        }
        depth *= dz / cos_l;
    }
    // In units of the light's irradiance there (its falloff, a spot's cone): the table's box
    // means mix rays the light reaches unequally.
    let e = light_at(light_ray_at(uv, hit)).irradiance;
    return vec4f(reflectance * e * lb.rgb * lb.a * exp(-depth), 1.0);
}

@fragment
fn fs_rows(@builtin(position) pos: vec4f) -> @location(0) vec4f {
    let p = vec2i(pos.xy);
    var sum = vec4f(0.0);
    for (var x = 0; x <= p.x; x++) {
        sum += textureLoad(source, vec2i(x, p.y), 0);
    }
    return sum;
}

@fragment
fn fs_cols(@builtin(position) pos: vec4f) -> @location(0) vec4f {
    let p = vec2i(pos.xy);
    var sum = vec4f(0.0);
    for (var y = 0; y <= p.y; y++) {
        sum += textureLoad(source, vec2i(p.x, y), 0);
    }
    return sum;
}
