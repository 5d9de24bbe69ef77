// Frame constants shared by every lightprop pass. Keep in sync with
// crates/kit/src/gpu.rs (FrameUniforms, MediumUniforms, SliceUniforms).

struct Frame {
    cam_pos: vec4f,      // w = 1 orthographic
    cam_right: vec4f,    // scaled by half width; w = medium samples per slab (slab_samples)
    cam_up: vec4f,       // scaled by half height
    cam_fwd: vec4f,      // w = 1 with jittered slab offsets (slab_offset)
    axis: vec4f,         // slice axis s, w = slab spacing D
    slices: vec4f,       // z0, count, order (+1 front to back), light plane z_ref
    light_pos: vec4f,    // w = kind: 0 directional, 1 point, 2 spot, 3 area (as centre)
    light_dir: vec4f,    // w = 1 for inverse-square falloff
    light_color: vec4f,  // w = emitting area of an area light
    spot: vec4f,         // cos outer, cos inner, tan outer, has texture
    spot_right: vec4f,
    spot_up: vec4f,
    light_e1: vec4f,
    light_e2: vec4f,
    light_rect: vec4f,   // uv_min.xy, 1 / extent.xy
    light_size: vec4f,   // w, h, 1/w, 1/h
    image: vec4f,        // w, h, 1/w, 1/h
    background: vec4f,
    ambient: vec4f,      // w = Henyey-Greenstein g
}

struct VolumeParams {
    box_min: vec4f,      // w = density scale
    box_max: vec4f,
    table: vec4f,        // tf_table row: density at entry 0, 1 / density span (0: one value), extinction of r = 1
    shading: vec4f,      // gradient shading: diffuse, specular, shininess, gain (0: off)
    grid: vec4u,         // voxels per axis; w = 1 when stored in bricks (0: one dense texture)
    brick: vec4u,        // voxels a brick has per axis; w = the first of its entries in brick_table
    bricks: vec4u,       // bricks per axis
    atlas: vec4u,        // atlas slots per axis
}

struct MediumParams {
    count: vec4u,        // x = volumes, y = volumes with gradient shading
    volumes: array<VolumeParams, 4>,
    // Bricked volumes' tables (crates/kit/src/bricks.rs), one entry per brick, x fastest:
    // its atlas slot (x | y << 16, z), or (0xffffffff, the bits of the value every voxel of
    // the brick holds).
    brick_table: array<vec2u>,
}

struct Slice {
    z: f32,
    index: u32,
    lo: f32,             // polygon fragments with lo < s.x <= hi composite at this slice
    hi: f32,
    next: f32,           // s.x of the next running slice's plane
    corners: u32,        // of polygon in use (0 to 6)
    pad1: f32,
    pad2: f32,
    polygon: array<vec4f, 6>, // the plane inside the medium's non-empty bounds, corners in order
}

struct MeshVertex {
    position: vec4f,     // w = material index
    normal: vec4f,
}

// Frame, medium and slice constants are read-only storage buffers, not uniform buffers: Mesa
// 22.3's lavapipe specialises a shader on the values of uniforms that decide branches (such as
// medium.count.y below) and compiles that variant afresh at every draw that rebinds them,
// never freeing it: about 1-2 MB per eye-composite draw. It never specialises storage loads.
@group(0) @binding(0) var<storage, read> frame: Frame;
@group(0) @binding(1) var<storage, read> medium: MediumParams;
@group(0) @binding(2) var linear_clamp: sampler;
@group(0) @binding(3) var volume0: texture_3d<f32>;
@group(0) @binding(4) var volume1: texture_3d<f32>;
@group(0) @binding(5) var volume2: texture_3d<f32>;
@group(0) @binding(6) var volume3: texture_3d<f32>;
@group(0) @binding(7) var spot_texture: texture_2d<f32>;
@group(0) @binding(8) var<storage, read> mesh_vertices: array<MeshVertex>;
@group(0) @binding(9) var<storage, read> mesh_materials: array<vec4f>; // albedo rgb, opacity
// The volumes' transfer functions, one row each (crates/kit/src/gpu.rs, tf_table):
// r = extinction / the row's largest, gba = albedo, over the row's density span.
@group(0) @binding(10) var tf_table: texture_2d<f32>;
@group(1) @binding(0) var<storage, read> slice: Slice;

const PI: f32 = 3.14159265358979;

// What the scene holds, fixed for a renderer's life and given to every pipeline by the pass
// kit (crates/kit/src/pass.rs, the renderer's pipeline constants), so the code for what a
// scene lacks is compiled out: lavapipe runs both sides of a branch and every case of a switch
// on a value it cannot prove uniform, so each volume slot's texture was sampled and each
// light's spot texture read at every fragment. The defaults (everything on) are correct for
// any scene. VOLUMES: volumes in the medium (at most 4); GRADIENT: any volume has gradient
// shading; SPOT_TEXTURE: any light projects a texture.
// LIGHT_KIND: the kind (frame.light_pos.w) that every light of the scene has, -1 when they
// differ; ORTHOGRAPHIC: 1 or 0 for the camera, -1 to read frame.cam_pos.w.
override VOLUMES: u32 = 4u;
override GRADIENT: bool = true;
override SPOT_TEXTURE: bool = true;
override LIGHT_KIND: i32 = -1;
override ORTHOGRAPHIC: i32 = -1;
// BRICKED: any volume is stored in bricks (a sparse atlas and its table, sample_bricked).
override BRICKED: bool = true;

// The key light's kind: 0 directional, 1 point, 2 spot, 3 area (as its centre).
fn light_kind() -> f32 {
    if (LIGHT_KIND >= 0) {
        return f32(LIGHT_KIND);
    }
    return frame.light_pos.w;
}

fn is_orthographic() -> bool {
    if (ORTHOGRAPHIC >= 0) {
        return ORTHOGRAPHIC == 1;
    }
    return frame.cam_pos.w > 0.5;
}

struct Ray {
    origin: vec3f,
    dir: vec3f,
}

// The eye ray through a framebuffer position (pixels, y down); same formula as
// lightprop_scene::Camera::ray_pixel.
fn eye_ray(frag: vec2f) -> Ray {
    let ndc = vec2f(frag.x * frame.image.z * 2.0 - 1.0, 1.0 - frag.y * frame.image.w * 2.0);
    let offset = frame.cam_right.xyz * ndc.x + frame.cam_up.xyz * ndc.y;
    if (is_orthographic()) {
        return Ray(frame.cam_pos.xyz + offset, frame.cam_fwd.xyz);
    }
    return Ray(frame.cam_pos.xyz, normalize(frame.cam_fwd.xyz + offset));
}

// Light-plane point (on z_ref) of the light buffer coordinate uv in [0,1]^2.
fn light_plane_point(uv: vec2f) -> vec3f {
    let q = frame.light_rect.xy + uv / frame.light_rect.zw;
    return frame.axis.xyz * frame.slices.w + frame.light_e1.xyz * q.x + frame.light_e2.xyz * q.y;
}

fn is_directional() -> bool {
    return light_kind() < 0.5;
}

// Propagation direction of the light ray through light-buffer coordinate uv.
fn light_ray_dir(uv: vec2f) -> vec3f {
    if (is_directional()) {
        return frame.light_dir.xyz;
    }
    return normalize(light_plane_point(uv) - frame.light_pos.xyz);
}

// Where the light ray of texel uv crosses the plane s.x = z.
fn light_ray_at(uv: vec2f, z: f32) -> vec3f {
    let y = light_plane_point(uv);
    let s = frame.axis.xyz;
    if (is_directional()) {
        let l = frame.light_dir.xyz;
        return y + l * ((z - frame.slices.w) / dot(s, l));
    }
    let p = frame.light_pos.xyz;
    return p + (y - p) * ((z - dot(s, p)) / (frame.slices.w - dot(s, p)));
}

// Light-plane coordinates (e1, e2) of the light ray through world point x.
fn light_plane_coords(x: vec3f) -> vec2f {
    let s = frame.axis.xyz;
    var y: vec3f;
    if (is_directional()) {
        let l = frame.light_dir.xyz;
        y = x - l * ((dot(s, x) - frame.slices.w) / dot(s, l));
    } else {
        let p = frame.light_pos.xyz;
        y = p + (x - p) * ((frame.slices.w - dot(s, p)) / dot(s, x - p));
    }
    return vec2f(dot(frame.light_e1.xyz, y), dot(frame.light_e2.xyz, y));
}

// Light-buffer coordinate of world point x (inverse of light_ray_at).
fn light_uv(x: vec3f) -> vec2f {
    return (light_plane_coords(x) - frame.light_rect.xy) * frame.light_rect.zw;
}

// Light-depth map coordinate of world point x.
fn depth_uv(x: vec3f) -> vec2f {
    return (light_plane_coords(x) - polygons.depth_rect.xy) * polygons.depth_rect.zw;
}

// Light-depth map coordinate of light-buffer coordinate uv (same light ray).
fn depth_uv_of_light_uv(uv: vec2f) -> vec2f {
    let q = frame.light_rect.xy + uv / frame.light_rect.zw;
    return (q - polygons.depth_rect.xy) * polygons.depth_rect.zw;
}

// Distance factor of x from a point light along the slice axis relative to the light plane
// (1 for directional lights): light texels grow with it.
fn light_spread(x: vec3f) -> f32 {
    if (is_directional()) {
        return 1.0;
    }
    let s = frame.axis.xyz;
    let p = frame.light_pos.xyz;
    return max(dot(s, x - p), 1e-6) / max(frame.slices.w - dot(s, p), 1e-6);
}

// The same for the plane at s.x = z.
fn light_spread_at(z: f32) -> f32 {
    if (is_directional()) {
        return 1.0;
    }
    let sp = dot(frame.axis.xyz, frame.light_pos.xyz);
    return max(z - sp, 1e-6) / max(frame.slices.w - sp, 1e-6);
}

// Unoccluded irradiance of the key light at x, and its propagation direction there.
struct LightAt {
    irradiance: vec3f,
    dir: vec3f,
}

fn light_at(x: vec3f) -> LightAt {
    let kind = light_kind();
    if (kind < 0.5) {
        return LightAt(frame.light_color.rgb, frame.light_dir.xyz);
    }
    let d = x - frame.light_pos.xyz;
    let r2 = max(dot(d, d), 1e-12);
    let w = d * inverseSqrt(r2);
    var scale = 1.0;
    if (frame.light_dir.w > 0.5) {
        scale = 1.0 / r2;
    }
    var e = frame.light_color.rgb * scale;
    if (kind > 1.5 && kind < 2.5) {
        let axis = frame.light_dir.xyz;
        let c = dot(axis, w);
        let co = frame.spot.x;
        let ci = frame.spot.y;
        var cone = 0.0;
        if (c >= ci || ci - co < 1e-6) {
            cone = 1.0;
        } else if (c > co) {
            let t = (c - co) / (ci - co);
            cone = t * t * (3.0 - 2.0 * t);
        }
        if (c <= co) {
            cone = 0.0;
        }
        e = e * cone;
        if (SPOT_TEXTURE && frame.spot.w > 0.5 && cone > 0.0) {
            let z = max(c, 1e-6);
            let uv = vec2f(0.5 + 0.5 * dot(frame.spot_right.xyz, w) / z / frame.spot.z,
                           0.5 - 0.5 * dot(frame.spot_up.xyz, w) / z / frame.spot.z);
            e = e * textureSampleLevel(spot_texture, linear_clamp, uv, 0.0).rgb;
        }
    } else if (kind > 2.5) {
        // An area light as its centre, times r^2 / (r^2 + A / pi): the exact on-axis factor
        // of a disk of the same area (light_color.w), so a large light near the point does
        // not give the point light's 1 / r^2.
        e = e * max(dot(frame.light_dir.xyz, w), 0.0) * r2 / (r2 + frame.light_color.w / PI);
    }
    return LightAt(e, w);
}

// Henyey-Greenstein phase function; cos_theta between propagation directions.
fn phase_hg(g: f32, cos_theta: f32) -> f32 {
    let g2 = g * g;
    let denom = max(1.0 + g2 - 2.0 * g * cos_theta, 1e-6);
    return (1.0 - g2) / (4.0 * PI * denom * sqrt(denom));
}

// In-slab light attenuation (EyeComposite's `in_slab`; off: the paper's point sample). A slab
// holds its sample's medium over its thickness D along the slice axis, from its plane (where
// the light buffer's transmittance holds) away from the light. Lit in-scattering of the slab
// per unit albedo and incident light is then the integral over its eye path of
// sigma T_eye T_light, exactly: with a = sigma D / |d.s| (its optical depth along the eye ray)
// and b = sigma D / |l.s| (along the light), a (1 - e^-(a+b)) / (a+b) where the eye enters at
// the plane (front to back) and a (e^-b - e^-a) / (a-b) where it enters at the far side (back
// to front). The point sample's 1 - e^-a lights the whole slab with the plane's light, which
// is too bright by up to a half slab of light attenuation (about 25% at a = b = 0.5).
// Where the medium varies along the slice axis only (laterally constant over the slab), both
// forms stay exact for any profile with a and b taken from the slab's whole optical depth:
// eye and light then cross the same medium up to each depth. What is left is the sample's
// estimate of that depth (sigma_t at the slab's centre times D).
override IN_SLAB: bool = false;

// (1 - e^-x) / x, also near 0.
fn one_minus_exp_over(x: f32) -> f32 {
    if (abs(x) < 1e-3) {
        return 1.0 - x * (0.5 - x / 6.0);
    }
    return (1.0 - exp(-x)) / x;
}

// The weight of the slab's lit in-scattering in place of its opacity 1 - e^-a (the comment on
// IN_SLAB); `cos_l` is |l.s| at the sample.
fn slab_lit(alpha: f32, sigma_t: f32, ds: f32, cos_l: f32) -> f32 {
    return slab_lit_part(alpha, sigma_t, ds, cos_l, 1.0);
}

// slab_lit for the part of the slab the eye meets first, a fraction f of its thickness (the
// part in front of an opaque surface inside the slab; `alpha` is that part's opacity
// 1 - e^-(a f)). Front to back the eye enters at the light-near face, so the part spans light
// depths 0 to b f: a f (1 - e^-(a+b) f) / ((a+b) f). Back to front it enters at the far face,
// so the part spans b (1 - f) to b: e^-b a f (1 - e^-(a-b) f) / ((a-b) f). f = 1 is the
// whole slab.
fn slab_lit_part(alpha: f32, sigma_t: f32, ds: f32, cos_l: f32, f: f32) -> f32 {
    if (!IN_SLAB) {
        return alpha;
    }
    let a = sigma_t * frame.axis.w / max(abs(ds), 1e-6);
    let b = sigma_t * frame.axis.w / max(cos_l, 1e-3);
    if (frame.slices.z > 0.0) {
        return a * f * one_minus_exp_over((a + b) * f);
    }
    return a * f * exp(-b) * one_minus_exp_over((a - b) * f);
}

// Volume i's texture (its grid, or its brick atlas) at texture coordinate uvw, filtered.
fn texture_value(i: u32, uvw: vec3f) -> f32 {
    switch i {
        case 0u: { return textureSampleLevel(volume0, linear_clamp, uvw, 0.0).r; }
        case 1u: { return textureSampleLevel(volume1, linear_clamp, uvw, 0.0).r; }
        case 2u: { return textureSampleLevel(volume2, linear_clamp, uvw, 0.0).r; }
        default: { return textureSampleLevel(volume3, linear_clamp, uvw, 0.0).r; }
    }
}

// Volume i's value at texture coordinate uvw of its grid, trilinear with clamped edges.
fn sample_volume(i: u32, uvw: vec3f) -> f32 {
    if (BRICKED && medium.volumes[i].grid.w != 0u) {
        return sample_bricked(i, uvw);
    }
    return texture_value(i, uvw);
}

// A bricked grid's sample, as lightprop_slicing::bricks::sample: the voxel-space position
// (clamped as the dense texture's sampler clamps), its brick's table entry, then the filter
// inside the brick's atlas slot, whose upper apron holds the next brick's first voxels.
fn sample_bricked(i: u32, uvw: vec3f) -> f32 {
    let v = medium.volumes[i];
    let dims = vec3f(v.grid.xyz);
    let size = vec3f(v.brick.xyz);
    let q = clamp(uvw * dims - 0.5, vec3f(0.0), dims - 1.0);
    let cell = min(vec3u(q / size), v.bricks.xyz - 1u);
    let entry = medium.brick_table[v.brick.w + cell.x + v.bricks.x * (cell.y + v.bricks.y * cell.z)];
    if (entry.x == 0xffffffffu) {
        return bitcast<f32>(entry.y);
    }
    let slot = vec3f(vec3u(entry.x & 0xffffu, entry.x >> 16u, entry.y));
    let span = size + 1.0;
    let p = slot * span + (q - vec3f(cell) * size) + 0.5;
    return texture_value(i, p / (vec3f(v.atlas.xyz) * span));
}

// Volume v's transfer function at density rho: extinction (x, density scale applied) and
// albedo (yzw), as lightprop_scene::TransferFunction, from its row of tf_table with linear
// filtering (exact between control points; clamped at the ends like the curves).
fn classify(v: u32, rho: f32) -> vec4f {
    let t = medium.volumes[v].table;
    let width = f32(textureDimensions(tf_table).x);
    let u = clamp((rho - t.x) * t.y, 0.0, 1.0);
    let coord = vec2f((0.5 + u * (width - 1.0)) / width, (f32(v) + 0.5) / f32(textureDimensions(tf_table).y));
    let c = textureSampleLevel(tf_table, linear_clamp, coord, 0.0);
    return vec4f(c.x * t.z, c.yzw);
}

// Extinction (x) and extinction times albedo (yzw) of volume v at x; zero outside its box.
fn volume_at(v: u32, x: vec3f) -> vec4f {
    let lo = medium.volumes[v].box_min.xyz;
    let hi = medium.volumes[v].box_max.xyz;
    if (v >= medium.count.x || any(x < lo) || any(x > hi)) {
        return vec4f(0.0);
    }
    let c = classify(v, sample_volume(v, (x - lo) / (hi - lo)));
    return vec4f(c.x, c.yzw * c.x);
}

// Jittered slab offsets (SlicePlanner(jitter: true) sets frame.cam_fwd.w = 1; else 0): how far
// from the slice plane along s the fragment at `frag` samples the medium, in [-D/2, D/2):
// interleaved gradient noise of the position, the same at every slice, so a hard-edged
// medium's slab steps (wood-grain bands) turn into fine noise (docs/stability.md).
fn slab_offset(frag: vec2f) -> f32 {
    let ign = fract(52.9829189 * fract(dot(floor(frag), vec2f(0.06711056, 0.00583715))));
    return (ign - 0.5) * frame.cam_fwd.w * frame.axis.w;
}

// Samples of the medium per slab (SlicePlanner(slab_samples), frame.cam_right.w; at least 1).
fn slab_samples() -> u32 {
    return max(u32(frame.cam_right.w), 1u);
}

// The medium of a slab part as one sample, summed over its strata samples: their extinction
// and extinction-weighted albedo; slab_sum_medium gives the mean extinction (x) and the
// weighted albedo (yzw), as sample_medium gives for one.
struct SlabSum {
    sigma: f32,
    weighted: vec3f,
}

fn slab_sum_add(acc: SlabSum, m: vec4f) -> SlabSum {
    return SlabSum(acc.sigma + m.x, acc.weighted + m.yzw * m.x);
}

fn slab_sum_medium(acc: SlabSum, k: u32) -> vec4f {
    if (acc.sigma <= 0.0) {
        return vec4f(0.0);
    }
    return vec4f(acc.sigma / f32(k), acc.weighted / acc.sigma);
}

// Where along s the medium of the slab part [centre - len/2, centre + len/2] is sampled when
// it is sampled once (slab_samples() = 1): its centre moved by the jittered offset, scaled to
// the part. With k samples the offset is scaled to one stratum, sample i lies at this plus
// stratum_step(i, k, len), and this is the point the light is looked up at.
fn slab_point_s(centre: f32, len: f32, frag: vec2f) -> f32 {
    return centre + slab_offset(frag) * (len / frame.axis.w) / f32(slab_samples());
}

// From slab_point_s to the centre of stratum i of k over a part `len` thick.
fn stratum_step(i: u32, k: u32, len: f32) -> f32 {
    return ((f32(i) + 0.5) / f32(k) - 0.5) * len;
}

// The medium of the slab part [centre - len/2, centre + len/2] along s on the eye ray: one
// sample at slab_point_s, or the mean of slab_samples() stratified ones (those behind the eye
// count as empty).
fn eye_slab_medium(ray: Ray, ds: f32, centre: f32, len: f32, frag: vec2f) -> vec4f {
    let o = dot(frame.axis.xyz, ray.origin);
    let p = slab_point_s(centre, len, frag);
    let k = slab_samples();
    if (k == 1u) {
        return sample_medium(ray.origin + ray.dir * ((p - o) / ds));
    }
    var acc = SlabSum(0.0, vec3f(0.0));
    for (var i = 0u; i < k; i++) {
        let t = (p + stratum_step(i, k, len) - o) / ds;
        if (t > 0.0) {
            acc = slab_sum_add(acc, sample_medium(ray.origin + ray.dir * t));
        }
    }
    return slab_sum_medium(acc, k);
}

// The medium of this slice's slab along s on the light ray of texel uv, as eye_slab_medium.
fn light_slab_medium(uv: vec2f, frag: vec2f) -> vec4f {
    let p = slab_point_s(slice.z, frame.axis.w, frag);
    let k = slab_samples();
    if (k == 1u) {
        return sample_medium(light_ray_at(uv, p));
    }
    var acc = SlabSum(0.0, vec3f(0.0));
    for (var i = 0u; i < k; i++) {
        acc = slab_sum_add(acc, sample_medium(light_ray_at(uv, p + stratum_step(i, k, frame.axis.w))));
    }
    return slab_sum_medium(acc, k);
}

// Extinction (x) and extinction-weighted albedo (yzw) of all volumes at x, as
// lightprop_scene::Medium::sample. Unrolled over the VOLUMES slots, so each reads its own
// texture only.
fn sample_medium(x: vec3f) -> vec4f {
    var sum = vec4f(0.0);
    if (VOLUMES > 0u) {
        sum += volume_at(0u, x);
    }
    if (VOLUMES > 1u) {
        sum += volume_at(1u, x);
    }
    if (VOLUMES > 2u) {
        sum += volume_at(2u, x);
    }
    if (VOLUMES > 3u) {
        sum += volume_at(3u, x);
    }
    if (sum.x <= 0.0) {
        return vec4f(0.0);
    }
    return vec4f(sum.x, sum.yzw / sum.x);
}

// Volume i's voxels per axis.
fn volume_dims(i: u32) -> vec3f {
    return vec3f(medium.volumes[i].grid.xyz);
}

// Gradient shading of the volumes that enable it, as lightprop_scene::Shading::Gradient:
// Blinn-Phong on the normalized density gradient (central differences over one voxel, in
// world units), weighted by clamp(|grad| * voxel_len * gain, 0, 1) and by each volume's share
// of the extinction `sigma` at x. The caller multiplies by the light reaching x and the
// slab's alpha. The reference renderer does not model this term.
fn gradient_term(x: vec3f, sigma: f32, to_light: vec3f, to_eye: vec3f) -> vec3f {
    var sum = vec3f(0.0);
    if (!GRADIENT || sigma <= 0.0) {
        return sum;
    }
    let half_vector = to_light + to_eye;
    let h = half_vector / max(length(half_vector), 1e-6);
    if (VOLUMES > 0u) {
        sum += volume_gradient_term(0u, x, sigma, to_light, h);
    }
    if (VOLUMES > 1u) {
        sum += volume_gradient_term(1u, x, sigma, to_light, h);
    }
    if (VOLUMES > 2u) {
        sum += volume_gradient_term(2u, x, sigma, to_light, h);
    }
    if (VOLUMES > 3u) {
        sum += volume_gradient_term(3u, x, sigma, to_light, h);
    }
    return sum;
}

// Volume v's part of gradient_term (h: the half vector).
fn volume_gradient_term(v: u32, x: vec3f, sigma: f32, to_light: vec3f, h: vec3f) -> vec3f {
    let sh = medium.volumes[v].shading;
    let lo = medium.volumes[v].box_min.xyz;
    let hi = medium.volumes[v].box_max.xyz;
    if (v >= medium.count.x || sh.w <= 0.0 || any(x < lo) || any(x > hi)) {
        return vec3f(0.0);
    }
    let size = hi - lo;
    let uvw = (x - lo) / size;
    let step = 1.0 / volume_dims(v);
    let voxel = size * step;
    let dx = vec3f(step.x, 0.0, 0.0);
    let dy = vec3f(0.0, step.y, 0.0);
    let dz = vec3f(0.0, 0.0, step.z);
    let grad = vec3f(
        sample_volume(v, uvw + dx) - sample_volume(v, uvw - dx),
        sample_volume(v, uvw + dy) - sample_volume(v, uvw - dy),
        sample_volume(v, uvw + dz) - sample_volume(v, uvw - dz),
    ) / (2.0 * voxel);
    let magnitude = length(grad);
    if (magnitude <= 0.0) {
        return vec3f(0.0);
    }
    let weight = clamp(magnitude * (voxel.x + voxel.y + voxel.z) / 3.0 * sh.w, 0.0, 1.0);
    let n = -grad / magnitude;
    let c = classify(v, sample_volume(v, uvw));
    let share = c.x / sigma;
    let diffuse = c.yzw * (sh.x * max(dot(n, to_light), 0.0) / PI);
    let specular = sh.y * pow(max(dot(n, h), 0.0), sh.z);
    return share * weight * (diffuse + vec3f(specular));
}

// The separable blurs' kernel (scatter/scatter_propagate.wgsl, soft_shadow/soft_blur.wgsl):
// the weight at offset i (texels) for taps `stride` texels apart, of a Gaussian of standard
// deviation sigma or (box) a box of the same variance, half width sqrt(3) sigma, its end taps
// weighted by the part of their stride it covers.
fn blur_weight(i: f32, sigma: f32, stride: f32, box: bool) -> f32 {
    if (!box) {
        return exp(-0.5 * i * i / (sigma * sigma));
    }
    return clamp((sqrt(3.0) * sigma + 0.5 * stride - abs(i)) / stride, 0.0, 1.0);
}

// Its taps: every `stride`-th texel (at least 2/3 sigma and 3 sigma / most apart, so at most 5
// Gaussian taps per side and never more than `most`), `count` on each side, so the cost per
// texel stays bounded as kernels widen.
struct BlurTaps {
    stride: i32,
    count: i32,
}

fn blur_taps(sigma: f32, box: bool, most: f32) -> BlurTaps {
    let stride = max(1, i32(floor(max(sigma / 1.5, sigma * 3.0 / most))));
    let reach = select(3.0 * sigma, sqrt(3.0) * sigma + 0.5 * f32(stride), box);
    return BlurTaps(stride, i32(min(ceil(reach / f32(stride)), most)));
}

// The 2x2 texels and weights of a bilinear lookup at uv in [0,1]^2 of a size-texel image
// (texel centres at (i + 0.5) / size, clamped at the edges).
struct Footprint {
    i0: vec2i,
    i1: vec2i,
    w: vec2f,
}

fn footprint(size: vec2i, uv: vec2f) -> Footprint {
    let t = uv * vec2f(size) - 0.5;
    let f = floor(t);
    return Footprint(clamp(vec2i(f), vec2i(0), size - 1), clamp(vec2i(f) + 1, vec2i(0), size - 1), t - f);
}

// Bilinear weighting of the footprint's four values (a at i0, b at (i1.x, i0.y), c at
// (i0.x, i1.y), d at i1).
fn bilinear4(fp: Footprint, a: vec4f, b: vec4f, c: vec4f, d: vec4f) -> vec4f {
    return mix(mix(a, b, fp.w.x), mix(c, d, fp.w.x), fp.w.y);
}

// Bilinear light-buffer lookup with textureLoad, so any float format works (Rgba32Float
// is not filterable everywhere). Outside the buffer, light passes unattenuated. rgb is the
// transmittance; mixed pipelines keep the opaque-polygon channel in a.
fn light_buffer_lookup4(tex: texture_2d<f32>, uv: vec2f) -> vec4f {
    if (any(uv < vec2f(0.0)) || any(uv > vec2f(1.0))) {
        return vec4f(1.0);
    }
    return bilinear_load(tex, uv);
}

// Bilinear lookup of any float texture at uv in [0,1]^2 with textureLoad.
fn bilinear_load(tex: texture_2d<f32>, uv: vec2f) -> vec4f {
    let fp = footprint(vec2i(textureDimensions(tex)), uv);
    return bilinear4(
        fp,
        textureLoad(tex, fp.i0, 0),
        textureLoad(tex, vec2i(fp.i1.x, fp.i0.y), 0),
        textureLoad(tex, vec2i(fp.i0.x, fp.i1.y), 0),
        textureLoad(tex, fp.i1, 0),
    );
}

fn light_buffer_lookup(tex: texture_2d<f32>, uv: vec2f) -> vec3f {
    return light_buffer_lookup4(tex, uv).rgb;
}

// Bilinear rgb of a scattering channel at uv; zero outside it.
fn channel_lookup(tex: texture_2d<f32>, uv: vec2f) -> vec3f {
    if (any(uv < vec2f(0.0)) || any(uv > vec2f(1.0))) {
        return vec3f(0.0);
    }
    return bilinear_load(tex, uv).rgb;
}

struct FullscreenOut {
    @builtin(position) pos: vec4f,
}

// One triangle covering the viewport.
fn fullscreen_position(vi: u32) -> vec4f {
    let x = f32((vi << 1u) & 2u) * 2.0 - 1.0;
    let y = f32(vi & 2u) * 2.0 - 1.0;
    return vec4f(x, y, 0.0, 1.0);
}

// The features' modules: the polygon prepass's uniforms (`polygons`, crates/prepass) and
// multiple scattering's light_phase_sum, scattered_lookup and back_lookup (crates/scatter).
#include "feature/polygons.wgsl"
#include "feature/scattering.wgsl"
