use crate::common::{
    Formats, exit_slot, library, scatter_slot, slice_polygons, soft_slot, surface_handles,
    surface_slots,
};
use lightprop_frame_graph::{
    BuildContext, ParamError, Pass, PassError, PassScope, PassType, PrepareContext, PreparedPass,
    RecordContext, Slot, TextureHandle,
};
use lightprop_kit::gpu::SliceDraws;
use lightprop_kit::{
    self as kit, FeatureGroup, PipelineDesc, PreparedFeatures, SceneHandles, Shader, WindowTest,
    begin_pass, draw_polygons, render_pipeline, texture_group, texture_layout, window_state,
};
use lightprop_slicing::features::{LIGHT_DEPTH, LIGHT_EXIT};
use lightprop_slicing::{SliceOrder, SlicePlan, features};
use serde::{Deserialize, Serialize};

/// Parameters of `EyeComposite`. What it composites beyond the medium follows from the
/// pipeline's feature nodes (`lightprop_slicing::features`): with a `PolygonPrepass` the
/// polygon fragments of each slice's interval too (opaque ones from the prepass's G-buffer
/// with opacity 1, semi-transparent ones drawn clipped to the interval), with the medium drawn
/// only in front of opaque surfaces; with a `Scattering` node the scattering model's octaves
/// and its scattered-light and back channels (`scatter_buffer`, `back_buffer`), read at each
/// slice; with a `SoftShadows` node and polygons, surfaces read the light buffer blurred by
/// what their shadows still owe at their depth (the blocker channel `soft_buffer`; volume
/// samples read the per-slice blurred buffer as is).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EyeCompositeParams {
    /// Light each slab's in-scattering with the light's attenuation inside the slab (exact for
    /// a medium constant over the slab: `slab_lit` in kit/frame.wgsl), and the polygons a
    /// slab holds with the light's attenuation from its light-near face to them
    /// (`surface_in_slab` in compositor/eye_mixed.wgsl). Off, the slab is lit throughout by the
    /// light at its face, the paper's point sample, which is too bright by up to half a slab's
    /// light attenuation (about 25% where a slab's optical depth is 0.5).
    #[serde(default = "in_slab_default")]
    pub in_slab: bool,
    /// Early ray termination, for the front-to-back slice order (the back-to-front order
    /// composites every slice): every `every` slices the pixels whose eye-buffer opacity
    /// reached `alpha` are marked in the pass's stencil, and later slices' medium and polygon
    /// draws skip them before their shaders run. A marked pixel loses at most `1 - alpha` of
    /// the light behind it. `None` composites every slice at every pixel.
    #[serde(default = "stop_default")]
    pub stop: Option<OpaqueStop>,
    /// Empty-space skipping, for scenes of volumes alone (with polygons the pass's depth is
    /// the surface window): at the frame's first slice the medium's occupied bricks are drawn
    /// into a depth buffer, where each pixel keeps the first of them its ray meets in the
    /// slice loop's order, and a slab's medium draw before that fails an early depth test.
    /// Exact: every point of non-zero extinction lies in an occupied brick (widened by a voxel
    /// for the trilinear reach). Off for a frame where a brick reaches the camera's plane.
    #[serde(default = "skip_default")]
    pub skip_empty: bool,
}

fn skip_default() -> bool {
    true
}

/// When `EyeComposite` stops compositing a pixel ([`EyeCompositeParams::stop`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpaqueStop {
    /// The eye-buffer opacity at which a pixel stops, in [0.5, 1].
    #[serde(default = "stop_alpha_default")]
    pub alpha: f32,
    /// Slices between two markings, in [1, 4096]. Each marking is a pass over the slice's
    /// rectangle reading one texel per pixel.
    #[serde(default = "stop_every_default")]
    pub every: u32,
}

fn in_slab_default() -> bool {
    true
}

fn stop_alpha_default() -> f32 {
    0.998
}

fn stop_every_default() -> u32 {
    8
}

fn stop_default() -> Option<OpaqueStop> {
    Some(OpaqueStop::default())
}

impl Default for OpaqueStop {
    fn default() -> Self {
        OpaqueStop {
            alpha: stop_alpha_default(),
            every: stop_every_default(),
        }
    }
}

impl Default for EyeCompositeParams {
    fn default() -> Self {
        EyeCompositeParams {
            in_slab: in_slab_default(),
            stop: stop_default(),
            skip_empty: skip_default(),
        }
    }
}

impl EyeCompositeParams {
    /// Check ranges.
    pub fn validate(&self) -> Result<(), ParamError> {
        if let Some(stop) = &self.stop {
            if !(0.5..=1.0).contains(&stop.alpha) {
                return Err(ParamError::new(
                    "stop.alpha",
                    format!(
                        "{} is outside [0.5, 1] (the eye-buffer opacity at which a pixel stops; \
                         write `stop: None` to composite every slice)",
                        stop.alpha
                    ),
                ));
            }
            if !(1..=4096).contains(&stop.every) {
                return Err(ParamError::new(
                    "stop.every",
                    format!(
                        "{} is outside [1, 4096] (the slices between two markings)",
                        stop.every
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// Composites one slab into the eye buffer, per slice.
pub struct EyeComposite {
    formats: Formats,
    surfaces: bool,
    in_slab: bool,
    stop: Option<OpaqueStop>,
    /// Empty-space skipping (volumes alone).
    skip: bool,
    /// The scattered and back channels' read slots, with a `Scattering` node.
    scattered: Option<[Slot; 2]>,
    /// The blocker channel's read slot, with a `SoftShadows` node and polygons.
    soft: Option<Slot>,
    /// The feature blocks the shaders read (scattering's; soft shadows' and the polygons' in
    /// mixed scenes).
    features: FeatureGroup,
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
    /// The medium, over the slice's polygon in it.
    slab: Ordered,
    /// With empty-space skipping: the medium without the depth test, for frames the
    /// classifier finds nothing to skip in (`SliceDraws::skippable`).
    slab_unskipped: Option<Ordered>,
    /// Opaque surfaces of the slice's interval (mixed scenes only), over its rectangle: after
    /// `slab` front to back, before it back to front, which blends to one draw's result.
    surface: Option<Ordered>,
    /// The window's depth-stencil view: mixed scenes' surface window (bit 0 of the stencil)
    /// and early termination's marks (`kit::STOP_BIT`).
    window: Option<wgpu::TextureView>,
    /// Mixed scenes: the pipeline that writes the surface window's depth at the frame's first
    /// slice.
    setup: Option<wgpu::RenderPipeline>,
    /// Early termination: the marking pass.
    stop: Option<StopGpu>,
    /// Empty-space skipping: the occupied boxes' pass.
    skip: Option<SkipGpu>,
    /// Semi-transparent polygons (mixed scenes only).
    polygons: Option<Ordered>,
    layout: kit::GroupLayout,
    inputs: Vec<TextureHandle>,
    eye: TextureHandle,
    scene: SceneHandles,
    features: Option<PreparedFeatures>,
}

/// The surface window of mixed scenes (with `kit::depth_target`). lavapipe shades every fragment of a draw (a discard
/// only masks it), so an opaque surface's shading ran at every slice for every pixel of the
/// rectangle, for the one slice whose interval holds it. Instead the frame's first slice
/// writes each pixel's surface s.x into a depth buffer (`fs_window_depth`: mapped into
/// (0, 1) over the loop's surface range, 1 where no surface composites in the loop), and
/// `fs_surface` draws at depth `hi` of its slice (slices run in increasing s.x) with depth
/// test `>=` and stencil 0 (`kit::WindowTest::Test`), setting its bit 0 where it passes: each pixel's
/// surface shades once, at the first slice whose interval ends at or beyond it, and early
/// depth and stencil tests cull the rest before the shader runs.
const WINDOW_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth24PlusStencil8;

/// Empty-space skipping's pass (shaders/compositor/eye_skip.wgsl): the occupied boxes drawn
/// into the window's depth at the frame's first slice.
struct SkipGpu {
    pipeline: wgpu::RenderPipeline,
    layout: kit::GroupLayout,
    /// The boxes uploaded, with their buffer's group (made again when the classifier's boxes
    /// change).
    boxes: std::sync::Mutex<Option<UploadedBoxes>>,
}

/// Occupied boxes as uploaded, with the group of their buffer.
type UploadedBoxes = (std::sync::Arc<Vec<[f32; 8]>>, wgpu::BindGroup);

impl SkipGpu {
    /// The group of `boxes`, uploading them when they are not the ones uploaded.
    fn group(
        &self,
        device: &wgpu::Device,
        boxes: &std::sync::Arc<Vec<[f32; 8]>>,
    ) -> wgpu::BindGroup {
        use wgpu::util::DeviceExt;
        let mut kept = self.boxes.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((b, g)) = kept.as_ref()
            && std::sync::Arc::ptr_eq(b, boxes)
        {
            return g.clone();
        }
        let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("eye skip boxes"),
            contents: bytemuck::cast_slice(boxes.as_slice()),
            usage: wgpu::BufferUsages::STORAGE,
        });
        let group = self
            .layout
            .group(device, "eye skip boxes", &[kit::Bind::Buffer(&buffer)]);
        *kept = Some((boxes.clone(), group.clone()));
        group
    }
}

/// The layout of the boxes' pass's group 2: the occupied boxes, a read-only storage buffer
/// the vertex stage reads.
pub fn skip_layout_entries() -> Vec<wgpu::BindGroupLayoutEntry> {
    vec![wgpu::BindGroupLayoutEntry {
        binding: 0,
        visibility: wgpu::ShaderStages::VERTEX,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only: true },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }]
}

/// Early termination's marking pass (shaders/compositor/eye_stop.wgsl): a draw over the
/// slice's rectangle that sets `kit::STOP_BIT` where the eye buffer is opaque.
struct StopGpu {
    every: u32,
    pipeline: wgpu::RenderPipeline,
    /// The eye buffer's layout, which keeps its group (`kit::GroupLayout::group`).
    layout: kit::GroupLayout,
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

impl PassType for EyeComposite {
    const NAME: &'static str = "EyeComposite";
    const SCOPE: PassScope = PassScope::PerSlice;
    const SUMMARY: &'static str =
        "composites the slab's in-scattered light (and the slice's polygons) into the eye buffer";
    type Params = EyeCompositeParams;

    fn new(params: EyeCompositeParams, ctx: &BuildContext<'_>) -> Result<Self, ParamError> {
        params.validate()?;
        let surfaces = ctx.has_feature(features::POLYGONS);
        // Only surfaces read the blocker channel; volume samples read the blurred light buffer
        // as is.
        let soft = surfaces && ctx.has_feature(features::SOFT_SHADOWS);
        let blocks: &[_] = if surfaces {
            &[
                features::SCATTERING_BLOCK,
                features::SOFT_SHADOWS_BLOCK,
                features::POLYGONS_BLOCK,
            ]
        } else {
            &[features::SCATTERING_BLOCK]
        };
        Ok(EyeComposite {
            features: FeatureGroup::of(ctx, blocks),
            soft: soft.then(|| soft_slot(ctx, "soft", "soft_buffer")),
            formats: Formats::new(ctx),
            surfaces,
            in_slab: params.in_slab,
            stop: params.stop,
            skip: params.skip_empty && !surfaces,
            scattered: ctx.has_feature(features::SCATTERING).then(|| {
                [
                    scatter_slot(ctx, "scattered", "scatter_buffer"),
                    scatter_slot(ctx, "back", "back_buffer"),
                ]
            }),
        })
    }
}

impl Pass for EyeComposite {
    fn slots(&self) -> Vec<Slot> {
        let mut slots = kit::scene_slots(true);
        slots.extend([
            Slot::read("light", self.formats.light()).resource("light_buffer"),
            Slot::accumulate("eye", self.formats.eye(), wgpu::Color::TRANSPARENT)
                .resource("eye_buffer"),
            Slot::consume::<SlicePlan>("slice_plan"),
            Slot::consume::<SliceDraws>("slice_draws"),
        ]);
        if self.surfaces {
            slots.extend(surface_slots(&self.formats));
        }
        slots.extend(self.scattered.into_iter().flatten());
        if self.soft.is_some() {
            slots.extend(self.soft);
            slots.push(exit_slot(&self.formats));
        }
        slots.extend(self.features.slots());
        slots
    }

    fn prepare(&self, ctx: &PrepareContext<'_>) -> Result<Box<dyn PreparedPass>, PassError> {
        let mut inputs = vec![ctx.texture("light")?];
        if self.surfaces {
            inputs.extend(surface_handles(ctx)?);
        }
        // The shaders' last bindings: the scattered and back channels, or the light buffer in
        // their place (frame.scatter.x and .w are then 0 and they are not read).
        if self.scattered.is_some() {
            inputs.extend([ctx.texture("scattered")?, ctx.texture("back")?]);
        } else {
            inputs.extend([inputs[0], inputs[0]]);
        }
        // Mixed shaders: then the blocker channel and the exit map, or the light buffer and the
        // light-depth map in their place (not read without soft shadows).
        if self.surfaces {
            if self.soft.is_some() {
                inputs.extend([ctx.texture("soft")?, ctx.texture(LIGHT_EXIT.0)?]);
            } else {
                inputs.extend([inputs[0], ctx.texture(LIGHT_DEPTH.0)?]);
            }
        }
        let scene = SceneHandles::new(ctx, true)?;
        let layout = texture_layout(ctx.device(), "eye inputs", inputs.len() as u32, false);
        let features = self.features.prepare(ctx)?;
        let mut layouts = scene.layouts(ctx)?;
        layouts.push(Some(layout.get()));
        layouts.extend(features.as_ref().map(|f| Some(f.layout())));
        let format = ctx.format("eye").unwrap_or(self.formats.eye);
        let name = if self.surfaces {
            "compositor/eye_mixed.wgsl"
        } else {
            "compositor/eye_composite.wgsl"
        };
        let shader = Shader::new(ctx, &library(), name)?;
        let mut constants = Vec::new();
        if self.in_slab {
            constants.push(("IN_SLAB", 1.0));
        }
        let constants = &constants;
        // Mixed scenes draw with the surface window (depth and stencil, see WINDOW_FORMAT),
        // and early termination marks its stencil.
        let window = (self.surfaces || self.stop.is_some() || self.skip).then(|| {
            kit::depth_target(
                ctx.device(),
                "eye surface window",
                ctx.size("eye"),
                WINDOW_FORMAT,
            )
        });
        let surfaces = self.surfaces;
        let stop = self.stop.is_some();
        let skip = self.skip;
        // Which draws have the window: mixed scenes' all; volume-only scenes' front to back
        // with early termination (back to front it cannot apply, so those draws stay as
        // they are without it: no attachment, no test).
        let windowed = move |order| surfaces || skip || (stop && order == SliceOrder::FrontToBack);
        let pipeline = |entries, order, test: WindowTest, windowed: bool| {
            render_pipeline(
                ctx,
                &shader,
                &PipelineDesc {
                    entries,
                    layouts: &layouts,
                    targets: &[Some(wgpu::ColorTargetState {
                        format,
                        blend: Some(blend(order)),
                        write_mask: if test == WindowTest::Setup {
                            wgpu::ColorWrites::empty()
                        } else {
                            wgpu::ColorWrites::ALL
                        },
                    })],
                    depth: windowed.then(|| window_state(WINDOW_FORMAT, test)),
                    constants,
                },
            )
        };
        let ordered = |entries, test| -> Result<Ordered, PassError> {
            // Back to front nothing is marked, so the stop test is left out there.
            let back = match test {
                WindowTest::Stop => WindowTest::Off,
                WindowTest::PastStop => WindowTest::Past,
                t => t,
            };
            Ok(Ordered {
                front_to_back: pipeline(
                    entries,
                    SliceOrder::FrontToBack,
                    test,
                    windowed(SliceOrder::FrontToBack),
                )?,
                back_to_front: pipeline(
                    entries,
                    SliceOrder::BackToFront,
                    back,
                    windowed(SliceOrder::BackToFront),
                )?,
            })
        };
        // The medium over the slice's polygon in it (vs_eye_slab); mixed scenes' surfaces,
        // which lie anywhere in the slice's rectangle, in a draw of their own.
        // With early termination the medium and the semi-transparent polygons skip marked
        // pixels, and so do opaque surfaces (WindowTest::Test): a surface behind a stop must
        // not show through the medium the stop left out.
        let medium = if self.stop.is_some() {
            WindowTest::Stop
        } else {
            WindowTest::Off
        };
        let (slab, surface) = if self.surfaces {
            (
                ordered(("vs_eye_slab", "fs_medium"), medium)?,
                Some(ordered(("vs_window", "fs_surface"), WindowTest::Test)?),
            )
        } else if self.skip {
            let test = if stop {
                WindowTest::PastStop
            } else {
                WindowTest::Past
            };
            (ordered(("vs_eye_slab_skip", "fs"), test)?, None)
        } else {
            (ordered(("vs_eye_slab", "fs"), medium)?, None)
        };
        // As without skipping: the window only front to back with early termination.
        let slab_unskipped = if self.skip {
            let entries = ("vs_eye_slab", "fs");
            Some(Ordered {
                front_to_back: pipeline(entries, SliceOrder::FrontToBack, medium, stop)?,
                back_to_front: pipeline(entries, SliceOrder::BackToFront, WindowTest::Off, false)?,
            })
        } else {
            None
        };
        let polygons = if self.surfaces {
            Some(ordered(("vs_polygon", "fs_polygon"), medium)?)
        } else {
            None
        };
        let setup = if self.surfaces {
            Some(pipeline(
                ("vs", "fs_window_depth"),
                SliceOrder::FrontToBack,
                WindowTest::Setup,
                true,
            )?)
        } else {
            None
        };
        let stop = match self.stop {
            Some(stop) => {
                let shader = Shader::new(ctx, &library(), "compositor/eye_stop.wgsl")?;
                let layout = texture_layout(ctx.device(), "eye stop", 1, false);
                let pipeline = render_pipeline(
                    ctx,
                    &shader,
                    &PipelineDesc {
                        entries: ("vs_stop", "fs_stop"),
                        layouts: &[Some(layout.get())],
                        targets: &[],
                        depth: Some(window_state(WINDOW_FORMAT, WindowTest::Mark)),
                        constants: &[("STOP_ALPHA", stop.alpha as f64)],
                    },
                )?;
                Some(StopGpu {
                    every: stop.every,
                    pipeline,
                    layout,
                })
            }
            None => None,
        };
        let skip = if self.skip {
            let shader = Shader::new(ctx, &library(), "compositor/eye_skip.wgsl")?;
            let layout =
                kit::GroupLayout::new(ctx.device(), "eye skip boxes", skip_layout_entries());
            let mut box_layouts = scene.layouts(ctx)?;
            box_layouts.push(Some(layout.get()));
            let pipeline = render_pipeline(
                ctx,
                &shader,
                &PipelineDesc {
                    entries: ("vs_box", "fs_box"),
                    layouts: &box_layouts,
                    targets: &[],
                    depth: Some(window_state(WINDOW_FORMAT, WindowTest::Nearest)),
                    constants: &[],
                },
            )?;
            Some(SkipGpu {
                pipeline,
                layout,
                boxes: Default::default(),
            })
        } else {
            None
        };
        Ok(Box::new(EyeGpu {
            slab,
            slab_unskipped,
            surface,
            window,
            setup,
            stop,
            skip,
            polygons,
            layout,
            inputs,
            eye: ctx.texture("eye")?,
            scene,
            features,
        }))
    }
}

impl PreparedPass for EyeGpu {
    fn record(&self, ctx: &mut RecordContext<'_>) -> Result<(), PassError> {
        let gpu = self;
        let order = ctx.get::<SlicePlan>()?.order;
        let draws = ctx.get::<SliceDraws>()?;
        let inputs = texture_group(ctx, &gpu.layout, &gpu.inputs, None)?;
        let polygons = gpu
            .polygons
            .as_ref()
            .map(|p| p.get(order))
            .zip(slice_polygons(ctx, draws));
        let blocks = gpu.features.as_ref().map(|f| f.group(ctx)).transpose()?;
        let mut scene = gpu.scene.groups(ctx)?;
        scene.features = blocks.as_ref();
        let rect = ctx
            .slice()
            .and_then(|s| draws.eye_rects.get(s.index as usize).copied());
        let first = ctx.slice().is_none_or(|s| s.index == 0);
        let empty = matches!(rect, Some([_, _, w, h]) if w == 0 || h == 0);
        // Early termination marks opaque pixels every `every` slices, front to back only.
        let marking = match (&gpu.stop, ctx.slice(), order) {
            (Some(stop), Some(s), SliceOrder::FrontToBack) => {
                !first && !empty && s.index % stop.every == 0
            }
            _ => false,
        };
        // Empty-space skipping draws the occupied boxes into the window at the frame's first
        // slice.
        // A frame the classifier finds nothing to skip in runs as without skipping.
        let skip_frame = gpu.skip.is_some() && draws.skippable;
        let skipping = first && skip_frame;
        // A marking or the boxes is a render pass of its own before the eye pass; the node's
        // timestamps then span both.
        let timestamps = ctx.timestamp_writes();
        let (mut mark_timestamps, timestamps) = match timestamps {
            Some(t) if marking || skipping => (
                Some(wgpu::RenderPassTimestampWrites {
                    query_set: t.query_set,
                    beginning_of_pass_write_index: t.beginning_of_pass_write_index,
                    end_of_pass_write_index: None,
                }),
                Some(wgpu::RenderPassTimestampWrites {
                    query_set: t.query_set,
                    beginning_of_pass_write_index: None,
                    end_of_pass_write_index: t.end_of_pass_write_index,
                }),
            ),
            t => (None, t),
        };
        if let (Some(stop), Some(window), true) = (&gpu.stop, &gpu.window, marking) {
            let group = texture_group(ctx, &stop.layout, &[gpu.eye], None)?;
            let mut pass = begin_pass(
                ctx.encoder(),
                "eye stop",
                &[],
                Some(kit::window_attachment(window, false)),
                mark_timestamps.take(),
            );
            pass.set_pipeline(&stop.pipeline);
            pass.set_bind_group(0, &group, &[]);
            pass.set_stencil_reference(kit::STOP_BIT);
            if let Some([x, y, w, h]) = rect {
                pass.set_scissor_rect(x, y, w, h);
            }
            pass.draw(0..3, 0..1);
        }
        if let (Some(skip), Some(window), true) = (&gpu.skip, &gpu.window, skipping) {
            let boxes = skip.group(ctx.device(), &draws.occupied);
            let mut pass = begin_pass(
                ctx.encoder(),
                "eye skip",
                &[],
                Some(wgpu::RenderPassDepthStencilAttachment {
                    view: window,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(0),
                        store: wgpu::StoreOp::Store,
                    }),
                }),
                mark_timestamps.take(),
            );
            pass.set_pipeline(&skip.pipeline);
            scene.set(&mut pass);
            pass.set_bind_group(2, &boxes, &[]);
            pass.draw(0..36, 0..draws.occupied.len() as u32);
        }
        let view = ctx.view(gpu.eye)?;
        let windowed = gpu.setup.is_some()
            || skip_frame
            || (gpu.stop.is_some() && order == SliceOrder::FrontToBack);
        // The window is cleared at the frame's first slice, by the boxes' pass when it ran.
        let depth = gpu
            .window
            .as_ref()
            .filter(|_| windowed)
            .map(|view| kit::window_attachment(view, first && !skipping));
        let mut pass = begin_pass(
            ctx.encoder(),
            "eye composite",
            &[(view, wgpu::LoadOp::Load)],
            depth,
            timestamps,
        );
        scene.set(&mut pass);
        pass.set_bind_group(2, &inputs, &[]);
        // The frame's first slice writes the surface window over the whole image.
        if let (Some(setup), true) = (&gpu.setup, first) {
            pass.set_pipeline(setup);
            pass.draw(0..3, 0..1);
        }
        // The window's tests compare with 0 (kit::WindowTest).
        pass.set_stencil_reference(0);
        // Only the pixels slice k's polygon covers can composite anything.
        if let Some([x, y, w, h]) = rect {
            if empty {
                return Ok(());
            }
            pass.set_scissor_rect(x, y, w, h);
        }
        let surface = gpu.surface.as_ref().map(|s| s.get(order));
        if let (Some(surface), SliceOrder::BackToFront) = (surface, order) {
            pass.set_pipeline(surface);
            pass.draw(0..3, 0..1);
        }
        let slab = match &gpu.slab_unskipped {
            Some(plain) if !skip_frame => plain,
            _ => &gpu.slab,
        };
        pass.set_pipeline(slab.get(order));
        pass.draw(0..12, 0..1);
        if let (Some(surface), SliceOrder::FrontToBack) = (surface, order) {
            pass.set_pipeline(surface);
            pass.draw(0..3, 0..1);
        }
        draw_polygons(&mut pass, polygons);
        Ok(())
    }
}
