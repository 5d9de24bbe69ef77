//! The pass kit: what every lightprop pass crate builds its passes from. Layouts and bind
//! groups of the shared `scene` (group 0) and `slice` (group 1, dynamic offset) externals,
//! group-2 texture layouts and bind groups, render pipelines from a shader library (fullscreen
//! triangles or pulled mesh vertices), and one-render-pass recording with the executor's
//! timestamps.
//!
//! Layouts travel with the entries they were created from ([`Layout`]): before a pipeline is
//! created, [`render_pipeline`] reflects its shader through naga and checks every binding the
//! two entry points use against them ([`check_bindings`]), so a shader and a layout that
//! disagree fail `prepare` with the shader's file and line, never a wgpu validation panic.

use lightprop_frame_graph::{
    ExternalHandle, PassError, PassErrorKind, PrepareContext, RecordContext, Slot, TextureHandle,
};
use lightprop_gpu::ShaderLibrary;
use std::sync::LazyLock;

use crate::gpu::GpuFrame;

/// A bind group layout and the entries it was created from: what [`render_pipeline`] checks
/// a shader's bindings against.
#[derive(Clone, Copy, Debug)]
pub struct Layout<'a> {
    pub layout: &'a wgpu::BindGroupLayout,
    pub entries: &'a [wgpu::BindGroupLayoutEntry],
}

/// A pass's own bind group layout (group 2) with its entries, and the bind groups made of it
/// ([`GroupLayout::group`]); derefs to the layout.
#[derive(Debug)]
pub struct GroupLayout {
    pub layout: wgpu::BindGroupLayout,
    pub entries: Vec<wgpu::BindGroupLayoutEntry>,
    /// The groups made so far, each with the resources it binds, oldest first.
    groups: std::sync::Mutex<Vec<(Vec<Bound>, wgpu::BindGroup)>>,
}

/// One binding of a group made with [`GroupLayout::group`]: binding `i` is the `i`th.
#[derive(Clone, Copy, Debug)]
pub enum Bind<'a> {
    View(&'a wgpu::TextureView),
    Buffer(&'a wgpu::Buffer),
}

/// A resource a kept group binds (wgpu's handles compare by identity).
#[derive(Clone, Debug, PartialEq, Eq)]
enum Bound {
    View(wgpu::TextureView),
    Buffer(wgpu::Buffer),
}

/// The most groups a [`GroupLayout`] keeps. A pass's bindings change only with the versions
/// of the resources a slice loop carries (two each, swapped between slices), so a pass sees a
/// handful of distinct sets per prepared graph; past this many the oldest is dropped.
const KEPT_GROUPS: usize = 16;

impl GroupLayout {
    /// Creates the layout of `entries`.
    pub fn new(
        device: &wgpu::Device,
        label: &str,
        entries: Vec<wgpu::BindGroupLayoutEntry>,
    ) -> Self {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(label),
            entries: &entries,
        });
        GroupLayout {
            layout,
            entries,
            groups: Default::default(),
        }
    }

    /// The bind group of `bindings` (binding `i` is `bindings[i]`), made at its first use and
    /// kept: later slices and frames that bind the same resources reuse it rather than create
    /// a group per slice (a create is a validation and a descriptor-set write on the CPU, for
    /// every pass of every slice).
    pub fn group(
        &self,
        device: &wgpu::Device,
        label: &str,
        bindings: &[Bind<'_>],
    ) -> wgpu::BindGroup {
        let key: Vec<Bound> = bindings
            .iter()
            .map(|b| match *b {
                Bind::View(v) => Bound::View(v.clone()),
                Bind::Buffer(b) => Bound::Buffer(b.clone()),
            })
            .collect();
        let mut groups = self.groups.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, group)) = groups.iter().find(|(k, _)| *k == key) {
            return group.clone();
        }
        let entries: Vec<wgpu::BindGroupEntry> = bindings
            .iter()
            .enumerate()
            .map(|(i, b)| wgpu::BindGroupEntry {
                binding: i as u32,
                resource: match *b {
                    Bind::View(v) => wgpu::BindingResource::TextureView(v),
                    Bind::Buffer(b) => b.as_entire_binding(),
                },
            })
            .collect();
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(label),
            layout: &self.layout,
            entries: &entries,
        });
        if groups.len() == KEPT_GROUPS {
            groups.remove(0);
        }
        groups.push((key, group.clone()));
        group
    }

    /// How many groups it keeps now.
    pub fn kept_groups(&self) -> usize {
        self.groups.lock().map(|g| g.len()).unwrap_or(0)
    }

    /// The layout with its entries, for [`PipelineDesc::layouts`].
    pub fn get(&self) -> Layout<'_> {
        Layout {
            layout: &self.layout,
            entries: &self.entries,
        }
    }
}

impl std::ops::Deref for GroupLayout {
    type Target = wgpu::BindGroupLayout;
    fn deref(&self) -> &wgpu::BindGroupLayout {
        &self.layout
    }
}

/// Entries of the `scene` and `slice` externals' layouts: the caller supplies layouts created
/// by [`crate::gpu::scene_layout`] and [`crate::gpu::slice_layout`] (as `SceneGpu` does).
static SCENE_ENTRIES: LazyLock<Vec<wgpu::BindGroupLayoutEntry>> =
    LazyLock::new(crate::gpu::scene_layout_entries);
static SLICE_ENTRIES: LazyLock<Vec<wgpu::BindGroupLayoutEntry>> =
    LazyLock::new(crate::gpu::slice_layout_entries);

/// The slots of the shared scene data: the `scene` external, with `per_slice` also the
/// `slice` external and the frame buffers whose stride gives each slice's offset.
pub fn scene_slots(per_slice: bool) -> Vec<Slot> {
    let mut slots = vec![Slot::external("scene")];
    if per_slice {
        slots.push(Slot::external("slice"));
        slots.push(Slot::input::<GpuFrame>("gpu_frame"));
    }
    slots
}

/// The `scene` and (per slice) `slice` externals of a pass, resolved at prepare.
#[derive(Clone, Copy, Debug)]
pub struct SceneHandles {
    scene: ExternalHandle,
    slice: Option<ExternalHandle>,
}

impl SceneHandles {
    /// Resolves the slots [`scene_slots`] declared.
    pub fn new(ctx: &PrepareContext<'_>, per_slice: bool) -> Result<Self, PassError> {
        Ok(SceneHandles {
            scene: ctx.external("scene")?,
            slice: if per_slice {
                Some(ctx.external("slice")?)
            } else {
                None
            },
        })
    }

    /// Layouts of groups 0 and 1 (left empty for frame-level passes) with their entries
    /// ([`crate::gpu::scene_layout_entries`], [`crate::gpu::slice_layout_entries`]); the
    /// pass's own group follows as group 2.
    pub fn layouts<'a>(
        &self,
        ctx: &PrepareContext<'a>,
    ) -> Result<Vec<Option<Layout<'a>>>, PassError> {
        let scene = Self::scene_layout(ctx)?;
        let slice = match self.slice {
            Some(_) => Some(Layout {
                layout: ctx.external_layout("slice")?,
                entries: &SLICE_ENTRIES,
            }),
            None => None,
        };
        Ok(vec![Some(scene), slice])
    }

    /// The layout of group 0 alone (the `scene` external), with its entries.
    pub fn scene_layout<'a>(ctx: &PrepareContext<'a>) -> Result<Layout<'a>, PassError> {
        Ok(Layout {
            layout: ctx.external_layout("scene")?,
            entries: &SCENE_ENTRIES,
        })
    }

    /// The `scene` bind group, and this slice's `slice` bind group with its dynamic offset.
    pub fn groups<'a>(&self, ctx: &RecordContext<'a>) -> Result<SceneGroups<'a>, PassError> {
        let scene = ctx.external_group(self.scene)?;
        let slice = match (self.slice, ctx.slice()) {
            (Some(handle), Some(s)) => {
                let frame = ctx.get::<GpuFrame>()?;
                Some((ctx.external_group(handle)?, frame.slice_offset(s.index)))
            }
            _ => None,
        };
        Ok(SceneGroups {
            scene,
            slice,
            features: None,
        })
    }
}

/// Groups 0 and 1 of one invocation, and group 3 (the pass's feature blocks,
/// [`PreparedFeatures::group`]) where it has one.
#[derive(Clone, Copy, Debug)]
pub struct SceneGroups<'a> {
    pub scene: &'a wgpu::BindGroup,
    pub slice: Option<(&'a wgpu::BindGroup, u32)>,
    pub features: Option<&'a wgpu::BindGroup>,
}

impl SceneGroups<'_> {
    /// Sets groups 0 and 1 (and 3) on `pass`.
    pub fn set(&self, pass: &mut wgpu::RenderPass<'_>) {
        pass.set_bind_group(0, self.scene, &[]);
        if let Some((group, offset)) = self.slice {
            pass.set_bind_group(1, group, &[offset]);
        }
        if let Some(group) = self.features {
            pass.set_bind_group(3, group, &[]);
        }
    }
}

/// Entries of a layout of `n` unfilterable-float 2D textures (bindings 0..n), then
/// optionally one parameter buffer (binding n, read-only storage: see
/// [`crate::gpu::CONSTANTS`]), visible to the fragment stage.
pub fn texture_layout_entries(n: u32, with_buffer: bool) -> Vec<wgpu::BindGroupLayoutEntry> {
    let mut entries: Vec<wgpu::BindGroupLayoutEntry> = (0..n)
        .map(|binding| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable: false },
                view_dimension: wgpu::TextureViewDimension::D2,
                multisampled: false,
            },
            count: None,
        })
        .collect();
    if with_buffer {
        entries.push(wgpu::BindGroupLayoutEntry {
            binding: n,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: crate::gpu::CONSTANTS,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        });
    }
    entries
}

/// The layout of [`texture_layout_entries`]`(n, with_buffer)`.
pub fn texture_layout(
    device: &wgpu::Device,
    label: &str,
    n: u32,
    with_buffer: bool,
) -> GroupLayout {
    GroupLayout::new(device, label, texture_layout_entries(n, with_buffer))
}

/// A bind group of `layout` ([`texture_layout`]) holding the views of `textures` in order and
/// an optional parameter buffer after them, kept by the layout ([`GroupLayout::group`]).
pub fn texture_group(
    ctx: &RecordContext<'_>,
    layout: &GroupLayout,
    textures: &[TextureHandle],
    uniform: Option<&wgpu::Buffer>,
) -> Result<wgpu::BindGroup, PassError> {
    let mut bindings = Vec::with_capacity(textures.len() + 1);
    for &t in textures {
        bindings.push(Bind::View(ctx.view(t)?));
    }
    bindings.extend(uniform.map(Bind::Buffer));
    Ok(layout.group(ctx.device(), ctx.node(), &bindings))
}

/// What a render pipeline is built from, beyond its shader.
#[derive(Clone, Debug)]
pub struct PipelineDesc<'a> {
    /// Vertex and fragment entry points.
    pub entries: (&'a str, &'a str),
    /// Bind group layouts (with their entries) by group index.
    pub layouts: &'a [Option<Layout<'a>>],
    /// Colour targets.
    pub targets: &'a [Option<wgpu::ColorTargetState>],
    /// Depth attachment, if any.
    pub depth: Option<wgpu::DepthStencilState>,
    /// Values of the fragment stage's pipeline-overridable constants (`override` in WGSL, e.g.
    /// `SCATTERING`); those not given keep their defaults.
    pub constants: &'a [(&'a str, f64)],
}

/// Checks that every binding the entry points `entries` of `shader` use is in `layouts`
/// (layout entries by group index) with the same kind (texture dimension and sample type,
/// sampler, uniform or read-only storage buffer), visible to the stages that use it, large
/// enough, and filterable where a filtering sampler samples it. The error names the shader
/// file and line of each global that disagrees, its group and binding, and both kinds.
pub fn check_bindings(
    library: &ShaderLibrary,
    shader: &str,
    entries: (&str, &str),
    layouts: &[Option<&[wgpu::BindGroupLayoutEntry]>],
) -> Result<(), PassError> {
    let validated = library
        .validated(shader)
        .map_err(|e| PassError::of(PassErrorKind::Shader, format!("shader {shader}: {e}")))?;
    check_validated(&validated, entries, layouts)
}

fn check_validated(
    validated: &lightprop_gpu::Validated,
    entries: (&str, &str),
    layouts: &[Option<&[wgpu::BindGroupLayoutEntry]>],
) -> Result<(), PassError> {
    validated
        .reflect()
        .check_bindings(&[entries.0, entries.1], layouts)
        .map_err(|e| {
            PassError::of(
                PassErrorKind::Shader,
                format!(
                    "shader {} ({} / {}) does not fit its pipeline layout:\n{e}",
                    validated.name, entries.0, entries.1
                ),
            )
        })
}

/// A shader of a pass, composed and validated once with its wgpu module: every pipeline the
/// pass builds from it shares them.
#[derive(Debug)]
pub struct Shader {
    validated: lightprop_gpu::Validated,
    module: wgpu::ShaderModule,
}

impl Shader {
    /// Composes and validates `name` from `library` and the pipeline's feature modules
    /// (`PrepareContext::feature_shaders`: `#include "feature/<name>.wgsl"` resolves to the
    /// feature's module where a node provides it, to its off version where none does), and
    /// creates its module.
    pub fn new(
        ctx: &PrepareContext<'_>,
        library: &ShaderLibrary,
        name: &str,
    ) -> Result<Self, PassError> {
        let validated = library
            .with(ctx.feature_shaders())
            .validated(name)
            .map_err(|e| PassError::of(PassErrorKind::Shader, format!("shader {name}: {e}")))?;
        let module = validated.create_module(ctx.device());
        Ok(Shader { validated, module })
    }
}

/// A render pipeline from `shader`, without vertex buffers (the fullscreen triangle of
/// `kit/fullscreen.wgsl`, or mesh triangles pulled from the `scene` group's storage
/// buffer), culling nothing. The shader's bindings are checked against the layouts' entries
/// first ([`check_bindings`]).
pub fn render_pipeline(
    ctx: &PrepareContext<'_>,
    shader: &Shader,
    desc: &PipelineDesc<'_>,
) -> Result<wgpu::RenderPipeline, PassError> {
    let device = ctx.device();
    let entries: Vec<_> = desc.layouts.iter().map(|l| l.map(|l| l.entries)).collect();
    check_validated(&shader.validated, desc.entries, &entries)?;
    let module = &shader.module;
    let layouts: Vec<_> = desc.layouts.iter().map(|l| l.map(|l| l.layout)).collect();
    let constants = pipeline_constants(ctx, shader, desc.constants);
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(ctx.node()),
        bind_group_layouts: &layouts,
        immediate_size: 0,
    });
    Ok(
        device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(ctx.node()),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module,
                entry_point: Some(desc.entries.0),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants: &constants,
                    ..Default::default()
                },
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: desc.depth.clone(),
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module,
                entry_point: Some(desc.entries.1),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants: &constants,
                    ..Default::default()
                },
                targets: desc.targets,
            }),
            multiview_mask: None,
            cache: None,
        }),
    )
}

/// The pass's own constants, then the caller's scene constants
/// ([`PrepareContext::constants`]: `VOLUMES`, `GRADIENT`, `SPOT_TEXTURE` of
/// shaders/kit/frame.wgsl) that the shader declares as overrides and the pass left unset.
fn pipeline_constants<'x>(
    ctx: &'x PrepareContext<'_>,
    shader: &Shader,
    own: &[(&'x str, f64)],
) -> Vec<(&'x str, f64)> {
    let declared = |name: &str| {
        shader
            .validated
            .module
            .overrides
            .iter()
            .any(|(_, o)| o.name.as_deref() == Some(name))
    };
    let mut constants = own.to_vec();
    for (name, value) in ctx.constants() {
        if declared(name) && !own.iter().any(|(n, _)| n == name) {
            constants.push((name.as_str(), *value));
        }
    }
    constants
}

/// A fullscreen pipeline (entry points `vs` and `fs`) with colour targets only.
pub fn fullscreen_pipeline(
    ctx: &PrepareContext<'_>,
    shader: &Shader,
    layouts: &[Option<Layout<'_>>],
    targets: &[Option<wgpu::ColorTargetState>],
) -> Result<wgpu::RenderPipeline, PassError> {
    let [pipeline] = fullscreen_pipelines(ctx, shader, layouts, [("fs", targets)])?;
    Ok(pipeline)
}

/// Fullscreen pipelines of one shader (vertex entry `vs`, no depth), one per fragment entry
/// and its colour targets: a pass's passes, e.g. a separable blur's two halves.
pub fn fullscreen_pipelines<const N: usize>(
    ctx: &PrepareContext<'_>,
    shader: &Shader,
    layouts: &[Option<Layout<'_>>],
    entries: [(&str, &[Option<wgpu::ColorTargetState>]); N],
) -> Result<[wgpu::RenderPipeline; N], PassError> {
    let mut built = Vec::with_capacity(N);
    for (fs, targets) in entries {
        built.push(render_pipeline(
            ctx,
            shader,
            &PipelineDesc {
                entries: ("vs", fs),
                layouts,
                targets,
                depth: None,
                constants: &[],
            },
        )?);
    }
    Ok(built
        .try_into()
        .unwrap_or_else(|_| unreachable!("one pipeline per entry")))
}

/// An unblended colour target writing every channel of `format`.
pub fn target(format: wgpu::TextureFormat) -> Option<wgpu::ColorTargetState> {
    Some(wgpu::ColorTargetState {
        format,
        blend: None,
        write_mask: wgpu::ColorWrites::ALL,
    })
}

/// Whether `format` can be blended into on this device.
pub fn blendable(device: &wgpu::Device, format: wgpu::TextureFormat) -> bool {
    format
        .guaranteed_format_features(device.features())
        .flags
        .contains(wgpu::TextureFormatFeatureFlags::BLENDABLE)
}

/// Begins a pass's single render pass over `targets` (view and load op each) with an
/// optional depth attachment, carrying the executor's timestamp writes so the node gets its
/// GPU time.
pub fn begin_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    targets: &[(&wgpu::TextureView, wgpu::LoadOp<wgpu::Color>)],
    depth: Option<wgpu::RenderPassDepthStencilAttachment<'_>>,
    timestamps: Option<wgpu::RenderPassTimestampWrites<'_>>,
) -> wgpu::RenderPass<'e> {
    let attachments: Vec<Option<wgpu::RenderPassColorAttachment>> = targets
        .iter()
        .map(|(view, load)| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: *load,
                    store: wgpu::StoreOp::Store,
                },
            })
        })
        .collect();
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &attachments,
        depth_stencil_attachment: depth,
        timestamp_writes: timestamps,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

/// Sets groups 0–2 and draws one slice: the fullscreen triangle with `slab`, then the
/// slice's semi-transparent triangles with `polygons` (when both exist).
pub fn draw_slice(
    pass: &mut wgpu::RenderPass<'_>,
    groups: &SceneGroups<'_>,
    inputs: &wgpu::BindGroup,
    slab: &wgpu::RenderPipeline,
    polygons: Option<(&wgpu::RenderPipeline, &[(u32, u32)])>,
) {
    pass.set_pipeline(slab);
    groups.set(pass);
    pass.set_bind_group(2, inputs, &[]);
    pass.draw(0..3, 0..1);
    draw_polygons(pass, polygons);
}

/// Draws a slice's semi-transparent triangles (vertex ranges of the `scene` group's buffer)
/// with `pipeline`, when there are any.
pub fn draw_polygons(
    pass: &mut wgpu::RenderPass<'_>,
    polygons: Option<(&wgpu::RenderPipeline, &[(u32, u32)])>,
) {
    if let Some((pipeline, ranges)) = polygons {
        pass.set_pipeline(pipeline);
        for &(first, count) in ranges {
            pass.draw(first..first + count, 0..1);
        }
    }
}

/// What a draw of a slice pass does with the pass's window ([`depth_target`]): the depth
/// (and stencil) target that the frame's first slice writes so that early tests pick the
/// fragments a later slice's draw shades (the eye pass's surfaces, the light pass's
/// polygon channel).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WindowTest {
    /// Neither tests nor writes.
    Off,
    /// Writes the window's depth (at the frame's first slice).
    Setup,
    /// Passes where the fragment's depth is `>=` the window's and, with a stencil aspect,
    /// where neither bit 0 (this draw passed here before) nor [`STOP_BIT`] (the pixel is
    /// marked opaque) is set, setting bit 0 there. The pass's stencil reference is 0.
    Test,
    /// Passes where the stencil's [`STOP_BIT`] is clear: pixels not yet marked opaque (the
    /// eye pass's early ray termination); the depth is neither tested nor written. The pass's
    /// stencil reference is 0.
    Stop,
    /// Sets [`STOP_BIT`] in the stencil wherever the fragment survives (the pass's stencil
    /// reference is `STOP_BIT`); the depth is neither tested nor written.
    Mark,
    /// Writes the depth where it is `<` the window's (the occupied boxes of empty-space
    /// skipping: each pixel keeps the nearest in the slice loop's order).
    Nearest,
    /// Passes where the fragment's depth is `>=` the window's (a slab at or past the pixel's
    /// first occupied box), writing nothing.
    Past,
    /// `Past` and `Stop` together.
    PastStop,
}

/// The stencil bit that marks a pixel whose eye-buffer opacity reached the early-termination
/// threshold ([`WindowTest::Mark`], [`WindowTest::Stop`]); bit 0 is the surface window's.
pub const STOP_BIT: u32 = 2;

/// The depth-stencil state of a draw into a window of `format` ([`WindowTest`]).
pub fn window_state(format: wgpu::TextureFormat, test: WindowTest) -> wgpu::DepthStencilState {
    let face = |compare, pass_op| wgpu::StencilFaceState {
        compare,
        fail_op: wgpu::StencilOperation::Keep,
        depth_fail_op: wgpu::StencilOperation::Keep,
        pass_op,
    };
    let keep = face(wgpu::CompareFunction::Always, wgpu::StencilOperation::Keep);
    // (depth write, depth compare, stencil face, read mask, write mask)
    let (write, compare, stencil, read_mask, write_mask) = match test {
        WindowTest::Off => (false, wgpu::CompareFunction::Always, keep, 0, 0),
        WindowTest::Setup => (true, wgpu::CompareFunction::Always, keep, 0, 0),
        WindowTest::Test => (
            false,
            wgpu::CompareFunction::GreaterEqual,
            face(wgpu::CompareFunction::Equal, wgpu::StencilOperation::Invert),
            1 | STOP_BIT,
            1,
        ),
        // The pass's reference is 0: equal where the bit is clear.
        WindowTest::Stop => (
            false,
            wgpu::CompareFunction::Always,
            face(wgpu::CompareFunction::Equal, wgpu::StencilOperation::Keep),
            STOP_BIT,
            0,
        ),
        WindowTest::Mark => (
            false,
            wgpu::CompareFunction::Always,
            face(
                wgpu::CompareFunction::Always,
                wgpu::StencilOperation::Replace,
            ),
            0,
            STOP_BIT,
        ),
        WindowTest::Nearest => (true, wgpu::CompareFunction::Less, keep, 0, 0),
        WindowTest::Past => (false, wgpu::CompareFunction::GreaterEqual, keep, 0, 0),
        WindowTest::PastStop => (
            false,
            wgpu::CompareFunction::GreaterEqual,
            face(wgpu::CompareFunction::Equal, wgpu::StencilOperation::Keep),
            STOP_BIT,
            0,
        ),
    };
    let stencil = if format.has_stencil_aspect() {
        wgpu::StencilState {
            front: stencil,
            back: stencil,
            read_mask,
            write_mask,
        }
    } else {
        Default::default()
    };
    wgpu::DepthStencilState {
        format,
        depth_write_enabled: Some(write),
        depth_compare: Some(compare),
        stencil,
        bias: Default::default(),
    }
}

/// A pass's parameter buffer (read-only storage, see [`crate::gpu::CONSTANTS`]) holding
/// `bytes`, written once through the queue.
/// A pass's own intermediate render target (not graph-managed): a texture of `size` and
/// `format` that is rendered to and then read, as a view.
pub fn scratch_view(
    device: &wgpu::Device,
    label: &str,
    size: wgpu::Extent3d,
    format: wgpu::TextureFormat,
) -> wgpu::TextureView {
    own_view(
        device,
        label,
        size,
        format,
        wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
    )
}

/// A pass's own depth (or depth-stencil) attachment of `size` (1x1 when unknown), never
/// sampled: the prepass's depth buffers, the windows of the eye and light passes.
pub fn depth_target(
    device: &wgpu::Device,
    label: &str,
    size: Option<wgpu::Extent3d>,
    format: wgpu::TextureFormat,
) -> wgpu::TextureView {
    let size = size.unwrap_or(wgpu::Extent3d {
        width: 1,
        height: 1,
        depth_or_array_layers: 1,
    });
    own_view(
        device,
        label,
        size,
        format,
        wgpu::TextureUsages::RENDER_ATTACHMENT,
    )
}

fn own_view(
    device: &wgpu::Device,
    label: &str,
    size: wgpu::Extent3d,
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::TextureView {
    device
        .create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage,
            view_formats: &[],
        })
        .create_view(&Default::default())
}

/// The attachment of a [`depth_target`] that persists over the frame's slices: cleared (depth
/// 1, stencil 0 where the view has a stencil aspect) at the `first` slice, loaded after,
/// stored.
pub fn window_attachment(
    view: &wgpu::TextureView,
    first: bool,
) -> wgpu::RenderPassDepthStencilAttachment<'_> {
    let stencil = view.texture().format().has_stencil_aspect();
    fn ops<V>(first: bool, clear: V) -> wgpu::Operations<V> {
        wgpu::Operations {
            load: if first {
                wgpu::LoadOp::Clear(clear)
            } else {
                wgpu::LoadOp::Load
            },
            store: wgpu::StoreOp::Store,
        }
    }
    wgpu::RenderPassDepthStencilAttachment {
        view,
        depth_ops: Some(ops(first, 1.0)),
        stencil_ops: stencil.then(|| ops(first, 0)),
    }
}

pub fn params_buffer(ctx: &PrepareContext<'_>, label: &str, bytes: &[u8]) -> wgpu::Buffer {
    let buffer = ctx.device().create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: bytes.len() as u64,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    ctx.queue().write_buffer(&buffer, 0, bytes);
    buffer
}

/// A separable blur's two full-screen passes over one set of scratch textures: the first
/// pipeline (the x or horizontal blur) reads the pass's input and writes the scratch targets,
/// the second (y, or the pass's update) reads the scratch and writes the pass's outputs. Each
/// half is its own render pass with the executor's timestamps; both clear their targets to one
/// colour, since every texel is written. LightBlur, ScatterPropagate and SoftShadow record
/// through it.
pub struct SeparableBlur {
    label: &'static str,
    first: wgpu::RenderPipeline,
    second: wgpu::RenderPipeline,
    scratch: Vec<wgpu::TextureView>,
    clear: wgpu::Color,
}

impl SeparableBlur {
    /// The blur `label` with its two pipelines and one scratch texture of `size` per entry of
    /// `scratch` (label, format): the first half's targets, in attachment order.
    pub fn new(
        device: &wgpu::Device,
        label: &'static str,
        (first, second): (wgpu::RenderPipeline, wgpu::RenderPipeline),
        size: wgpu::Extent3d,
        scratch: &[(&str, wgpu::TextureFormat)],
        clear: wgpu::Color,
    ) -> Self {
        let scratch = scratch
            .iter()
            .map(|&(label, format)| scratch_view(device, label, size, format))
            .collect();
        SeparableBlur {
            label,
            first,
            second,
            scratch,
            clear,
        }
    }

    /// The scratch views, in attachment order: what the second half's bind group reads.
    pub fn scratch(&self) -> &[wgpu::TextureView] {
        &self.scratch
    }

    /// Records both halves: `groups` are each half's group 2 (the first reading the pass's
    /// input, the second the scratch), `outputs` the second half's targets.
    pub fn record(
        &self,
        ctx: &mut RecordContext<'_>,
        scene: &SceneGroups<'_>,
        groups: [&wgpu::BindGroup; 2],
        outputs: &[&wgpu::TextureView],
    ) {
        let load = wgpu::LoadOp::Clear(self.clear);
        let scratch: Vec<_> = self.scratch.iter().map(|v| (v, load)).collect();
        let outputs: Vec<_> = outputs.iter().map(|&v| (v, load)).collect();
        for (pipeline, group, targets) in [
            (&self.first, groups[0], scratch),
            (&self.second, groups[1], outputs),
        ] {
            let timestamps = ctx.timestamp_writes();
            let mut pass = begin_pass(ctx.encoder(), self.label, &targets, None, timestamps);
            pass.set_pipeline(pipeline);
            scene.set(&mut pass);
            pass.set_bind_group(2, group, &[]);
            pass.draw(0..3, 0..1);
        }
    }
}

/// Bytes of every feature's uniform block (a storage buffer the feature's node writes and the
/// passes that read the feature bind at group 3): room for sixteen vectors.
pub const FEATURE_BLOCK_BYTES: u64 = 256;

/// A feature's uniform block: the graph resource its providing node writes
/// ([`feature_block_write`]) and the binding of group 3 at which its WGSL module
/// (`feature/<name>.wgsl`) declares it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FeatureBlock {
    /// The feature (`crate::features`).
    pub feature: &'static str,
    /// The buffer resource, `<feature>_uniforms`.
    pub resource: &'static str,
    /// Its binding in group 3.
    pub binding: u32,
}

fn block_desc() -> lightprop_frame_graph::ResourceDesc {
    lightprop_frame_graph::ResourceDesc::Buffer {
        size: FEATURE_BLOCK_BYTES,
        usage: wgpu::BufferUsages::STORAGE,
    }
}

/// The write slot of `block`, for the feature's providing node.
pub fn feature_block_write(block: &FeatureBlock) -> Slot {
    Slot::write(block.resource, block_desc())
}

/// Writes `value` into `block`'s buffer (a feature node's `record`: queue writes land before
/// the frame's work), refusing a type larger than [`FEATURE_BLOCK_BYTES`].
pub fn write_feature_block<T: bytemuck::Pod>(
    ctx: &RecordContext<'_>,
    block: lightprop_frame_graph::BufferHandle,
    value: &T,
) -> Result<(), PassError> {
    let bytes = bytemuck::bytes_of(value);
    if bytes.len() as u64 > FEATURE_BLOCK_BYTES {
        return Err(PassError::of(
            PassErrorKind::Other,
            format!(
                "node `{}`: its uniforms take {} bytes, over a feature block's {FEATURE_BLOCK_BYTES}",
                ctx.node(),
                bytes.len()
            ),
        ));
    }
    ctx.queue().write_buffer(ctx.buffer(block)?, 0, bytes);
    Ok(())
}

/// The uniform blocks of the features a pass reads (group 3), as far as the pipeline has
/// them: built with the pass ([`FeatureGroup::of`]), declared among its slots, resolved at
/// prepare and bound at record. A feature the pipeline lacks has no block and its WGSL module
/// is the off version, which reads none.
#[derive(Clone, Debug, Default)]
pub struct FeatureGroup {
    blocks: Vec<FeatureBlock>,
}

impl FeatureGroup {
    /// The blocks of `reads` (features the pass's shaders read) that the pipeline provides.
    pub fn of(ctx: &lightprop_frame_graph::BuildContext<'_>, reads: &[FeatureBlock]) -> Self {
        FeatureGroup {
            blocks: reads
                .iter()
                .filter(|b| ctx.has_feature(b.feature))
                .copied()
                .collect(),
        }
    }

    /// The blocks of a feature's providing node, which writes them
    /// ([`feature_block_write`]) and whose own shaders read them: no read slots, the handles
    /// are its write slots'.
    pub fn of_provider(blocks: &[FeatureBlock]) -> Self {
        FeatureGroup {
            blocks: blocks.to_vec(),
        }
    }

    /// The read slots of the blocks.
    pub fn slots(&self) -> Vec<Slot> {
        self.blocks
            .iter()
            .map(|b| Slot::read(b.resource, block_desc()))
            .collect()
    }

    /// The group-3 layout and buffer handles; `None` without blocks (no group 3).
    pub fn prepare(&self, ctx: &PrepareContext<'_>) -> Result<Option<PreparedFeatures>, PassError> {
        if self.blocks.is_empty() {
            return Ok(None);
        }
        let entries = feature_layout_entries(&self.blocks);
        let handles = self
            .blocks
            .iter()
            .map(|b| Ok((b.binding, ctx.buffer(b.resource)?)))
            .collect::<Result<Vec<_>, PassError>>()?;
        Ok(Some(PreparedFeatures {
            layout: GroupLayout::new(ctx.device(), "feature uniforms", entries),
            handles,
            group: std::sync::OnceLock::new(),
        }))
    }
}

/// Entries of group 3's layout for `blocks`: one read-only storage buffer per block at its
/// binding.
pub fn feature_layout_entries(blocks: &[FeatureBlock]) -> Vec<wgpu::BindGroupLayoutEntry> {
    let vis =
        wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT | wgpu::ShaderStages::COMPUTE;
    blocks
        .iter()
        .map(|b| wgpu::BindGroupLayoutEntry {
            binding: b.binding,
            visibility: vis,
            ty: wgpu::BindingType::Buffer {
                ty: crate::gpu::CONSTANTS,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        })
        .collect()
}

/// For tests that compose shaders without a pipeline (the binding checks): the feature
/// modules in the two ways a pipeline composes them, every feature on and every feature off
/// (`feature/<name>.wgsl` from `shaders/<crate>/feature_<name>[_off].wgsl`, read from the
/// source tree). A pipeline gets its own from the frame graph
/// (`PrepareContext::feature_shaders`).
pub fn feature_shader_variants() -> [Vec<(&'static str, &'static str)>; 2] {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shaders");
    let files = lightprop_wgsl::build::read_shaders(&root)
        .unwrap_or_else(|e| panic!("reading {}: {e}", root.display()));
    let leak = |s: &str| -> &'static str { Box::leak(s.to_owned().into_boxed_str()) };
    let modules = lightprop_wgsl::build::feature_modules(&files);
    [true, false].map(|on| {
        modules
            .iter()
            .map(|m| {
                let file = if on { &m.on } else { &m.off };
                (leak(&m.include), leak(&files[file]))
            })
            .collect()
    })
}

/// A pass's group 3: its feature blocks' layout and buffers.
#[derive(Debug)]
pub struct PreparedFeatures {
    layout: GroupLayout,
    handles: Vec<(u32, lightprop_frame_graph::BufferHandle)>,
    /// The bind group, made at the first record: the blocks are plain graph buffers, never
    /// carried from slice to slice, so one group serves every slice and frame of the
    /// prepared graph.
    group: std::sync::OnceLock<wgpu::BindGroup>,
}

impl PreparedFeatures {
    /// The layout with its entries, for [`PipelineDesc::layouts`] (index 3).
    pub fn layout(&self) -> Layout<'_> {
        self.layout.get()
    }

    /// The bind group of the blocks' buffers (made once).
    pub fn group(&self, ctx: &RecordContext<'_>) -> Result<wgpu::BindGroup, PassError> {
        if let Some(group) = self.group.get() {
            return Ok(group.clone());
        }
        let mut entries = Vec::with_capacity(self.handles.len());
        for &(binding, handle) in &self.handles {
            entries.push(wgpu::BindGroupEntry {
                binding,
                resource: ctx.buffer(handle)?.as_entire_binding(),
            });
        }
        let group = ctx.device().create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(ctx.node()),
            layout: &self.layout.layout,
            entries: &entries,
        });
        Ok(self.group.get_or_init(|| group).clone())
    }
}
