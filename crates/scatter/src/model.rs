//! The scattering model of a pipeline: the `Scattering` node (frame scope) resolves the
//! model's constants from the scene's phase function, writes the frame's scattering
//! uniforms, seeds the scattered-light channel and publishes a [`ScatterModel`].

use bytemuck::Zeroable;
use lightprop_frame_graph::{
    BuildContext, Datum, ParamError, Pass, PassError, PassErrorKind, PassScope, PassType,
    PrepareContext, PreparedPass, RecordContext, ResourceDesc, SizeRule, Slot, TextureHandle,
    UpdateContext,
};
use lightprop_kit::{self as kit, begin_pass};
use lightprop_slicing::SCATTER_BUFFER;
use lightprop_slicing::{SceneInputs, SlicePlan, features};
use serde::Deserialize;
use std::f32::consts::FRAC_PI_2;

/// The texel format of the scattered-light channel when the pipeline gives none: its
/// per-slab increments are small against its value, which f16 would round away.
pub const SCATTER_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;

/// Lateral blur kernel of the forward cone.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
pub enum Kernel {
    /// A Gaussian of the accumulated variance.
    #[default]
    Gaussian,
    /// A box of the same variance (half width sqrt(3) sigma).
    Box,
}

/// How the scattered and back channels' light is shaded toward the eye.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize)]
pub enum ScatteredPhase {
    /// Henyey-Greenstein with g times the cone's mean cosine (with the two streams: each
    /// hemisphere's): light scattered once into the cone, then scattered toward the eye (HG
    /// lobes compose to roughly HG with the product of their g). Best where the light is
    /// behind the medium (measured with the cones: clouds_backlit).
    Blurred,
    /// Isotropic: light that has bounced often enough to forget its direction. Best where
    /// the light is on the eye's side (measured on front-lit clouds and slabs), and with the
    /// two streams the default everywhere (as Blurred, the albedo-0.99 g-0.7 cloud rendered
    /// 0.63 of full transport's mean radiance, against 0.97).
    #[default]
    Isotropic,
    /// This Henyey-Greenstein g, in (-1, 1).
    G(f32),
}

/// Where the cone model sends the light that each scattering event scatters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
pub enum Energy {
    /// Two streams, nothing lost: the forward hemisphere's HG mass joins the scattered
    /// channel S, the backward hemisphere's goes toward the light. The back window integrates
    /// the returning stream in closed form per step with the two-stream decay rates (the
    /// returning light's own forward share keeps it going, and the forward stream is fed back
    /// by what returns), so light that turns around many times in a bright medium is kept.
    #[default]
    Streams,
    /// The paper's cones: the forward cone's HG mass joins S, the back cone's goes toward the
    /// light (single back scattering in the window), and the rest leaves the model.
    Cones,
}

/// Parameters of the cone models (forward, and forward + back with `back_window` > 1).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConeParams {
    /// Half angle of the forward cone, degrees in (0, 90). Default: acos(g) clamped to
    /// [5, 60], from the scene's Henyey-Greenstein g.
    #[serde(default)]
    pub cone_deg: Option<f32>,
    /// Half angle of the back cone, degrees in (0, 90). Default: 89, the whole backward
    /// hemisphere (light scattered back toward the light, whatever the phase function).
    #[serde(default)]
    pub back_cone_deg: Option<f32>,
    /// Steps of the back-scattering window, the slab being shaded included (the paper uses
    /// 3 slabs); 0 or 1: forward scattering only.
    #[serde(default)]
    pub back_window: u32,
    /// How deep (world units along the light) the window reaches beyond the slab being shaded.
    /// Default: 4 mean free paths at the medium's largest extinction, so that the window does
    /// not shrink as slices get finer.
    #[serde(default)]
    pub back_depth: Option<f32>,
    /// Lateral blur kernel.
    #[serde(default)]
    pub kernel: Kernel,
    /// Longest free path (world units) the lateral spread uses where the medium is thin or
    /// empty. Default: a tenth of the diagonal of the medium's occupied box.
    #[serde(default)]
    pub max_free_path: Option<f32>,
    /// How the scattered light is shaded toward the eye.
    #[serde(default)]
    pub scattered_phase: ScatteredPhase,
    /// Where scattered light goes: two energy-keeping streams (default) or the paper's cones.
    #[serde(default)]
    pub energy: Energy,
}

/// Parameters of the octave model (Wrenninge et al.).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OctaveParams {
    /// Octaves, the single-scattering one included (1 to 16; default 4).
    #[serde(default = "default_octaves")]
    pub count: u32,
    /// Extinction factor per octave, in (0, 1] (default 0.5).
    #[serde(default = "half")]
    pub a: f32,
    /// Scattering factor per octave, in (0, a] (default 0.5): at most the extinction factor,
    /// or the octaves would scatter more light than the medium removes.
    #[serde(default = "half")]
    pub b: f32,
    /// Phase-g factor per octave, in [0, 1] (default 0.5).
    #[serde(default = "half")]
    pub c: f32,
}

fn default_octaves() -> u32 {
    4
}

fn half() -> f32 {
    0.5
}

/// Which multiple-scattering model a pipeline runs.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub enum Model {
    /// The paper's cone model: forward scattering in a cone carried by the scattered channel,
    /// with a back-scattering window when `back_window` > 1 (needs a `ScatterPropagate` node
    /// per slice).
    Cone(ConeParams),
    /// N octaves of single scattering with scaled extinction, scattering and phase; no
    /// lateral spread, no per-slice work.
    Octaves(OctaveParams),
}

/// Parameters of `Scattering`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScatteringParams {
    /// The model.
    pub model: Model,
}

/// A pipeline's scattering model with its constants resolved for the scene (frame data).
#[derive(Clone, Debug, PartialEq)]
pub struct ScatterModel {
    /// What the render summary calls it, with its constants.
    pub description: String,
    /// The constants of the cone model; `None` for octaves.
    pub cone: Option<ConeConstants>,
}

impl Datum for ScatterModel {
    const PRODUCER: &'static str = "a Scattering node";
}

/// The cone model's constants for one scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConeConstants {
    /// Share of scattered light in the forward cone.
    pub forward: f32,
    /// Share in the back cone (0 without a window).
    pub back: f32,
    /// Share leaving the model: 1 - forward - back.
    pub out: f32,
    /// Two energy-keeping streams ([`Energy::Streams`]) rather than the paper's cones.
    pub streams: bool,
    /// Mean cosine to the light of the forward stream's light (1 for the cones: along the
    /// light): it crosses a slab of thickness D on a path D / mu, and its fluence is its flux
    /// over mu.
    pub forward_cos: f32,
    /// The same for the back stream (to the direction toward the light).
    pub back_cos: f32,
    /// Forward cone half angle, radians.
    pub cone: f32,
    /// Back cone half angle, radians.
    pub back_cone: f32,
    /// Back window in steps (1: none).
    pub window: u32,
    /// Depth the back window reaches, world units along the light.
    pub back_depth: f32,
    /// HG g of the back channel's shading.
    pub back_g: f32,
    /// Lateral kernel.
    pub kernel: Kernel,
    /// Longest free path of the spread, world units.
    pub max_free_path: f32,
    /// HG g of the scattered channel's shading.
    pub scattered_g: f32,
}

/// The Henyey-Greenstein phase function's mass within `theta` radians of the forward
/// direction: the integral of p over the cone cos >= cos(theta).
pub fn hg_cone_mass(g: f32, theta: f32) -> f32 {
    let (g, mu0) = (g as f64, (theta as f64).cos());
    if g.abs() < 1e-4 {
        return ((1.0 - mu0) / 2.0) as f32;
    }
    let at = |mu: f64| 1.0 / (1.0 + g * g - 2.0 * g * mu).sqrt();
    ((1.0 - g * g) / (2.0 * g) * (at(1.0) - at(mu0))).clamp(0.0, 1.0) as f32
}

/// The mean cosine (to the forward direction) of HG-scattered light within the forward cone
/// of half angle `theta`.
pub fn hg_cone_mean_cosine(g: f32, theta: f32) -> f32 {
    let (g, mu0) = (g as f64, (theta as f64).cos());
    let p = |mu: f64| (1.0 - g * g) / (1.0 + g * g - 2.0 * g * mu).powf(1.5);
    // Simpson's rule over [mu0, 1].
    let n = 256;
    let h = (1.0 - mu0) / n as f64;
    let (mut num, mut den) = (0.0, 0.0);
    for i in 0..=n {
        let mu = mu0 + i as f64 * h;
        let w = if i == 0 || i == n {
            1.0
        } else if i % 2 == 1 {
            4.0
        } else {
            2.0
        };
        num += w * mu * p(mu);
        den += w * p(mu);
    }
    if den <= 0.0 {
        return 1.0;
    }
    (num / den) as f32
}

/// The default back cone half angle: the backward hemisphere, short of 90 degrees.
pub const DEFAULT_BACK_CONE: f32 = 89.0 * std::f32::consts::PI / 180.0;

/// The default forward cone half angle for HG g: acos(g) (the angle of the phase function's
/// mean cosine), clamped to [5, 60] degrees.
pub fn default_cone(g: f32) -> f32 {
    g.clamp(-1.0, 1.0)
        .acos()
        .clamp(5f32.to_radians(), 60f32.to_radians())
}

fn angle(field: &str, deg: Option<f32>, default: f32) -> Result<f32, ParamError> {
    match deg {
        None => Ok(default),
        Some(d) if d.is_finite() && d > 0.0 && d < 90.0 => Ok(d.to_radians()),
        Some(d) => Err(ParamError::new(
            field,
            format!("{d} must be a half angle in degrees strictly between 0 and 90"),
        )),
    }
}

impl ConeParams {
    fn check(&self) -> Result<(), ParamError> {
        angle("cone_deg", self.cone_deg, 0.0)?;
        angle("back_cone_deg", self.back_cone_deg, 0.0)?;
        if let ScatteredPhase::G(g) = self.scattered_phase
            && !(g > -1.0 && g < 1.0)
        {
            return Err(ParamError::new(
                "scattered_phase",
                format!(
                    "G({g}): a Henyey-Greenstein g must lie strictly between -1 and 1 (|g| < 1)"
                ),
            ));
        }
        if self.back_window > 16 {
            return Err(ParamError::new(
                "back_window",
                format!(
                    "{} slabs: at most 16 (each costs a medium sample per light texel)",
                    self.back_window
                ),
            ));
        }
        for (field, value) in [
            ("max_free_path", self.max_free_path),
            ("back_depth", self.back_depth),
        ] {
            if let Some(l) = value
                && !(l.is_finite() && l > 0.0)
            {
                return Err(ParamError::new(
                    field,
                    format!("{l} must be a positive length in world units"),
                ));
            }
        }
        Ok(())
    }

    /// The constants for HG g and a medium whose occupied box has diagonal `diagonal` and
    /// whose extinction peaks at `max_sigma_t`.
    pub fn resolve(
        &self,
        g: f32,
        diagonal: f32,
        max_sigma_t: f32,
    ) -> Result<ConeConstants, ParamError> {
        let cone = angle("cone_deg", self.cone_deg, default_cone(g))?;
        let back_cone = angle("back_cone_deg", self.back_cone_deg, DEFAULT_BACK_CONE)?;
        let window = self.back_window.max(1);
        let streams = self.energy == Energy::Streams;
        if streams && self.back_cone_deg.is_some() {
            return Err(ParamError::new(
                "back_cone_deg",
                "the two streams (energy: Streams, the default) send the whole backward \
                 hemisphere back; remove back_cone_deg or set `energy: Cones`",
            ));
        }
        let (forward, back_cone) = if streams {
            // The forward hemisphere; the cone angle still sets the lateral spread.
            (hg_cone_mass(g, FRAC_PI_2), FRAC_PI_2)
        } else {
            (hg_cone_mass(g, cone), back_cone)
        };
        // The back cone around the backward direction holds the forward-cone mass of -g.
        let back = if window > 1 {
            hg_cone_mass(-g, back_cone)
        } else {
            0.0
        };
        let (scattered_g, back_g) = match self.scattered_phase {
            ScatteredPhase::Blurred if streams => (
                g * hg_cone_mean_cosine(g, FRAC_PI_2),
                g * hg_cone_mean_cosine(-g, FRAC_PI_2),
            ),
            ScatteredPhase::Blurred => (
                g * hg_cone_mean_cosine(g, cone),
                g * hg_cone_mean_cosine(-g, back_cone),
            ),
            ScatteredPhase::Isotropic => (0.0, 0.0),
            ScatteredPhase::G(g) => (g, g),
        };
        let free_path = 1.0 / max_sigma_t.max(1e-6);
        // The window reaches 4 decay lengths of the returning light: with the cones, 4 free
        // paths; with the streams, 4 over the sum of the two streams' decay rates at the
        // largest extinction and albedo 1, the brightest case (there the forward stream does
        // not decay and the returning one decays as its back share f_B scatters it, so the
        // reach is 4 / f_B free paths); at most the medium's diagonal.
        let reach = if streams {
            4.0 * free_path / (1.0 - forward).max(0.05)
        } else {
            4.0 * free_path
        };
        // The streams' light is taken as once-scattered: HG's mean cosine over each
        // hemisphere.
        let (forward_cos, back_cos) = if streams {
            (
                hg_cone_mean_cosine(g, FRAC_PI_2),
                hg_cone_mean_cosine(-g, FRAC_PI_2),
            )
        } else {
            (1.0, 1.0)
        };
        Ok(ConeConstants {
            forward,
            back,
            out: (1.0 - forward - back).max(0.0),
            streams,
            forward_cos,
            back_cos,
            cone,
            back_cone,
            window,
            back_depth: self.back_depth.unwrap_or(reach.min(diagonal.max(1e-6))),
            back_g,
            kernel: self.kernel,
            max_free_path: self
                .max_free_path
                .unwrap_or((0.1 * diagonal).max(f32::MIN_POSITIVE)),
            scattered_g,
        })
    }
}

impl OctaveParams {
    fn check(&self) -> Result<(), ParamError> {
        if !(1..=16).contains(&self.count) {
            return Err(ParamError::new(
                "count",
                format!("{} octaves: give 1 to 16", self.count),
            ));
        }
        if !(self.a > 0.0 && self.a <= 1.0) {
            return Err(ParamError::new(
                "a",
                format!("{} must lie in (0, 1]", self.a),
            ));
        }
        if !(self.b > 0.0 && self.b <= self.a) {
            return Err(ParamError::new(
                "b",
                format!(
                    "{} must lie in (0, a] with a = {}: octave i scatters b^i of the light while \
                     its extinction falls as a^i, so b > a adds up to more light than was \
                     scattered (Wrenninge's condition: the scattering factor may not exceed \
                     the extinction factor)",
                    self.b, self.a
                ),
            ));
        }
        if !(0.0..=1.0).contains(&self.c) {
            return Err(ParamError::new(
                "c",
                format!("{} must lie in [0, 1]", self.c),
            ));
        }
        Ok(())
    }
}

/// Frame scope: resolves the pipeline's scattering model for the scene, writes the frame's
/// scattering uniforms, clears the scattered and back channels (`scatter_buffer` and
/// `back_buffer`, the `scatter` buffer class; 1x1 and unused for octaves) and publishes the
/// [`ScatterModel`].
pub struct Scattering {
    model: Model,
    format: wgpu::TextureFormat,
}

/// The scattering feature's uniforms, which the `Scattering` node writes into its own block
/// (`features::SCATTERING_BLOCK`, `scattering` in shaders/scatter/feature_scattering.wgsl);
/// the eye and surface passes read them.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable, PartialEq)]
pub struct ScatterUniforms {
    /// x = 1 when a scattered-light channel (`scatter` buffer) holds light, y = the
    /// Henyey-Greenstein g its light is shaded with toward the eye, z = octave count (at most
    /// 1: single scattering only), w = 1 when a back channel (light travelling toward the
    /// light) holds light.
    pub scatter: [f32; 4],
    /// Octave constants a (extinction), b (scattering), c (phase g), each raised to the
    /// octave's index; w = the HG g the back channel is shaded with.
    pub octaves: [f32; 4],
    /// The eye's weights of the scattered (x) and back (y) channels: their light's fluence
    /// per unit flux along the light, 1 / (its mean cosine to the light) for the
    /// energy-keeping streams, 1 for the paper's cones (taken as travelling along the light).
    pub fluence: [f32; 4],
}

/// A prepared [`Scattering`] node: the model, the scattered and back channels, and the
/// feature's uniform block with this frame's values for it.
struct ScatteringPrepared {
    model: Model,
    outputs: [TextureHandle; 2],
    block: lightprop_frame_graph::BufferHandle,
    uniforms: ScatterUniforms,
}

impl PassType for Scattering {
    const NAME: &'static str = "Scattering";
    const SCOPE: PassScope = PassScope::Frame;
    const SUMMARY: &'static str = "sets up the multiple-scattering model (Cone or Octaves) and seeds the scattered-light channel";
    type Params = ScatteringParams;

    fn new(params: ScatteringParams, ctx: &BuildContext<'_>) -> Result<Self, ParamError> {
        match &params.model {
            Model::Cone(c) => c.check()?,
            Model::Octaves(o) => o.check()?,
        }
        Ok(Scattering {
            model: params.model,
            format: ctx.format(SCATTER_BUFFER, SCATTER_FORMAT),
        })
    }

    fn provides(_: &ScatteringParams) -> Vec<&'static str> {
        vec![features::SCATTERING]
    }
}

/// The scattered channel as the cone model's nodes declare it.
pub(crate) fn scatter_desc(format: wgpu::TextureFormat) -> ResourceDesc {
    ResourceDesc::Texture2d {
        format,
        size: SizeRule::Buffer {
            class: SCATTER_BUFFER,
            scale: 1.0,
        },
    }
}

impl Pass for Scattering {
    fn slots(&self) -> Vec<Slot> {
        let desc = match self.model {
            Model::Cone(_) => scatter_desc(self.format),
            Model::Octaves(_) => ResourceDesc::Texture2d {
                format: self.format,
                size: SizeRule::Fixed {
                    width: 1,
                    height: 1,
                },
            },
        };
        vec![
            Slot::input::<SceneInputs>("scene_inputs"),
            Slot::consume::<SlicePlan>("slice_plan"),
            kit::feature_block_write(&features::SCATTERING_BLOCK),
            Slot::write("scattered", desc).resource("scatter_buffer"),
            Slot::write("back", desc).resource("back_buffer"),
            Slot::produce::<ScatterModel>("scatter_model"),
        ]
    }

    fn prepare(&self, ctx: &PrepareContext<'_>) -> Result<Box<dyn PreparedPass>, PassError> {
        Ok(Box::new(ScatteringPrepared {
            model: self.model.clone(),
            outputs: [ctx.texture("scattered")?, ctx.texture("back")?],
            block: ctx.buffer(features::SCATTERING_BLOCK.resource)?,
            uniforms: ScatterUniforms::zeroed(),
        }))
    }
}

impl PreparedPass for ScatteringPrepared {
    fn update(&mut self, ctx: &mut UpdateContext<'_>) -> Result<(), PassError> {
        let inputs = ctx.get::<SceneInputs>()?;
        let g = inputs.scene.phase_g;
        let diagonal = inputs
            .nonempty
            .map(|b| (b.max - b.min).length())
            .unwrap_or(1.0);
        let max_sigma_t = inputs
            .nonempty
            .map(|b| inputs.medium.max_sigma_t_in(&b))
            .unwrap_or(0.0);
        let (uniforms, model) = match &self.model {
            Model::Cone(params) => {
                let c = params
                    .resolve(g, diagonal, max_sigma_t)
                    .map_err(|e| PassError::of(PassErrorKind::Input, e.to_string()))?;
                let mut description = if c.streams {
                    format!(
                        "two streams, forward hemisphere ({:.3} of scattered light, mean cosine \
                         {:.3}), spread in a {:.1} deg cone",
                        c.forward,
                        c.forward_cos,
                        c.cone.to_degrees()
                    )
                } else {
                    format!(
                        "cone, forward {:.1} deg ({:.3} of scattered light)",
                        c.cone.to_degrees(),
                        c.forward
                    )
                };
                if c.window > 1 && c.streams {
                    description += &format!(
                        ", backward hemisphere ({:.3}, mean cosine {:.3}) returning from {} \
                         two-stream steps over {:.3} beyond each slab",
                        c.back,
                        c.back_cos,
                        c.window - 1,
                        c.back_depth
                    );
                } else if c.window > 1 {
                    description += &format!(
                        ", back {:.1} deg ({:.3}) from {} steps over {:.3} beyond each slab",
                        c.back_cone.to_degrees(),
                        c.back,
                        c.window - 1,
                        c.back_depth
                    );
                }
                description += &format!(
                    ", {:.3} leaves the model; {:?} kernel, scattered light shaded with g {:.3}",
                    c.out, c.kernel, c.scattered_g
                );
                let back = if c.window > 1 { 1.0 } else { 0.0 };
                let u = ScatterUniforms {
                    scatter: [1.0, c.scattered_g, 1.0, back],
                    octaves: [1.0, 1.0, 1.0, c.back_g],
                    fluence: [1.0 / c.forward_cos, 1.0 / c.back_cos, 0.0, 0.0],
                };
                (
                    u,
                    ScatterModel {
                        description,
                        cone: Some(c),
                    },
                )
            }
            Model::Octaves(o) => {
                let u = ScatterUniforms {
                    scatter: [0.0, 0.0, o.count as f32, 0.0],
                    octaves: [o.a, o.b, o.c, 0.0],
                    fluence: [1.0, 1.0, 0.0, 0.0],
                };
                let description = format!(
                    "{} octaves (a {}, b {}, c {}), no lateral spread",
                    o.count, o.a, o.b, o.c
                );
                (
                    u,
                    ScatterModel {
                        description,
                        cone: None,
                    },
                )
            }
        };
        self.uniforms = uniforms;
        ctx.put(model)
    }

    fn record(&self, ctx: &mut RecordContext<'_>) -> Result<(), PassError> {
        kit::write_feature_block(ctx, self.block, &self.uniforms)?;
        let outputs = self.outputs;
        let clear = wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT);
        let views = [ctx.view(outputs[0])?, ctx.view(outputs[1])?];
        let timestamps = ctx.timestamp_writes();
        // No scattered or back light before the first slab; alpha (the variance owed) is 0.
        begin_pass(
            ctx.encoder(),
            "scatter seed",
            &[(views[0], clear), (views[1], clear)],
            None,
            timestamps,
        );
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scatter_uniforms_match_the_feature_module() {
        let [on, _] = kit::feature_shader_variants();
        let lib = lightprop_kit::shader_library(crate::SHADERS).with(&on);
        lightprop_gpu::assert_mirrors!(
            lib,
            "scatter/scatter_propagate.wgsl",
            "ScatterUniforms",
            ScatterUniforms {
                scatter,
                octaves,
                fluence
            }
        );
        assert!(std::mem::size_of::<ScatterUniforms>() as u64 <= kit::FEATURE_BLOCK_BYTES);
    }

    fn numeric_mass(g: f64, mu_lo: f64, mu_hi: f64) -> f64 {
        let n = 20000;
        let h = (mu_hi - mu_lo) / n as f64;
        (0..n)
            .map(|i| {
                let mu = mu_lo + (i as f64 + 0.5) * h;
                0.5 * (1.0 - g * g) / (1.0 + g * g - 2.0 * g * mu).powf(1.5) * h
            })
            .sum()
    }

    #[test]
    fn cone_mass_matches_numeric_integration_and_fills_the_sphere() {
        for g in [-0.5f32, 0.0, 0.3, 0.9] {
            for deg in [5.0f32, 25.0, 60.0, 90.0, 180.0] {
                let theta = deg.to_radians();
                let exact = numeric_mass(g as f64, (theta as f64).cos(), 1.0);
                let m = hg_cone_mass(g, theta) as f64;
                assert!((m - exact).abs() < 1e-4, "g {g} cone {deg}: {m} vs {exact}");
            }
            assert!((hg_cone_mass(g, std::f32::consts::PI) - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn forward_back_and_out_shares_sum_to_what_was_scattered() {
        for g in [-0.5f32, 0.0, 0.5, 0.9, 0.99] {
            let params = ConeParams {
                back_window: 3,
                energy: Energy::Cones,
                ..ConeParams::default()
            };
            let c = params.resolve(g, 2.0, 10.0).unwrap();
            assert!(c.forward > 0.0 && c.back > 0.0 && c.out >= 0.0, "{c:?}");
            assert!(
                (c.forward + c.back + c.out - 1.0).abs() < 1e-6,
                "g {g}: {c:?}"
            );
            // The back cone around the backward direction is a forward cone of -g.
            let mirrored_back = |g: f32| hg_cone_mass(-g, 60f32.to_radians());
            let hemisphere = ConeParams {
                back_window: 3,
                back_cone_deg: Some(60.0),
                energy: Energy::Cones,
                ..ConeParams::default()
            }
            .resolve(g, 2.0, 10.0)
            .unwrap();
            assert!((hemisphere.back - mirrored_back(g)).abs() < 1e-6);
        }
    }

    #[test]
    fn the_streams_keep_all_scattered_light() {
        for g in [-0.5f32, 0.0, 0.5, 0.9, 0.99] {
            let c = ConeParams {
                back_window: 8,
                ..ConeParams::default()
            }
            .resolve(g, 2.0, 10.0)
            .unwrap();
            assert!(c.streams, "{c:?}");
            assert!((c.forward + c.back - 1.0).abs() < 1e-5, "g {g}: {c:?}");
            assert_eq!(c.out, 0.0, "g {g}: {c:?}");
            // The hemispheres' mean cosines: 1/2 at g 0, forward light more aligned for g > 0.
            assert!(
                c.forward_cos > 0.0 && c.forward_cos < 1.0 && c.back_cos > 0.0,
                "{c:?}"
            );
            if g == 0.0 {
                assert!((c.forward_cos - 0.5).abs() < 1e-3 && (c.back_cos - 0.5).abs() < 1e-3);
            }
            if g > 0.0 {
                assert!(c.forward_cos > c.back_cos, "g {g}: {c:?}");
            }
            // The window reaches farther than the cones' 4 free paths (at most the diagonal).
            assert!(c.back_depth > 0.4 - 1e-6 && c.back_depth <= 2.0, "{c:?}");
        }
        // Blurred shading takes each hemisphere's mean cosine with the streams.
        let c = ConeParams {
            back_window: 8,
            scattered_phase: ScatteredPhase::Blurred,
            ..ConeParams::default()
        }
        .resolve(0.8, 2.0, 10.0)
        .unwrap();
        assert!((c.scattered_g - 0.8 * c.forward_cos).abs() < 1e-6, "{c:?}");
        assert!((c.back_g - 0.8 * c.back_cos).abs() < 1e-6, "{c:?}");
        // The whole backward hemisphere goes back: a back cone is the paper's parameter.
        let e = ConeParams {
            back_window: 3,
            back_cone_deg: Some(60.0),
            ..ConeParams::default()
        }
        .resolve(0.5, 2.0, 10.0)
        .unwrap_err();
        assert_eq!(e.field, "back_cone_deg");
        assert!(e.message.contains("energy: Cones"), "{e}");
    }

    #[test]
    fn default_cones_follow_g() {
        assert!((default_cone(0.9).to_degrees() - 25.84).abs() < 0.01);
        assert!((default_cone(0.0).to_degrees() - 60.0).abs() < 1e-4);
        assert!((default_cone(0.999).to_degrees() - 5.0).abs() < 1e-4);
        // Forward-peaked light in the cone keeps most of its direction.
        let mu = hg_cone_mean_cosine(0.9, default_cone(0.9));
        assert!(mu > 0.9 && mu < 1.0, "{mu}");
        assert!((hg_cone_mean_cosine(0.0, std::f32::consts::FRAC_PI_2) - 0.5).abs() < 1e-4);
    }

    #[test]
    fn parameters_out_of_range_name_their_field() {
        let bad_cone = ConeParams {
            cone_deg: Some(90.0),
            ..ConeParams::default()
        };
        assert_eq!(bad_cone.check().unwrap_err().field, "cone_deg");
        let bad_window = ConeParams {
            back_window: 40,
            ..ConeParams::default()
        };
        assert_eq!(bad_window.check().unwrap_err().field, "back_window");
        let adds_light = OctaveParams {
            count: 4,
            a: 0.5,
            b: 0.8,
            c: 0.5,
        };
        let e = adds_light.check().unwrap_err();
        assert_eq!(e.field, "b");
        assert!(e.message.contains("(0, a]"), "{e}");
        let none = OctaveParams {
            count: 0,
            a: 0.5,
            b: 0.5,
            c: 0.5,
        };
        assert_eq!(none.check().unwrap_err().field, "count");
    }
}
