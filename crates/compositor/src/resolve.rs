use crate::common::{Formats, library};
use bytemuck::{Pod, Zeroable};
use lightprop_frame_graph::{
    BuildContext, ParamError, Pass, PassError, PassScope, PassType, PrepareContext, PreparedPass,
    RecordContext, ResourceDesc, SizeRule, Slot, TextureHandle,
};
use lightprop_kit::{self as kit, SceneHandles, Shader, begin_pass, texture_group, texture_layout};
use lightprop_metrics::Tonemap;
use serde::{Deserialize, Serialize};

/// Parameters of `Resolve`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResolveParams {
    /// Display transform applied after exposure.
    #[serde(default)]
    pub tonemap: Tonemap,
    /// Exposure in stops: radiance is scaled by 2^exposure before the tonemap.
    #[serde(default)]
    pub exposure: f32,
}

impl Default for ResolveParams {
    fn default() -> Self {
        ResolveParams {
            tonemap: Tonemap::default(),
            exposure: 0.0,
        }
    }
}

impl ResolveParams {
    /// Check ranges.
    pub fn validate(&self) -> Result<(), ParamError> {
        if !(self.exposure.is_finite() && self.exposure.abs() <= 32.0) {
            return Err(ParamError::new(
                "exposure",
                format!("{} stops is outside [-32, 32]", self.exposure),
            ));
        }
        Ok(())
    }
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct ResolveUniform {
    exposure_scale: f32,
    tonemap: u32,
    /// Eye-buffer texels per image pixel along x and y (the eye class's supersampling).
    eye_per_pixel: [f32; 2],
}

/// Composites the eye buffer over the background and writes the display image (`output`,
/// sRGB-encoded RGBA8) and linear radiance (`hdr`, in the eye buffer's format), both the
/// image's size. An eye buffer of another size (the eye class's `scale`: supersampling) is
/// box-filtered to it, each eye texel weighted by the part of its area a pixel covers. It is
/// the frame's only tonemapper: a `LightLoop` sums the lights' radiance before it
/// (`LightSum`), so every frame, however many lights, is tonemapped here once.
pub struct Resolve {
    params: ResolveParams,
    formats: Formats,
}

struct ResolveGpu {
    pipeline: wgpu::RenderPipeline,
    layout: kit::GroupLayout,
    uniform: wgpu::Buffer,
    eye: TextureHandle,
    output: TextureHandle,
    hdr: TextureHandle,
    scene: SceneHandles,
}

impl PassType for Resolve {
    const NAME: &'static str = "Resolve";
    const SCOPE: PassScope = PassScope::Frame;
    const SUMMARY: &'static str =
        "adds the background, applies exposure and the tonemap; writes `output` and `hdr`";
    type Params = ResolveParams;

    fn new(params: ResolveParams, ctx: &BuildContext<'_>) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Resolve {
            params,
            formats: Formats::new(ctx),
        })
    }
}

impl Pass for Resolve {
    fn slots(&self) -> Vec<Slot> {
        let image = |format| ResourceDesc::Texture2d {
            format,
            size: SizeRule::Image { scale: 1.0 },
        };
        let mut slots = kit::scene_slots(false);
        slots.extend([
            Slot::read("eye", self.formats.eye()).resource("eye_buffer"),
            Slot::write("output", image(wgpu::TextureFormat::Rgba8Unorm)).sink(),
            // Linear radiance at the eye buffer's precision.
            Slot::write("hdr", image(self.formats.eye)).sink(),
        ]);
        slots
    }

    fn prepare(&self, ctx: &PrepareContext<'_>) -> Result<Box<dyn PreparedPass>, PassError> {
        let device = ctx.device();
        let scene = SceneHandles::new(ctx, false)?;
        let layout = texture_layout(device, "resolve inputs", 1, true);
        let mut layouts = scene.layouts(ctx)?;
        layouts.push(Some(layout.get()));
        let extent = |slot| {
            ctx.size(slot)
                .map(|e| [e.width as f32, e.height as f32])
                .ok_or_else(|| PassError::new(format!("slot `{slot}` has no texture size")))
        };
        let (eye, image) = (extent("eye")?, extent("output")?);
        let eye_per_pixel = [eye[0] / image[0], eye[1] / image[1]];
        let supersampled = eye != image;
        let pipeline = kit::render_pipeline(
            ctx,
            &Shader::new(ctx, &library(), "compositor/resolve.wgsl")?,
            &kit::PipelineDesc {
                entries: ("vs", "fs"),
                layouts: &layouts,
                targets: &[
                    kit::target(wgpu::TextureFormat::Rgba8Unorm),
                    kit::target(ctx.format("hdr").unwrap_or(self.formats.eye)),
                ],
                depth: None,
                constants: &[("SUPERSAMPLED", f64::from(u8::from(supersampled)))],
            },
        )?;
        let tonemap = match self.params.tonemap {
            Tonemap::Linear => 0,
            Tonemap::Reinhard => 1,
            Tonemap::Aces => 2,
        };
        let values = ResolveUniform {
            exposure_scale: self.params.exposure.exp2(),
            tonemap,
            eye_per_pixel,
        };
        let uniform = kit::params_buffer(ctx, "resolve params", bytemuck::bytes_of(&values));
        Ok(Box::new(ResolveGpu {
            pipeline,
            layout,
            uniform,
            eye: ctx.texture("eye")?,
            output: ctx.texture("output")?,
            hdr: ctx.texture("hdr")?,
            scene,
        }))
    }
}

impl PreparedPass for ResolveGpu {
    fn record(&self, ctx: &mut RecordContext<'_>) -> Result<(), PassError> {
        let gpu = self;
        let inputs = texture_group(ctx, &gpu.layout, &[gpu.eye], Some(&gpu.uniform))?;
        let scene = gpu.scene.groups(ctx)?;
        let (output, hdr) = (ctx.view(gpu.output)?, ctx.view(gpu.hdr)?);
        let timestamps = ctx.timestamp_writes();
        let clear = wgpu::LoadOp::Clear(wgpu::Color::BLACK);
        let mut pass = begin_pass(
            ctx.encoder(),
            "resolve",
            &[(output, clear), (hdr, clear)],
            None,
            timestamps,
        );
        pass.set_pipeline(&gpu.pipeline);
        scene.set(&mut pass);
        pass.set_bind_group(2, &inputs, &[]);
        pass.draw(0..3, 0..1);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolve_params_match_the_wgsl_struct() {
        let [_, off] = lightprop_kit::feature_shader_variants();
        lightprop_gpu::assert_mirrors!(
            library().with(&off),
            "compositor/resolve.wgsl",
            "ResolveParams",
            ResolveUniform {
                exposure_scale,
                tonemap,
                eye_per_pixel
            }
        );
    }
}
