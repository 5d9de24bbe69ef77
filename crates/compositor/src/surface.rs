use crate::common::{
    SURFACE_INPUTS, begin_pass, fullscreen_pipeline, scene_groups, scene_layouts, surface_slots,
    texture_group, texture_layout,
};
use lightprop_frame_graph::{
    Pass, PassError, PipelineSettings, PrepareContext, RecordContext, ResourceDesc, SizeRule, Slot,
};
use serde::{Deserialize, Serialize};

/// Parameters of `SurfaceShade` (none yet).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceShadeParams {}

/// After the slices: shades the opaque surfaces of regions 1 and 3 in one step and places
/// them in front of or behind the slices' result (paper section 4.1). Writes `eye_surfaces`.
pub struct SurfaceShade {
    settings: PipelineSettings,
    gpu: Option<(wgpu::RenderPipeline, wgpu::BindGroupLayout)>,
}

impl SurfaceShade {
    /// A pass for the pipeline's buffer formats.
    pub fn new(_params: &SurfaceShadeParams, settings: &PipelineSettings) -> Self {
        SurfaceShade {
            settings: *settings,
            gpu: None,
        }
    }
}

const INPUTS: [&str; 6] = [
    "light",
    SURFACE_INPUTS[0],
    SURFACE_INPUTS[1],
    SURFACE_INPUTS[2],
    SURFACE_INPUTS[3],
    "eye",
];

impl Pass for SurfaceShade {
    fn slots(&self) -> Vec<Slot> {
        let image = ResourceDesc::Texture2d {
            format: self.settings.eye_format,
            size: SizeRule::Image { scale: 1.0 },
        };
        let mut slots = vec![
            Slot::external("scene"),
            // The final light buffer: the carried state after the last slice.
            Slot::read(
                "light",
                ResourceDesc::Texture2d {
                    format: self.settings.light_format,
                    size: SizeRule::LightBuffer { scale: 1.0 },
                },
            )
            .resource("light_next"),
            Slot::read("eye", image).resource("eye_buffer"),
            Slot::write("eye_out", image).resource("eye_surfaces"),
        ];
        slots.extend(surface_slots());
        slots
    }

    fn prepare(&mut self, ctx: &PrepareContext<'_>) -> Result<(), PassError> {
        let inputs = texture_layout(ctx.device(), "surface inputs", INPUTS.len() as u32, false);
        let mut layouts = scene_layouts(ctx, false)?;
        layouts.push(Some(&inputs));
        let format = ctx.format("eye_out").unwrap_or(self.settings.eye_format);
        let target = [Some(wgpu::ColorTargetState {
            format,
            blend: None,
            write_mask: wgpu::ColorWrites::ALL,
        })];
        let pipeline =
            fullscreen_pipeline(ctx, "compositor/surface_shade.wgsl", &layouts, &target)?;
        self.gpu = Some((pipeline, inputs));
        Ok(())
    }

    fn record(&self, ctx: &mut RecordContext<'_>) {
        let (pipeline, layout) = self
            .gpu
            .as_ref()
            .unwrap_or_else(|| panic!("SurfaceShade recorded before prepare"));
        let inputs = texture_group(ctx, layout, &INPUTS, None);
        let (scene, _) = scene_groups(ctx);
        let view = ctx.view("eye_out");
        let timestamps = ctx.timestamp_writes();
        let mut pass = begin_pass(
            ctx.encoder(),
            "surface shade",
            &[(view, wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT))],
            timestamps,
        );
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, scene, &[]);
        pass.set_bind_group(2, &inputs, &[]);
        pass.draw(0..3, 0..1);
    }
}
