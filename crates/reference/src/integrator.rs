//! The light transport estimators: single scattering and full multiple scattering.
use crate::bvh::{Bvh, SurfaceHit};
use crate::error::ReferenceError;
use crate::lights::sample_light;
use crate::sampler::{INV_PI, Rng, sample_cosine_hemisphere, sample_henyey_greenstein};
use crate::tracking::{FreePath, TrackedMedium};
use glam::Vec3;
use lightprop_scene::{Light, Material, Medium, Scene, SpotTexture, henyey_greenstein};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Which transport the reference computes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Mode {
    /// One medium scattering event or one surface reflection per camera ray, with the
    /// per-vertex ambient term: what the GPU single-scattering pipelines compute.
    Single,
    /// Full transport; ambient is true (occluded) environment light.
    #[default]
    Multiple,
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Mode::Single => "single",
            Mode::Multiple => "multiple",
        })
    }
}

impl FromStr for Mode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "single" => Ok(Mode::Single),
            "multiple" => Ok(Mode::Multiple),
            other => Err(format!(
                "unknown mode `{other}`; use `single` or `multiple`"
            )),
        }
    }
}

/// How long a multiple-scattering path may get.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Depth {
    /// Most scattering events (medium and surface) per path.
    pub max: u32,
    /// Most surface bounces per path (`None`: no limit); see
    /// [`RenderSettings::surface_bounces`](crate::RenderSettings::surface_bounces).
    pub surface_bounces: Option<u32>,
}

impl Depth {
    /// `max` scattering events, no limit on surface bounces.
    pub fn events(max: u32) -> Self {
        Depth {
            max,
            surface_bounces: None,
        }
    }
}

/// Most surface crossings (semi-transparent pass-throughs) one path may make.
const MAX_CROSSINGS: u32 = 256;
/// Bounces before Russian roulette starts.
const RR_DEPTH: u32 = 3;

/// Everything a path needs: the medium with its majorants, the triangle BVH, materials,
/// lights and the environment.
#[derive(Clone, Debug)]
pub struct TraceScene {
    pub medium: TrackedMedium,
    pub bvh: Bvh,
    pub materials: Vec<Material>,
    pub lights: Vec<Light>,
    /// Projected texture of each light (spot lights that name one), parallel to `lights`.
    pub textures: Vec<Option<SpotTexture>>,
    pub phase_g: f32,
    pub ambient: Vec3,
    pub background: Vec3,
}

/// A surface hit resolved for shading: position, normals facing the incoming ray, material.
struct Shading {
    p: Vec3,
    ng: Vec3,
    ns: Vec3,
    material: u32,
}

/// Offset of a ray origin off a surface, relative to the coordinates' magnitude.
fn offset(p: Vec3, ng: Vec3, toward: Vec3) -> Vec3 {
    let eps = 1e-4 * p.abs().max_element().max(1.0);
    if ng.dot(toward) >= 0.0 {
        p + ng * eps
    } else {
        p - ng * eps
    }
}

/// Load the projected texture of every spot light that names one (relative to the scene
/// file's folder), `None` for the other lights.
pub fn spot_textures(scene: &Scene) -> Result<Vec<Option<SpotTexture>>, ReferenceError> {
    scene
        .lights
        .iter()
        .map(|l| match l {
            Light::Spot {
                texture: Some(path),
                ..
            } => Ok(Some(SpotTexture::load(&scene.base_dir.join(path))?)),
            _ => Ok(None),
        })
        .collect()
}

impl TraceScene {
    /// Triangulate the meshes, build the BVH and the majorant grid.
    pub fn new(scene: &Scene, medium: &Medium) -> Result<Self, ReferenceError> {
        let meshes: Vec<_> = scene
            .meshes_world()?
            .into_iter()
            .enumerate()
            .map(|(index, (tri, _))| (tri, index as u32))
            .collect();
        Ok(TraceScene {
            medium: TrackedMedium::new(medium),
            bvh: Bvh::build(&meshes),
            materials: scene.meshes.iter().map(|m| m.material.clone()).collect(),
            lights: scene.lights.clone(),
            textures: spot_textures(scene)?,
            phase_g: scene.phase_g,
            ambient: scene.ambient,
            background: scene.background,
        })
    }

    /// Radiance along a camera ray.
    pub fn radiance(
        &self,
        origin: Vec3,
        dir: Vec3,
        mode: Mode,
        depth: Depth,
        rng: &mut Rng,
    ) -> Vec3 {
        match mode {
            Mode::Single => self.single(origin, dir, rng),
            Mode::Multiple => self.multiple(origin, dir, depth, rng),
        }
    }

    fn shading(&self, o: Vec3, d: Vec3, hit: &SurfaceHit) -> Shading {
        let flip = if hit.geometric_normal.dot(d) > 0.0 {
            -1.0
        } else {
            1.0
        };
        let ng = hit.geometric_normal * flip;
        let mut ns = hit.shading_normal * flip;
        if ns.dot(ng) <= 0.0 {
            ns = ng;
        }
        Shading {
            p: o + d * hit.t,
            ng,
            ns,
            material: hit.material,
        }
    }

    /// Transmittance along a shadow ray: surfaces (opaque blocks, semi-transparent multiplies
    /// by 1 - opacity) and the medium (ratio tracking).
    pub fn shadow(&self, o: Vec3, d: Vec3, distance: f32, rng: &mut Rng) -> f32 {
        let mut t = 1.0f32;
        self.bvh.for_each_hit(o, d, distance, |m| {
            t *= 1.0 - self.materials[m as usize].opacity;
            t > 0.0
        });
        if t <= 0.0 {
            return 0.0;
        }
        t * self.medium.transmittance_along(o, d, distance, rng)
    }

    /// Sum over lights of phase * irradiance * transmittance at medium point `p`, for light
    /// leaving toward `-dir` (the path arrived travelling along `dir`).
    fn medium_nee(&self, p: Vec3, dir: Vec3, rng: &mut Rng) -> Vec3 {
        let mut sum = Vec3::ZERO;
        for (light, tex) in self.lights.iter().zip(&self.textures) {
            let Some(s) = sample_light(light, tex.as_ref(), p, rng) else {
                continue;
            };
            let phase = henyey_greenstein(self.phase_g, (-s.to_light).dot(-dir));
            let tr = self.shadow(p, s.to_light, s.distance, rng);
            sum += s.irradiance * (phase * tr);
        }
        sum
    }

    /// Sum over lights of albedo / pi * cos * irradiance * transmittance at a surface point.
    fn surface_nee(&self, sh: &Shading, albedo: Vec3, rng: &mut Rng) -> Vec3 {
        let mut sum = Vec3::ZERO;
        for (light, tex) in self.lights.iter().zip(&self.textures) {
            let Some(s) = sample_light(light, tex.as_ref(), sh.p, rng) else {
                continue;
            };
            let cos = sh.ns.dot(s.to_light);
            if cos <= 0.0 {
                continue;
            }
            let o = offset(sh.p, sh.ng, s.to_light);
            let tr = self.shadow(o, s.to_light, s.distance, rng);
            sum += s.irradiance * (cos * tr);
        }
        sum * albedo * INV_PI
    }

    /// Single scattering: the first real medium collision or surface along the camera ray.
    /// Semi-transparent surfaces are split deterministically: opacity of the weight is shaded,
    /// 1 - opacity passes on.
    fn single(&self, mut o: Vec3, d: Vec3, rng: &mut Rng) -> Vec3 {
        let mut l = Vec3::ZERO;
        let mut weight = 1.0f32;
        for _ in 0..MAX_CROSSINGS {
            let hit = self.bvh.closest(o, d, f32::INFINITY);
            let t_surf = hit.map_or(f32::INFINITY, |h| h.t);
            match self.medium.sample_free_path(o, d, t_surf, rng) {
                FreePath::Collision { t, medium } => {
                    let p = o + d * t;
                    let direct = self.medium_nee(p, d, rng);
                    return l + medium.albedo * (direct + self.ambient) * weight;
                }
                FreePath::Cut => return l,
                FreePath::Passed => {}
            }
            let Some(hit) = hit else {
                return l + self.background * weight;
            };
            let sh = self.shading(o, d, &hit);
            let mat = &self.materials[sh.material as usize];
            let direct = self.surface_nee(&sh, mat.albedo, rng);
            l += (direct + mat.albedo * self.ambient) * (weight * mat.opacity);
            if mat.opacity >= 1.0 {
                return l;
            }
            weight *= 1.0 - mat.opacity;
            o = offset(sh.p, sh.ng, d);
        }
        l
    }

    /// Full multiple scattering with NEE at every vertex, Russian roulette after 3 bounces,
    /// at most `depth.max` scattering events. Semi-transparent surfaces are chosen
    /// stochastically: reflect with probability opacity, else pass. Once the path has made
    /// `depth.surface_bounces` surface bounces, a surface ends it: with its direct light
    /// when it is the camera ray's first vertex (that costs no bounce), with nothing
    /// otherwise. A cut path draws the same random numbers as the full one up to the cut.
    fn multiple(&self, mut o: Vec3, mut d: Vec3, depth: Depth, rng: &mut Rng) -> Vec3 {
        let max_depth = depth.max;
        let mut l = Vec3::ZERO;
        let mut beta = Vec3::ONE;
        let mut bounces = 0u32;
        let mut surface_bounces = 0u32;
        let mut crossings = 0u32;
        loop {
            let hit = self.bvh.closest(o, d, f32::INFINITY);
            let t_surf = hit.map_or(f32::INFINITY, |h| h.t);
            match self.medium.sample_free_path(o, d, t_surf, rng) {
                FreePath::Collision { t, medium } => {
                    let p = o + d * t;
                    beta *= medium.albedo;
                    l += beta * self.medium_nee(p, d, rng);
                    bounces += 1;
                    if bounces >= max_depth {
                        return l;
                    }
                    d = sample_henyey_greenstein(self.phase_g, d, rng);
                    o = p;
                }
                FreePath::Cut => return l,
                FreePath::Passed => {
                    let Some(hit) = hit else {
                        return l + beta
                            * if bounces > 0 {
                                self.ambient
                            } else {
                                self.background
                            };
                    };
                    let sh = self.shading(o, d, &hit);
                    let mat = &self.materials[sh.material as usize];
                    if mat.opacity < 1.0 && rng.next_f32() >= mat.opacity {
                        crossings += 1;
                        if crossings > MAX_CROSSINGS {
                            return l;
                        }
                        o = offset(sh.p, sh.ng, d);
                        continue;
                    }
                    if depth.surface_bounces.is_some_and(|n| surface_bounces >= n) {
                        if bounces == 0 {
                            l += beta * self.surface_nee(&sh, mat.albedo, rng);
                        }
                        return l;
                    }
                    surface_bounces += 1;
                    l += beta * self.surface_nee(&sh, mat.albedo, rng);
                    beta *= mat.albedo;
                    bounces += 1;
                    if bounces >= max_depth {
                        return l;
                    }
                    d = sample_cosine_hemisphere(sh.ns, rng);
                    if d.dot(sh.ng) <= 0.0 {
                        return l;
                    }
                    o = offset(sh.p, sh.ng, d);
                }
            }
            if bounces >= RR_DEPTH {
                let survive = beta.max_element().min(1.0);
                if survive <= 0.0 || rng.next_f32() >= survive {
                    return l;
                }
                beta /= survive;
            }
        }
    }
}
