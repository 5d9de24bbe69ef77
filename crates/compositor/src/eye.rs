use crate::common::{
    SURFACE_INPUTS, begin_pass, draw_slice, render_pipeline, scene_groups, scene_layouts,
    slice_polygons, surface_slots, texture_group, texture_layout,
};
use lightprop_frame_graph::{
    Pass, PassError, PipelineSettings, PrepareContext, RecordContext, ResourceDesc, SizeRule, Slot,
};
use lightprop_slicing::SliceOrder;
use lightprop_slicing::gpu::FrameData;
use serde::{Deserialize, Serialize};

/// Parameters of `EyeComposite`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EyeCompositeParams {
    /// Mixed scenes: composite the polygon fragments of each slice's interval too (opaque ones
    /// from the prepass's G-buffer with opacity 1, semi-transparent ones drawn clipped to the
    /// interval), and draw the medium only in front of opaque surfaces.
    #[serde(default)]
    pub surfaces: bool,
}

/// Composites one slab into the eye buffer, per slice.
pub struct EyeComposite {
    settings: PipelineSettings,
    surfaces: bool,
    gpu: Option<EyeGpu>,
}

/// A pipeline per slice order.
struct Ordered {
    front_to_back: wgpu::RenderPipeline,
    back_to_front: wgpu::RenderPipeline,
}

impl Ordered {
    fn get(&self, order: SliceOrder) -> &wgpu::RenderPipeline {
        match order {
            SliceOrder::FrontToBack => &self.front_to_back,
            SliceOrder::BackToFront => &self.back_to_front,
        }
    }
}

struct EyeGpu {
    slab: Ordered,
    /// Semi-transparent polygons (mixed scenes only).
    polygons: Option<Ordered>,
    inputs: wgpu::BindGroupLayout,
}

impl EyeComposite {
    /// A pass for the pipeline's buffer formats.
    pub fn new(params: &EyeCompositeParams, settings: &PipelineSettings) -> Self {
        EyeComposite {
            settings: *settings,
            surfaces: params.surfaces,
            gpu: None,
        }
    }

    fn inputs(&self) -> Vec<&'static str> {
        let mut v = vec!["light"];
        if self.surfaces {
            v.extend(SURFACE_INPUTS);
        }
        v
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
        let mut slots = vec![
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
        ];
        if self.surfaces {
            slots.extend(surface_slots());
        }
        slots
    }

    fn prepare(&mut self, ctx: &PrepareContext<'_>) -> Result<(), PassError> {
        let names = self.inputs();
        let inputs = texture_layout(ctx.device(), "eye inputs", names.len() as u32, false);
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
        let shader = if self.surfaces {
            "compositor/eye_mixed.wgsl"
        } else {
            "compositor/eye_composite.wgsl"
        };
        let ordered = |entries| -> Result<Ordered, PassError> {
            Ok(Ordered {
                front_to_back: render_pipeline(
                    ctx,
                    shader,
                    entries,
                    &layouts,
                    &target(SliceOrder::FrontToBack),
                )?,
                back_to_front: render_pipeline(
                    ctx,
                    shader,
                    entries,
                    &layouts,
                    &target(SliceOrder::BackToFront),
                )?,
            })
        };
        let slab = ordered(("vs", "fs"))?;
        let polygons = if self.surfaces {
            Some(ordered(("vs_polygon", "fs_polygon"))?)
        } else {
            None
        };
        self.gpu = Some(EyeGpu {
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
            .unwrap_or_else(|| panic!("EyeComposite recorded before prepare"));
        let data: &FrameData = ctx.frame_data();
        let order = data.plan.order;
        let inputs = texture_group(ctx, &gpu.inputs, &self.inputs(), None);
        let polygons = gpu
            .polygons
            .as_ref()
            .map(|p| p.get(order))
            .zip(slice_polygons(ctx));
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
        draw_slice(
            &mut pass,
            (scene, slice, &inputs),
            gpu.slab.get(order),
            polygons,
        );
    }
}
