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
    BuildContext, ParamError, Pass, PassError, PassScope, PassType, PrepareContext, PreparedPass,
    RecordContext, ResourceDesc, SizeRule, Slot, TextureHandle, UpdateContext,
};
use lightprop_kit::gpu::SliceDraws;
use lightprop_kit::{self as kit, PipelineDesc, SceneHandles, Shader, begin_pass, render_pipeline};
use lightprop_scene::Camera;
use lightprop_slicing::features::{GBUFFER, LIGHT_ALBEDO, LIGHT_DEPTH, LIGHT_EXIT};
use lightprop_slicing::{SceneInputs, SlicePlan, features};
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

/// Adds this crate's passes to `registry`.
pub fn register(registry: &mut lightprop_frame_graph::PassRegistry) {
    registry
        .add::<PolygonPrepass>()
        .feature_shader(features::POLYGONS, FEATURE_SHADER);
}

/// What the feature adds to the shaders of the passes that draw or shade meshes:
/// `feature/polygons.wgsl`, on (feature_polygons.wgsl, the prepass's uniforms) where a
/// PolygonPrepass node is in the pipeline, off (feature_polygons_off.wgsl, the uniforms of a
/// scene without meshes as constants) where none is.
pub const FEATURE_SHADER: lightprop_frame_graph::FeatureShader =
    lightprop_frame_graph::FeatureShader {
        name: "feature/polygons.wgsl",
        on: include_str!("../../../shaders/prepass/feature_polygons.wgsl"),
        off: include_str!("../../../shaders/prepass/feature_polygons_off.wgsl"),
    };

/// Parameters of `PolygonPrepass`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolygonPrepassParams {
    /// Texels per side of the square light-depth map (the shadow z-buffer).
    #[serde(default = "default_depth_size")]
    pub light_depth_size: u32,
    /// Polygon shadows: with `false` the light-depth map is left empty and every shadow
    /// z-buffer test passes (the unshadowed baseline).
    #[serde(default = "yes")]
    pub shadows: bool,
    /// Also keep the nearest back-facing opaque hit per light ray (`light_exit`, where the ray
    /// leaves the first closed mesh it meets; meshes wound outward): soft shadows take it as
    /// a second occluder layer, so a closed mesh shadows as a solid. Not written in files: on
    /// exactly when the pipeline has a `SoftShadows` node.
    #[serde(skip)]
    pub exits: bool,
    /// Also keep the first opaque hit's albedo times its cosine to the light per light ray
    /// (`light_albedo`), what it reflects: the surface bounce reads it. Not written in files:
    /// on exactly when the pipeline has a `SurfaceBounce` node.
    #[serde(skip)]
    pub albedo: bool,
    /// Shadow-map depth bias and normal offset, in light-depth texels.
    #[serde(default = "default_bias")]
    pub depth_bias: f32,
    #[serde(default = "default_offset")]
    pub normal_offset: f32,
}

fn default_depth_size() -> u32 {
    2048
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
            shadows: true,
            exits: false,
            albedo: false,
            depth_bias: default_bias(),
            normal_offset: default_offset(),
        }
    }
}

impl PolygonPrepassParams {
    /// Check ranges.
    pub fn validate(&self) -> Result<(), ParamError> {
        if !(16..=8192).contains(&self.light_depth_size) {
            return Err(ParamError::new(
                "light_depth_size",
                format!("{} must lie in 16..=8192 texels", self.light_depth_size),
            ));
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

/// The polygon feature's uniforms, which the `PolygonPrepass` node writes into its own block
/// (`features::POLYGONS_BLOCK`, `polygons` in shaders/prepass/feature_polygons.wgsl); without a
/// prepass the shaders read [`PolygonUniforms::NONE`] as constants
/// (feature_polygons_off.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable, PartialEq)]
pub struct PolygonUniforms {
    /// Light-depth map rectangle on the light plane: uv_min.xy, 1 / (uv_max - uv_min).xy.
    pub depth_rect: [f32; 4],
    /// Light-depth map texels: w, h, 1/w, 1/h.
    pub depth_size: [f32; 4],
    /// World size of one light-depth texel on the light plane, depth bias in texels, normal
    /// offset in texels, 1 when the scene has meshes.
    pub depth_params: [f32; 4],
    /// Surfaces with s.x <= x are region 1 (shaded before the slices), s.x > y region 3
    /// (after them); z = eye near plane, w = eye far plane of the polygon prepass.
    pub surface_range: [f32; 4],
    /// s.x range the light-depth attachment maps onto [0, 1] (x, y).
    pub depth_range: [f32; 4],
}

impl PolygonUniforms {
    /// No meshes: no depth map, every surface range empty.
    pub const NONE: PolygonUniforms = PolygonUniforms {
        depth_rect: [0.0, 0.0, 1.0, 1.0],
        depth_size: [1.0, 1.0, 1.0, 1.0],
        depth_params: [0.0; 4],
        surface_range: [f32::MAX, f32::MAX, 0.01, 100.0],
        depth_range: [0.0, 1.0, 0.0, 0.0],
    };
}

/// The polygon prepass node.
pub struct PolygonPrepass {
    params: PolygonPrepassParams,
    /// G-buffer formats in attachment order, and the light-depth map's: the preferred ones,
    /// or 16-bit fallbacks where the adapter cannot render 32-bit float.
    gbuffer: [wgpu::TextureFormat; 3],
    depth_format: wgpu::TextureFormat,
}

struct PrepassGpu {
    params: PolygonPrepassParams,
    gbuffer: wgpu::RenderPipeline,
    light: wgpu::RenderPipeline,
    eye_depth: wgpu::TextureView,
    light_depth: wgpu::TextureView,
    targets: Vec<TextureHandle>,
    light_target: TextureHandle,
    /// With `albedo`: the light-albedo map, written by the light pass beside the depth.
    albedo_target: Option<TextureHandle>,
    /// With `exits`: the nearest-back-face pipeline, its depth view and target.
    exit: Option<(wgpu::RenderPipeline, wgpu::TextureView, TextureHandle)>,
    scene: SceneHandles,
    /// The feature's uniform block (written here, read by its own shaders too) and this
    /// frame's values for it.
    features: Option<kit::PreparedFeatures>,
    block: lightprop_frame_graph::BufferHandle,
    uniforms: PolygonUniforms,
}

impl PassType for PolygonPrepass {
    const NAME: &'static str = "PolygonPrepass";
    const SCOPE: PassScope = PassScope::Frame;
    const SUMMARY: &'static str = "rasterizes opaque meshes into the eye G-buffer and the \
                                   light-space first-hit depth; writes the polygon uniforms";
    type Params = PolygonPrepassParams;

    fn new(mut params: PolygonPrepassParams, ctx: &BuildContext<'_>) -> Result<Self, ParamError> {
        params.validate()?;
        params.exits = ctx.has_feature(features::SOFT_SHADOWS);
        params.albedo = ctx.has_feature(features::SURFACE_BOUNCE);
        Ok(PolygonPrepass {
            params,
            gbuffer: GBUFFER.map(|(name, f)| ctx.renderable(name, f)),
            depth_format: ctx.renderable(LIGHT_DEPTH.0, LIGHT_DEPTH.1),
        })
    }

    fn provides(params: &PolygonPrepassParams) -> Vec<&'static str> {
        let mut provided = vec![features::POLYGONS];
        if params.shadows {
            provided.push(features::POLYGON_SHADOWS);
        }
        provided
    }
}

fn depth_view(device: &wgpu::Device, label: &str, size: wgpu::Extent3d) -> wgpu::TextureView {
    kit::depth_target(device, label, Some(size), DEPTH_FORMAT)
}

fn pipeline(
    ctx: &PrepareContext<'_>,
    shader: &str,
    entries: (&str, &str),
    layouts: &[Option<kit::Layout<'_>>],
    targets: &[Option<wgpu::ColorTargetState>],
    depth_compare: wgpu::CompareFunction,
) -> Result<wgpu::RenderPipeline, PassError> {
    render_pipeline(
        ctx,
        &Shader::new(ctx, &lightprop_kit::shader_library(SHADERS), shader)?,
        &PipelineDesc {
            entries,
            layouts,
            targets,
            depth: Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(depth_compare),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            constants: &[],
        },
    )
}

/// Eye near and far planes of the prepass, around `bounds`.
fn eye_depth_range(camera: &Camera, bounds: &lightprop_scene::Aabb) -> (f32, f32) {
    let (_, _, fwd) = camera.basis();
    let eye = camera.eye();
    let (lo, hi) = bounds
        .corners()
        .iter()
        .map(|c| (*c - eye).dot(fwd))
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), z| {
            (a.min(z), b.max(z))
        });
    let far = (hi * 1.01).max(1e-3);
    let near = match camera {
        Camera::Orthographic { .. } => lo.min(0.0) - 0.01 * far,
        Camera::Perspective { .. } => (lo * 0.99).max(far * 1e-5),
    };
    (near, far)
}

impl Pass for PolygonPrepass {
    fn slots(&self) -> Vec<Slot> {
        // The G-buffer is eye-space: the eye class's size (supersampled where it is).
        let image = lightprop_slicing::eye_texture;
        let mut slots = kit::scene_slots(false);
        slots.extend([
            Slot::input::<SceneInputs>("scene_inputs"),
            Slot::consume::<SlicePlan>("slice_plan"),
            Slot::consume::<SliceDraws>("slice_draws"),
            kit::feature_block_write(&features::POLYGONS_BLOCK),
        ]);
        slots.extend(
            GBUFFER
                .iter()
                .zip(self.gbuffer)
                .map(|((name, _), f)| Slot::write(name, image(f))),
        );
        let depth_map = ResourceDesc::Texture2d {
            format: self.depth_format,
            size: SizeRule::Fixed {
                width: self.params.light_depth_size,
                height: self.params.light_depth_size,
            },
        };
        slots.push(Slot::write(LIGHT_DEPTH.0, depth_map));
        if self.params.exits {
            slots.push(Slot::write(LIGHT_EXIT.0, depth_map));
        }
        if self.params.albedo {
            let albedo_map = ResourceDesc::Texture2d {
                format: LIGHT_ALBEDO.1,
                size: SizeRule::Fixed {
                    width: self.params.light_depth_size,
                    height: self.params.light_depth_size,
                },
            };
            slots.push(Slot::write(LIGHT_ALBEDO.0, albedo_map));
        }
        slots
    }

    fn prepare(&self, ctx: &PrepareContext<'_>) -> Result<Box<dyn PreparedPass>, PassError> {
        let scene = SceneHandles::new(ctx, false)?;
        // Group 0 and the feature's own block (group 3; the prepass's shaders read it too).
        let features = kit::FeatureGroup::of_provider(&[features::POLYGONS_BLOCK]).prepare(ctx)?;
        let layouts = [
            Some(SceneHandles::scene_layout(ctx)?),
            None,
            None,
            features.as_ref().map(|f| f.layout()),
        ];
        let layout = &layouts[..];
        let formats: Vec<_> = GBUFFER
            .iter()
            .zip(self.gbuffer)
            .map(|((name, _), f)| kit::target(ctx.format(name).unwrap_or(f)))
            .collect();
        let less = wgpu::CompareFunction::Less;
        let main = ("vs", "fs");
        let gbuffer = pipeline(ctx, "prepass/gbuffer.wgsl", main, layout, &formats, less)?;
        let light = if self.params.albedo {
            let targets = [kit::target(self.depth_format), kit::target(LIGHT_ALBEDO.1)];
            let entries = ("vs_albedo", "fs_albedo");
            pipeline(
                ctx,
                "prepass/light_depth.wgsl",
                entries,
                layout,
                &targets,
                less,
            )?
        } else {
            let targets = [kit::target(self.depth_format)];
            pipeline(
                ctx,
                "prepass/light_depth.wgsl",
                main,
                layout,
                &targets,
                less,
            )?
        };
        let size = |slot| {
            ctx.size(slot)
                .ok_or_else(|| PassError::new(format!("slot `{slot}` has no size")))
        };
        let eye_depth = depth_view(ctx.device(), "prepass eye depth", size("gbuffer_position")?);
        let light_depth = depth_view(ctx.device(), "prepass light depth", size(LIGHT_DEPTH.0)?);
        let targets = GBUFFER
            .iter()
            .map(|(n, _)| ctx.texture(n))
            .collect::<Result<Vec<_>, _>>()?;
        let exit = if self.params.exits {
            let pipeline = pipeline(
                ctx,
                "prepass/light_depth.wgsl",
                ("vs_faces", "fs_exit"),
                layout,
                &[kit::target(self.depth_format)],
                less,
            )?;
            let view = depth_view(ctx.device(), "prepass light exit", size(LIGHT_EXIT.0)?);
            Some((pipeline, view, ctx.texture(LIGHT_EXIT.0)?))
        } else {
            None
        };
        Ok(Box::new(PrepassGpu {
            params: self.params.clone(),
            gbuffer,
            light,
            eye_depth,
            light_depth,
            targets,
            light_target: ctx.texture(LIGHT_DEPTH.0)?,
            albedo_target: if self.params.albedo {
                Some(ctx.texture(LIGHT_ALBEDO.0)?)
            } else {
                None
            },
            exit,
            scene,
            block: ctx.buffer(features::POLYGONS_BLOCK.resource)?,
            features,
            uniforms: PolygonUniforms::NONE,
        }))
    }
}

impl PreparedPass for PrepassGpu {
    fn update(&mut self, ctx: &mut UpdateContext<'_>) -> Result<(), PassError> {
        let inputs = ctx.get::<SceneInputs>()?;
        let plan = ctx.get::<SlicePlan>()?;
        let draws = ctx.get::<SliceDraws>()?;
        let bounds = inputs.scene_bounds(plan);
        let depth = lightprop_regions::light_depth_frame(plan, &bounds);
        let side = self.params.light_depth_size;
        let shadows = self.params.shadows && draws.opaque_vertices > 0;
        let (near, far) = eye_depth_range(&inputs.scene.camera, &bounds);
        let (lo, hi) = draws.surface_range.unwrap_or((f32::MAX, f32::MAX));
        let uniforms = PolygonUniforms {
            depth_rect: depth.rect_uniform(),
            depth_size: [
                side as f32,
                side as f32,
                1.0 / side as f32,
                1.0 / side as f32,
            ],
            depth_params: [
                depth.texel_size((side, side)),
                self.params.depth_bias,
                self.params.normal_offset,
                if shadows { 1.0 } else { 0.0 },
            ],
            surface_range: [lo, hi, near, far],
            depth_range: [depth.z_lo, depth.z_hi, 0.0, 0.0],
        };
        self.uniforms = uniforms;
        Ok(())
    }

    fn record(&self, ctx: &mut RecordContext<'_>) -> Result<(), PassError> {
        let gpu = self;
        kit::write_feature_block(ctx, gpu.block, &gpu.uniforms)?;
        let vertices = ctx.get::<SliceDraws>()?.opaque_vertices;
        let blocks = gpu.features.as_ref().map(|f| f.group(ctx)).transpose()?;
        let mut scene = gpu.scene.groups(ctx)?;
        scene.features = blocks.as_ref();
        let views = gpu
            .targets
            .iter()
            .map(|&t| ctx.view(t))
            .collect::<Result<Vec<_>, _>>()?;
        let light_view = ctx.view(gpu.light_target)?;
        let albedo_view = match gpu.albedo_target {
            Some(target) => Some(ctx.view(target)?),
            None => None,
        };
        let exit_view = match &gpu.exit {
            Some((_, _, target)) => Some(ctx.view(*target)?),
            None => None,
        };
        let timestamps = ctx.timestamp_writes();
        let encoder = ctx.encoder();
        {
            let clear = wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT);
            let targets: Vec<_> = views.iter().map(|v| (*v, clear)).collect();
            let mut pass = begin_pass(
                encoder,
                "prepass g-buffer",
                &targets,
                Some(depth_attachment(&gpu.eye_depth)),
                timestamps,
            );
            if vertices > 0 {
                pass.set_pipeline(&gpu.gbuffer);
                scene.set(&mut pass);
                pass.draw(0..vertices, 0..1);
            }
        }
        let draws = vertices > 0 && self.params.shadows;
        light_map_pass(
            encoder,
            "prepass light depth",
            (light_view, albedo_view),
            &gpu.light_depth,
            draws.then_some(&gpu.light),
            &scene,
            vertices,
        );
        if let (Some((pipeline, depth, _)), Some(exit_view)) = (&gpu.exit, exit_view) {
            light_map_pass(
                encoder,
                "prepass light exit",
                (exit_view, None),
                depth,
                draws.then_some(pipeline),
                &scene,
                vertices,
            );
        }
        Ok(())
    }
}

/// One light-space map (first hits or exits): cleared to NO_HIT, then the opaque triangles
/// drawn with `pipeline` (none: left empty, the unshadowed baseline or no meshes). The
/// target's second view, where there is one, is the light-albedo map, cleared to 0.
fn light_map_pass(
    encoder: &mut wgpu::CommandEncoder,
    label: &str,
    (target, albedo): (&wgpu::TextureView, Option<&wgpu::TextureView>),
    depth: &wgpu::TextureView,
    pipeline: Option<&wgpu::RenderPipeline>,
    scene: &kit::SceneGroups<'_>,
    vertices: u32,
) {
    let no_hit = wgpu::LoadOp::Clear(wgpu::Color {
        r: NO_HIT,
        g: 0.0,
        b: 0.0,
        a: 1.0,
    });
    let mut targets = vec![(target, no_hit)];
    targets.extend(albedo.map(|v| (v, wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT))));
    let mut pass = begin_pass(
        encoder,
        label,
        &targets,
        Some(depth_attachment(depth)),
        None,
    );
    if let Some(pipeline) = pipeline {
        pass.set_pipeline(pipeline);
        scene.set(&mut pass);
        pass.draw(0..vertices, 0..1);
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
