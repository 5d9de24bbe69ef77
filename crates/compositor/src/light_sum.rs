//! `LightSum`: the light loop's accumulating slot.

use crate::common::{Formats, library};
use lightprop_frame_graph::{
    BuildContext, ParamError, Pass, PassError, PassScope, PassType, PrepareContext, PreparedPass,
    RecordContext, Slot, SweepStep, TextureHandle,
};
use lightprop_kit::{self as kit, Shader, begin_pass, texture_group, texture_layout};
use serde::{Deserialize, Serialize};

/// Parameters of `LightSum` (none).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightSumParams {}

/// Adds this light sweep's eye buffer (`radiance`, premultiplied radiance and alpha) into
/// `sum`, which the light loop clears once before its first sweep: `sum.rgb += w * rgb` with
/// the run's weight `w` (`SweepStep`: 1, or a flip blend's part), and `sum.a += w * a` for
/// the first sweep only, so that Resolve composites the background once, behind the first
/// sweep's transmittance (every sweep sees the same medium). It belongs inside a `LightLoop`,
/// whose executor supplies the `SweepStep`. Blending needs a blendable eye format (Rgba32Float with `FLOAT32_BLENDABLE`).
pub struct LightSum {
    formats: Formats,
}

struct LightSumGpu {
    pipeline: wgpu::RenderPipeline,
    layout: kit::GroupLayout,
    radiance: TextureHandle,
    sum: TextureHandle,
}

impl PassType for LightSum {
    const NAME: &'static str = "LightSum";
    const SCOPE: PassScope = PassScope::Frame;
    const SUMMARY: &'static str =
        "adds a light sweep's eye buffer, weighted, into the light loop's sum (`light_sum`)";
    type Params = LightSumParams;

    fn new(_: LightSumParams, ctx: &BuildContext<'_>) -> Result<Self, ParamError> {
        Ok(LightSum {
            formats: Formats::new(ctx),
        })
    }
}

impl Pass for LightSum {
    fn slots(&self) -> Vec<Slot> {
        vec![
            Slot::input::<SweepStep>("sweep_step"),
            Slot::read("radiance", self.formats.eye()).resource("eye_buffer"),
            Slot::accumulate("sum", self.formats.eye(), wgpu::Color::TRANSPARENT)
                .resource("light_sum"),
        ]
    }

    fn prepare(&self, ctx: &PrepareContext<'_>) -> Result<Box<dyn PreparedPass>, PassError> {
        let device = ctx.device();
        let format = ctx.format("sum").unwrap_or(self.formats.eye);
        if !kit::blendable(device, format) {
            return Err(PassError::new(format!(
                "the eye buffer's format {format:?} cannot be blended on this adapter, so the \
                 sweeps cannot be summed: give the eye class a blendable format \
                 (`buffers: {{\"eye\": (format: Rgba16Float)}}`)"
            )));
        }
        let layout = texture_layout(device, "light sum input", 1, false);
        let add = wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::Constant,
            dst_factor: wgpu::BlendFactor::One,
            operation: wgpu::BlendOperation::Add,
        };
        // Groups 0 and 1 (the scene's) are declared by the shared vertex shader's include,
        // not used: only the input group is bound.
        let pipeline = kit::fullscreen_pipeline(
            ctx,
            &Shader::new(ctx, &library(), "compositor/light_sum.wgsl")?,
            &[None, None, Some(layout.get())],
            &[Some(wgpu::ColorTargetState {
                format,
                blend: Some(wgpu::BlendState {
                    color: add,
                    alpha: add,
                }),
                write_mask: wgpu::ColorWrites::ALL,
            })],
        )?;
        Ok(Box::new(LightSumGpu {
            pipeline,
            layout,
            radiance: ctx.texture("radiance")?,
            sum: ctx.texture("sum")?,
        }))
    }
}

impl PreparedPass for LightSumGpu {
    fn record(&self, ctx: &mut RecordContext<'_>) -> Result<(), PassError> {
        let step = ctx.get::<SweepStep>()?;
        let w = step.weight;
        let alpha = if step.sweep == 0 { w } else { 0.0 };
        let input = texture_group(ctx, &self.layout, &[self.radiance], None)?;
        let sum = ctx.view(self.sum)?;
        let timestamps = ctx.timestamp_writes();
        let mut pass = begin_pass(
            ctx.encoder(),
            "light sum",
            &[(sum, wgpu::LoadOp::Load)],
            None,
            timestamps,
        );
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(2, &input, &[]);
        pass.set_blend_constant(wgpu::Color {
            r: f64::from(w),
            g: f64::from(w),
            b: f64::from(w),
            a: f64::from(alpha),
        });
        pass.draw(0..3, 0..1);
        Ok(())
    }
}
