use crate::common::{
    begin_pass, fullscreen_pipeline, scene_groups, scene_layouts, texture_group, texture_layout,
};
use lightprop_frame_graph::{
    Pass, PassError, PipelineSettings, PrepareContext, RecordContext, ResourceDesc, SizeRule, Slot,
};
use lightprop_slicing::SliceOrder;
use lightprop_slicing::gpu::FrameData;
use serde::{Deserialize, Serialize};

/// Parameters of `EyeComposite` (none yet; the struct keeps the RON form `EyeComposite()`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EyeCompositeParams {}

/// Composites one slab into the eye buffer, per slice.
pub struct EyeComposite {
    settings: PipelineSettings,
    gpu: Option<EyeGpu>,
}

struct EyeGpu {
    front_to_back: wgpu::RenderPipeline,
    back_to_front: wgpu::RenderPipeline,
    inputs: wgpu::BindGroupLayout,
}

impl EyeComposite {
    /// A pass for the pipeline's buffer formats.
    pub fn new(_params: &EyeCompositeParams, settings: &PipelineSettings) -> Self {
        EyeComposite {
            settings: *settings,
            gpu: None,
        }
    }
}

fn blend(order: SliceOrder) -> wgpu::BlendState {
    let c = match order {
        // dst += (1 - dst.a) * src: the new slab lies behind what is already there.
        SliceOrder::FrontToBack => wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::OneMinusDstAlpha,
            dst_factor: wgpu::BlendFactor::One,
            operation: wgpu::BlendOperation::Add,
        },
        // dst = src + (1 - src.a) * dst: the new slab lies in front.
        SliceOrder::BackToFront => wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::One,
            dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
            operation: wgpu::BlendOperation::Add,
        },
    };
    wgpu::BlendState { color: c, alpha: c }
}

impl Pass for EyeComposite {
    fn slots(&self) -> Vec<Slot> {
        vec![
            Slot::external("scene"),
            Slot::external("slice"),
            Slot::read(
                "light",
                ResourceDesc::Texture2d {
                    format: self.settings.light_format,
                    size: SizeRule::LightBuffer { scale: 1.0 },
                },
            )
            .resource("light_buffer"),
            Slot::accumulate(
                "eye",
                ResourceDesc::Texture2d {
                    format: self.settings.eye_format,
                    size: SizeRule::Image { scale: 1.0 },
                },
                wgpu::Color::TRANSPARENT,
            )
            .resource("eye_buffer"),
        ]
    }

    fn prepare(&mut self, ctx: &PrepareContext<'_>) -> Result<(), PassError> {
        let inputs = texture_layout(ctx.device(), "eye inputs", 1, false);
        let mut layouts = scene_layouts(ctx, true)?;
        layouts.push(Some(&inputs));
        let format = ctx.format("eye").unwrap_or(self.settings.eye_format);
        let target = |order| {
            [Some(wgpu::ColorTargetState {
                format,
                blend: Some(blend(order)),
                write_mask: wgpu::ColorWrites::ALL,
            })]
        };
        let front_to_back = fullscreen_pipeline(
            ctx,
            "compositor/eye_composite.wgsl",
            &layouts,
            &target(SliceOrder::FrontToBack),
        )?;
        let back_to_front = fullscreen_pipeline(
            ctx,
            "compositor/eye_composite.wgsl",
            &layouts,
            &target(SliceOrder::BackToFront),
        )?;
        self.gpu = Some(EyeGpu {
            front_to_back,
            back_to_front,
            inputs,
        });
        Ok(())
    }

    fn record(&self, ctx: &mut RecordContext<'_>) {
        let gpu = self
            .gpu
            .as_ref()
            .unwrap_or_else(|| panic!("EyeComposite recorded before prepare"));
        let data: &FrameData = ctx.frame_data();
        let pipeline = match data.plan.order {
            SliceOrder::FrontToBack => &gpu.front_to_back,
            SliceOrder::BackToFront => &gpu.back_to_front,
        };
        let inputs = texture_group(ctx, &gpu.inputs, &["light"], None);
        let (scene, slice) = scene_groups(ctx);
        let view = ctx.view("eye");
        let rect = ctx
            .slice()
            .and_then(|s| data.eye_rects.get(s.index as usize).copied());
        let timestamps = ctx.timestamp_writes();
        let mut pass = begin_pass(
            ctx.encoder(),
            "eye composite",
            &[(view, wgpu::LoadOp::Load)],
            timestamps,
        );
        // Only the pixels slice k's polygon covers can composite anything.
        if let Some([x, y, w, h]) = rect {
            if w == 0 || h == 0 {
                return;
            }
            pass.set_scissor_rect(x, y, w, h);
        }
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, scene, &[]);
        if let Some((group, offset)) = slice {
            pass.set_bind_group(1, group, &[offset]);
        }
        pass.set_bind_group(2, &inputs, &[]);
        pass.draw(0..3, 0..1);
    }
}
