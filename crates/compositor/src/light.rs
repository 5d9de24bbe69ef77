use crate::common::{
    begin_pass, blendable, depth_slot, draw_slice, fullscreen_pipeline, render_pipeline,
    scene_groups, scene_layouts, slice_polygons, texture_group, texture_layout,
};
use lightprop_frame_graph::{
    Pass, PassError, PipelineSettings, PrepareContext, RecordContext, ResourceDesc, SizeRule, Slot,
};
use serde::{Deserialize, Serialize};

/// Parameters of `LightSeed`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightSeedParams {
    /// Mixed scenes: cut the light buffer's polygon channel (alpha) where a region-1 polygon
    /// blocks the light ray (reads the prepass's `light_depth`).
    #[serde(default)]
    pub occluders: bool,
}

/// Fills the light buffer with full transmittance before the first slice (and, with
/// `occluders`, the shadow of region-1 polygons in its alpha channel).
pub struct LightSeed {
    settings: PipelineSettings,
    occluders: bool,
    gpu: Option<(wgpu::RenderPipeline, wgpu::BindGroupLayout)>,
}

impl LightSeed {
    /// A pass for the pipeline's light-buffer format.
    pub fn new(params: &LightSeedParams, settings: &PipelineSettings) -> Self {
        LightSeed {
            settings: *settings,
            occluders: params.occluders,
            gpu: None,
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
        let mut slots =
            vec![Slot::write("light", light_desc(&self.settings)).resource("light_buffer")];
        if self.occluders {
            slots.push(Slot::external("scene"));
            slots.push(depth_slot());
        }
        slots
    }

    fn prepare(&mut self, ctx: &PrepareContext<'_>) -> Result<(), PassError> {
        if !self.occluders {
            return Ok(());
        }
        let inputs = texture_layout(ctx.device(), "light seed inputs", 1, false);
        let mut layouts = scene_layouts(ctx, false)?;
        layouts.push(Some(&inputs));
        let format = ctx.format("light").unwrap_or(self.settings.light_format);
        let target = [Some(wgpu::ColorTargetState {
            format,
            blend: None,
            write_mask: wgpu::ColorWrites::ALL,
        })];
        let pipeline = fullscreen_pipeline(ctx, "compositor/light_seed.wgsl", &layouts, &target)?;
        self.gpu = Some((pipeline, inputs));
        Ok(())
    }

    fn record(&self, ctx: &mut RecordContext<'_>) {
        let inputs = self
            .gpu
            .as_ref()
            .map(|(p, layout)| (p, texture_group(ctx, layout, &["light_depth"], None)));
        let scene = inputs.as_ref().map(|_| scene_groups(ctx).0);
        let view = ctx.view("light");
        let timestamps = ctx.timestamp_writes();
        let mut pass = begin_pass(
            ctx.encoder(),
            "light seed",
            &[(view, wgpu::LoadOp::Clear(wgpu::Color::WHITE))],
            timestamps,
        );
        if let (Some((pipeline, group)), Some(scene)) = (&inputs, scene) {
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, scene, &[]);
            pass.set_bind_group(2, group, &[]);
            pass.draw(0..3, 0..1);
        }
    }
}

/// Parameters of `LightAttenuate`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightAttenuateParams {
    /// Mixed scenes: also composite the polygons of each slice's interval into the light
    /// buffer: opaque ones (first hits in the prepass's `light_depth`) into its alpha channel,
    /// semi-transparent ones by multiplying rgb by 1 - opacity per layer.
    #[serde(default)]
    pub occluders: bool,
}

/// Attenuates every light ray by the slab it crosses, per slice (ping-pong).
pub struct LightAttenuate {
    settings: PipelineSettings,
    occluders: bool,
    gpu: Option<LightGpu>,
}

struct LightGpu {
    slab: wgpu::RenderPipeline,
    /// Semi-transparent polygons, multiplied in; `None` where the light-buffer format cannot
    /// blend on this device (the renderer then refuses scenes that need it).
    polygons: Option<wgpu::RenderPipeline>,
    inputs: wgpu::BindGroupLayout,
}

impl LightAttenuate {
    /// A pass for the pipeline's light-buffer format.
    pub fn new(params: &LightAttenuateParams, settings: &PipelineSettings) -> Self {
        LightAttenuate {
            settings: *settings,
            occluders: params.occluders,
            gpu: None,
        }
    }
}

impl Pass for LightAttenuate {
    fn slots(&self) -> Vec<Slot> {
        let mut slots = vec![
            Slot::external("scene"),
            Slot::external("slice"),
            Slot::read("light_in", light_desc(&self.settings)).resource("light_buffer"),
            Slot::write("light_out", light_desc(&self.settings)).resource("light_next"),
        ];
        if self.occluders {
            slots.push(depth_slot());
        }
        slots
    }

    fn prepare(&mut self, ctx: &PrepareContext<'_>) -> Result<(), PassError> {
        let n = if self.occluders { 2 } else { 1 };
        let inputs = texture_layout(ctx.device(), "light inputs", n, false);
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
        let shader = "compositor/light_attenuate.wgsl";
        let fs = if self.occluders { "fs_occluders" } else { "fs" };
        let slab = render_pipeline(ctx, shader, ("vs", fs), &layouts, &target)?;
        let polygons = if self.occluders && blendable(ctx.device(), format) {
            let multiply = wgpu::BlendComponent {
                src_factor: wgpu::BlendFactor::Zero,
                dst_factor: wgpu::BlendFactor::Src,
                operation: wgpu::BlendOperation::Add,
            };
            let target = [Some(wgpu::ColorTargetState {
                format,
                blend: Some(wgpu::BlendState {
                    color: multiply,
                    alpha: multiply,
                }),
                write_mask: wgpu::ColorWrites::ALL,
            })];
            Some(render_pipeline(
                ctx,
                shader,
                ("vs_polygon", "fs_polygon"),
                &layouts,
                &target,
            )?)
        } else {
            None
        };
        self.gpu = Some(LightGpu {
            slab,
            polygons,
            inputs,
        });
        Ok(())
    }

    fn record(&self, ctx: &mut RecordContext<'_>) {
        let gpu = self
            .gpu
            .as_ref()
            .unwrap_or_else(|| panic!("LightAttenuate recorded before prepare"));
        let names: &[&str] = if self.occluders {
            &["light_in", "light_depth"]
        } else {
            &["light_in"]
        };
        let inputs = texture_group(ctx, &gpu.inputs, names, None);
        let polygons = gpu.polygons.as_ref().zip(slice_polygons(ctx));
        let (scene, slice) = scene_groups(ctx);
        let view = ctx.view("light_out");
        let timestamps = ctx.timestamp_writes();
        let mut pass = begin_pass(
            ctx.encoder(),
            "light attenuate",
            &[(view, wgpu::LoadOp::Clear(wgpu::Color::WHITE))],
            timestamps,
        );
        draw_slice(&mut pass, (scene, slice, &inputs), &gpu.slab, polygons);
    }
}
