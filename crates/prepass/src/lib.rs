//! The polygon prepass (paper section 4.1, first stage): opaque meshes rasterized once per
//! frame, before any light is known.
//!
//! - From the eye, into the G-buffer: `gbuffer_position` (world position, w = 1 where a
//!   surface is), `gbuffer_normal` (shading normal, w = opacity) and `gbuffer_albedo`.
//! - From the light, into `light_depth`: per light ray of the light-depth map (the slicing's
//!   light plane, over every mesh), the s.x of the first opaque hit; 3.0e38 where none.
//!
//! Semi-transparent meshes are not drawn here: the compositor draws them slice by slice, from
//! the eye and from the light, clipped to each slice's interval.

use lightprop_frame_graph::{
    Pass, PassError, PipelineSettings, PrepareContext, RecordContext, ResourceDesc, SizeRule, Slot,
};
use lightprop_slicing::gpu::FrameData;
use serde::{Deserialize, Serialize};

/// WGSL files this crate owns, for [`lightprop_gpu::ShaderLibrary`].
pub const SHADERS: &[(&str, &str)] = &[
    (
        "prepass/gbuffer.wgsl",
        include_str!("../../../shaders/prepass/gbuffer.wgsl"),
    ),
    (
        "prepass/light_depth.wgsl",
        include_str!("../../../shaders/prepass/light_depth.wgsl"),
    ),
];

/// Value of `light_depth` where no opaque polygon lies along the light ray.
pub const NO_HIT: f64 = 3.0e38;

/// Format of the depth attachments the prepass uses internally.
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Parameters of `PolygonPrepass`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolygonPrepassParams {
    /// Texels per side of the square light-depth map (the shadow z-buffer).
    #[serde(default = "default_depth_size")]
    pub light_depth_size: u32,
    /// Triangles per cluster for the region classifier.
    #[serde(default = "default_cluster")]
    pub cluster_triangles: u32,
    /// Skip slices that hold no medium and no semi-transparent polygon (exact: such slices
    /// change nothing).
    #[serde(default = "yes")]
    pub skip_empty_slices: bool,
    /// Region classification. With `false` (an ablation) the slices cover every mesh and
    /// none is skipped: all polygons are region 2, composited slice by slice, as a slicer
    /// without regions would have to.
    #[serde(default = "yes")]
    pub regions: bool,
    /// Polygon shadows: with `false` the light-depth map is left empty and every shadow
    /// z-buffer test passes (the unshadowed baseline).
    #[serde(default = "yes")]
    pub shadows: bool,
    /// Shadow-map depth bias and normal offset, in light-depth texels.
    #[serde(default = "default_bias")]
    pub depth_bias: f32,
    #[serde(default = "default_offset")]
    pub normal_offset: f32,
}

fn default_depth_size() -> u32 {
    2048
}
fn default_cluster() -> u32 {
    256
}
fn yes() -> bool {
    true
}
fn default_bias() -> f32 {
    1.0
}
fn default_offset() -> f32 {
    1.5
}

impl Default for PolygonPrepassParams {
    fn default() -> Self {
        PolygonPrepassParams {
            light_depth_size: default_depth_size(),
            cluster_triangles: default_cluster(),
            skip_empty_slices: true,
            regions: true,
            shadows: true,
            depth_bias: default_bias(),
            normal_offset: default_offset(),
        }
    }
}

impl PolygonPrepassParams {
    /// Check ranges.
    pub fn validate(&self) -> Result<(), lightprop_frame_graph::ParamError> {
        use lightprop_frame_graph::ParamError;
        if !(16..=8192).contains(&self.light_depth_size) {
            return Err(ParamError::new(
                "light_depth_size",
                format!("{} must lie in 16..=8192 texels", self.light_depth_size),
            ));
        }
        if self.cluster_triangles == 0 {
            return Err(ParamError::new("cluster_triangles", "must be at least 1"));
        }
        for (name, v) in [
            ("depth_bias", self.depth_bias),
            ("normal_offset", self.normal_offset),
        ] {
            if !(v.is_finite() && (0.0..=64.0).contains(&v)) {
                return Err(ParamError::new(
                    name,
                    format!("{v} must lie in [0, 64] texels"),
                ));
            }
        }
        Ok(())
    }
}

/// The polygon prepass node.
pub struct PolygonPrepass {
    params: PolygonPrepassParams,
    gpu: Option<PrepassGpu>,
}

struct PrepassGpu {
    gbuffer: wgpu::RenderPipeline,
    light: wgpu::RenderPipeline,
    eye_depth: wgpu::TextureView,
    light_depth: wgpu::TextureView,
}

impl PolygonPrepass {
    /// A prepass with `params`.
    pub fn new(params: &PolygonPrepassParams, _settings: &PipelineSettings) -> Self {
        PolygonPrepass {
            params: params.clone(),
            gpu: None,
        }
    }
}

/// G-buffer slots and formats, in attachment order.
const GBUFFER: [(&str, wgpu::TextureFormat); 3] = [
    ("gbuffer_position", wgpu::TextureFormat::Rgba32Float),
    ("gbuffer_normal", wgpu::TextureFormat::Rgba16Float),
    ("gbuffer_albedo", wgpu::TextureFormat::Rgba8Unorm),
];

fn depth_view(device: &wgpu::Device, label: &str, size: wgpu::Extent3d) -> wgpu::TextureView {
    device
        .create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        })
        .create_view(&Default::default())
}

fn pipeline(
    ctx: &PrepareContext<'_>,
    shader: &str,
    layout: &wgpu::BindGroupLayout,
    targets: &[Option<wgpu::ColorTargetState>],
) -> Result<wgpu::RenderPipeline, PassError> {
    let device = ctx.device();
    let module = lightprop_gpu::ShaderLibrary::new(&[lightprop_slicing::SHADERS, SHADERS])
        .module(device, shader)
        .map_err(|e| PassError::new(format!("shader {shader}: {e}")))?;
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(shader),
        bind_group_layouts: &[Some(layout)],
        immediate_size: 0,
    });
    Ok(
        device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(shader),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState {
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs"),
                compilation_options: Default::default(),
                targets,
            }),
            multiview_mask: None,
            cache: None,
        }),
    )
}

fn target(format: wgpu::TextureFormat) -> Option<wgpu::ColorTargetState> {
    Some(wgpu::ColorTargetState {
        format,
        blend: None,
        write_mask: wgpu::ColorWrites::ALL,
    })
}

impl Pass for PolygonPrepass {
    fn slots(&self) -> Vec<Slot> {
        let image = |format| ResourceDesc::Texture2d {
            format,
            size: SizeRule::Image { scale: 1.0 },
        };
        let mut slots = vec![Slot::external("scene")];
        slots.extend(GBUFFER.iter().map(|(name, f)| Slot::write(name, image(*f))));
        slots.push(Slot::write(
            "light_depth",
            ResourceDesc::Texture2d {
                format: wgpu::TextureFormat::R32Float,
                size: SizeRule::Fixed {
                    width: self.params.light_depth_size,
                    height: self.params.light_depth_size,
                },
            },
        ));
        slots
    }

    fn prepare(&mut self, ctx: &PrepareContext<'_>) -> Result<(), PassError> {
        let scene = ctx
            .external_layout("scene")
            .ok_or_else(|| PassError::new("the caller supplied no layout for external `scene`"))?;
        let formats: Vec<_> = GBUFFER
            .iter()
            .map(|(name, f)| target(ctx.format(name).unwrap_or(*f)))
            .collect();
        let gbuffer = pipeline(ctx, "prepass/gbuffer.wgsl", scene, &formats)?;
        let light = pipeline(
            ctx,
            "prepass/light_depth.wgsl",
            scene,
            &[target(wgpu::TextureFormat::R32Float)],
        )?;
        let size = |slot| {
            ctx.size(slot)
                .ok_or_else(|| PassError::new(format!("slot `{slot}` has no size")))
        };
        let eye_depth = depth_view(ctx.device(), "prepass eye depth", size("gbuffer_position")?);
        let light_depth = depth_view(ctx.device(), "prepass light depth", size("light_depth")?);
        self.gpu = Some(PrepassGpu {
            gbuffer,
            light,
            eye_depth,
            light_depth,
        });
        Ok(())
    }

    fn record(&self, ctx: &mut RecordContext<'_>) {
        let gpu = self
            .gpu
            .as_ref()
            .unwrap_or_else(|| panic!("PolygonPrepass recorded before prepare"));
        let data: &FrameData = ctx.frame_data();
        let vertices = data.opaque_vertices;
        let scene = ctx
            .external("scene")
            .bind_group
            .as_ref()
            .unwrap_or_else(|| panic!("external `scene` has no bind group"));
        let views: Vec<&wgpu::TextureView> = GBUFFER.iter().map(|(n, _)| ctx.view(n)).collect();
        let light_view = ctx.view("light_depth");
        let timestamps = ctx.timestamp_writes();
        let encoder = ctx.encoder();
        {
            let attachments: Vec<_> = views
                .iter()
                .map(|view| {
                    Some(wgpu::RenderPassColorAttachment {
                        view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                            store: wgpu::StoreOp::Store,
                        },
                    })
                })
                .collect();
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("prepass g-buffer"),
                color_attachments: &attachments,
                depth_stencil_attachment: Some(depth_attachment(&gpu.eye_depth)),
                timestamp_writes: timestamps,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            if vertices > 0 {
                pass.set_pipeline(&gpu.gbuffer);
                pass.set_bind_group(0, scene, &[]);
                pass.draw(0..vertices, 0..1);
            }
        }
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("prepass light depth"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: light_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: NO_HIT,
                        g: 0.0,
                        b: 0.0,
                        a: 1.0,
                    }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(depth_attachment(&gpu.light_depth)),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        if vertices > 0 && self.params.shadows {
            pass.set_pipeline(&gpu.light);
            pass.set_bind_group(0, scene, &[]);
            pass.draw(0..vertices, 0..1);
        }
    }
}

fn depth_attachment(view: &wgpu::TextureView) -> wgpu::RenderPassDepthStencilAttachment<'_> {
    wgpu::RenderPassDepthStencilAttachment {
        view,
        depth_ops: Some(wgpu::Operations {
            load: wgpu::LoadOp::Clear(1.0),
            store: wgpu::StoreOp::Discard,
        }),
        stencil_ops: None,
    }
}
