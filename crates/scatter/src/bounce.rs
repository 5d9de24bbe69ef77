//! `SurfaceBounce`: light bounced once off opaque surfaces, returned to the medium through the
//! two-stream model's back stream (beyond the paper).
//!
//! With the node in a pipeline the prepass keeps, per light ray, its first opaque hit's albedo
//! times the cosine to the light (`light_albedo`). Once a frame the node marches each light
//! ray of the scattered channel's grid through the medium to that hit and writes the hit's
//! exitance under the direct light, as a summed-area table (`bounce_exitance`,
//! shaders/scatter/surface_bounce.wgsl). `ScatterPropagate` follows each back window on to the
//! hit: the surface reflects the direct light (the table's mean over a box as wide as the hit
//! is far, so the lit floor around a medium's shadow lights its underside too) and the forward
//! stream reaching it (Lambertian), and what returns toward the light through the medium
//! joins the back channel B. The eye shades B in the medium, and B's forward share turns into
//! the scattered channel, so the bounced light also lights the medium on its way down again
//! and, through it, the surfaces below. Surfaces are not lit by other surfaces' bounce.

use crate::model::ScatterModel;
use lightprop_frame_graph::{
    BuildContext, Datum, ParamError, Pass, PassError, PassErrorKind, PassScope, PassType,
    PrepareContext, PreparedPass, RecordContext, ResourceDesc, SizeRule, Slot, TextureHandle,
    UpdateContext,
};
use lightprop_kit::{self as kit, SceneHandles};
use lightprop_slicing::features::{LIGHT_ALBEDO, LIGHT_DEPTH};
use lightprop_slicing::{LIGHT_BUFFER, features};
use serde::Deserialize;

/// Most medium samples from the back window's end to a surface beyond it.
pub const MAX_TAIL: u32 = 32;

/// Medium samples per light ray of the exitance march.
pub const MARCH_STEPS: u32 = 48;

/// Texels per side of the exitance table, over the light-depth map's rectangle.
pub const TABLE_SIZE: u32 = 128;

/// The summed-area table of the first hits' exitance under the direct light (over the
/// light-depth map's rectangle), which `ScatterPropagate` reads.
pub const EXITANCE: (&str, wgpu::TextureFormat) =
    ("bounce_exitance", wgpu::TextureFormat::Rgba32Float);

/// How `SurfaceBounce` and `ScatterPropagate` declare the exitance table.
pub(crate) fn exitance_desc(size: SizeRule) -> ResourceDesc {
    ResourceDesc::Texture2d {
        format: EXITANCE.1,
        size,
    }
}

/// Parameters of `SurfaceBounce`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceBounceParams {
    /// Medium samples along the light ray from the back window's end to a surface beyond it,
    /// through which the light reaching the surface and its reflection are attenuated
    /// (1..=32; default 4).
    #[serde(default = "default_tail")]
    pub tail: u32,
}

fn default_tail() -> u32 {
    4
}

impl Default for SurfaceBounceParams {
    fn default() -> Self {
        SurfaceBounceParams {
            tail: default_tail(),
        }
    }
}

/// This frame's surface bounce (a `SurfaceBounce` node's), read by `ScatterPropagate`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceBounceModel {
    /// Medium samples from the back window's end to a surface beyond it.
    pub tail: u32,
}

impl Datum for SurfaceBounceModel {
    const PRODUCER: &'static str = "a SurfaceBounce node";
}

/// The surface-bounce node: checks that the scattering model has the back stream the bounce
/// returns through, writes the exitance table and hands its constants to the propagation.
pub struct SurfaceBounce {
    tail: u32,
    features: kit::FeatureGroup,
    light_format: wgpu::TextureFormat,
    depth_format: wgpu::TextureFormat,
}

struct BounceGpu {
    tail: u32,
    features: Option<kit::PreparedFeatures>,
    exitance: wgpu::RenderPipeline,
    /// The exitance (written by the first pass, summed along x into the blur's scratch and
    /// along y into the table).
    own: wgpu::TextureView,
    sums: kit::SeparableBlur,
    layout: kit::GroupLayout,
    params: wgpu::Buffer,
    light: TextureHandle,
    depth: TextureHandle,
    albedo: TextureHandle,
    table: TextureHandle,
    scene: SceneHandles,
}

impl PassType for SurfaceBounce {
    const NAME: &'static str = "SurfaceBounce";
    const SCOPE: PassScope = PassScope::Frame;
    const SUMMARY: &'static str = "light bounced once off opaque surfaces, returned to the medium \
                                   through the two-stream model's back stream";
    type Params = SurfaceBounceParams;
    const REQUIRES: &'static [(&'static str, &'static str)] = &[
        (
            features::SCATTERING,
            "add the model whose back stream carries the bounced light, a Scattering node in the \
             frame list, e.g. `Node(name: \"scattering\", pass: Scattering(model: \
             Cone(back_window: 8)))`",
        ),
        (
            features::POLYGON_SHADOWS,
            "add the meshes' light-space maps the bounce starts from, a \
             `PolygonPrepass(shadows: true)` node in the frame list",
        ),
    ];

    fn new(params: SurfaceBounceParams, ctx: &BuildContext<'_>) -> Result<Self, ParamError> {
        if !(1..=MAX_TAIL).contains(&params.tail) {
            return Err(ParamError::new(
                "tail",
                format!("{} must lie in 1..={MAX_TAIL} medium samples", params.tail),
            ));
        }
        Ok(SurfaceBounce {
            tail: params.tail,
            features: kit::FeatureGroup::of(ctx, &[features::POLYGONS_BLOCK]),
            light_format: ctx.format(LIGHT_BUFFER, wgpu::TextureFormat::Rgba16Float),
            depth_format: ctx.renderable(LIGHT_DEPTH.0, LIGHT_DEPTH.1),
        })
    }

    fn provides(_: &SurfaceBounceParams) -> Vec<&'static str> {
        vec![features::SURFACE_BOUNCE]
    }
}

impl Pass for SurfaceBounce {
    fn slots(&self) -> Vec<Slot> {
        let as_written = |format| ResourceDesc::Texture2d {
            format,
            size: SizeRule::AsWritten,
        };
        let table = SizeRule::Fixed {
            width: TABLE_SIZE,
            height: TABLE_SIZE,
        };
        let mut slots = kit::scene_slots(false);
        slots.extend([
            Slot::consume::<ScatterModel>("scatter_model"),
            Slot::produce::<SurfaceBounceModel>("surface_bounce"),
            // The seeded light buffer, before the slice loop attenuates it.
            Slot::read("light", as_written(self.light_format)).resource("light_buffer"),
            Slot::read(LIGHT_DEPTH.0, as_written(self.depth_format)),
            Slot::read(LIGHT_ALBEDO.0, as_written(LIGHT_ALBEDO.1)),
            Slot::write(EXITANCE.0, exitance_desc(table)),
        ]);
        slots.extend(self.features.slots());
        slots
    }

    fn prepare(&self, ctx: &PrepareContext<'_>) -> Result<Box<dyn PreparedPass>, PassError> {
        let device = ctx.device();
        let scene = SceneHandles::new(ctx, false)?;
        let layout = kit::texture_layout(device, "surface bounce inputs", 4, true);
        let features = self.features.prepare(ctx)?;
        let target = [kit::target(EXITANCE.1)];
        let [exitance, rows, cols] = crate::fullscreen_pipelines(
            ctx,
            &scene,
            &layout,
            features.as_ref(),
            "scatter/surface_bounce.wgsl",
            [
                ("fs_exitance", &target),
                ("fs_rows", &target),
                ("fs_cols", &target),
            ],
        )?;
        let size = ctx.size(EXITANCE.0).ok_or_else(|| {
            PassError::of(
                PassErrorKind::Binding,
                format!("slot `{}` has no size", EXITANCE.0),
            )
        })?;
        let sums = kit::SeparableBlur::new(
            device,
            "surface bounce sums",
            (rows, cols),
            size,
            &[("surface bounce row sums", EXITANCE.1)],
            wgpu::Color::TRANSPARENT,
        );
        let params = kit::params_buffer(
            ctx,
            "surface bounce params",
            bytemuck::cast_slice(&[MARCH_STEPS as f32, 0.0, 0.0, 0.0]),
        );
        Ok(Box::new(BounceGpu {
            tail: self.tail,
            features,
            exitance,
            own: kit::scratch_view(device, "surface bounce exitance", size, EXITANCE.1),
            sums,
            layout,
            params,
            light: ctx.texture("light")?,
            depth: ctx.texture(LIGHT_DEPTH.0)?,
            albedo: ctx.texture(LIGHT_ALBEDO.0)?,
            table: ctx.texture(EXITANCE.0)?,
            scene,
        }))
    }
}

impl PreparedPass for BounceGpu {
    fn update(&mut self, ctx: &mut UpdateContext<'_>) -> Result<(), PassError> {
        let model = ctx.get::<ScatterModel>()?;
        let streams = model
            .cone
            .as_ref()
            .is_some_and(|c| c.streams && c.window > 1);
        if !streams {
            return Err(PassError::of(
                PassErrorKind::Input,
                format!(
                    "SurfaceBounce returns the bounced light through the two-stream model's back \
                     stream, but the Scattering node runs {}: choose `model: Cone(back_window: \
                     8)` (the default energy, Streams, with a back window of at least 2) or \
                     remove the SurfaceBounce node",
                    model.description
                ),
            ));
        }
        ctx.put(SurfaceBounceModel { tail: self.tail })
    }

    fn record(&self, ctx: &mut RecordContext<'_>) -> Result<(), PassError> {
        let gpu = self;
        let (light, depth, albedo) = (
            ctx.view(gpu.light)?,
            ctx.view(gpu.depth)?,
            ctx.view(gpu.albedo)?,
        );
        let group = |source: &wgpu::TextureView| {
            use kit::Bind::{Buffer, View};
            let bindings = [
                View(light),
                View(depth),
                View(albedo),
                View(source),
                Buffer(&gpu.params),
            ];
            gpu.layout.group(ctx.device(), "surface bounce", &bindings)
        };
        // The column sums read the row sums; the exitance pass reads `source` only for its
        // size, so it takes the same group.
        let cols = group(&gpu.sums.scratch()[0]);
        let rows = group(&gpu.own);
        let blocks = gpu.features.as_ref().map(|f| f.group(ctx)).transpose()?;
        let mut scene = gpu.scene.groups(ctx)?;
        scene.features = blocks.as_ref();
        let table = ctx.view(gpu.table)?;
        {
            let timestamps = ctx.timestamp_writes();
            let clear = wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT);
            let mut pass = kit::begin_pass(
                ctx.encoder(),
                "surface bounce exitance",
                &[(&gpu.own, clear)],
                None,
                timestamps,
            );
            pass.set_pipeline(&gpu.exitance);
            scene.set(&mut pass);
            pass.set_bind_group(2, &cols, &[]);
            pass.draw(0..3, 0..1);
        }
        gpu.sums.record(ctx, &scene, [&rows, &cols], &[table]);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lightprop_kit::gpu::scene_layout_entries;

    #[test]
    fn bounce_pipelines_fit_their_layouts() {
        let [on, _] = kit::feature_shader_variants();
        let lib = lightprop_kit::shader_library(crate::SHADERS).with(&on);
        let scene = scene_layout_entries();
        let own = kit::texture_layout_entries(4, true);
        // Group 3: the polygons' block (the light-depth map's rectangle).
        let blocks = kit::feature_layout_entries(&[features::POLYGONS_BLOCK]);
        for fs in ["fs_exitance", "fs_rows", "fs_cols"] {
            kit::check_bindings(
                &lib,
                "scatter/surface_bounce.wgsl",
                ("vs", fs),
                &[Some(&scene), None, Some(&own), Some(&blocks)],
            )
            .unwrap_or_else(|e| panic!("{e}"));
        }
    }
}
