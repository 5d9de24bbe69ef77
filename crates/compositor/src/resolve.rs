use crate::common::{
    begin_pass, fullscreen_pipeline, scene_groups, scene_layouts, texture_group, texture_layout,
};
use bytemuck::{Pod, Zeroable};
use lightprop_frame_graph::{
    ParamError, Pass, PassError, PipelineSettings, PrepareContext, RecordContext, ResourceDesc,
    SizeRule, Slot,
};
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
    _pad: [u32; 2],
}

/// Composites the eye buffer over the background and writes the display image (`output`,
/// sRGB-encoded RGBA8) and linear radiance (`hdr`, in the eye buffer's format).
pub struct Resolve {
    params: ResolveParams,
    settings: PipelineSettings,
    gpu: Option<(wgpu::RenderPipeline, wgpu::BindGroupLayout, wgpu::Buffer)>,
}

impl Resolve {
    /// A resolve with the given display transform.
    pub fn new(params: &ResolveParams, settings: &PipelineSettings) -> Self {
        Resolve {
            params: params.clone(),
            settings: *settings,
            gpu: None,
        }
    }
}

impl Pass for Resolve {
    fn slots(&self) -> Vec<Slot> {
        let image = |format| ResourceDesc::Texture2d {
            format,
            size: SizeRule::Image { scale: 1.0 },
        };
        vec![
            Slot::external("scene"),
            Slot::read("eye", image(self.settings.eye_format)).resource("eye_buffer"),
            Slot::write("output", image(wgpu::TextureFormat::Rgba8Unorm)).sink(),
            // Linear radiance at the eye buffer's precision.
            Slot::write("hdr", image(self.settings.eye_format)).sink(),
        ]
    }

    fn prepare(&mut self, ctx: &PrepareContext<'_>) -> Result<(), PassError> {
        let device = ctx.device();
        let inputs = texture_layout(device, "resolve inputs", 1, true);
        let mut layouts = scene_layouts(ctx, false)?;
        layouts.push(Some(&inputs));
        let target = |format| {
            Some(wgpu::ColorTargetState {
                format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })
        };
        let pipeline = fullscreen_pipeline(
            ctx,
            "compositor/resolve.wgsl",
            &layouts,
            &[
                target(wgpu::TextureFormat::Rgba8Unorm),
                target(ctx.format("hdr").unwrap_or(self.settings.eye_format)),
            ],
        )?;
        let tonemap = match self.params.tonemap {
            Tonemap::Linear => 0,
            Tonemap::Reinhard => 1,
            Tonemap::Aces => 2,
        };
        let uniform = ResolveUniform {
            exposure_scale: self.params.exposure.exp2(),
            tonemap,
            _pad: [0; 2],
        };
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("resolve params"),
            size: std::mem::size_of::<ResolveUniform>() as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        ctx.queue()
            .write_buffer(&buffer, 0, bytemuck::bytes_of(&uniform));
        self.gpu = Some((pipeline, inputs, buffer));
        Ok(())
    }

    fn record(&self, ctx: &mut RecordContext<'_>) {
        let (pipeline, layout, buffer) = self
            .gpu
            .as_ref()
            .unwrap_or_else(|| panic!("Resolve recorded before prepare"));
        let inputs = texture_group(ctx, layout, &["eye"], Some(buffer));
        let (scene, _) = scene_groups(ctx);
        let (output, hdr) = (ctx.view("output"), ctx.view("hdr"));
        let timestamps = ctx.timestamp_writes();
        let clear = wgpu::LoadOp::Clear(wgpu::Color::BLACK);
        let mut pass = begin_pass(
            ctx.encoder(),
            "resolve",
            &[(output, clear), (hdr, clear)],
            timestamps,
        );
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, scene, &[]);
        pass.set_bind_group(2, &inputs, &[]);
        pass.draw(0..3, 0..1);
    }
}
