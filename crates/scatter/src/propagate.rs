//! `ScatterPropagate`: the cone model's per-slice step (shaders/scatter/scatter_propagate.wgsl).

use crate::bounce::{EXITANCE, SurfaceBounceModel, exitance_desc};
use crate::model::{Kernel, SCATTER_FORMAT, ScatterModel, scatter_desc};
use lightprop_frame_graph::{
    BuildContext, ParamError, Pass, PassError, PassErrorKind, PassScope, PassType, PrepareContext,
    PreparedPass, RecordContext, ResourceDesc, SizeRule, Slot, TextureHandle, UpdateContext,
};
use lightprop_kit::{self as kit, SceneHandles, texture_layout};
use lightprop_slicing::features::{LIGHT_ALBEDO, LIGHT_DEPTH};
use lightprop_slicing::{LIGHT_BUFFER, SCATTER_BUFFER, features};
use serde::Deserialize;

/// Most taps on each side of the lateral blur.
pub const MAX_SPREAD_TAPS: u32 = 32;

/// Parameters of `ScatterPropagate`: none. With polygon shadows (a `PolygonPrepass` with
/// `shadows: true`), opaque polygons (the prepass's light-depth map) stop scattered light at
/// the slice whose interval holds their first hit; with a `SurfaceBounce` node the back
/// window goes on to that hit and returns what it reflects (the light-albedo map).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScatterPropagateParams {}

#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct PropagateUniform {
    fractions: [f32; 4],
    params: [f32; 4],
    back: [f32; 4],
    bounce: [f32; 4],
}

/// Per slice: blurs the scattered channel by the spread the last slab owed, then adds this
/// slab's forward (and returning back) scattering and attenuates it (`scatter_buffer` ->
/// `scatter_next`, carried by the slice loop). Reads the light buffer before this slice's
/// attenuation.
pub struct ScatterPropagate {
    occluders: bool,
    /// Light bounced off surfaces (a `SurfaceBounce` node).
    bounce: bool,
    /// The polygons' uniform block, in mixed scenes.
    features: kit::FeatureGroup,
    light_format: wgpu::TextureFormat,
    format: wgpu::TextureFormat,
    depth_format: wgpu::TextureFormat,
}

struct PropagateGpu {
    occluders: bool,
    features: Option<kit::PreparedFeatures>,
    /// The x blur and the update (which blurs in y); the scratch is the update's input.
    blur: kit::SeparableBlur,
    layout: kit::GroupLayout,
    params: wgpu::Buffer,
    input: TextureHandle,
    back_input: TextureHandle,
    back_output: TextureHandle,
    light: TextureHandle,
    depth: Option<TextureHandle>,
    /// With the bounce: the light-albedo map and the exitance table.
    albedo: Option<(TextureHandle, TextureHandle)>,
    output: TextureHandle,
    scene: SceneHandles,
}

impl PassType for ScatterPropagate {
    const NAME: &'static str = "ScatterPropagate";
    const SCOPE: PassScope = PassScope::PerSlice;
    const SUMMARY: &'static str = "carries the cone model's scattered light one slab on: lateral spread, forward and back scattering, attenuation";
    type Params = ScatterPropagateParams;
    const REQUIRES: &'static [(&'static str, &'static str)] = &[(
        features::SCATTERING,
        "add the model it propagates, a Scattering node in the frame list, e.g. \
         `Node(name: \"scattering\", pass: Scattering(model: Cone(back_window: 8)))`",
    )];

    fn new(_: ScatterPropagateParams, ctx: &BuildContext<'_>) -> Result<Self, ParamError> {
        Ok(ScatterPropagate {
            features: kit::FeatureGroup::of(ctx, &[features::POLYGONS_BLOCK]),
            occluders: ctx.has_feature(features::POLYGON_SHADOWS),
            bounce: ctx.has_feature(features::SURFACE_BOUNCE),
            light_format: ctx.format(LIGHT_BUFFER, wgpu::TextureFormat::Rgba16Float),
            format: ctx.format(SCATTER_BUFFER, SCATTER_FORMAT),
            depth_format: ctx.renderable(LIGHT_DEPTH.0, LIGHT_DEPTH.1),
        })
    }
}

impl Pass for ScatterPropagate {
    fn carries(&self) -> Vec<(&'static str, &'static str)> {
        vec![("scattered_in", "scattered_out"), ("back_in", "back_out")]
    }

    fn slots(&self) -> Vec<Slot> {
        let as_written = |format| ResourceDesc::Texture2d {
            format,
            size: SizeRule::AsWritten,
        };
        let mut slots = kit::scene_slots(true);
        slots.extend([
            Slot::consume::<ScatterModel>("scatter_model"),
            Slot::read("light", as_written(self.light_format)).resource("light_buffer"),
            Slot::read("scattered_in", scatter_desc(self.format)).resource("scatter_buffer"),
            Slot::write("scattered_out", scatter_desc(self.format)).resource("scatter_next"),
            Slot::read("back_in", scatter_desc(self.format)).resource("back_buffer"),
            Slot::write("back_out", scatter_desc(self.format)).resource("back_next"),
        ]);
        if self.occluders {
            slots.push(Slot::read(LIGHT_DEPTH.0, as_written(self.depth_format)));
        }
        if self.bounce {
            slots.extend([
                Slot::consume::<SurfaceBounceModel>("surface_bounce"),
                Slot::read(LIGHT_ALBEDO.0, as_written(LIGHT_ALBEDO.1)),
                Slot::read(EXITANCE.0, exitance_desc(SizeRule::AsWritten)),
            ]);
        }
        slots.extend(self.features.slots());
        slots
    }

    fn prepare(&self, ctx: &PrepareContext<'_>) -> Result<Box<dyn PreparedPass>, PassError> {
        let device = ctx.device();
        let scene = SceneHandles::new(ctx, true)?;
        let layout = texture_layout(device, "scatter propagate inputs", 6, true);
        let features = self.features.prepare(ctx)?;
        let format = ctx.format("scattered_out").unwrap_or(self.format);
        let [blur_x, update] = crate::fullscreen_pipelines(
            ctx,
            &scene,
            &layout,
            features.as_ref(),
            "scatter/scatter_propagate.wgsl",
            [
                ("fs_blur_x", &[kit::target(format)]),
                ("fs_update", &[kit::target(format), kit::target(format)]),
            ],
        )?;
        let size = ctx.size("scattered_out").ok_or_else(|| {
            PassError::of(PassErrorKind::Binding, "slot `scattered_out` has no size")
        })?;
        let blur = kit::SeparableBlur::new(
            device,
            "scatter propagate",
            (blur_x, update),
            size,
            &[("scatter propagate scratch", format)],
            wgpu::Color::TRANSPARENT,
        );
        let params = kit::params_buffer(
            ctx,
            "scatter propagate params",
            bytemuck::bytes_of(&PropagateUniform {
                fractions: [0.0; 4],
                params: [1.0, 0.0, MAX_SPREAD_TAPS as f32, 0.0],
                back: [0.0; 4],
                bounce: [0.0; 4],
            }),
        );
        Ok(Box::new(PropagateGpu {
            occluders: self.occluders,
            features,
            blur,
            layout,
            params,
            input: ctx.texture("scattered_in")?,
            back_input: ctx.texture("back_in")?,
            back_output: ctx.texture("back_out")?,
            light: ctx.texture("light")?,
            depth: if self.occluders {
                Some(ctx.texture(LIGHT_DEPTH.0)?)
            } else {
                None
            },
            albedo: if self.bounce {
                Some((ctx.texture(LIGHT_ALBEDO.0)?, ctx.texture(EXITANCE.0)?))
            } else {
                None
            },
            output: ctx.texture("scattered_out")?,
            scene,
        }))
    }
}

impl PreparedPass for PropagateGpu {
    fn update(&mut self, ctx: &mut UpdateContext<'_>) -> Result<(), PassError> {
        let gpu = &*self;
        let model = ctx.get::<ScatterModel>()?;
        let Some(c) = model.cone else {
            return Err(PassError::of(
                PassErrorKind::Input,
                format!(
                    "ScatterPropagate needs the Cone model, but the Scattering node runs {}: remove \
                 the ScatterPropagate node (octaves need no per-slice work) or choose \
                 `model: Cone(...)`",
                    model.description
                ),
            ));
        };
        let bounce = self.albedo.is_some();
        let tail = if bounce {
            ctx.get::<SurfaceBounceModel>()?.tail
        } else {
            0
        };
        let tan = c.cone.tan();
        let values = PropagateUniform {
            fractions: [c.forward, c.back, tan * tan, c.max_free_path],
            params: [
                c.window as f32,
                match c.kernel {
                    Kernel::Gaussian => 0.0,
                    Kernel::Box => 1.0,
                },
                MAX_SPREAD_TAPS as f32,
                if self.occluders { 1.0 } else { 0.0 },
            ],
            back: [
                c.back_depth,
                if c.streams { 1.0 } else { 0.0 },
                c.forward_cos,
                c.back_cos,
            ],
            bounce: [if bounce { 1.0 } else { 0.0 }, tail as f32, 0.0, 0.0],
        };
        ctx.queue()
            .write_buffer(&gpu.params, 0, bytemuck::bytes_of(&values));
        Ok(())
    }

    fn record(&self, ctx: &mut RecordContext<'_>) -> Result<(), PassError> {
        let gpu = self;
        let light = ctx.view(gpu.light)?;
        let depth = match gpu.depth {
            Some(d) => ctx.view(d)?,
            None => light,
        };
        let back = ctx.view(gpu.back_input)?;
        let (albedo, exitance) = match gpu.albedo {
            Some((a, e)) => (ctx.view(a)?, ctx.view(e)?),
            None => (light, light),
        };
        let group = |source: &wgpu::TextureView| {
            use kit::Bind::{Buffer, View};
            let bindings = [
                View(source),
                View(light),
                View(depth),
                View(back),
                View(albedo),
                View(exitance),
                Buffer(&gpu.params),
            ];
            gpu.layout
                .group(ctx.device(), "scatter propagate", &bindings)
        };
        let first = group(ctx.view(gpu.input)?);
        let second = group(&gpu.blur.scratch()[0]);
        let blocks = gpu.features.as_ref().map(|f| f.group(ctx)).transpose()?;
        let mut scene = gpu.scene.groups(ctx)?;
        scene.features = blocks.as_ref();
        let output = ctx.view(gpu.output)?;
        let back_output = ctx.view(gpu.back_output)?;
        gpu.blur
            .record(ctx, &scene, [&first, &second], &[output, back_output]);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lightprop_kit::gpu::{scene_layout_entries, slice_layout_entries};

    #[test]
    fn propagate_pipelines_fit_their_layouts_and_params() {
        let [on, _] = kit::feature_shader_variants();
        let lib = lightprop_kit::shader_library(crate::SHADERS).with(&on);
        let (scene, slice) = (scene_layout_entries(), slice_layout_entries());
        let own = kit::texture_layout_entries(6, true);
        // Group 3: the polygons' block, in mixed scenes.
        let blocks = kit::feature_layout_entries(&[features::POLYGONS_BLOCK]);
        for fs in ["fs_blur_x", "fs_update"] {
            kit::check_bindings(
                &lib,
                "scatter/scatter_propagate.wgsl",
                ("vs", fs),
                &[Some(&scene), Some(&slice), Some(&own), Some(&blocks)],
            )
            .unwrap_or_else(|e| panic!("{e}"));
        }
        lightprop_gpu::assert_mirrors!(
            lib,
            "scatter/scatter_propagate.wgsl",
            "Propagate",
            PropagateUniform {
                fractions,
                params,
                back,
                bounce
            }
        );
    }
}
