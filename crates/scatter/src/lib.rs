//! Scattering passes: multiple scattering as per-slice convolutions (paper section 3) and
//! octaves, chosen in pipeline files.
//!
//! - [`Scattering`] (frame) picks the model (`Cone` or `Octaves`), resolves its constants
//!   from the scene's Henyey-Greenstein g, writes the frame's scattering uniforms and seeds the scattered-light
//!   channel `scatter_buffer` (buffer class `scatter`). It provides the `scattering`
//!   feature, with which the eye and surface passes shade with the model.
//! - [`ScatterPropagate`] (per slice, cone model) carries that channel one slab on: lateral
//!   spread by variance, forward-cone scattering, the back-scattering window, attenuation.
//! - [`SurfaceBounce`] (frame) returns light bounced once off opaque surfaces to the medium
//!   through the back stream (the prepass's light-albedo map, read by `ScatterPropagate`).
//! - [`LightBlur`] is a separable Gaussian blur of chosen light-buffer channels by a fixed
//!   world-space radius per slice.

mod bounce;
mod model;
mod propagate;

pub use bounce::{
    EXITANCE, MARCH_STEPS, MAX_TAIL, SurfaceBounce, SurfaceBounceModel, SurfaceBounceParams,
};
pub use model::{
    ConeConstants, ConeParams, DEFAULT_BACK_CONE, Kernel, Model, OctaveParams, SCATTER_FORMAT,
    ScatterModel, ScatteredPhase, Scattering, ScatteringParams, default_cone, hg_cone_mass,
    hg_cone_mean_cosine,
};
pub use propagate::{MAX_SPREAD_TAPS, ScatterPropagate, ScatterPropagateParams};

use lightprop_frame_graph::{
    BuildContext, ParamError, Pass, PassError, PassRegistry, PassScope, PassType, PrepareContext,
    PreparedPass, RecordContext, ResourceDesc, SizeRule, Slot, TextureHandle,
};
use lightprop_kit::{self as kit, SceneHandles, Shader, texture_layout};
use lightprop_slicing::LIGHT_BUFFER;
use serde::Deserialize;

/// WGSL files this crate owns, for [`lightprop_gpu::ShaderLibrary`].
pub const SHADERS: &[(&str, &str)] = &[
    (
        "scatter/light_blur.wgsl",
        include_str!("../../../shaders/scatter/light_blur.wgsl"),
    ),
    (
        "scatter/scatter_propagate.wgsl",
        include_str!("../../../shaders/scatter/scatter_propagate.wgsl"),
    ),
    (
        "scatter/surface_bounce.wgsl",
        include_str!("../../../shaders/scatter/surface_bounce.wgsl"),
    ),
];

/// What the feature adds to the shaders of the passes that read it: `feature/scattering.wgsl`,
/// on (feature_scattering.wgsl) where a Scattering node is in the pipeline, off
/// (feature_scattering_off.wgsl, single scattering) where none is.
pub const FEATURE_SHADER: lightprop_frame_graph::FeatureShader =
    lightprop_frame_graph::FeatureShader {
        name: "feature/scattering.wgsl",
        on: include_str!("../../../shaders/scatter/feature_scattering.wgsl"),
        off: include_str!("../../../shaders/scatter/feature_scattering_off.wgsl"),
    };

/// The fullscreen pipelines of one of this crate's passes in `shader`
/// ([`kit::fullscreen_pipelines`]) over the scene's groups (0, and 1 per slice), the pass's
/// own group 2 and, where it reads any, the feature blocks at group 3.
pub(crate) fn fullscreen_pipelines<const N: usize>(
    ctx: &PrepareContext<'_>,
    scene: &SceneHandles,
    own: &kit::GroupLayout,
    features: Option<&kit::PreparedFeatures>,
    shader: &str,
    entries: [(&str, &[Option<wgpu::ColorTargetState>]); N],
) -> Result<[wgpu::RenderPipeline; N], PassError> {
    let mut layouts = scene.layouts(ctx)?;
    layouts.push(Some(own.get()));
    layouts.extend(features.map(|f| Some(f.layout())));
    let shader = Shader::new(ctx, &lightprop_kit::shader_library(SHADERS), shader)?;
    kit::fullscreen_pipelines(ctx, &shader, &layouts, entries)
}

/// Adds this crate's passes to `registry`.
pub fn register(registry: &mut PassRegistry) {
    registry
        .add::<LightBlur>()
        .add::<Scattering>()
        .add::<ScatterPropagate>()
        .add::<SurfaceBounce>()
        .feature_shader(lightprop_slicing::features::SCATTERING, FEATURE_SHADER);
}

/// Most taps on each side of a blur pass (so a huge radius costs at most 129 taps).
pub const MAX_TAPS: u32 = 64;

/// Which light-buffer channels a blur touches.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
pub enum Channels {
    /// The medium's transmittance (rgb).
    #[default]
    Rgb,
    /// The opaque-polygon channel (a).
    A,
    /// All four.
    Rgba,
}

impl Channels {
    fn mask(self) -> [f32; 4] {
        match self {
            Channels::Rgb => [1.0, 1.0, 1.0, 0.0],
            Channels::A => [0.0, 0.0, 0.0, 1.0],
            Channels::Rgba => [1.0; 4],
        }
    }
}

/// Parameters of `LightBlur`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightBlurParams {
    /// Standard deviation of the Gaussian, in world units on the slice's plane.
    pub radius: f32,
    /// The channels blurred; default `Rgb`.
    #[serde(default)]
    pub channels: Channels,
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct BlurUniform {
    mask: [f32; 4],
    params: [f32; 4],
}

/// Per slice: blurs the light buffer's next state in place (a `Modify` slot: it reads the
/// version the attenuation wrote and writes the one the next slice starts from).
pub struct LightBlur {
    params: LightBlurParams,
    format: wgpu::TextureFormat,
}

struct BlurGpu {
    /// The horizontal and vertical passes; the scratch is the vertical pass's input.
    blur: kit::SeparableBlur,
    /// Group 2 of each pass: source texture, uniform.
    first: kit::GroupLayout,
    uniform: wgpu::Buffer,
    second: wgpu::BindGroup,
    input: TextureHandle,
    output: TextureHandle,
    scene: SceneHandles,
}

impl PassType for LightBlur {
    const NAME: &'static str = "LightBlur";
    const SCOPE: PassScope = PassScope::PerSlice;
    const SUMMARY: &'static str =
        "blurs light-buffer channels by a Gaussian of `radius` world units, per slice";
    type Params = LightBlurParams;

    fn new(params: LightBlurParams, ctx: &BuildContext<'_>) -> Result<Self, ParamError> {
        if !(params.radius.is_finite() && params.radius >= 0.0) {
            return Err(ParamError::new(
                "radius",
                format!(
                    "{} must be a finite distance >= 0 in world units",
                    params.radius
                ),
            ));
        }
        Ok(LightBlur {
            params,
            format: ctx.format(LIGHT_BUFFER, wgpu::TextureFormat::Rgba16Float),
        })
    }
}

impl Pass for LightBlur {
    fn slots(&self) -> Vec<Slot> {
        let light = ResourceDesc::Texture2d {
            format: self.format,
            size: SizeRule::Buffer {
                class: LIGHT_BUFFER,
                scale: 1.0,
            },
        };
        let mut slots = kit::scene_slots(true);
        slots.push(Slot::modify("light", light).resource("light_next"));
        slots
    }

    fn prepare(&self, ctx: &PrepareContext<'_>) -> Result<Box<dyn PreparedPass>, PassError> {
        let device = ctx.device();
        let scene = SceneHandles::new(ctx, true)?;
        let layout = texture_layout(device, "light blur inputs", 1, true);
        let target = [kit::target(self.format)];
        let [h, v] = fullscreen_pipelines(
            ctx,
            &scene,
            &layout,
            None,
            "scatter/light_blur.wgsl",
            [("fs_h", &target), ("fs_v", &target)],
        )?;
        let size = ctx
            .size("light")
            .ok_or_else(|| PassError::new("slot `light` has no size"))?;
        let blur = kit::SeparableBlur::new(
            device,
            "light blur",
            (h, v),
            size,
            &[("light blur scratch", self.format)],
            wgpu::Color::WHITE,
        );
        let values = BlurUniform {
            mask: self.params.channels.mask(),
            params: [self.params.radius, MAX_TAPS as f32, 0.0, 0.0],
        };
        let uniform = kit::params_buffer(ctx, "light blur params", bytemuck::bytes_of(&values));
        let second = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("light blur vertical"),
            layout: &layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&blur.scratch()[0]),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: uniform.as_entire_binding(),
                },
            ],
        });
        Ok(Box::new(BlurGpu {
            blur,
            first: layout,
            uniform,
            second,
            input: ctx.input_texture("light")?,
            output: ctx.texture("light")?,
            scene,
        }))
    }
}

impl PreparedPass for BlurGpu {
    fn record(&self, ctx: &mut RecordContext<'_>) -> Result<(), PassError> {
        let gpu = self;
        let bindings = [
            kit::Bind::View(ctx.view(gpu.input)?),
            kit::Bind::Buffer(&gpu.uniform),
        ];
        let first = gpu
            .first
            .group(ctx.device(), "light blur horizontal", &bindings);
        let scene = gpu.scene.groups(ctx)?;
        let output = ctx.view(gpu.output)?;
        gpu.blur
            .record(ctx, &scene, [&first, &gpu.second], &[output]);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lightprop_kit::gpu::{scene_layout_entries, slice_layout_entries};

    #[test]
    fn light_blur_pipelines_fit_their_layouts_and_params() {
        let [on, _] = kit::feature_shader_variants();
        let lib = lightprop_kit::shader_library(SHADERS).with(&on);
        // As `prepare` builds them: scene, slice, the source texture and the params buffer.
        let (scene, slice) = (scene_layout_entries(), slice_layout_entries());
        let own = kit::texture_layout_entries(1, true);
        for fs in ["fs_h", "fs_v"] {
            kit::check_bindings(
                &lib,
                "scatter/light_blur.wgsl",
                ("vs", fs),
                &[Some(&scene), Some(&slice), Some(&own)],
            )
            .unwrap_or_else(|e| panic!("{e}"));
        }
        lightprop_gpu::assert_mirrors!(
            lib,
            "scatter/light_blur.wgsl",
            "Blur",
            BlurUniform { mask, params }
        );
    }
}
