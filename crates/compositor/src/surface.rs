use crate::common::{
    Formats, exit_slot, library, scatter_slot, soft_slot, surface_handles, surface_slots,
};
use lightprop_frame_graph::{
    BuildContext, ParamError, Pass, PassError, PassScope, PassType, PrepareContext, PreparedPass,
    RecordContext, Slot, TextureHandle,
};
use lightprop_kit::{
    self as kit, FeatureGroup, PipelineDesc, PreparedFeatures, SceneHandles, Shader, begin_pass,
    render_pipeline, texture_group, texture_layout,
};
use lightprop_slicing::features;
use lightprop_slicing::features::{LIGHT_DEPTH, LIGHT_EXIT};
use serde::{Deserialize, Serialize};

/// Parameters of `SurfaceShade`: none. With a `Scattering` node, region-3 surfaces also
/// receive the scattering model's final scattered light (`scatter_next`, after the last
/// slice; region 1 lies before the medium and gets none); with a `SoftShadows` node, they
/// read the final light buffer blurred by what their shadows still owe at their depth (the
/// final blocker channel, `soft_next`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceShadeParams {}

/// After the slices: shades the opaque surfaces of regions 1 and 3 in one step and places
/// them in front of or behind the slices' result (paper section 4.1). Writes `eye_surfaces`.
pub struct SurfaceShade {
    formats: Formats,
    /// The final scattered channel's read slot, with a `Scattering` node.
    scattered: Option<Slot>,
    /// The final blocker channel's read slot, with a `SoftShadows` node.
    soft: Option<Slot>,
    /// The feature blocks the shader reads (scattering's, soft shadows' and the polygons').
    features: FeatureGroup,
}

struct SurfaceGpu {
    pipeline: wgpu::RenderPipeline,
    layout: kit::GroupLayout,
    /// light, the four prepass outputs, eye, scattered, soft, exit (the shader's binding
    /// order).
    inputs: Vec<TextureHandle>,
    output: TextureHandle,
    scene: SceneHandles,
    features: Option<PreparedFeatures>,
}

impl PassType for SurfaceShade {
    const NAME: &'static str = "SurfaceShade";
    const SCOPE: PassScope = PassScope::Frame;
    const SUMMARY: &'static str =
        "shades region-1 and region-3 surfaces after the slices and composites them";
    type Params = SurfaceShadeParams;

    fn new(_: SurfaceShadeParams, ctx: &BuildContext<'_>) -> Result<Self, ParamError> {
        Ok(SurfaceShade {
            features: FeatureGroup::of(
                ctx,
                &[
                    features::SCATTERING_BLOCK,
                    features::SOFT_SHADOWS_BLOCK,
                    features::POLYGONS_BLOCK,
                ],
            ),
            formats: Formats::new(ctx),
            scattered: ctx
                .has_feature(features::SCATTERING)
                .then(|| scatter_slot(ctx, "scattered", "scatter_next")),
            soft: ctx
                .has_feature(features::SOFT_SHADOWS)
                .then(|| soft_slot(ctx, "soft", "soft_next")),
        })
    }
}

impl Pass for SurfaceShade {
    fn slots(&self) -> Vec<Slot> {
        let mut slots = kit::scene_slots(false);
        slots.extend([
            // The final light buffer: the carried state after the last slice.
            Slot::read("light", self.formats.light()).resource("light_next"),
            Slot::read("eye", self.formats.eye()).resource("eye_buffer"),
            Slot::write("eye_out", self.formats.eye()).resource("eye_surfaces"),
        ]);
        slots.extend(surface_slots(&self.formats));
        slots.extend(self.scattered);
        if self.soft.is_some() {
            slots.extend(self.soft);
            slots.push(exit_slot(&self.formats));
        }
        slots.extend(self.features.slots());
        slots
    }

    fn prepare(&self, ctx: &PrepareContext<'_>) -> Result<Box<dyn PreparedPass>, PassError> {
        let mut inputs = vec![ctx.texture("light")?];
        inputs.extend(surface_handles(ctx)?);
        inputs.push(ctx.texture("eye")?);
        // The scattered channel, or the light buffer in its place (then not read).
        inputs.push(if self.scattered.is_some() {
            ctx.texture("scattered")?
        } else {
            inputs[0]
        });
        if self.soft.is_some() {
            inputs.extend([ctx.texture("soft")?, ctx.texture(LIGHT_EXIT.0)?]);
        } else {
            inputs.extend([inputs[0], ctx.texture(LIGHT_DEPTH.0)?]);
        }
        let scene = SceneHandles::new(ctx, false)?;
        let layout = texture_layout(ctx.device(), "surface inputs", inputs.len() as u32, false);
        let features = self.features.prepare(ctx)?;
        let mut layouts = scene.layouts(ctx)?;
        layouts.push(Some(layout.get()));
        layouts.extend(features.as_ref().map(|f| Some(f.layout())));
        let format = ctx.format("eye_out").unwrap_or(self.formats.eye);
        let pipeline = render_pipeline(
            ctx,
            &Shader::new(ctx, &library(), "compositor/surface_shade.wgsl")?,
            &PipelineDesc {
                entries: ("vs", "fs"),
                layouts: &layouts,
                targets: &[kit::target(format)],
                depth: None,
                constants: &[],
            },
        )?;
        Ok(Box::new(SurfaceGpu {
            pipeline,
            layout,
            inputs,
            output: ctx.texture("eye_out")?,
            scene,
            features,
        }))
    }
}

impl PreparedPass for SurfaceGpu {
    fn record(&self, ctx: &mut RecordContext<'_>) -> Result<(), PassError> {
        let gpu = self;
        let inputs = texture_group(ctx, &gpu.layout, &gpu.inputs, None)?;
        let blocks = gpu.features.as_ref().map(|f| f.group(ctx)).transpose()?;
        let mut scene = gpu.scene.groups(ctx)?;
        scene.features = blocks.as_ref();
        let view = ctx.view(gpu.output)?;
        let timestamps = ctx.timestamp_writes();
        let mut pass = begin_pass(
            ctx.encoder(),
            "surface shade",
            &[(view, wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT))],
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
