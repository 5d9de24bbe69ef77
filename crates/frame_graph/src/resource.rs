//! Resource descriptors as passes declare them (`ResourceDesc`, `SizeRule`), slot access, and the
//! resolved descriptors (`PhysicalDesc`) that the allocator compares and the executor creates.

use std::fmt;

/// What the caller fixes per compile: the size `SizeRule`s are relative to, and the formats
/// the adapter cannot render to (passes asking `BuildContext::format` or `renderable` for one
/// get its 16-bit fallback, and the compiled graph lists each substitution).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct GraphConfig {
    /// Output image size in pixels; buffer classes scale it.
    pub image_size: (u32, u32),
    /// Colour formats the device cannot use as render attachments (empty: all it is asked for).
    pub cannot_render: Vec<wgpu::TextureFormat>,
}

impl GraphConfig {
    /// A config for `image_size` on an adapter that renders every format asked for.
    pub fn new(image_size: (u32, u32)) -> Self {
        GraphConfig {
            image_size,
            cannot_render: Vec::new(),
        }
    }
}

/// The format used instead of `format` where the adapter cannot render it: the 16-bit float
/// format with the same channels (`None` when there is none).
pub fn fallback_format(format: wgpu::TextureFormat) -> Option<wgpu::TextureFormat> {
    use wgpu::TextureFormat as F;
    match format {
        F::Rgba32Float => Some(F::Rgba16Float),
        F::Rg32Float => Some(F::Rg16Float),
        F::R32Float => Some(F::R16Float),
        _ => None,
    }
}

/// Size of a 2D texture, resolved at compile time against `GraphConfig`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SizeRule {
    /// `scale` times the image size.
    Image {
        /// Factor, e.g. 0.5 for half resolution.
        scale: f32,
    },
    /// `scale` times the size of the pipeline's buffer class `class` (`buffers: {"light":
    /// (scale: 0.5)}`; the image size when the file does not list the class).
    Buffer {
        /// The class name, e.g. `"light"`.
        class: &'static str,
        /// Factor, e.g. 1.0 for the class's own size.
        scale: f32,
    },
    /// For readers only: whatever size the writer declares (a parameter of the writing pass,
    /// say). Writers must give a real size.
    AsWritten,
    /// A fixed size in texels.
    Fixed {
        /// Width in texels.
        width: u32,
        /// Height in texels.
        height: u32,
    },
}

/// What a slot's resource is, as the pass declares it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ResourceDesc {
    /// A 2D texture with a size rule.
    Texture2d {
        /// Texel format.
        format: wgpu::TextureFormat,
        /// Size rule.
        size: SizeRule,
    },
    /// A 3D texture of fixed size.
    Texture3d {
        /// Texel format.
        format: wgpu::TextureFormat,
        /// Width, height, depth in texels.
        size: (u32, u32, u32),
    },
    /// A graph-owned buffer (COPY_SRC and COPY_DST are always added to `usage`).
    Buffer {
        /// Size in bytes.
        size: u64,
        /// Usage the pass needs.
        usage: wgpu::BufferUsages,
    },
    /// A bind group and/or buffer supplied by the caller at execute time; only ever read.
    External,
    /// A typed value on the frame's blackboard, written by one node (`Slot::produce`) and read
    /// by others (`Slot::consume`); orders nodes like any resource, takes no GPU memory.
    Data(DataDesc),
    /// A typed value the caller puts on the blackboard (`Slot::input`); only ever read.
    Input(DataDesc),
}

/// The type of a blackboard entry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DataDesc {
    /// `std::any::type_name` of the value, for messages.
    pub type_name: &'static str,
    /// Its `TypeId`.
    pub type_id: std::any::TypeId,
    /// Who produces it (`Datum::PRODUCER`).
    pub producer: &'static str,
}

impl DataDesc {
    /// The descriptor of `T`.
    pub fn of<T: crate::pass::Datum>() -> Self {
        DataDesc {
            type_name: std::any::type_name::<T>(),
            type_id: std::any::TypeId::of::<T>(),
            producer: T::PRODUCER,
        }
    }

    /// The type's name without its module path.
    pub fn short_name(&self) -> &'static str {
        short_type_name(self.type_name)
    }
}

/// `a::b::C<d::E>` -> `C<d::E>`: the last path segment before any generics.
pub(crate) fn short_type_name(name: &'static str) -> &'static str {
    let head = name.split('<').next().unwrap_or(name);
    match head.rfind("::") {
        Some(i) => &name[i + 2..],
        None => name,
    }
}

impl fmt::Display for ResourceDesc {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ResourceDesc::Texture2d { format, size } => write!(f, "2D {format:?} ({size})"),
            ResourceDesc::Texture3d {
                format,
                size: (w, h, d),
            } => {
                write!(f, "3D {format:?} ({w}x{h}x{d})")
            }
            ResourceDesc::Buffer { size, usage } => write!(f, "buffer of {size} bytes ({usage:?})"),
            ResourceDesc::External => write!(f, "External"),
            ResourceDesc::Data(d) => write!(f, "data {}", d.short_name()),
            ResourceDesc::Input(d) => write!(f, "input {}", d.short_name()),
        }
    }
}

impl fmt::Display for SizeRule {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SizeRule::Image { scale } => write!(f, "image x{scale}"),
            SizeRule::Buffer { class, scale } => write!(f, "{class} x{scale}"),
            SizeRule::Fixed { width, height } => write!(f, "{width}x{height}"),
            SizeRule::AsWritten => write!(f, "as written"),
        }
    }
}

/// How a pass uses a slot's resource.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Access {
    /// Reads the value written before.
    Read,
    /// Overwrites the whole resource.
    Write,
    /// Blends into the resource; the executor clears it to `clear` before its first use in a
    /// frame (buffers are cleared to zero).
    Accumulate {
        /// Clear colour.
        clear: wgpu::Color,
    },
    /// Reads the resource's current version and writes its next one (two textures). Readers
    /// that do not modify see the last version; modifiers of one resource chain in file order
    /// after its writer.
    Modify,
}

impl Access {
    /// Whether the pass writes (or accumulates into) the resource.
    pub fn writes(&self) -> bool {
        !matches!(self, Access::Read)
    }
}

/// One resource a pass reads or writes, under a slot name that `bind` can rebind.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slot {
    /// Slot name, the key in a node's `bind` map.
    pub name: &'static str,
    /// Read, write or accumulate.
    pub access: Access,
    /// What the resource is.
    pub desc: ResourceDesc,
    /// Resource name used when `bind` does not name one.
    pub default_resource: &'static str,
    /// Whether this written resource is a graph output (pruning walks back from sinks).
    pub sink: bool,
}

impl Slot {
    /// A slot reading `desc`, bound by default to the resource of the same name.
    pub fn read(name: &'static str, desc: ResourceDesc) -> Self {
        Slot {
            name,
            access: Access::Read,
            desc,
            default_resource: name,
            sink: false,
        }
    }

    /// A slot overwriting `desc`, bound by default to the resource of the same name.
    pub fn write(name: &'static str, desc: ResourceDesc) -> Self {
        Slot {
            access: Access::Write,
            ..Slot::read(name, desc)
        }
    }

    /// A slot blending into `desc`, cleared to `clear` before its first use in a frame.
    pub fn accumulate(name: &'static str, desc: ResourceDesc, clear: wgpu::Color) -> Self {
        Slot {
            access: Access::Accumulate { clear },
            ..Slot::read(name, desc)
        }
    }

    /// A slot reading a resource's current version and writing its next (see
    /// `Access::Modify`); `RecordContext::view` gives the next, `input_view` the current.
    pub fn modify(name: &'static str, desc: ResourceDesc) -> Self {
        Slot {
            access: Access::Modify,
            ..Slot::read(name, desc)
        }
    }

    /// A slot reading a caller-supplied external (bind group or buffer) of the same name.
    pub fn external(name: &'static str) -> Self {
        Slot::read(name, ResourceDesc::External)
    }

    /// A slot producing blackboard value `T` under resource name `name`.
    pub fn produce<T: crate::pass::Datum>(name: &'static str) -> Self {
        Slot::write(name, ResourceDesc::Data(DataDesc::of::<T>()))
    }

    /// A slot reading blackboard value `T`, which a node of the graph must produce.
    pub fn consume<T: crate::pass::Datum>(name: &'static str) -> Self {
        Slot::read(name, ResourceDesc::Data(DataDesc::of::<T>()))
    }

    /// A slot reading blackboard value `T`, which the caller supplies (`FrameData::insert`).
    pub fn input<T: crate::pass::Datum>(name: &'static str) -> Self {
        Slot::read(name, ResourceDesc::Input(DataDesc::of::<T>()))
    }

    /// Binds the slot by default to `resource` instead of its own name.
    pub fn resource(self, resource: &'static str) -> Self {
        Slot {
            default_resource: resource,
            ..self
        }
    }

    /// Marks the slot as a graph output.
    pub fn sink(self) -> Self {
        Slot { sink: true, ..self }
    }
}

/// `size` scaled by `scale`, rounded, at least 1 in each dimension.
pub(crate) fn scale_size((w, h): (u32, u32), scale: f32) -> (u32, u32) {
    let scaled = |v: u32| ((v as f64 * scale as f64).round() as u32).max(1);
    (scaled(w), scaled(h))
}

/// The sizes size rules resolve against: the image and the pipeline's buffer classes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct BaseSizes {
    pub image: (u32, u32),
    pub classes: std::collections::BTreeMap<String, (u32, u32)>,
}

impl BaseSizes {
    /// The size of buffer class `class` (the image size when the pipeline does not list it).
    pub fn class(&self, class: &str) -> (u32, u32) {
        self.classes.get(class).copied().unwrap_or(self.image)
    }
}

/// A resource descriptor with its size resolved: what one physical resource is created from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PhysicalDesc {
    /// A texture (2D or 3D).
    Texture {
        /// Texel format.
        format: wgpu::TextureFormat,
        /// Dimension.
        dimension: wgpu::TextureDimension,
        /// Resolved size (depth 1 for 2D).
        size: wgpu::Extent3d,
    },
    /// A buffer.
    Buffer {
        /// Size in bytes.
        size: u64,
        /// Usage (union over the slots that use it).
        usage: wgpu::BufferUsages,
    },
}

impl PhysicalDesc {
    /// Resolves `desc` against `sizes`; `None` for externals.
    pub(crate) fn resolve(desc: &ResourceDesc, sizes: &BaseSizes) -> Option<Self> {
        let texture =
            |format, dimension, (width, height, depth): (u32, u32, u32)| PhysicalDesc::Texture {
                format,
                dimension,
                size: wgpu::Extent3d {
                    width: width.max(1),
                    height: height.max(1),
                    depth_or_array_layers: depth.max(1),
                },
            };
        match *desc {
            ResourceDesc::Texture2d { format, size } => {
                let (w, h) = match size {
                    SizeRule::Image { scale } => scale_size(sizes.image, scale),
                    SizeRule::Buffer { class, scale } => scale_size(sizes.class(class), scale),
                    SizeRule::Fixed { width, height } => (width, height),
                    // Placeholder: the writer's binding, which comes first, sizes the resource.
                    SizeRule::AsWritten => (1, 1),
                };
                Some(texture(format, wgpu::TextureDimension::D2, (w, h, 1)))
            }
            ResourceDesc::Texture3d { format, size } => {
                Some(texture(format, wgpu::TextureDimension::D3, size))
            }
            ResourceDesc::Buffer { size, usage } => Some(PhysicalDesc::Buffer {
                size,
                usage: usage | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
            }),
            ResourceDesc::External | ResourceDesc::Data(_) | ResourceDesc::Input(_) => None,
        }
    }

    /// Bytes of memory: format block size times extent for textures, the size for buffers.
    pub fn bytes(&self) -> u64 {
        match *self {
            PhysicalDesc::Texture { format, size, .. } => {
                let (bw, bh) = format.block_dimensions();
                let blocks_x = size.width.div_ceil(bw) as u64;
                let blocks_y = size.height.div_ceil(bh) as u64;
                block_bytes(format) * blocks_x * blocks_y * size.depth_or_array_layers as u64
            }
            PhysicalDesc::Buffer { size, .. } => size,
        }
    }

    /// The size as text: `WxH`, `WxHxD`, or `N bytes`.
    pub fn size_text(&self) -> String {
        match *self {
            PhysicalDesc::Texture {
                dimension: wgpu::TextureDimension::D3,
                size,
                ..
            } => {
                format!(
                    "{}x{}x{}",
                    size.width, size.height, size.depth_or_array_layers
                )
            }
            PhysicalDesc::Texture { size, .. } => format!("{}x{}", size.width, size.height),
            PhysicalDesc::Buffer { size, .. } => format!("{size} bytes"),
        }
    }
}

impl fmt::Display for PhysicalDesc {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PhysicalDesc::Texture {
                format, dimension, ..
            } => {
                let dim = if *dimension == wgpu::TextureDimension::D3 {
                    "3D"
                } else {
                    "2D"
                };
                write!(f, "{dim} {format:?} {}", self.size_text())
            }
            PhysicalDesc::Buffer { .. } => write!(f, "buffer {}", self.size_text()),
        }
    }
}

/// Bytes per block of `format`; depth/stencil formats without a copy size count 4 + 1.
fn block_bytes(format: wgpu::TextureFormat) -> u64 {
    if let Some(bytes) = format.block_copy_size(None) {
        return bytes as u64;
    }
    let depth = if format.has_depth_aspect() {
        format
            .block_copy_size(Some(wgpu::TextureAspect::DepthOnly))
            .unwrap_or(4)
    } else {
        0
    };
    let stencil = u32::from(format.has_stencil_aspect());
    (depth + stencil).max(1) as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolves_sizes_and_bytes() {
        let sizes = BaseSizes {
            image: (640, 480),
            classes: [("light".to_owned(), (256, 256))].into(),
        };
        let half = ResourceDesc::Texture2d {
            format: wgpu::TextureFormat::Rgba16Float,
            size: SizeRule::Image { scale: 0.5 },
        };
        let desc = PhysicalDesc::resolve(&half, &sizes).expect("texture");
        assert_eq!(desc.size_text(), "320x240");
        assert_eq!(desc.bytes(), 320 * 240 * 8);
        let tiny = ResourceDesc::Texture2d {
            format: wgpu::TextureFormat::R32Float,
            size: SizeRule::Buffer {
                class: "light",
                scale: 0.001,
            },
        };
        assert_eq!(
            PhysicalDesc::resolve(&tiny, &sizes).map(|d| d.bytes()),
            Some(4)
        );
        let depth = wgpu::TextureFormat::Depth24PlusStencil8;
        assert_eq!(block_bytes(depth), 5);
        assert_eq!(PhysicalDesc::resolve(&ResourceDesc::External, &sizes), None);
    }
}
