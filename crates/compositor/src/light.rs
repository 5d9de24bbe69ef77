use crate::common::{
    begin_pass, fullscreen_pipeline, scene_groups, scene_layouts, texture_group, texture_layout,
};
use lightprop_frame_graph::{
    Pass, PassError, PipelineSettings, PrepareContext, RecordContext, ResourceDesc, SizeRule, Slot,
};
use serde::{Deserialize, Serialize};

/// Parameters of `LightSeed` (none yet).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightSeedParams {}

/// Fills the light buffer with full transmittance before the first slice.
pub struct LightSeed {
    settings: PipelineSettings,
}

impl LightSeed {
    /// A pass for the pipeline's light-buffer format.
    pub fn new(_params: &LightSeedParams, settings: &PipelineSettings) -> Self {
        LightSeed {
            settings: *settings,
        }
    }
}

fn light_desc(settings: &PipelineSettings) -> ResourceDesc {
    ResourceDesc::Texture2d {
        format: settings.light_format,
        size: SizeRule::LightBuffer { scale: 1.0 },
    }
}

impl Pass for LightSeed {
    fn slots(&self) -> Vec<Slot> {
        vec![Slot::write("light", light_desc(&self.settings)).resource("light_buffer")]
    }

    fn prepare(&mut self, _ctx: &PrepareContext<'_>) -> Result<(), PassError> {
        Ok(())
    }

    fn record(&self, ctx: &mut RecordContext<'_>) {
        let view = ctx.view("light");
        let timestamps = ctx.timestamp_writes();
        begin_pass(
            ctx.encoder(),
            "light seed",
            &[(view, wgpu::LoadOp::Clear(wgpu::Color::WHITE))],
            timestamps,
        );
    }
}

/// Parameters of `LightAttenuate` (none yet).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightAttenuateParams {}

/// Attenuates every light ray by the slab it crosses, per slice (ping-pong).
pub struct LightAttenuate {
    settings: PipelineSettings,
    gpu: Option<(wgpu::RenderPipeline, wgpu::BindGroupLayout)>,
}

impl LightAttenuate {
    /// A pass for the pipeline's light-buffer format.
    pub fn new(_params: &LightAttenuateParams, settings: &PipelineSettings) -> Self {
        LightAttenuate {
            settings: *settings,
            gpu: None,
        }
    }
}

impl Pass for LightAttenuate {
    fn slots(&self) -> Vec<Slot> {
        vec![
            Slot::external("scene"),
            Slot::external("slice"),
            Slot::read("light_in", light_desc(&self.settings)).resource("light_buffer"),
            Slot::write("light_out", light_desc(&self.settings)).resource("light_next"),
        ]
    }

    fn prepare(&mut self, ctx: &PrepareContext<'_>) -> Result<(), PassError> {
        let inputs = texture_layout(ctx.device(), "light inputs", 1, false);
        let mut layouts = scene_layouts(ctx, true)?;
        layouts.push(Some(&inputs));
        let format = ctx
            .format("light_out")
            .unwrap_or(self.settings.light_format);
        let target = [Some(wgpu::ColorTargetState {
            format,
            blend: None,
            write_mask: wgpu::ColorWrites::ALL,
        })];
        let pipeline =
            fullscreen_pipeline(ctx, "compositor/light_attenuate.wgsl", &layouts, &target)?;
        self.gpu = Some((pipeline, inputs));
        Ok(())
    }

    fn record(&self, ctx: &mut RecordContext<'_>) {
        let (pipeline, layout) = self
            .gpu
            .as_ref()
            .unwrap_or_else(|| panic!("LightAttenuate recorded before prepare"));
        let inputs = texture_group(ctx, layout, &["light_in"], None);
        let (scene, slice) = scene_groups(ctx);
        let view = ctx.view("light_out");
        let timestamps = ctx.timestamp_writes();
        let mut pass = begin_pass(
            ctx.encoder(),
            "light attenuate",
            &[(view, wgpu::LoadOp::Clear(wgpu::Color::WHITE))],
            timestamps,
        );
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, scene, &[]);
        if let Some((group, offset)) = slice {
            pass.set_bind_group(1, group, &[offset]);
        }
        pass.set_bind_group(2, &inputs, &[]);
        pass.draw(0..3, 0..1);
    }
}
