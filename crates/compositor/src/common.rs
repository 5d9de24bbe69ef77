//! Slots and handles the compositor's passes share: the light and eye buffers and the polygon
//! prepass's outputs. Everything generic comes from `lightprop_kit`.

use lightprop_frame_graph::{
    BuildContext, PassError, PrepareContext, RecordContext, ResourceDesc, SizeRule, Slot,
    TextureHandle,
};
use lightprop_kit::gpu::SliceDraws;
use lightprop_slicing::features::{GBUFFER, LIGHT_DEPTH, LIGHT_EXIT, SOFT_BUFFER};
use lightprop_slicing::{EYE_BUFFER, LIGHT_BUFFER, SCATTER_BUFFER, eye_texture};

/// The light and eye buffer formats of a pipeline (`buffers: {"light": (format: ...)}`);
/// without one in the file, Rgba16Float.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Formats {
    pub light: wgpu::TextureFormat,
    pub eye: wgpu::TextureFormat,
    /// The prepass's G-buffer and light-depth map, as it writes them.
    pub gbuffer: [wgpu::TextureFormat; 3],
    pub depth: wgpu::TextureFormat,
}

impl Formats {
    pub fn new(ctx: &BuildContext<'_>) -> Self {
        Formats {
            light: ctx.format(LIGHT_BUFFER, wgpu::TextureFormat::Rgba16Float),
            eye: ctx.format(EYE_BUFFER, wgpu::TextureFormat::Rgba16Float),
            gbuffer: GBUFFER.map(|(name, f)| ctx.renderable(name, f)),
            depth: ctx.renderable(LIGHT_DEPTH.0, LIGHT_DEPTH.1),
        }
    }

    /// A texture of the light buffer's class.
    pub fn light(&self) -> ResourceDesc {
        ResourceDesc::Texture2d {
            format: self.light,
            size: SizeRule::Buffer {
                class: LIGHT_BUFFER,
                scale: 1.0,
            },
        }
    }

    /// A texture of the eye buffer's class (the image's size times the supersampling).
    pub fn eye(&self) -> ResourceDesc {
        eye_texture(self.eye)
    }
}

/// A read slot `slot` of a texture in `format` whose size is its writer's (`SizeRule::AsWritten`).
fn written_slot(slot: &'static str, format: wgpu::TextureFormat) -> Slot {
    Slot::read(
        slot,
        ResourceDesc::Texture2d {
            format,
            size: SizeRule::AsWritten,
        },
    )
}

/// A read slot `slot` of one of the scattering model's channels, bound to `resource`
/// (`scatter_buffer` or `back_buffer` per slice, `scatter_next` after the loop); its size is
/// the model's.
pub(crate) fn scatter_slot(
    ctx: &BuildContext<'_>,
    slot: &'static str,
    resource: &'static str,
) -> Slot {
    written_slot(
        slot,
        ctx.format(SCATTER_BUFFER, wgpu::TextureFormat::Rgba32Float),
    )
    .resource(resource)
}

/// A read slot `slot` of the soft-shadow blocker channel (`soft_buffer` per slice,
/// `soft_next` after the loop), the size of the light buffer it goes beside.
pub(crate) fn soft_slot(
    ctx: &BuildContext<'_>,
    slot: &'static str,
    resource: &'static str,
) -> Slot {
    written_slot(slot, ctx.renderable(SOFT_BUFFER.0, SOFT_BUFFER.1)).resource(resource)
}

/// The shader library the compositor's passes compile from.
pub(crate) fn library() -> lightprop_gpu::ShaderLibrary {
    lightprop_kit::shader_library(crate::SHADERS)
}

/// Read slots of the prepass outputs (G-buffer, then light-depth map: the shaders' binding
/// order after their first input), in the formats the prepass writes.
pub(crate) fn surface_slots(formats: &Formats) -> Vec<Slot> {
    let mut slots: Vec<Slot> = GBUFFER
        .iter()
        .zip(formats.gbuffer)
        .map(|((name, _), format)| Slot::read(name, eye_texture(format)))
        .collect();
    slots.push(depth_slot(formats));
    slots
}

/// Handles of the [`surface_slots`], in binding order.
pub(crate) fn surface_handles(ctx: &PrepareContext<'_>) -> Result<Vec<TextureHandle>, PassError> {
    GBUFFER
        .iter()
        .map(|(name, _)| *name)
        .chain([LIGHT_DEPTH.0])
        .map(|s| ctx.texture(s))
        .collect()
}

/// The read slot of the prepass's light-depth map (its size is the prepass's parameter).
pub(crate) fn depth_slot(formats: &Formats) -> Slot {
    written_slot(LIGHT_DEPTH.0, formats.depth)
}

/// The read slot of the prepass's exit map (kept with a `SoftShadows` node), which soft
/// shadows take as a second occluder layer.
pub(crate) fn exit_slot(formats: &Formats) -> Slot {
    written_slot(LIGHT_EXIT.0, formats.depth)
}

/// The vertex ranges of semi-transparent triangles this slice invocation draws (none outside
/// the slice loop or where the slice's interval holds none).
pub(crate) fn slice_polygons<'a>(
    ctx: &RecordContext<'a>,
    draws: &'a SliceDraws,
) -> Option<&'a [(u32, u32)]> {
    ctx.slice()
        .and_then(|s| draws.transparent.get(s.index as usize))
        .map(Vec::as_slice)
        .filter(|r| !r.is_empty())
}
