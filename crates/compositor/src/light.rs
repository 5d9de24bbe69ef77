use crate::common::{Formats, depth_slot, exit_slot, library, slice_polygons};
use lightprop_frame_graph::{
    BuildContext, ParamError, Pass, PassError, PassErrorKind, PassScope, PassType, PrepareContext,
    PreparedPass, RecordContext, Slot, TextureHandle, UpdateContext,
};
use lightprop_kit::gpu::SliceDraws;
use lightprop_kit::{
    self as kit, FeatureGroup, PipelineDesc, PreparedFeatures, SceneHandles, Shader, WindowTest,
    begin_pass, blendable, draw_polygons, draw_slice, fullscreen_pipeline, render_pipeline,
    texture_group, texture_layout, window_state,
};
use lightprop_slicing::features;
use lightprop_slicing::features::{LIGHT_DEPTH, LIGHT_EXIT};
use serde::{Deserialize, Serialize};

/// Parameters of `LightSeed`: none. With polygon shadows (a `PolygonPrepass` with
/// `shadows: true`) it also cuts the light buffer's polygon channel (alpha) where a region-1
/// polygon blocks the light ray (reading the prepass's `light_depth`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightSeedParams {}

/// Fills the light buffer with full transmittance before the first slice (and, with polygon
/// shadows, the shadow of region-1 polygons in its alpha channel).
pub struct LightSeed {
    formats: Formats,
    occluders: bool,
    /// The polygons' uniform block, with occluders.
    features: FeatureGroup,
}

struct SeedGpu {
    light: TextureHandle,
    features: Option<PreparedFeatures>,
    /// With occluders: the pipeline, its group-2 layout, the depth map and the scene group.
    occluders: Option<(
        wgpu::RenderPipeline,
        kit::GroupLayout,
        TextureHandle,
        SceneHandles,
    )>,
}

impl PassType for LightSeed {
    const NAME: &'static str = "LightSeed";
    const SCOPE: PassScope = PassScope::Frame;
    const SUMMARY: &'static str =
        "fills the light buffer with full transmittance (and region-1 polygon shadows)";
    type Params = LightSeedParams;

    fn new(_: LightSeedParams, ctx: &BuildContext<'_>) -> Result<Self, ParamError> {
        let occluders = ctx.has_feature(features::POLYGON_SHADOWS);
        let blocks: &[_] = if occluders {
            &[features::POLYGONS_BLOCK]
        } else {
            &[]
        };
        Ok(LightSeed {
            formats: Formats::new(ctx),
            occluders,
            features: FeatureGroup::of(ctx, blocks),
        })
    }
}

impl Pass for LightSeed {
    fn slots(&self) -> Vec<Slot> {
        let mut slots = vec![Slot::write("light", self.formats.light()).resource("light_buffer")];
        if self.occluders {
            slots.extend(kit::scene_slots(false));
            slots.push(depth_slot(&self.formats));
        }
        slots.extend(self.features.slots());
        slots
    }

    fn prepare(&self, ctx: &PrepareContext<'_>) -> Result<Box<dyn PreparedPass>, PassError> {
        let light = ctx.texture("light")?;
        let features = self.features.prepare(ctx)?;
        let occluders = if self.occluders {
            let scene = SceneHandles::new(ctx, false)?;
            let inputs = texture_layout(ctx.device(), "light seed inputs", 1, false);
            let mut layouts = scene.layouts(ctx)?;
            layouts.push(Some(inputs.get()));
            layouts.extend(features.as_ref().map(|f| Some(f.layout())));
            let format = ctx.format("light").unwrap_or(self.formats.light);
            let pipeline = fullscreen_pipeline(
                ctx,
                &Shader::new(ctx, &library(), "compositor/light_seed.wgsl")?,
                &layouts,
                &[kit::target(format)],
            )?;
            Some((pipeline, inputs, ctx.texture(LIGHT_DEPTH.0)?, scene))
        } else {
            None
        };
        Ok(Box::new(SeedGpu {
            light,
            features,
            occluders,
        }))
    }
}

impl PreparedPass for SeedGpu {
    fn record(&self, ctx: &mut RecordContext<'_>) -> Result<(), PassError> {
        let gpu = self;
        let blocks = gpu.features.as_ref().map(|f| f.group(ctx)).transpose()?;
        let occluders = match &gpu.occluders {
            Some((pipeline, layout, depth, scene)) => Some((
                pipeline,
                texture_group(ctx, layout, &[*depth], None)?,
                kit::SceneGroups {
                    features: blocks.as_ref(),
                    ..scene.groups(ctx)?
                },
            )),
            None => None,
        };
        let view = ctx.view(gpu.light)?;
        let timestamps = ctx.timestamp_writes();
        let mut pass = begin_pass(
            ctx.encoder(),
            "light seed",
            &[(view, wgpu::LoadOp::Clear(wgpu::Color::WHITE))],
            None,
            timestamps,
        );
        if let Some((pipeline, group, scene)) = &occluders {
            pass.set_pipeline(pipeline);
            scene.set(&mut pass);
            pass.set_bind_group(2, group, &[]);
            pass.draw(0..3, 0..1);
        }
        Ok(())
    }
}

/// Parameters of `LightAttenuate`: none. With polygon shadows (a `PolygonPrepass` with
/// `shadows: true`) it also composites the polygons of each slice's interval into the light
/// buffer: opaque ones (first hits in the prepass's `light_depth`) into its alpha channel,
/// semi-transparent ones by multiplying rgb by 1 - opacity per layer. With soft shadows too
/// (a `SoftShadows` node) the polygon channel is the opaque polygons' percentage-closer soft
/// shadow at the next slice's plane, filtered over the light's shape in the light-depth and
/// exit maps.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightAttenuateParams {}

/// Attenuates every light ray by the slab it crosses, per slice (ping-pong).
pub struct LightAttenuate {
    formats: Formats,
    occluders: bool,
    soft: bool,
    /// The feature blocks the shader reads (soft shadows' and the polygons', with occluders).
    features: FeatureGroup,
}

/// The occluder window of the hard pipelines with occluders. lavapipe shades every fragment of
/// a draw, and the polygon channel's `hard_open` (a 2x2 test of the light-depth map) cost a
/// third of a mixed scene's light pass when every texel ran it at every slice, though it can
/// only change where the slice's interval reaches a texel's nearest first hit. The frame's
/// first slice writes, per light texel, the smallest first-hit s.x of its 2x2 footprint into
/// a depth buffer (`fs_occluder_window_depth`, mapped into (0, 1) over the loop's range, 1
/// where nothing is hit); each slice then recomputes the channel (alpha only) in a draw at
/// the depth of its `hi` with depth test `>=` (`vs_window`), which early depth tests
/// cull before the shader for texels whose footprint the slices have not reached. Elsewhere
/// the copy carries the channel on unchanged, which is what `hard_open` gives there.
struct OccluderWindow {
    view: wgpu::TextureView,
    setup: wgpu::RenderPipeline,
    open: wgpu::RenderPipeline,
}

const WINDOW_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

struct LightGpu {
    occluders: bool,
    /// With occluders (hard): the occluder window.
    window: Option<OccluderWindow>,
    /// The hard pipelines' pass-through of the whole buffer, drawn before `slab`, which then
    /// covers only the slice's polygon inside the medium.
    copy: Option<wgpu::RenderPipeline>,
    slab: wgpu::RenderPipeline,
    /// Semi-transparent polygons, multiplied in; `None` where the light-buffer format cannot
    /// blend on this device (then scenes that need it are refused in `update`).
    polygons: Option<wgpu::RenderPipeline>,
    layout: kit::GroupLayout,
    inputs: Vec<TextureHandle>,
    output: TextureHandle,
    scene: SceneHandles,
    format: wgpu::TextureFormat,
    features: Option<PreparedFeatures>,
}

impl PassType for LightAttenuate {
    const NAME: &'static str = "LightAttenuate";
    const SCOPE: PassScope = PassScope::PerSlice;
    const SUMMARY: &'static str =
        "attenuates every light ray by the slab it crosses (and by the slice's polygons)";
    type Params = LightAttenuateParams;

    fn new(_: LightAttenuateParams, ctx: &BuildContext<'_>) -> Result<Self, ParamError> {
        let occluders = ctx.has_feature(features::POLYGON_SHADOWS);
        let blocks: &[_] = if occluders {
            &[features::SOFT_SHADOWS_BLOCK, features::POLYGONS_BLOCK]
        } else {
            &[]
        };
        Ok(LightAttenuate {
            features: FeatureGroup::of(ctx, blocks),
            formats: Formats::new(ctx),
            occluders,
            // Soft shadows of polygons need their depth map.
            soft: occluders && ctx.has_feature(features::SOFT_SHADOWS),
        })
    }
}

impl Pass for LightAttenuate {
    fn carries(&self) -> Vec<(&'static str, &'static str)> {
        vec![("light_in", "light_out")]
    }

    fn slots(&self) -> Vec<Slot> {
        let mut slots = kit::scene_slots(true);
        slots.extend([
            Slot::read("light_in", self.formats.light()).resource("light_buffer"),
            Slot::write("light_out", self.formats.light()).resource("light_next"),
            Slot::consume::<SliceDraws>("slice_draws"),
        ]);
        if self.occluders {
            slots.push(depth_slot(&self.formats));
        }
        if self.soft {
            slots.push(exit_slot(&self.formats));
        }
        slots.extend(self.features.slots());
        slots
    }

    fn prepare(&self, ctx: &PrepareContext<'_>) -> Result<Box<dyn PreparedPass>, PassError> {
        let mut inputs = vec![ctx.texture("light_in")?];
        if self.occluders {
            inputs.push(ctx.texture(LIGHT_DEPTH.0)?);
        }
        if self.soft {
            inputs.push(ctx.texture(LIGHT_EXIT.0)?);
        }
        let scene = SceneHandles::new(ctx, true)?;
        let layout = texture_layout(ctx.device(), "light inputs", inputs.len() as u32, false);
        let features = self.features.prepare(ctx)?;
        let mut layouts = scene.layouts(ctx)?;
        layouts.push(Some(layout.get()));
        layouts.extend(features.as_ref().map(|f| Some(f.layout())));
        let format = ctx.format("light_out").unwrap_or(self.formats.light);
        let shader = Shader::new(ctx, &library(), "compositor/light_attenuate.wgsl")?;

        // The hard pipelines with occluders draw with the occluder window (`OccluderWindow`).
        let windowed = self.occluders && !self.soft;
        let pipeline = |entries, test: WindowTest, write_mask| {
            render_pipeline(
                ctx,
                &shader,
                &PipelineDesc {
                    entries,
                    layouts: &layouts,
                    targets: &[Some(wgpu::ColorTargetState {
                        format,
                        blend: None,
                        write_mask,
                    })],
                    depth: windowed.then(|| window_state(WINDOW_FORMAT, test)),
                    constants: &[],
                },
            )
        };
        let all = wgpu::ColorWrites::ALL;
        // The hard pipelines copy the buffer and attenuate only the slice's polygon inside the
        // medium (vs_light_slab); the soft one filters the polygon channel everywhere.
        // With occluders the slab writes rgb only: the copy carries the polygon channel on and
        // the occluder window recomputes it where it can change.
        let (copy, slab) = if self.soft {
            (None, pipeline(("vs", "fs_soft"), WindowTest::Off, all)?)
        } else {
            let slab_mask = if windowed {
                wgpu::ColorWrites::COLOR
            } else {
                all
            };
            (
                Some(pipeline(("vs", "fs_copy"), WindowTest::Off, all)?),
                pipeline(("vs_light_slab", "fs"), WindowTest::Off, slab_mask)?,
            )
        };
        let window = if windowed {
            Some(OccluderWindow {
                view: kit::depth_target(
                    ctx.device(),
                    "light occluder window",
                    ctx.size("light_out"),
                    WINDOW_FORMAT,
                ),
                setup: pipeline(
                    ("vs", "fs_occluder_window_depth"),
                    WindowTest::Setup,
                    wgpu::ColorWrites::empty(),
                )?,
                open: pipeline(
                    ("vs_window", "fs_occluder_window"),
                    WindowTest::Test,
                    wgpu::ColorWrites::ALPHA,
                )?,
            })
        } else {
            None
        };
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
                &shader,
                &PipelineDesc {
                    entries: ("vs_polygon", "fs_polygon"),
                    layouts: &layouts,
                    targets: &target,
                    depth: windowed.then(|| window_state(WINDOW_FORMAT, WindowTest::Off)),
                    constants: &[],
                },
            )?)
        } else {
            None
        };
        Ok(Box::new(LightGpu {
            occluders: self.occluders,
            window,
            copy,
            slab,
            polygons,
            layout,
            inputs,
            output: ctx.texture("light_out")?,
            scene,
            format,
            features,
        }))
    }
}

impl PreparedPass for LightGpu {
    fn update(&mut self, ctx: &mut UpdateContext<'_>) -> Result<(), PassError> {
        let gpu = &*self;
        let draws = ctx.get::<SliceDraws>()?;
        let transparent = draws.transparent.iter().any(|r| !r.is_empty());
        if self.occluders && transparent && gpu.polygons.is_none() {
            return Err(PassError::of(
                PassErrorKind::Input,
                format!(
                    "the scene has semi-transparent meshes, which this pass blends into a {:?} light \
                 buffer, and this adapter cannot blend that format: set `buffers: {{\"light\": \
                 (format: Rgba16Float)}}`",
                    gpu.format
                ),
            ));
        }
        Ok(())
    }

    fn record(&self, ctx: &mut RecordContext<'_>) -> Result<(), PassError> {
        let gpu = self;
        let draws = ctx.get::<SliceDraws>()?;
        let inputs = texture_group(ctx, &gpu.layout, &gpu.inputs, None)?;
        let polygons = gpu.polygons.as_ref().zip(slice_polygons(ctx, draws));
        let blocks = gpu.features.as_ref().map(|f| f.group(ctx)).transpose()?;
        let mut scene = gpu.scene.groups(ctx)?;
        scene.features = blocks.as_ref();
        let view = ctx.view(gpu.output)?;
        let timestamps = ctx.timestamp_writes();
        let first = ctx.slice().is_none_or(|s| s.index == 0);
        let depth = gpu
            .window
            .as_ref()
            .map(|w| kit::window_attachment(&w.view, first));
        // Every texel is written before anything blends into it (fs_copy, or fs_soft over the
        // whole buffer), so the target is loaded, not cleared: a clear is a pass over the whole
        // buffer at every slice.
        let mut pass = begin_pass(
            ctx.encoder(),
            "light attenuate",
            &[(view, wgpu::LoadOp::Load)],
            depth,
            timestamps,
        );
        match &gpu.copy {
            Some(copy) => {
                scene.set(&mut pass);
                pass.set_bind_group(2, &inputs, &[]);
                if let (Some(w), true) = (&gpu.window, first) {
                    pass.set_pipeline(&w.setup);
                    pass.draw(0..3, 0..1);
                }
                pass.set_pipeline(copy);
                pass.draw(0..3, 0..1);
                pass.set_pipeline(&gpu.slab);
                pass.draw(0..12, 0..1);
                if let Some(w) = &gpu.window {
                    pass.set_pipeline(&w.open);
                    pass.draw(0..3, 0..1);
                }
                draw_polygons(&mut pass, polygons);
            }
            None => draw_slice(&mut pass, &scene, &inputs, &gpu.slab, polygons),
        }
        Ok(())
    }
}
