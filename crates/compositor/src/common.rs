//! Slots and handles the compositor's passes share: the light and eye buffers and the polygon
//! prepass's outputs. Everything generic comes from `lightprop_slicing::kit`.

use lightprop_frame_graph::{
    BuildContext, PassError, PrepareContext, RecordContext, ResourceDesc, SizeRule, Slot,
    TextureHandle,
};
use lightprop_slicing::gpu::SliceDraws;
use lightprop_slicing::{EYE_BUFFER, LIGHT_BUFFER};

/// The light and eye buffer formats of a pipeline (`buffers: {"light": (format: ...)}`);
/// without one in the file, Rgba16Float.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Formats {
    pub light: wgpu::TextureFormat,
    pub eye: wgpu::TextureFormat,
    /// The prepass's world-position G-buffer and light-depth map, as it writes them.
    pub position: wgpu::TextureFormat,
    pub depth: wgpu::TextureFormat,
}

impl Formats {
    pub fn new(ctx: &BuildContext<'_>) -> Self {
        use lightprop_prepass_formats as p;
        Formats {
            light: ctx.format(LIGHT_BUFFER, wgpu::TextureFormat::Rgba16Float),
            eye: ctx.format(EYE_BUFFER, wgpu::TextureFormat::Rgba16Float),
            position: ctx.renderable(p::POSITION.0, p::POSITION.1),
            depth: ctx.renderable(p::LIGHT_DEPTH.0, p::LIGHT_DEPTH.1),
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

    /// A texture of the eye buffer's class (image sized).
    pub fn eye(&self) -> ResourceDesc {
        ResourceDesc::Texture2d {
            format: self.eye,
            size: SizeRule::Image { scale: 1.0 },
        }
    }
}

/// The shader library the compositor's passes compile from.
pub(crate) fn library() -> lightprop_gpu::ShaderLibrary {
    lightprop_slicing::shader_library(crate::SHADERS)
}

/// The prepass's own render targets (name, preferred format); `lightprop-prepass` writes them
/// with the same names and formats, and both ask `BuildContext::renderable` for the format.
mod lightprop_prepass_formats {
    pub const POSITION: (&str, wgpu::TextureFormat) =
        ("gbuffer_position", wgpu::TextureFormat::Rgba32Float);
    pub const LIGHT_DEPTH: (&str, wgpu::TextureFormat) =
        ("light_depth", wgpu::TextureFormat::R32Float);
}

/// Slots of the polygon prepass outputs a mixed-scene pass reads, in binding order after
/// its first input.
const SURFACE_INPUTS: [&str; 4] = [
    "gbuffer_position",
    "gbuffer_normal",
    "gbuffer_albedo",
    "light_depth",
];

/// Read slots of the prepass outputs, in the formats the prepass writes.
pub(crate) fn surface_slots(formats: &Formats) -> Vec<Slot> {
    let image = |format| ResourceDesc::Texture2d {
        format,
        size: SizeRule::Image { scale: 1.0 },
    };
    vec![
        Slot::read("gbuffer_position", image(formats.position)),
        Slot::read("gbuffer_normal", image(wgpu::TextureFormat::Rgba16Float)),
        Slot::read("gbuffer_albedo", image(wgpu::TextureFormat::Rgba8Unorm)),
        depth_slot(formats),
    ]
}

/// Handles of the [`surface_slots`], in binding order.
pub(crate) fn surface_handles(ctx: &PrepareContext<'_>) -> Result<Vec<TextureHandle>, PassError> {
    SURFACE_INPUTS.iter().map(|s| ctx.texture(s)).collect()
}

/// The read slot of the prepass's light-depth map (its size is the prepass's parameter).
pub(crate) fn depth_slot(formats: &Formats) -> Slot {
    Slot::read(
        "light_depth",
        ResourceDesc::Texture2d {
            format: formats.depth,
            size: SizeRule::AsWritten,
        },
    )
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

/// "`pass` was recorded before prepare": a bug in the executor, reported, not panicked.
pub(crate) fn unprepared(kind: &str) -> PassError {
    PassError::new(format!("{kind} was recorded before it was prepared"))
}
