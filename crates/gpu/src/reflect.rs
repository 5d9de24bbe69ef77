//! Reflection of composed WGSL through naga, compared with the Rust side: the bindings an
//! entry point pair uses against the bind group layout entries a pipeline is built with, and
//! the layout of a WGSL struct against a `#[repr(C)]` Rust struct. A mismatch is an error
//! naming the shader's file and line instead of a wgpu validation panic at submission.
use std::fmt;

use lightprop_wgsl::{Composed, Location};

/// What a binding is, as far as a pipeline layout must agree with the shader.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum BindingKind {
    /// A sampled texture.
    Texture {
        dim: wgpu::TextureViewDimension,
        sample: SampleClass,
        multisampled: bool,
    },
    /// A storage texture (format and access as naga names them).
    StorageTexture {
        dim: wgpu::TextureViewDimension,
        format: String,
        access: StorageAccess,
    },
    ExternalTexture,
    Sampler {
        comparison: bool,
    },
    Buffer(wgpu::BufferBindingType),
    AccelerationStructure,
    /// Anything this reflection does not model (e.g. binding arrays); never matches.
    Other(String),
}

/// The sample type class of a sampled texture (filterability is checked separately, from the
/// samplers an entry point uses it with).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleClass {
    Float,
    Sint,
    Uint,
    Depth,
}

/// Storage texture access.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StorageAccess {
    Read,
    Write,
    ReadWrite,
    Atomic,
}

fn dim_name(dim: wgpu::TextureViewDimension) -> &'static str {
    use wgpu::TextureViewDimension as D;
    match dim {
        D::D1 => "1d",
        D::D2 => "2d",
        D::D2Array => "2d_array",
        D::Cube => "cube",
        D::CubeArray => "cube_array",
        D::D3 => "3d",
    }
}

impl fmt::Display for BindingKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BindingKind::Texture {
                dim,
                sample,
                multisampled,
            } => {
                let ms = if *multisampled { "multisampled_" } else { "" };
                match sample {
                    SampleClass::Depth => write!(f, "texture_depth_{ms}{}", dim_name(*dim)),
                    s => {
                        let t = match s {
                            SampleClass::Sint => "i32",
                            SampleClass::Uint => "u32",
                            _ => "f32",
                        };
                        write!(f, "texture_{ms}{}<{t}>", dim_name(*dim))
                    }
                }
            }
            BindingKind::StorageTexture {
                dim,
                format,
                access,
            } => write!(
                f,
                "texture_storage_{}<{format}, {access:?}>",
                dim_name(*dim)
            ),
            BindingKind::ExternalTexture => f.write_str("texture_external"),
            BindingKind::Sampler { comparison: false } => f.write_str("sampler"),
            BindingKind::Sampler { comparison: true } => f.write_str("sampler_comparison"),
            BindingKind::Buffer(wgpu::BufferBindingType::Uniform) => f.write_str("var<uniform>"),
            BindingKind::Buffer(wgpu::BufferBindingType::Storage { read_only: true }) => {
                f.write_str("var<storage, read>")
            }
            BindingKind::Buffer(wgpu::BufferBindingType::Storage { read_only: false }) => {
                f.write_str("var<storage, read_write>")
            }
            BindingKind::AccelerationStructure => f.write_str("acceleration_structure"),
            BindingKind::Other(s) => f.write_str(s),
        }
    }
}

impl BindingKind {
    /// The kind a layout entry's binding type declares.
    pub fn of_layout(ty: &wgpu::BindingType) -> Self {
        use wgpu::BindingType as B;
        match *ty {
            B::Buffer { ty, .. } => BindingKind::Buffer(ty),
            B::Sampler(s) => BindingKind::Sampler {
                comparison: s == wgpu::SamplerBindingType::Comparison,
            },
            B::Texture {
                sample_type,
                view_dimension,
                multisampled,
            } => BindingKind::Texture {
                dim: view_dimension,
                sample: match sample_type {
                    wgpu::TextureSampleType::Float { .. } => SampleClass::Float,
                    wgpu::TextureSampleType::Sint => SampleClass::Sint,
                    wgpu::TextureSampleType::Uint => SampleClass::Uint,
                    wgpu::TextureSampleType::Depth => SampleClass::Depth,
                },
                multisampled,
            },
            B::StorageTexture {
                access,
                format,
                view_dimension,
            } => BindingKind::StorageTexture {
                dim: view_dimension,
                format: format!("{format:?}"),
                access: match access {
                    wgpu::StorageTextureAccess::ReadOnly => StorageAccess::Read,
                    wgpu::StorageTextureAccess::WriteOnly => StorageAccess::Write,
                    wgpu::StorageTextureAccess::ReadWrite => StorageAccess::ReadWrite,
                    wgpu::StorageTextureAccess::Atomic => StorageAccess::Atomic,
                },
            },
            B::ExternalTexture => BindingKind::ExternalTexture,
            B::AccelerationStructure { .. } => BindingKind::AccelerationStructure,
        }
    }

    /// The kind of a naga global (`None`: not a resource binding).
    pub fn of_global(module: &naga::Module, var: &naga::GlobalVariable) -> Option<Self> {
        Some(match var.space {
            naga::AddressSpace::Uniform => BindingKind::Buffer(wgpu::BufferBindingType::Uniform),
            naga::AddressSpace::Storage { access } => {
                BindingKind::Buffer(wgpu::BufferBindingType::Storage {
                    read_only: !access.contains(naga::StorageAccess::STORE),
                })
            }
            naga::AddressSpace::Handle => match module.types[var.ty].inner {
                naga::TypeInner::Image {
                    dim,
                    arrayed,
                    class,
                } => {
                    use naga::ImageDimension as N;
                    use wgpu::TextureViewDimension as D;
                    let dim = match (dim, arrayed) {
                        (N::D1, _) => D::D1,
                        (N::D2, false) => D::D2,
                        (N::D2, true) => D::D2Array,
                        (N::D3, _) => D::D3,
                        (N::Cube, false) => D::Cube,
                        (N::Cube, true) => D::CubeArray,
                    };
                    match class {
                        naga::ImageClass::Sampled { kind, multi } => BindingKind::Texture {
                            dim,
                            sample: match kind {
                                naga::ScalarKind::Sint => SampleClass::Sint,
                                naga::ScalarKind::Uint => SampleClass::Uint,
                                _ => SampleClass::Float,
                            },
                            multisampled: multi,
                        },
                        naga::ImageClass::Depth { multi } => BindingKind::Texture {
                            dim,
                            sample: SampleClass::Depth,
                            multisampled: multi,
                        },
                        naga::ImageClass::External => BindingKind::ExternalTexture,
                        naga::ImageClass::Storage { format, access } => {
                            let (load, store) = (
                                access.contains(naga::StorageAccess::LOAD),
                                access.contains(naga::StorageAccess::STORE),
                            );
                            BindingKind::StorageTexture {
                                dim,
                                format: format!("{format:?}"),
                                access: if access.contains(naga::StorageAccess::ATOMIC) {
                                    StorageAccess::Atomic
                                } else if load && store {
                                    StorageAccess::ReadWrite
                                } else if store {
                                    StorageAccess::Write
                                } else {
                                    StorageAccess::Read
                                },
                            }
                        }
                    }
                }
                naga::TypeInner::Sampler { comparison } => BindingKind::Sampler { comparison },
                naga::TypeInner::AccelerationStructure { .. } => BindingKind::AccelerationStructure,
                naga::TypeInner::BindingArray { .. } => {
                    BindingKind::Other("binding_array (not checked)".into())
                }
                ref other => BindingKind::Other(format!("{other:?}")),
            },
            _ => return None,
        })
    }

    /// Whether a layout entry of kind `layout` can serve a shader binding of kind `self`
    /// (as wgpu decides: equal, except that a write-only storage texture may sit in a
    /// read-write binding).
    pub fn accepts(&self, layout: &BindingKind) -> bool {
        match (self, layout) {
            (
                BindingKind::StorageTexture {
                    dim,
                    format,
                    access: StorageAccess::Write,
                },
                BindingKind::StorageTexture {
                    dim: d,
                    format: f,
                    access: StorageAccess::ReadWrite,
                },
            ) => dim == d && format == f,
            (BindingKind::Other(_), _) => false,
            (a, b) => a == b,
        }
    }
}

/// One resource binding of a shader that given entry points use.
#[derive(Clone, Debug)]
pub struct ShaderBinding {
    pub group: u32,
    pub binding: u32,
    /// The global's name in WGSL.
    pub name: String,
    pub kind: BindingKind,
    /// The stages of the entry points that use it.
    pub stages: wgpu::ShaderStages,
    /// Bytes a buffer binding reads (one element of a runtime-sized array).
    pub size: Option<u64>,
    /// Where the global is declared.
    pub at: Location,
    handle: naga::Handle<naga::GlobalVariable>,
}

/// The bindings some entry points use ([`Reflected::bindings`]).
#[derive(Clone, Debug)]
pub struct EntryBindings {
    /// By (group, binding).
    pub bindings: Vec<ShaderBinding>,
    /// (texture, sampler) pairs sampled together, as indices into `bindings`.
    pub sampled: Vec<(usize, usize)>,
}

/// A binding the layout does not provide as the shader declares it.
#[derive(Clone, Debug)]
pub struct BindingMismatch {
    /// The shader (library name) the pipeline is built from.
    pub shader: String,
    /// Where the global is declared (file, line).
    pub at: Location,
    pub group: u32,
    pub binding: u32,
    pub name: String,
    /// The binding's kind in the shader.
    pub shader_kind: BindingKind,
    /// The layout entry's kind, if the layout has one at (group, binding).
    pub layout_kind: Option<BindingKind>,
    /// What disagrees.
    pub problem: String,
}

impl fmt::Display for BindingMismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: @group({}) @binding({}) `{}` is {} in {}, but {}",
            self.at,
            self.group,
            self.binding,
            self.name,
            self.shader_kind,
            self.shader,
            self.problem
        )
    }
}

/// Why a shader's bindings do not fit a pipeline layout.
#[derive(Clone, Debug, thiserror::Error)]
pub enum BindingError {
    /// A requested entry point does not exist.
    #[error("{shader} has no entry point `{name}` (it has {known})")]
    NoEntryPoint {
        shader: String,
        name: String,
        known: String,
    },
    /// Bindings that disagree with the layout, one per line.
    #[error("{}", .0.iter().map(ToString::to_string).collect::<Vec<_>>().join("\n"))]
    Mismatches(Vec<BindingMismatch>),
}

impl BindingError {
    /// The mismatches (empty for a missing entry point).
    pub fn mismatches(&self) -> &[BindingMismatch] {
        match self {
            BindingError::Mismatches(m) => m,
            BindingError::NoEntryPoint { .. } => &[],
        }
    }
}

fn stage_bit(stage: naga::ShaderStage) -> wgpu::ShaderStages {
    match stage {
        naga::ShaderStage::Vertex => wgpu::ShaderStages::VERTEX,
        naga::ShaderStage::Fragment => wgpu::ShaderStages::FRAGMENT,
        naga::ShaderStage::Compute => wgpu::ShaderStages::COMPUTE,
        naga::ShaderStage::Task => wgpu::ShaderStages::TASK,
        naga::ShaderStage::Mesh => wgpu::ShaderStages::MESH,
        _ => wgpu::ShaderStages::empty(),
    }
}

/// A validated module with its composition, for reflection.
#[derive(Debug)]
pub struct Reflected<'a> {
    /// Library name of the shader (for messages).
    pub shader: &'a str,
    pub composed: &'a Composed,
    pub module: &'a naga::Module,
    pub info: &'a naga::valid::ModuleInfo,
}

impl Reflected<'_> {
    fn entry_point(&self, name: &str) -> Result<usize, BindingError> {
        self.module
            .entry_points
            .iter()
            .position(|e| e.name == name)
            .ok_or_else(|| BindingError::NoEntryPoint {
                shader: self.shader.to_string(),
                name: name.to_string(),
                known: self
                    .module
                    .entry_points
                    .iter()
                    .map(|e| format!("`{}`", e.name))
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }

    /// The resource bindings `entry_points` use, by (group, binding), and the (texture,
    /// sampler) pairs they sample with.
    pub fn bindings(&self, entry_points: &[&str]) -> Result<EntryBindings, BindingError> {
        let mut out: Vec<ShaderBinding> = Vec::new();
        let mut pairs = Vec::new();
        let eps = entry_points
            .iter()
            .map(|n| self.entry_point(n))
            .collect::<Result<Vec<_>, _>>()?;
        for &i in &eps {
            let ep = &self.module.entry_points[i];
            let fi = self.info.get_entry_point(i);
            for (h, var) in self.module.global_variables.iter() {
                let Some(rb) = var.binding else { continue };
                if fi[h].is_empty() {
                    continue;
                }
                let Some(kind) = BindingKind::of_global(self.module, var) else {
                    continue;
                };
                if let Some(b) = out.iter_mut().find(|b| b.handle == h) {
                    b.stages |= stage_bit(ep.stage);
                    continue;
                }
                let size = matches!(kind, BindingKind::Buffer(_))
                    .then(|| self.module.types[var.ty].inner.size(self.module.to_ctx()) as u64);
                out.push(ShaderBinding {
                    group: rb.group,
                    binding: rb.binding,
                    name: var.name.clone().unwrap_or_default(),
                    kind,
                    stages: stage_bit(ep.stage),
                    size,
                    at: self
                        .composed
                        .locate_span(self.module.global_variables.get_span(h)),
                    handle: h,
                });
            }
            for key in &fi.sampling_set {
                let pair = (key.image, key.sampler);
                if !pairs.contains(&pair) {
                    pairs.push(pair);
                }
            }
        }
        out.sort_by_key(|b| (b.group, b.binding));
        let find = |h| out.iter().position(|b: &ShaderBinding| b.handle == h);
        let pairs = pairs
            .into_iter()
            .filter_map(|(t, s)| Some((find(t)?, find(s)?)))
            .collect();
        Ok(EntryBindings {
            bindings: out,
            sampled: pairs,
        })
    }

    /// Checks that every binding `entry_points` use exists in `layouts` (entries by group
    /// index) with the same kind, is visible to the stages that use it, and (for buffers
    /// with a `min_binding_size`) is at least as large as what the shader reads; and that
    /// textures sampled with a filtering sampler are filterable in the layout.
    pub fn check_bindings(
        &self,
        entry_points: &[&str],
        layouts: &[Option<&[wgpu::BindGroupLayoutEntry]>],
    ) -> Result<(), BindingError> {
        let EntryBindings {
            bindings,
            sampled: pairs,
        } = self.bindings(entry_points)?;
        let entry = |b: &ShaderBinding| -> Result<&wgpu::BindGroupLayoutEntry, String> {
            let group = match layouts.get(b.group as usize) {
                Some(Some(group)) => *group,
                Some(None) => {
                    return Err(format!("group {} of the pipeline layout is empty", b.group));
                }
                None => {
                    return Err(format!(
                        "the pipeline layout has no group {} (only {} groups)",
                        b.group,
                        layouts.len()
                    ));
                }
            };
            group
                .iter()
                .find(|e| e.binding == b.binding)
                .ok_or_else(|| {
                    format!(
                        "group {}'s layout has no binding {} (it has {:?})",
                        b.group,
                        b.binding,
                        group.iter().map(|e| e.binding).collect::<Vec<_>>()
                    )
                })
        };
        let mut mismatches = Vec::new();
        let mut report = |b: &ShaderBinding, layout_kind: Option<BindingKind>, problem: String| {
            mismatches.push(BindingMismatch {
                shader: self.shader.to_string(),
                at: b.at.clone(),
                group: b.group,
                binding: b.binding,
                name: b.name.clone(),
                shader_kind: b.kind.clone(),
                layout_kind,
                problem,
            })
        };
        for b in &bindings {
            let e = match entry(b) {
                Ok(e) => e,
                Err(problem) => {
                    report(b, None, problem);
                    continue;
                }
            };
            let kind = BindingKind::of_layout(&e.ty);
            if !b.kind.accepts(&kind) {
                report(b, Some(kind.clone()), format!("the layout entry is {kind}"));
                continue;
            }
            if !e.visibility.contains(b.stages) {
                report(
                    b,
                    Some(kind),
                    format!(
                        "the layout entry is visible to {:?}, not to {:?} that uses it",
                        e.visibility, b.stages
                    ),
                );
                continue;
            }
            if let (
                Some(size),
                wgpu::BindingType::Buffer {
                    min_binding_size: Some(min),
                    ..
                },
            ) = (b.size, e.ty)
                && min.get() < size
            {
                report(
                    b,
                    Some(kind),
                    format!(
                        "the layout entry's min_binding_size is {min} bytes and the shader reads {size}"
                    ),
                );
            }
        }
        for (t, s) in pairs {
            let (tex, sampler) = (&bindings[t], &bindings[s]);
            let (Ok(te), Ok(se)) = (entry(tex), entry(sampler)) else {
                continue;
            };
            let filtering = matches!(
                se.ty,
                wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering)
            );
            let unfilterable = matches!(
                te.ty,
                wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: false }
                        | wgpu::TextureSampleType::Sint
                        | wgpu::TextureSampleType::Uint,
                    ..
                }
            );
            if filtering && unfilterable {
                report(
                    tex,
                    Some(BindingKind::of_layout(&te.ty)),
                    format!(
                        "it is sampled with filtering sampler `{}` (@group({}) @binding({})) and \
                         the layout entry is not filterable",
                        sampler.name, sampler.group, sampler.binding
                    ),
                );
            }
        }
        if mismatches.is_empty() {
            Ok(())
        } else {
            Err(BindingError::Mismatches(mismatches))
        }
    }

    /// The layout naga gives WGSL struct `name` (`None` if the module has no such struct).
    pub fn struct_layout(&self, name: &str) -> Option<StructLayout> {
        struct_layout(self.composed, self.module, name)
    }
}

/// A struct member's place in its struct.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MemberLayout {
    pub name: String,
    pub offset: u64,
    pub size: u64,
}

/// A WGSL struct's layout (host-shareable: storage and uniform buffers).
#[derive(Clone, Debug)]
pub struct StructLayout {
    pub name: String,
    /// Size of the struct in bytes.
    pub span: u64,
    pub members: Vec<MemberLayout>,
    /// Where the struct is declared.
    pub at: Location,
}

/// The layout of WGSL struct `name` in `module`, by naga's layouter.
pub fn struct_layout(c: &Composed, module: &naga::Module, name: &str) -> Option<StructLayout> {
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).ok()?;
    let (h, ty) = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(name))?;
    let naga::TypeInner::Struct { ref members, span } = ty.inner else {
        return None;
    };
    Some(StructLayout {
        name: name.to_string(),
        span: span as u64,
        members: members
            .iter()
            .map(|m| MemberLayout {
                name: m.name.clone().unwrap_or_default(),
                offset: m.offset as u64,
                size: layouter[m.ty].size as u64,
            })
            .collect(),
        at: c.locate_span(module.types.get_span(h)),
    })
}

/// One field of a Rust `#[repr(C)]` struct (see [`repr_c_fields!`](crate::repr_c_fields)).
#[derive(Clone, Copy, Debug)]
pub struct RustField {
    /// Field path, e.g. `polygons.depth_rect`; compared with the WGSL member by its last
    /// segment.
    pub name: &'static str,
    pub offset: usize,
    pub size: usize,
}

/// The size of the field a projection returns (for [`repr_c_fields!`](crate::repr_c_fields)).
pub fn field_size<T, F>(_: fn(&T) -> &F) -> usize {
    std::mem::size_of::<F>()
}

/// The fields of a `#[repr(C)]` struct with offsets and sizes, in the order given:
/// `repr_c_fields!(FrameUniforms { cam_pos, polygons.depth_rect })`.
#[macro_export]
macro_rules! repr_c_fields {
    ($t:ty { $($($f:ident).+),* $(,)? }) => {
        [$($crate::reflect::RustField {
            name: stringify!($($f).+),
            offset: ::std::mem::offset_of!($t, $($f).+),
            size: $crate::reflect::field_size(|s: &$t| &s.$($f).+),
        }),*]
    };
}

/// Panics unless WGSL struct `$wgsl` of shader `$shader`, composed from library `$lib`,
/// mirrors Rust type `$t` with the fields listed ([`compare_struct`]), naming every
/// difference: the one-line check a crate's tests make for each struct it shares with WGSL.
#[macro_export]
macro_rules! assert_mirrors {
    ($lib:expr, $shader:expr, $wgsl:expr, $t:ty { $($($f:ident).+),* $(,)? }) => {{
        let validated = $lib
            .validated($shader)
            .unwrap_or_else(|e| panic!("{e}"));
        let layout = validated
            .reflect()
            .struct_layout($wgsl)
            .unwrap_or_else(|| panic!("{}: no struct {}", $shader, $wgsl));
        $crate::reflect::compare_struct(
            &layout,
            stringify!($t),
            ::std::mem::size_of::<$t>(),
            &$crate::repr_c_fields!($t { $($($f).+),* }),
        )
        .unwrap_or_else(|e| panic!("{e}"));
    }};
}

/// Padding, not data: Rust fields named `_...`, WGSL members named `_...` or `pad<digits>`.
fn is_padding(name: &str) -> bool {
    name.starts_with('_')
        || name
            .strip_prefix("pad")
            .is_some_and(|d| d.bytes().all(|b| b.is_ascii_digit()))
}

/// Compares a WGSL struct layout with a Rust struct of `size` bytes and `fields` (in
/// declaration order): the same size, and the same data members in the same order with
/// the same names, offsets and sizes (padding members on either side are skipped). The
/// error lists every difference, naming the WGSL struct's file and line.
pub fn compare_struct(
    wgsl: &StructLayout,
    rust: &str,
    size: usize,
    fields: &[RustField],
) -> Result<(), String> {
    let mut problems = Vec::new();
    if wgsl.span != size as u64 {
        problems.push(format!("size: WGSL {} bytes, Rust {size} bytes", wgsl.span));
    }
    let members: Vec<_> = wgsl
        .members
        .iter()
        .filter(|m| !is_padding(&m.name))
        .collect();
    let fields: Vec<_> = fields
        .iter()
        .filter(|f| !is_padding(f.name.rsplit('.').next().unwrap_or(f.name)))
        .collect();
    for i in 0..members.len().max(fields.len()) {
        match (members.get(i), fields.get(i)) {
            (Some(m), Some(f)) => {
                let short = f.name.rsplit('.').next().unwrap_or(f.name);
                if m.name != short {
                    problems.push(format!("member {i}: WGSL `{}`, Rust `{}`", m.name, f.name));
                }
                if m.offset != f.offset as u64 || m.size != f.size as u64 {
                    problems.push(format!(
                        "`{}`: WGSL offset {} size {}, Rust `{}` offset {} size {}",
                        m.name, m.offset, m.size, f.name, f.offset, f.size
                    ));
                }
            }
            (Some(m), None) => problems.push(format!("`{}` is only in WGSL", m.name)),
            (None, Some(f)) => problems.push(format!("`{}` is only in Rust", f.name)),
            (None, None) => {}
        }
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "{}: struct {} does not match Rust {rust}:\n  {}",
            wgsl.at,
            wgsl.name,
            problems.join("\n  ")
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ShaderLibrary;

    const SHADER: &str = "#include \"t/lib.wgsl\"
@group(1) @binding(0) var tex: texture_2d<f32>;
@group(1) @binding(1) var<storage, read> params: vec4f;
@group(1) @binding(2) var unused: texture_3d<f32>;
@vertex fn vs() -> @builtin(position) vec4f { return params; }
@fragment fn fs() -> @location(0) vec4f { return textureSample(tex, smp, vec2f(0.5)); }
";
    const LIB: &str = "// lib\n@group(0) @binding(0) var smp: sampler;\n";

    fn entries(tex: wgpu::BindingType, vis: wgpu::ShaderStages) -> Vec<wgpu::BindGroupLayoutEntry> {
        let e = |binding, ty| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: vis,
            ty,
            count: None,
        };
        vec![
            e(0, tex),
            e(
                1,
                wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Storage { read_only: true },
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
            ),
        ]
    }

    fn check(group1: &[wgpu::BindGroupLayoutEntry]) -> Result<(), BindingError> {
        let files: &[(&str, &str)] = &[("t/main.wgsl", SHADER), ("t/lib.wgsl", LIB)];
        let lib = ShaderLibrary::new(&[files]);
        let v = lib.validated("t/main.wgsl").unwrap();
        let group0 = [wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
            count: None,
        }];
        v.reflect()
            .check_bindings(&["vs", "fs"], &[Some(&group0), Some(group1)])
    }

    const TEX: wgpu::BindingType = wgpu::BindingType::Texture {
        sample_type: wgpu::TextureSampleType::Float { filterable: true },
        view_dimension: wgpu::TextureViewDimension::D2,
        multisampled: false,
    };
    const VF: wgpu::ShaderStages = wgpu::ShaderStages::VERTEX_FRAGMENT;

    #[test]
    fn matching_layout_passes_and_unused_bindings_are_ignored() {
        check(&entries(TEX, VF)).unwrap();
    }

    #[test]
    fn wrong_kind_names_file_line_and_both_kinds() {
        let bad = wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        };
        let err = check(&entries(bad, VF)).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.starts_with("t/main.wgsl:2:")
                && msg.contains("@group(1) @binding(0) `tex`")
                && msg.contains("texture_2d<f32>")
                && msg.contains("var<uniform>"),
            "{msg}"
        );
        assert_eq!(err.mismatches().len(), 1);
    }

    #[test]
    fn missing_group_binding_visibility_and_filtering_are_reported() {
        let files: &[(&str, &str)] = &[("t/main.wgsl", SHADER), ("t/lib.wgsl", LIB)];
        let lib = ShaderLibrary::new(&[files]);
        let v = lib.validated("t/main.wgsl").unwrap();
        let r = v.reflect();
        let err = r.check_bindings(&["vs", "fs"], &[None]).unwrap_err();
        assert!(err.to_string().contains("t/lib.wgsl:2:"), "{err}");
        assert!(
            err.to_string()
                .contains("group 0 of the pipeline layout is empty"),
            "{err}"
        );
        let mut only_tex = entries(TEX, VF);
        only_tex.truncate(1);
        let err = check(&only_tex).unwrap_err().to_string();
        assert!(
            err.contains("t/main.wgsl:3:") && err.contains("no binding 1"),
            "{err}"
        );
        let err = check(&entries(TEX, wgpu::ShaderStages::FRAGMENT))
            .unwrap_err()
            .to_string();
        assert!(err.contains("`params`") && err.contains("visible"), "{err}");
        let unfilterable = wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: false },
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        };
        let err = check(&entries(unfilterable, VF)).unwrap_err().to_string();
        assert!(
            err.contains("`tex`") && err.contains("filtering sampler `smp`"),
            "{err}"
        );
        let err = r
            .check_bindings(&["vs", "fs"], &[])
            .unwrap_err()
            .to_string();
        assert!(err.contains("has no group 0 (only 0 groups)"), "{err}");
        let err = r
            .check_bindings(&["vs", "main"], &[])
            .unwrap_err()
            .to_string();
        assert!(err.contains("no entry point `main`"), "{err}");
    }

    #[repr(C)]
    struct Params {
        a: [f32; 4],
        b: u32,
        _pad: [u32; 3],
    }

    #[test]
    fn struct_layouts_compare_by_offset_size_and_name() {
        let files: &[(&str, &str)] = &[(
            "t/s.wgsl",
            "struct Params {\n  a: vec4f,\n  b: u32,\n  pad0: u32,\n}\n\
             @group(0) @binding(0) var<storage, read> p: Params;\n",
        )];
        let lib = ShaderLibrary::new(&[files]);
        let v = lib.validated("t/s.wgsl").unwrap();
        let layout = v.reflect().struct_layout("Params").unwrap();
        assert_eq!(layout.span, 32);
        let fields = crate::repr_c_fields!(Params { a, b, _pad });
        compare_struct(&layout, "Params", std::mem::size_of::<Params>(), &fields).unwrap();
        let err = compare_struct(&layout, "Params", 48, &fields[..1]).unwrap_err();
        assert!(
            err.starts_with("t/s.wgsl:1:")
                && err.contains("size")
                && err.contains("`b` is only in WGSL"),
            "{err}"
        );
        let _ = Params {
            a: [0.0; 4],
            b: 0,
            _pad: [0; 3],
        };
    }
}
