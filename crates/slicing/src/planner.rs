//! The `SlicePlanner` node: plans the slices of each frame (axis, order, spacing, planes,
//! light-buffer frame) and writes the frame constants every pass reads.

use glam::Vec3;
use lightprop_frame_graph::{
    BuildContext, Datum, ParamError, Pass, PassError, PassErrorKind, PassScope, PassType,
    PrepareContext, PreparedPass, RecordContext, Slot, SweepSplit, UpdateContext,
};
use lightprop_scene::{Aabb, Medium, Scene};
use serde::Deserialize;

use crate::plan::{MAX_SLICES, PlanInputs, SliceOrder, SlicePlan, SliceSpacing, flip_blend_weight};
use lightprop_kit::gpu::GpuFrame;

/// The buffer class of the light buffer (`buffers: {"light": (...)}` in pipeline files).
pub const LIGHT_BUFFER: &str = "light";
/// The buffer class of the eye buffer and every eye-space target (the prepass's G-buffer, the
/// shaded surfaces). Its `scale` is the eye pass's supersampling: `"eye": (scale: 2.0)` renders
/// the eye passes at twice the image's width and height, and `Resolve` area-filters them to
/// the image (a scale below 1 renders them coarser, each pixel the area mean of the texels it
/// overlaps). Without the class, the image's size.
pub const EYE_BUFFER: &str = "eye";

/// A 2D texture of the eye buffer's class (`EYE_BUFFER`) in `format`.
pub fn eye_texture(format: wgpu::TextureFormat) -> lightprop_frame_graph::ResourceDesc {
    lightprop_frame_graph::ResourceDesc::Texture2d {
        format,
        size: lightprop_frame_graph::SizeRule::Buffer {
            class: EYE_BUFFER,
            scale: 1.0,
        },
    }
}
/// The buffer class of the scattered-light channel (crates/scatter's models), usually a
/// fraction of the light buffer: `"scatter": (scale: 0.5, of: "light")`.
pub const SCATTER_BUFFER: &str = "scatter";

/// The loaded scene, as the renderer hands it to the graph (an input on the frame data).
#[derive(Clone, Debug)]
pub struct SceneInputs {
    pub scene: Scene,
    pub medium: std::sync::Arc<Medium>,
    /// The medium's non-empty extent (from its brick grid), if any.
    pub nonempty: Option<Aabb>,
    /// Box around every kept (non-degenerate) mesh triangle.
    pub mesh_bounds: Option<Aabb>,
    /// Box around the semi-transparent ones.
    pub transparent_bounds: Option<Aabb>,
    /// Fail instead of warning when slicing is not valid for the view and light.
    pub strict: bool,
    /// The slice order to use instead of the planner's choice: `None` always, except for the
    /// renderer's second render of a flip blend (a `FlipBlend` node).
    pub order: Option<SliceOrder>,
}

impl Datum for SceneInputs {
    const PRODUCER: &'static str = "the renderer (the loaded scene)";
}

impl Datum for SlicePlan {
    const PRODUCER: &'static str = "a SlicePlanner node";
}

impl SceneInputs {
    /// The box everything visible lies in: the sliced extent and every mesh.
    pub fn scene_bounds(&self, plan: &SlicePlan) -> Aabb {
        self.mesh_bounds
            .map_or(plan.extent, |m| m.union(&plan.extent))
    }
}

/// Which meshes the slices cover.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
pub enum SlicedMeshes {
    /// Only semi-transparent meshes (they composite slice by slice); opaque ones are shaded
    /// before or after the slices where they lie outside the medium (regions 1 and 3).
    #[default]
    Transparent,
    /// Every mesh: the ablation without regions 1 and 3 (no slice is skipped either).
    All,
}

/// The most medium samples a slab may take (`SlicePlanner(slab_samples)`).
pub const MAX_SLAB_SAMPLES: u32 = 16;

fn one_sample() -> u32 {
    1
}

/// Parameters of `SlicePlanner`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlicePlannerParams {
    /// `VoxelSpacing(f)` (f voxels along the slice axis), `Count(n)` or `Spacing(d)` (world
    /// units); default `VoxelSpacing(1.0)`.
    #[serde(default)]
    pub spacing: SliceSpacing,
    /// Which meshes the slices cover; default `Transparent`.
    #[serde(default)]
    pub meshes: SlicedMeshes,
    /// Jittered slab offsets (default false): each pixel and light texel samples the medium
    /// at its own offset in [-D/2, D/2) from the slice plane along s (interleaved gradient
    /// noise, fixed across slices), so the slab steps of a hard-edged medium (wood-grain
    /// banding) become fine noise. `frame.cam_fwd.w` carries it to the shaders.
    #[serde(default)]
    pub jitter: bool,
    /// Medium samples per slab (default 1, at most [`MAX_SLAB_SAMPLES`]): the eye and light
    /// passes sample the medium at the centres of this many equal strata of each slab along
    /// the ray (jittered within their strata with `jitter`) and composite their mean, so a
    /// layer thinner than the slice spacing is met by every ray instead of by the few whose
    /// one sample falls in it, without the cost of more slices (more light-buffer passes).
    /// `frame.cam_right.w` carries it to the shaders (`eye_slab_medium`).
    #[serde(default = "one_sample")]
    pub slab_samples: u32,
}

impl Default for SlicePlannerParams {
    fn default() -> Self {
        SlicePlannerParams {
            spacing: SliceSpacing::default(),
            meshes: SlicedMeshes::default(),
            jitter: false,
            slab_samples: one_sample(),
        }
    }
}

/// Plans each frame's slices from the scene and writes the frame constants.
pub struct SlicePlanner {
    params: SlicePlannerParams,
}

impl SlicePlanner {
    /// The box slices cover: the medium's non-empty extent and the sliced meshes. Without
    /// either, the meshes' box (no slice runs; it only orients the light plane), else the
    /// medium's whole box or a unit box.
    fn extent(meshes: SlicedMeshes, inputs: &SceneInputs) -> Aabb {
        let polygons = match meshes {
            SlicedMeshes::Transparent => inputs.transparent_bounds,
            SlicedMeshes::All => inputs.mesh_bounds,
        };
        let sliced = match (inputs.nonempty, polygons) {
            (Some(a), Some(b)) => Some(a.union(&b)),
            (a, b) => a.or(b),
        };
        sliced
            .or(inputs.mesh_bounds)
            .or_else(|| inputs.medium.bounds())
            .unwrap_or(Aabb {
                min: Vec3::splat(-0.5),
                max: Vec3::splat(0.5),
            })
    }
}

fn positive(field: &str, value: f32) -> Result<(), ParamError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ParamError::new(
            field,
            format!("{value} must be a positive number"),
        ))
    }
}

impl PassType for SlicePlanner {
    const NAME: &'static str = "SlicePlanner";
    const SCOPE: PassScope = PassScope::Frame;
    const SUMMARY: &'static str =
        "plans the half-angle slices (axis, order, spacing, planes) and writes the frame constants";
    type Params = SlicePlannerParams;

    fn new(params: SlicePlannerParams, _: &BuildContext<'_>) -> Result<Self, ParamError> {
        match params.spacing {
            SliceSpacing::VoxelSpacing(f) => positive("spacing", f)?,
            SliceSpacing::Spacing(d) => positive("spacing", d)?,
            SliceSpacing::Count(n) if n == 0 || n > MAX_SLICES => {
                return Err(ParamError::new(
                    "spacing",
                    format!("Count({n}) must be between 1 and {MAX_SLICES}"),
                ));
            }
            SliceSpacing::Count(_) => {}
        }
        if !(1..=MAX_SLAB_SAMPLES).contains(&params.slab_samples) {
            return Err(ParamError::new(
                "slab_samples",
                format!(
                    "{} must be between 1 and {MAX_SLAB_SAMPLES}",
                    params.slab_samples
                ),
            ));
        }
        Ok(SlicePlanner { params })
    }
}

impl Pass for SlicePlanner {
    fn slots(&self) -> Vec<Slot> {
        vec![
            Slot::input::<SceneInputs>("scene_inputs"),
            Slot::input::<GpuFrame>("gpu_frame"),
            Slot::produce::<SlicePlan>("slice_plan").sink(),
        ]
    }

    fn prepare(&self, _: &PrepareContext<'_>) -> Result<Box<dyn PreparedPass>, PassError> {
        Ok(Box::new(SlicePlanner {
            params: self.params.clone(),
        }))
    }
}

impl PreparedPass for SlicePlanner {
    fn update(&mut self, ctx: &mut UpdateContext<'_>) -> Result<(), PassError> {
        // The eye passes' size, which the supersampling factor scales.
        let image = ctx.buffer_size(EYE_BUFFER);
        let light_size = ctx.buffer_size(LIGHT_BUFFER);
        let inputs = ctx.get::<SceneInputs>()?;
        let extent = Self::extent(self.params.meshes, inputs);
        // Without a medium, 1/64 of the extent, at least 1/64 of its largest side: a flat
        // extent (one plane alone) must not give a zero spacing.
        let voxel = inputs.medium.min_voxel_size().unwrap_or_else(|| {
            let size = extent.size();
            (size / 64.0).max(glam::Vec3::splat(size.max_element().max(1e-6) / 64.0))
        });
        let mut plan = SlicePlan::new_ordered(
            &PlanInputs {
                camera: &inputs.scene.camera,
                aspect: image.0 as f32 / image.1 as f32,
                light: inputs.scene.key_light(),
                extent,
                voxel,
                spacing: self.params.spacing,
            },
            inputs.order,
        )
        .map_err(|e| PassError::of(PassErrorKind::Input, e.to_string()))?;
        plan.all_meshes = self.params.meshes == SlicedMeshes::All;
        if inputs.strict {
            plan.strict()
                .map_err(|e| PassError::of(PassErrorKind::Input, e.to_string()))?;
        }
        let mut frame = crate::frame_uniforms(&inputs.scene, &plan, image, light_size);
        frame.cam_fwd[3] = if self.params.jitter { 1.0 } else { 0.0 };
        frame.cam_right[3] = self.params.slab_samples as f32;
        let buffers = ctx.get::<GpuFrame>()?;
        ctx.queue()
            .write_buffer(&buffers.frame_buffer, 0, bytemuck::bytes_of(&frame));
        ctx.put(plan)
    }

    fn record(&self, _: &mut RecordContext<'_>) -> Result<(), PassError> {
        Ok(())
    }
}

/// Parameters of `FlipBlend`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlipBlendParams {
    /// Half-width in degrees of the blend, between 0 (off) and 45.
    pub degrees: f32,
}

/// The flip blend: within `degrees` of v.l = 0, where the slicing switches between front to
/// back and back to front, the frame is rendered in both orders and blended with a smooth
/// weight ([`flip_blend_weight`]), so the image does not jump as the light or camera crosses
/// the flip; those frames cost two renders. It sits in the pipeline's `LightLoop` and splits
/// each light's sweep ([`SweepSplit`]: this order keeps the weight, a second run in the other
/// order the rest). The multiple-scattering pipelines carry one
/// (their scattered light changes most at the flip); measured by `lightprop stability`
/// (docs/stability.md).
pub struct FlipBlend {
    degrees: f32,
}

impl PassType for FlipBlend {
    const NAME: &'static str = "FlipBlend";
    const SCOPE: PassScope = PassScope::Frame;
    const SUMMARY: &'static str = "near v.l = 0, blends the frame rendered in both slice orders";
    type Params = FlipBlendParams;

    fn new(params: FlipBlendParams, _: &BuildContext<'_>) -> Result<Self, ParamError> {
        if !(params.degrees.is_finite() && (0.0..=45.0).contains(&params.degrees)) {
            return Err(ParamError::new(
                "degrees",
                format!(
                    "{} must be a half-width in degrees between 0 (off) and 45",
                    params.degrees
                ),
            ));
        }
        Ok(FlipBlend {
            degrees: params.degrees,
        })
    }
}

impl Pass for FlipBlend {
    fn slots(&self) -> Vec<Slot> {
        vec![
            Slot::consume::<SlicePlan>("slice_plan"),
            Slot::produce::<SweepSplit>("flip_weight").sink(),
        ]
    }

    fn prepare(&self, _: &PrepareContext<'_>) -> Result<Box<dyn PreparedPass>, PassError> {
        Ok(Box::new(FlipBlend {
            degrees: self.degrees,
        }))
    }
}

impl PreparedPass for FlipBlend {
    fn update(&mut self, ctx: &mut UpdateContext<'_>) -> Result<(), PassError> {
        let plan = ctx.get::<SlicePlan>()?;
        let weight = (self.degrees > 0.0).then(|| {
            let w = flip_blend_weight(plan.view, plan.light_dir, self.degrees);
            if plan.order == SliceOrder::FrontToBack {
                w
            } else {
                1.0 - w
            }
        });
        ctx.put(SweepSplit(weight))
    }

    fn record(&self, _: &mut RecordContext<'_>) -> Result<(), PassError> {
        Ok(())
    }
}
