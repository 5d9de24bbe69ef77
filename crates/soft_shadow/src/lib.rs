//! Soft shadows from area lights by convolution between slices (the paper's section 5).
//!
//! - `SoftShadows` (frame scope): projects the scene's area light along the slice axis onto
//!   the plane through its centre parallel to the slices (the virtual light), writes
//!   [`SoftUniforms`] and clears the blocker channel `soft_buffer`. With [`SoftUniforms`]
//!   written, every surface's shadow test (`shadow_visibility` in
//!   shaders/kit/surface.wgsl) becomes a percentage-closer soft shadow of the opaque
//!   polygons over the light's shape, and `LightAttenuate` gives the medium the same (it
//!   provides the `soft_shadows` feature, which those passes and the prepass build in).
//! - `SoftShadow` (per slice, after `LightAttenuate`): blurs the light buffer's transmittance
//!   (what the medium and semi-transparent polygons leave) and the blocker channel by the
//!   variance their shadows owe at the next slice (shaders/soft_shadow/soft_blur.wgsl) and
//!   adds what the slab removed to the channel.
//!
//! The approximation, where it holds and where it breaks, is in docs/ARCHITECTURE.md
//! ("Soft shadows").

mod light;

pub use light::{Shape, VirtualLight};

use bytemuck::{Pod, Zeroable};
use lightprop_frame_graph::{
    BufferHandle, BuildContext, Datum, ParamError, Pass, PassError, PassScope, PassType,
    PrepareContext, PreparedPass, RecordContext, ResourceDesc, SizeRule, Slot, TextureHandle,
    UpdateContext,
};
use lightprop_kit::{self as kit, SceneHandles, Shader, begin_pass, texture_layout};
use lightprop_slicing::features::SOFT_BUFFER;
use lightprop_slicing::{LIGHT_BUFFER, SceneInputs, SlicePlan, features};
use serde::Deserialize;

/// WGSL files this crate owns, for [`lightprop_gpu::ShaderLibrary`].
pub const SHADERS: &[(&str, &str)] = &[(
    "soft_shadow/soft_blur.wgsl",
    include_str!("../../../shaders/soft_shadow/soft_blur.wgsl"),
)];

/// What the feature adds to the shaders of the passes that read it: `feature/soft_shadows.wgsl`,
/// on (feature_soft_shadows.wgsl) where a SoftShadows node is in the pipeline, off
/// (feature_soft_shadows_off.wgsl, hard shadows) where none is.
pub const FEATURE_SHADER: lightprop_frame_graph::FeatureShader =
    lightprop_frame_graph::FeatureShader {
        name: "feature/soft_shadows.wgsl",
        on: include_str!("../../../shaders/soft_shadow/feature_soft_shadows.wgsl"),
        off: include_str!("../../../shaders/soft_shadow/feature_soft_shadows_off.wgsl"),
    };

/// The soft-shadow feature's uniforms, which the `SoftShadows` node writes into its own
/// block (`features::SOFT_SHADOWS_BLOCK`, `soft` in shaders/soft_shadow/feature_soft_shadows.wgsl);
/// [`SoftUniforms::NONE`] for a light without a shape (hard shadows: the light is its centre).
///
/// The virtual light is the area light projected along its propagation direction onto the
/// plane through its centre parallel to the slices (the paper's section 5, which projects
/// along the slice axis; crates/soft_shadow/src/light.rs says why). A light point at offset `y` in
/// that plane sees an occluder at distance `z_o` from the plane (along s) shifted, on the
/// light-buffer plane at `z_ref`, by `(z_ref - s.p) * y * (1/z_o - 1/z_r)` for a receiver at
/// `z_r`: the penumbra is the light's shape scaled by the difference of inverse distances.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct SoftUniforms {
    /// The projected light's two half axes in light-plane coordinates (e1, e2): xy = A, zw =
    /// B. A rectangle is `a A + b B` for a, b in [-1, 1]; a disk `r (cos t A + sin t B)`.
    pub soft_shape: [f32; 4],
    /// x = shape (0: none, hard shadows; 1 rectangle; 2 disk), y = per-slice kernel (0
    /// Gaussian, 1 box of the same variance), zw = the projected light's variance along e1 and
    /// e2 (world units squared).
    pub soft_params: [f32; 4],
    /// x = s.p (the light plane's offset along the slice axis), y = surface samples per axis
    /// (percentage-closer filtering over the light's shape), z = blocker-search samples per
    /// axis, w = most taps on each side of the per-slice blur.
    pub soft_extra: [f32; 4],
    /// The depth the projection drops: xy = the true light's offset along s per unit of each
    /// half axis (a light point `a A + b B` lies `a x + b y` off the plane), zw = the
    /// propagation direction's in-plane lean per unit of s, `(e1.d, e2.d) / (s.d)`: that point
    /// sits at in-plane offset `a A + b B + zw * depth` (percentage-closer filtering places
    /// each light sample at its true position).
    pub soft_depth: [f32; 4],
}

impl SoftUniforms {
    /// Hard shadows: no light shape.
    pub const NONE: SoftUniforms = SoftUniforms {
        soft_shape: [0.0; 4],
        soft_params: [0.0; 4],
        soft_extra: [0.0, 1.0, 1.0, 0.0],
        soft_depth: [0.0; 4],
    };
}

/// Most taps on each side of the per-slice blur (wider kernels take strided taps).
pub const MAX_BLUR_TAPS: u32 = 11;

/// Adds this crate's passes to `registry`.
pub fn register(registry: &mut lightprop_frame_graph::PassRegistry) {
    registry.add::<SoftShadows>();
    registry.add::<SoftShadow>();
    registry.feature_shader(features::SOFT_SHADOWS, FEATURE_SHADER);
}

fn library() -> lightprop_gpu::ShaderLibrary {
    lightprop_kit::shader_library(SHADERS)
}

/// Shape of the per-slice kernel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
pub enum Kernel {
    /// A Gaussian of the owed variance.
    #[default]
    Gaussian,
    /// A box of the same variance (half width sqrt(3) sigma).
    Box,
}

/// Parameters of `SoftShadows`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SoftShadowsParams {
    /// The per-slice kernel's shape.
    #[serde(default)]
    pub kernel: Kernel,
    /// Samples per axis of the light's shape in a surface's percentage-closer filter (n^2
    /// shadow-map tests of 2x2 texels each).
    #[serde(default = "default_surface_samples")]
    pub surface_samples: u32,
    /// Samples per axis of the blocker search before it.
    #[serde(default = "default_blocker_samples")]
    pub blocker_samples: u32,
}

fn default_surface_samples() -> u32 {
    8
}

fn default_blocker_samples() -> u32 {
    4
}

impl Default for SoftShadowsParams {
    fn default() -> Self {
        SoftShadowsParams {
            kernel: Kernel::Gaussian,
            surface_samples: default_surface_samples(),
            blocker_samples: default_blocker_samples(),
        }
    }
}

/// The soft-shadow model of a frame (frame data): what the render summary prints.
#[derive(Clone, Debug, PartialEq)]
pub struct SoftShadowModel {
    pub description: String,
    pub light: VirtualLight,
}

impl Datum for SoftShadowModel {
    const PRODUCER: &'static str = "a SoftShadows node";
}

fn soft_desc(format: wgpu::TextureFormat) -> ResourceDesc {
    ResourceDesc::Texture2d {
        format,
        size: SizeRule::Buffer {
            class: LIGHT_BUFFER,
            scale: 1.0,
        },
    }
}

/// Frame node: the virtual light, its uniforms, and the blocker channel's first state.
pub struct SoftShadows {
    params: SoftShadowsParams,
    format: wgpu::TextureFormat,
}

/// A prepared [`SoftShadows`] node: its parameters and the blocker channel it clears.
struct SoftShadowsPrepared {
    params: SoftShadowsParams,
    output: TextureHandle,
    /// The feature's uniform block and this frame's values for it.
    block: BufferHandle,
    uniforms: SoftUniforms,
}

impl PassType for SoftShadows {
    const NAME: &'static str = "SoftShadows";
    const SCOPE: PassScope = PassScope::Frame;
    const SUMMARY: &'static str = "projects the area light onto the light plane (soft shadows), \
                                   writes its uniforms and seeds the blocker channel";
    type Params = SoftShadowsParams;

    fn new(params: SoftShadowsParams, ctx: &BuildContext<'_>) -> Result<Self, ParamError> {
        if !(1..=16).contains(&params.surface_samples) {
            return Err(ParamError::new(
                "surface_samples",
                format!("{} must lie in 1..=16", params.surface_samples),
            ));
        }
        if !(1..=8).contains(&params.blocker_samples) {
            return Err(ParamError::new(
                "blocker_samples",
                format!("{} must lie in 1..=8", params.blocker_samples),
            ));
        }
        Ok(SoftShadows {
            params,
            format: ctx.renderable(SOFT_BUFFER.0, SOFT_BUFFER.1),
        })
    }

    fn provides(_: &SoftShadowsParams) -> Vec<&'static str> {
        vec![features::SOFT_SHADOWS]
    }
}

impl Pass for SoftShadows {
    fn slots(&self) -> Vec<Slot> {
        vec![
            Slot::input::<SceneInputs>("scene_inputs"),
            Slot::consume::<SlicePlan>("slice_plan"),
            Slot::write("soft", soft_desc(self.format)).resource(SOFT_BUFFER.0),
            kit::feature_block_write(&features::SOFT_SHADOWS_BLOCK),
            Slot::produce::<SoftShadowModel>("soft_model"),
        ]
    }

    fn prepare(&self, ctx: &PrepareContext<'_>) -> Result<Box<dyn PreparedPass>, PassError> {
        Ok(Box::new(SoftShadowsPrepared {
            params: self.params.clone(),
            output: ctx.texture("soft")?,
            block: ctx.buffer(features::SOFT_SHADOWS_BLOCK.resource)?,
            uniforms: SoftUniforms::NONE,
        }))
    }
}

impl PreparedPass for SoftShadowsPrepared {
    fn update(&mut self, ctx: &mut UpdateContext<'_>) -> Result<(), PassError> {
        let inputs = ctx.get::<SceneInputs>()?;
        let plan = ctx.get::<SlicePlan>()?;
        let light = inputs.scene.key_light();
        let lf = &plan.light_frame;
        let v = VirtualLight::new(light, plan.axis, plan.axis, lf.e1, lf.e2);
        let var = v.variance();
        let sp = light.position().map_or(0.0, |p| plan.axis.dot(p));
        let uniforms = SoftUniforms {
            soft_shape: [v.a.x, v.a.y, v.b.x, v.b.y],
            soft_params: [
                v.code(),
                match self.params.kernel {
                    Kernel::Gaussian => 0.0,
                    Kernel::Box => 1.0,
                },
                var.x,
                var.y,
            ],
            soft_extra: [
                sp,
                self.params.surface_samples as f32,
                self.params.blocker_samples as f32,
                MAX_BLUR_TAPS as f32,
            ],
            soft_depth: [v.depth.x, v.depth.y, v.lean.x, v.lean.y],
        };
        let description = describe(&v, light, &self.params);
        self.uniforms = uniforms;
        ctx.put(SoftShadowModel {
            description,
            light: v,
        })
    }

    fn record(&self, ctx: &mut RecordContext<'_>) -> Result<(), PassError> {
        kit::write_feature_block(ctx, self.block, &self.uniforms)?;
        let output = self.output;
        let view = ctx.view(output)?;
        let timestamps = ctx.timestamp_writes();
        // Nothing lost yet; w (how far the channel has been spread) is 0.
        begin_pass(
            ctx.encoder(),
            "soft shadow seed",
            &[(view, wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT))],
            None,
            timestamps,
        );
        Ok(())
    }
}

/// The render summary's line for the model.
fn describe(v: &VirtualLight, light: &lightprop_scene::Light, p: &SoftShadowsParams) -> String {
    let kind = match light {
        lightprop_scene::Light::RectArea { size, .. } => {
            format!("rect light {} x {}", size.0, size.1)
        }
        lightprop_scene::Light::DiskArea { radius, .. } => format!("disk light r {radius}"),
        _ => return "the light is a point: hard shadows".to_owned(),
    };
    let sd = v.variance().map(f32::sqrt);
    format!(
        "{kind}, {:.1} deg from the slices (its depth +-{:.3} placed in the centre's plane), \
         projected sd {:.3} x {:.3}; {:?} kernel per slice, {n}x{n} surface samples",
        v.tilt.to_degrees(),
        v.half_depth,
        sd.x,
        sd.y,
        p.kernel,
        n = p.surface_samples
    )
}

/// Parameters of `SoftShadow` (none yet).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SoftShadowParams {}

/// Per slice, after the light buffer's attenuation: blurs `light_next` and the blocker
/// channel (`soft_buffer` -> `soft_next`, carried by the slice loop) by what their shadows owe
/// at the next slice, and adds this slab's losses to the channel.
pub struct SoftShadow {
    light_format: wgpu::TextureFormat,
    format: wgpu::TextureFormat,
    /// The feature's own uniform block (and the polygons', in mixed scenes).
    features: kit::FeatureGroup,
}

struct BlurGpu {
    /// The x and y blurs; the scratch (light, blocker channel) is the y blur's input.
    blur: kit::SeparableBlur,
    layout: kit::GroupLayout,
    before: TextureHandle,
    after: TextureHandle,
    output: TextureHandle,
    aux_in: TextureHandle,
    aux_out: TextureHandle,
    scene: SceneHandles,
    features: Option<kit::PreparedFeatures>,
}

impl PassType for SoftShadow {
    const NAME: &'static str = "SoftShadow";
    const SCOPE: PassScope = PassScope::PerSlice;
    const SUMMARY: &'static str = "blurs the light buffer by the variance its shadows owe at \
                                   the next slice (soft shadows) and tracks their blockers";
    type Params = SoftShadowParams;
    const REQUIRES: &'static [(&'static str, &'static str)] = &[(
        features::SOFT_SHADOWS,
        "add the virtual light it blurs by, a SoftShadows node in the frame list, e.g. \
         `Node(name: \"soft\", pass: SoftShadows(kernel: Gaussian))`",
    )];

    fn new(_: SoftShadowParams, ctx: &BuildContext<'_>) -> Result<Self, ParamError> {
        Ok(SoftShadow {
            features: kit::FeatureGroup::of(
                ctx,
                &[features::SOFT_SHADOWS_BLOCK, features::POLYGONS_BLOCK],
            ),
            light_format: ctx.format(LIGHT_BUFFER, wgpu::TextureFormat::Rgba16Float),
            format: ctx.renderable(SOFT_BUFFER.0, SOFT_BUFFER.1),
        })
    }
}

impl Pass for SoftShadow {
    fn carries(&self) -> Vec<(&'static str, &'static str)> {
        vec![("soft_in", "soft_out")]
    }

    fn slots(&self) -> Vec<Slot> {
        let light = ResourceDesc::Texture2d {
            format: self.light_format,
            size: SizeRule::Buffer {
                class: LIGHT_BUFFER,
                scale: 1.0,
            },
        };
        let mut slots = kit::scene_slots(true);
        slots.extend([
            Slot::consume::<SoftShadowModel>("soft_model"),
            Slot::read("before", light).resource("light_buffer"),
            Slot::modify("light", light).resource("light_next"),
            Slot::read("soft_in", soft_desc(self.format)).resource(SOFT_BUFFER.0),
            Slot::write("soft_out", soft_desc(self.format)).resource("soft_next"),
        ]);
        slots.extend(self.features.slots());
        slots
    }

    fn prepare(&self, ctx: &PrepareContext<'_>) -> Result<Box<dyn PreparedPass>, PassError> {
        let device = ctx.device();
        let scene = SceneHandles::new(ctx, true)?;
        let layout = texture_layout(device, "soft shadow inputs", 5, false);
        let features = self.features.prepare(ctx)?;
        let mut layouts = scene.layouts(ctx)?;
        layouts.push(Some(layout.get()));
        layouts.extend(features.as_ref().map(|f| Some(f.layout())));
        let shader = Shader::new(ctx, &library(), "soft_shadow/soft_blur.wgsl")?;
        let light_format = ctx.format("light").unwrap_or(self.light_format);
        let format = ctx.format("soft_out").unwrap_or(self.format);
        let targets = [kit::target(light_format), kit::target(format)];
        let [x, y] = kit::fullscreen_pipelines(
            ctx,
            &shader,
            &layouts,
            [("fs_x", &targets), ("fs_y", &targets)],
        )?;

        let size = ctx
            .size("soft_out")
            .ok_or_else(|| PassError::new("slot `soft_out` has no size"))?;
        let blur = kit::SeparableBlur::new(
            device,
            "soft shadow",
            (x, y),
            size,
            &[
                ("soft shadow light scratch", light_format),
                ("soft shadow blocker scratch", format),
            ],
            wgpu::Color::TRANSPARENT,
        );
        Ok(Box::new(BlurGpu {
            blur,
            layout,
            before: ctx.texture("before")?,
            after: ctx.input_texture("light")?,
            output: ctx.texture("light")?,
            aux_in: ctx.texture("soft_in")?,
            aux_out: ctx.texture("soft_out")?,
            scene,
            features,
        }))
    }
}

impl PreparedPass for BlurGpu {
    fn update(&mut self, ctx: &mut UpdateContext<'_>) -> Result<(), PassError> {
        ctx.get::<SoftShadowModel>()?;
        Ok(())
    }

    fn record(&self, ctx: &mut RecordContext<'_>) -> Result<(), PassError> {
        let gpu = self;
        let before = ctx.view(gpu.before)?;
        let after = ctx.view(gpu.after)?;
        let aux_start = ctx.view(gpu.aux_in)?;
        let group = |light: &wgpu::TextureView, aux: &wgpu::TextureView| {
            let bindings = [light, aux, before, after, aux_start].map(kit::Bind::View);
            gpu.layout.group(ctx.device(), "soft shadow", &bindings)
        };
        let first = group(after, aux_start);
        let scratch = gpu.blur.scratch();
        let second = group(&scratch[0], &scratch[1]);
        let blocks = gpu.features.as_ref().map(|f| f.group(ctx)).transpose()?;
        let mut scene = gpu.scene.groups(ctx)?;
        scene.features = blocks.as_ref();
        let output = ctx.view(gpu.output)?;
        let aux_out = ctx.view(gpu.aux_out)?;
        gpu.blur
            .record(ctx, &scene, [&first, &second], &[output, aux_out]);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lightprop_kit::gpu::{scene_layout_entries, slice_layout_entries};

    #[test]
    fn blur_pipelines_fit_their_layouts() {
        // The blur runs only where the feature is on (its node needs a SoftShadows node).
        let [on, _] = kit::feature_shader_variants();
        let lib = library().with(&on);
        let (scene, slice) = (scene_layout_entries(), slice_layout_entries());
        let own = kit::texture_layout_entries(5, false);
        let blocks = kit::feature_layout_entries(&[features::SOFT_SHADOWS_BLOCK]);
        for fs in ["fs_x", "fs_y"] {
            kit::check_bindings(
                &lib,
                "soft_shadow/soft_blur.wgsl",
                ("vs", fs),
                &[Some(&scene), Some(&slice), Some(&own), Some(&blocks)],
            )
            .unwrap_or_else(|e| panic!("{e}"));
            // Without group 3 the feature's uniforms are unbound, and the check says so.
            let e = kit::check_bindings(
                &lib,
                "soft_shadow/soft_blur.wgsl",
                ("vs", fs),
                &[Some(&scene), Some(&slice), Some(&own)],
            )
            .unwrap_err()
            .to_string();
            assert!(e.contains("@group(3) @binding(0)"), "{e}");
        }
    }

    #[test]
    fn soft_uniforms_match_the_feature_module() {
        let [on, _] = kit::feature_shader_variants();
        let lib = library().with(&on);
        lightprop_gpu::assert_mirrors!(
            lib,
            "soft_shadow/soft_blur.wgsl",
            "SoftUniforms",
            SoftUniforms {
                soft_shape,
                soft_params,
                soft_extra,
                soft_depth
            }
        );
        assert!(std::mem::size_of::<SoftUniforms>() as u64 <= kit::FEATURE_BLOCK_BYTES);
    }
}
