//! Mock pass kinds, one `PassType` each: generic passes whose reads and writes are parameters
//! (for compile tests), small GPU passes (seed, add-one, accumulate, resolve, bump) for the
//! execute tests, frame-data passes (planner, count) that use `update`, and a light loop's
//! splitter and weighted sum.

use lightprop_frame_graph::{
    BuildContext, CompiledGraph, Datum, ExternalHandle, GraphConfig, GraphError, Idle, ParamError,
    Pass, PassError, PassRegistry, PassScope, PassType, PrepareContext, PreparedPass,
    RecordContext, ResourceDesc, SizeRule, SliceCount, Slot, Source, SweepSource, SweepSplit,
    SweepStep, TextureFormatSpec, TextureHandle, UpdateContext, compile_keeping, parse_pipeline,
};
use serde::Deserialize;
use std::collections::BTreeMap;

/// Every mock pass kind.
pub fn registry() -> PassRegistry {
    let mut registry = PassRegistry::new();
    registry
        .add::<FramePass>()
        .add::<SlicePass>()
        .add::<Seed>()
        .add::<AddOne>()
        .add::<Accum>()
        .add::<Resolve>()
        .add::<Bump>()
        .add::<BadShader>()
        .add::<Planner>()
        .add::<Count>()
        .add::<Split>()
        .add::<WeightedSum>();
    registry
}

/// Frame data made by a planner node (`Slot::produce`), read with `Slot::consume`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Plan(pub u32);

impl Datum for Plan {
    const PRODUCER: &'static str = "a Planner node (the mock slice planner)";
}

/// Frame data the caller supplies (`Slot::input`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Budget(pub u32);

impl Datum for Budget {
    const PRODUCER: &'static str = "the test (FrameData::insert(Budget(n)))";
}

/// Parameters of the GPU passes: none.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoParams {}

/// Slots as parameters: every listed name is a slot bound to the resource of the same name.
#[derive(Debug, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Generic {
    pub reads: Vec<String>,
    pub writes: Vec<String>,
    pub accumulates: Vec<String>,
    /// Slots that read a resource's current version and write its next (`Slot::modify`).
    pub modifies: Vec<String>,
    pub sinks: Vec<String>,
    pub externals: Vec<String>,
    /// Slots that (wrongly) write a resource they declare External.
    pub external_writes: Vec<String>,
    /// Data slots producing a `Plan`.
    pub produces: Vec<String>,
    /// Data slots consuming a `Plan` (a node must produce it).
    pub consumes: Vec<String>,
    /// Data slots reading a caller-supplied `Budget`.
    pub inputs: Vec<String>,
    /// Texel format of every texture slot (default Rgba16Float).
    pub format: Option<TextureFormatSpec>,
    /// Per-resource format overrides.
    pub formats: BTreeMap<String, TextureFormatSpec>,
    /// Fixed size of every texture slot, instead of the image size.
    pub size: Option<(u32, u32)>,
    /// Per-resource fixed-size overrides.
    pub sizes: BTreeMap<String, (u32, u32)>,
    /// Size texture slots like the `light` buffer class instead of the image.
    pub light: bool,
    /// A parameter with a range, to test `InvalidParam` (must be at least 1).
    pub samples: Option<u32>,
    /// Features the node provides (`PassType::provides`).
    pub provides: Vec<String>,
    /// Read slots the node adds when the pipeline has a feature: feature -> slots.
    pub with_feature: BTreeMap<String, Vec<String>>,
    /// Loop carries the node declares (`Pass::carries`): pairs of its slot names.
    pub carries: Vec<(String, String)>,
}

fn leak(name: &str) -> &'static str {
    Box::leak(name.to_owned().into_boxed_str())
}

fn generic_slots(params: &Generic, ctx: &BuildContext<'_>) -> Result<Vec<Slot>, ParamError> {
    if params.samples == Some(0) {
        return Err(ParamError::new(
            "samples",
            "must be at least 1, e.g. `samples: 4`",
        ));
    }
    let desc = |name: &String| {
        let format = params
            .formats
            .get(name)
            .copied()
            .or(params.format)
            .unwrap_or(TextureFormatSpec::Rgba16Float);
        let size = match (
            params.sizes.get(name).copied().or(params.size),
            params.light,
        ) {
            (Some((width, height)), _) => SizeRule::Fixed { width, height },
            (None, true) => SizeRule::Buffer {
                class: "light",
                scale: 1.0,
            },
            (None, false) => SizeRule::Image { scale: 1.0 },
        };
        ResourceDesc::Texture2d {
            format: format.into(),
            size,
        }
    };
    let mut slots: Vec<Slot> = Vec::new();
    slots.extend(params.reads.iter().map(|n| Slot::read(leak(n), desc(n))));
    slots.extend(params.writes.iter().map(|n| Slot::write(leak(n), desc(n))));
    slots.extend(
        params
            .accumulates
            .iter()
            .map(|n| Slot::accumulate(leak(n), desc(n), wgpu::Color::BLACK)),
    );
    slots.extend(
        params
            .modifies
            .iter()
            .map(|n| Slot::modify(leak(n), desc(n))),
    );
    slots.extend(
        params
            .sinks
            .iter()
            .map(|n| Slot::write(leak(n), desc(n)).sink()),
    );
    slots.extend(params.externals.iter().map(|n| Slot::external(leak(n))));
    slots.extend(
        params
            .external_writes
            .iter()
            .map(|n| Slot::write(leak(n), ResourceDesc::External)),
    );
    slots.extend(
        params
            .produces
            .iter()
            .map(|n| Slot::produce::<Plan>(leak(n))),
    );
    slots.extend(
        params
            .consumes
            .iter()
            .map(|n| Slot::consume::<Plan>(leak(n))),
    );
    slots.extend(params.inputs.iter().map(|n| Slot::input::<Budget>(leak(n))));
    for (feature, reads) in &params.with_feature {
        if ctx.has_feature(feature) {
            slots.extend(reads.iter().map(|n| Slot::read(leak(n), desc(n))));
        }
    }
    Ok(slots)
}

fn generic_pass<const PER_SLICE: bool>(
    params: &Generic,
    ctx: &BuildContext<'_>,
) -> Result<GenericPass<PER_SLICE>, ParamError> {
    Ok(GenericPass {
        slots: generic_slots(params, ctx)?,
        carries: params
            .carries
            .iter()
            .map(|(s, n)| (leak(s), leak(n)))
            .collect(),
    })
}

/// A pass that only declares slots: `Frame(...)` when `PER_SLICE` is false, `Slice(...)`
/// otherwise; both take the `Generic` parameters.
pub struct GenericPass<const PER_SLICE: bool> {
    slots: Vec<Slot>,
    carries: Vec<(&'static str, &'static str)>,
}

/// `Frame(...)`.
pub type FramePass = GenericPass<false>;
/// `Slice(...)`.
pub type SlicePass = GenericPass<true>;

impl PassType for GenericPass<false> {
    const NAME: &'static str = "Frame";
    const SCOPE: PassScope = PassScope::Frame;
    const SUMMARY: &'static str = "a frame pass with parameterized slots";
    type Params = Generic;

    fn new(params: Generic, ctx: &BuildContext<'_>) -> Result<Self, ParamError> {
        generic_pass(&params, ctx)
    }

    fn provides(params: &Generic) -> Vec<&'static str> {
        params.provides.iter().map(|f| leak(f)).collect()
    }
}

impl PassType for GenericPass<true> {
    const NAME: &'static str = "Slice";
    const SCOPE: PassScope = PassScope::PerSlice;
    const SUMMARY: &'static str = "a per-slice pass with parameterized slots";
    type Params = Generic;

    fn new(params: Generic, ctx: &BuildContext<'_>) -> Result<Self, ParamError> {
        generic_pass(&params, ctx)
    }

    fn provides(params: &Generic) -> Vec<&'static str> {
        params.provides.iter().map(|f| leak(f)).collect()
    }
}

impl<const PER_SLICE: bool> Pass for GenericPass<PER_SLICE> {
    fn slots(&self) -> Vec<Slot> {
        self.slots.clone()
    }

    fn carries(&self) -> Vec<(&'static str, &'static str)> {
        self.carries.clone()
    }

    fn prepare(&self, _: &PrepareContext<'_>) -> Result<Box<dyn PreparedPass>, PassError> {
        Ok(Box::new(Idle))
    }
}

/// The `light` buffer class: its format from the file (default Rgba16Float), its size.
fn light_desc(ctx: &BuildContext<'_>) -> ResourceDesc {
    ResourceDesc::Texture2d {
        format: ctx.format("light", wgpu::TextureFormat::Rgba16Float),
        size: SizeRule::Buffer {
            class: "light",
            scale: 1.0,
        },
    }
}

/// The `eye` buffer class: image-sized, its format from the file (default Rgba16Float).
fn eye_desc(ctx: &BuildContext<'_>) -> ResourceDesc {
    ResourceDesc::Texture2d {
        format: ctx.format("eye", wgpu::TextureFormat::Rgba16Float),
        size: SizeRule::Image { scale: 1.0 },
    }
}

/// The caller-side config of every test compile: a 64x64 image, every format renderable.
pub fn config() -> GraphConfig {
    GraphConfig::new((64, 64))
}

/// Parses and compiles `text` as file `test.ron`.
pub fn compile_text(text: &str, prunes: &[(&str, &str)]) -> Result<CompiledGraph, GraphError> {
    compile_text_keeping(text, prunes, &[])
}

/// Like `compile_text`, keeping the resources `keep_alive` to the frame's end.
pub fn compile_text_keeping(
    text: &str,
    prunes: &[(&str, &str)],
    keep_alive: &[&str],
) -> Result<CompiledGraph, GraphError> {
    let spec = parse_pipeline("test.ron", text)?;
    let prunes: Vec<(String, String)> = prunes
        .iter()
        .map(|&(n, r)| (n.to_owned(), r.to_owned()))
        .collect();
    compile_keeping(
        &spec,
        &Source::new("test.ron", text),
        &registry(),
        &config(),
        &prunes,
        keep_alive,
    )
}

const SHADER: &str = r#"
@vertex
fn vs(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

@group(0) @binding(0) var input: texture_2d<f32>;
struct Scene { offset: vec4<f32> }
@group(1) @binding(0) var<uniform> scene: Scene;

@fragment
fn add_one(@builtin(position) p: vec4<f32>) -> @location(0) vec4<f32> {
    return textureLoad(input, vec2<i32>(p.xy), 0) + vec4<f32>(1.0);
}

@fragment
fn resolve(@builtin(position) p: vec4<f32>) -> @location(0) vec4<f32> {
    return textureLoad(input, vec2<i32>(p.xy), 0) + scene.offset;
}

@fragment
fn copy(@builtin(position) p: vec4<f32>) -> @location(0) vec4<f32> {
    return textureLoad(input, vec2<i32>(p.xy), 0);
}

@fragment
fn one() -> @location(0) vec4<f32> {
    return vec4<f32>(1.0);
}
"#;

fn pipeline(
    ctx: &PrepareContext<'_>,
    layouts: &[Option<&wgpu::BindGroupLayout>],
    entry: &str,
    format: wgpu::TextureFormat,
    blend: Option<wgpu::BlendState>,
) -> wgpu::RenderPipeline {
    let device = ctx.device();
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("mock passes"),
        source: wgpu::ShaderSource::Wgsl(SHADER.into()),
    });
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(ctx.node()),
        bind_group_layouts: layouts,
        immediate_size: 0,
    });
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(ctx.node()),
        layout: Some(&layout),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: None,
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some(entry),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format,
                blend,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// The layout of one unfilterable 2D texture input at binding 0.
fn input_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("mock input"),
        entries: &[wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable: false },
                view_dimension: wgpu::TextureViewDimension::D2,
                multisampled: false,
            },
            count: None,
        }],
    })
}

/// A group of `layout` ([`input_layout`]) holding `input`'s view.
fn input_group(
    ctx: &RecordContext<'_>,
    layout: &wgpu::BindGroupLayout,
    input: TextureHandle,
) -> Result<wgpu::BindGroup, PassError> {
    Ok(ctx.device().create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("mock input"),
        layout,
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: wgpu::BindingResource::TextureView(ctx.view(input)?),
        }],
    }))
}

fn attachment(
    view: &wgpu::TextureView,
    load: wgpu::LoadOp<wgpu::Color>,
) -> wgpu::RenderPassColorAttachment<'_> {
    wgpu::RenderPassColorAttachment {
        view,
        depth_slice: None,
        resolve_target: None,
        ops: wgpu::Operations {
            load,
            store: wgpu::StoreOp::Store,
        },
    }
}

/// GPU: clears `light_buffer` to 0, the carried state's initial value.
pub struct Seed {
    slots: Vec<Slot>,
}

/// A prepared `Seed`: the texture it clears.
struct SeedTarget(TextureHandle);

impl PassType for Seed {
    const NAME: &'static str = "Seed";
    const SCOPE: PassScope = PassScope::Frame;
    const SUMMARY: &'static str = "clears light_buffer to 0";
    type Params = NoParams;

    fn new(_: NoParams, ctx: &BuildContext<'_>) -> Result<Self, ParamError> {
        Ok(Seed {
            slots: vec![Slot::write("light_buffer", light_desc(ctx))],
        })
    }
}

impl Pass for Seed {
    fn slots(&self) -> Vec<Slot> {
        self.slots.clone()
    }

    fn prepare(&self, ctx: &PrepareContext<'_>) -> Result<Box<dyn PreparedPass>, PassError> {
        Ok(Box::new(SeedTarget(ctx.texture("light_buffer")?)))
    }
}

impl PreparedPass for SeedTarget {
    fn record(&self, ctx: &mut RecordContext<'_>) -> Result<(), PassError> {
        let view = ctx.view(self.0)?;
        let (label, timestamp_writes) = (ctx.node(), ctx.timestamp_writes());
        ctx.encoder()
            .begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some(label),
                color_attachments: &[Some(attachment(
                    view,
                    wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                ))],
                timestamp_writes,
                ..Default::default()
            });
        Ok(())
    }
}

/// What an `Offset` pass resolved at prepare.
struct Prepared {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    input: TextureHandle,
    output: TextureHandle,
    scene: Option<ExternalHandle>,
}

/// `output` = `input` + 1 (add-one, bump) or + the scene offset (resolve), by a fullscreen
/// triangle. `K` picks the kind: `AddOne`, `Resolve` or `Bump`.
pub struct Offset<const K: u8> {
    slots: Vec<Slot>,
}

const ADD_ONE: u8 = 0;
const RESOLVE: u8 = 1;
const BUMP: u8 = 2;

/// GPU, per slice: `light_out` (default `light_next`) = `light_buffer` + 1.
pub type AddOne = Offset<ADD_ONE>;
/// GPU, frame: `output` = `light_next` + the `scene` external's offset; also reads
/// `eye_buffer`.
pub type Resolve = Offset<RESOLVE>;
/// GPU, frame: adds 1 to `output` in place (a `Modify` slot, marked a sink).
pub type Bump = Offset<BUMP>;

impl PassType for AddOne {
    const NAME: &'static str = "AddOne";
    const SCOPE: PassScope = PassScope::PerSlice;
    const SUMMARY: &'static str = "light_out = light_buffer + 1";
    type Params = NoParams;

    fn new(_: NoParams, ctx: &BuildContext<'_>) -> Result<Self, ParamError> {
        let light = light_desc(ctx);
        Ok(Offset {
            slots: vec![
                Slot::read("light_buffer", light),
                Slot::write("light_out", light).resource("light_next"),
            ],
        })
    }
}

impl PassType for Resolve {
    const NAME: &'static str = "Resolve";
    const SCOPE: PassScope = PassScope::Frame;
    const SUMMARY: &'static str = "output = light_next + scene offset";
    type Params = NoParams;

    fn new(_: NoParams, ctx: &BuildContext<'_>) -> Result<Self, ParamError> {
        let light = light_desc(ctx);
        Ok(Offset {
            slots: vec![
                Slot::read("light_next", light),
                Slot::read("eye_buffer", eye_desc(ctx)),
                Slot::external("scene"),
                Slot::write("output", light).sink(),
            ],
        })
    }
}

impl PassType for Bump {
    const NAME: &'static str = "Bump";
    const SCOPE: PassScope = PassScope::Frame;
    const SUMMARY: &'static str = "output += 1, in place";
    type Params = NoParams;

    fn new(_: NoParams, ctx: &BuildContext<'_>) -> Result<Self, ParamError> {
        Ok(Offset {
            slots: vec![Slot::modify("output", light_desc(ctx)).sink()],
        })
    }
}

impl<const K: u8> Pass for Offset<K> {
    fn slots(&self) -> Vec<Slot> {
        self.slots.clone()
    }

    fn prepare(&self, ctx: &PrepareContext<'_>) -> Result<Box<dyn PreparedPass>, PassError> {
        let layout = input_layout(ctx.device());
        let (input, output) = match K {
            ADD_ONE => (ctx.texture("light_buffer")?, "light_out"),
            RESOLVE => (ctx.texture("light_next")?, "output"),
            _ => (ctx.input_texture("output")?, "output"),
        };
        let format = ctx
            .format(output)
            .ok_or_else(|| PassError::new(format!("slot `{output}` is not a texture")))?;
        let (pipeline, scene) = if K == RESOLVE {
            let scene_layout = ctx.external_layout("scene")?;
            let pipeline = pipeline(
                ctx,
                &[Some(&layout), Some(scene_layout)],
                "resolve",
                format,
                None,
            );
            (pipeline, Some(ctx.external("scene")?))
        } else {
            (
                pipeline(ctx, &[Some(&layout)], "add_one", format, None),
                None,
            )
        };
        Ok(Box::new(Prepared {
            pipeline,
            layout,
            input,
            output: ctx.texture(output)?,
            scene,
        }))
    }
}

impl PreparedPass for Prepared {
    fn record(&self, ctx: &mut RecordContext<'_>) -> Result<(), PassError> {
        let prepared = self;
        let input = input_group(ctx, &prepared.layout, prepared.input)?;
        let scene = match prepared.scene {
            Some(handle) => Some(ctx.external_group(handle)?),
            None => None,
        };
        let output = ctx.view(prepared.output)?;
        let (label, timestamp_writes) = (ctx.node(), ctx.timestamp_writes());
        let mut pass = ctx
            .encoder()
            .begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some(label),
                color_attachments: &[Some(attachment(
                    output,
                    wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                ))],
                timestamp_writes,
                ..Default::default()
            });
        pass.set_pipeline(&prepared.pipeline);
        pass.set_bind_group(0, &input, &[]);
        if let Some(scene) = scene {
            pass.set_bind_group(1, scene, &[]);
        }
        pass.draw(0..3, 0..1);
        Ok(())
    }
}

/// GPU, per slice: adds 1 into `eye_buffer` with additive blending (the executor clears it to
/// 0.5 first).
pub struct Accum {
    slots: Vec<Slot>,
}

impl PassType for Accum {
    const NAME: &'static str = "Accum";
    const SCOPE: PassScope = PassScope::PerSlice;
    const SUMMARY: &'static str = "eye_buffer += 1 (cleared to 0.5)";
    type Params = NoParams;

    fn new(_: NoParams, ctx: &BuildContext<'_>) -> Result<Self, ParamError> {
        Ok(Accum {
            slots: vec![Slot::accumulate(
                "eye_buffer",
                eye_desc(ctx),
                wgpu::Color {
                    r: 0.5,
                    g: 0.5,
                    b: 0.5,
                    a: 0.5,
                },
            )],
        })
    }
}

impl Pass for Accum {
    fn slots(&self) -> Vec<Slot> {
        self.slots.clone()
    }

    fn prepare(&self, ctx: &PrepareContext<'_>) -> Result<Box<dyn PreparedPass>, PassError> {
        let format = ctx
            .format("eye_buffer")
            .ok_or_else(|| PassError::new("no eye_buffer"))?;
        let add = wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::One,
            dst_factor: wgpu::BlendFactor::One,
            operation: wgpu::BlendOperation::Add,
        };
        let blend = wgpu::BlendState {
            color: add,
            alpha: add,
        };
        let pipeline = pipeline(ctx, &[], "one", format, Some(blend));
        Ok(Box::new(AccumPrepared(
            pipeline,
            ctx.texture("eye_buffer")?,
        )))
    }
}

/// A prepared `Accum`: its pipeline and target.
struct AccumPrepared(wgpu::RenderPipeline, TextureHandle);

impl PreparedPass for AccumPrepared {
    fn record(&self, ctx: &mut RecordContext<'_>) -> Result<(), PassError> {
        let AccumPrepared(pipeline, target) = self;
        let view = ctx.view(*target)?;
        let (label, timestamp_writes) = (ctx.node(), ctx.timestamp_writes());
        let mut pass = ctx
            .encoder()
            .begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some(label),
                color_attachments: &[Some(attachment(view, wgpu::LoadOp::Load))],
                timestamp_writes,
                ..Default::default()
            });
        pass.set_pipeline(pipeline);
        pass.draw(0..3, 0..1);
        Ok(())
    }
}

/// GPU, frame: compiles WGSL with a syntax error in `prepare`, so wgpu reports a validation
/// error.
pub struct BadShader {
    slots: Vec<Slot>,
}

impl PassType for BadShader {
    const NAME: &'static str = "BadShader";
    const SCOPE: PassScope = PassScope::Frame;
    const SUMMARY: &'static str = "a shader that does not compile";
    type Params = NoParams;

    fn new(_: NoParams, ctx: &BuildContext<'_>) -> Result<Self, ParamError> {
        let light = light_desc(ctx);
        Ok(BadShader {
            slots: vec![
                Slot::read("light_next", light),
                Slot::write("debug", light).sink(),
            ],
        })
    }
}

impl Pass for BadShader {
    fn slots(&self) -> Vec<Slot> {
        self.slots.clone()
    }

    fn prepare(&self, ctx: &PrepareContext<'_>) -> Result<Box<dyn PreparedPass>, PassError> {
        let _broken = ctx
            .device()
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("broken"),
                source: wgpu::ShaderSource::Wgsl("fn broken( {".into()),
            });
        Ok(Box::new(Idle))
    }
}

/// Frame: in `update`, reads the caller's `Budget` input and produces `Plan(budget)`.
pub struct Planner;

impl PassType for Planner {
    const NAME: &'static str = "Planner";
    const SCOPE: PassScope = PassScope::Frame;
    const SUMMARY: &'static str = "plan = budget";
    type Params = NoParams;

    fn new(_: NoParams, _: &BuildContext<'_>) -> Result<Self, ParamError> {
        Ok(Planner)
    }
}

impl Pass for Planner {
    fn slots(&self) -> Vec<Slot> {
        vec![
            Slot::input::<Budget>("budget"),
            Slot::produce::<Plan>("plan"),
        ]
    }

    fn prepare(&self, _: &PrepareContext<'_>) -> Result<Box<dyn PreparedPass>, PassError> {
        Ok(Box::new(Planner))
    }
}

impl PreparedPass for Planner {
    fn update(&mut self, ctx: &mut UpdateContext<'_>) -> Result<(), PassError> {
        let budget = ctx.get::<Budget>()?.0;
        ctx.put(Plan(budget))
    }

    fn record(&self, _: &mut RecordContext<'_>) -> Result<(), PassError> {
        Ok(())
    }
}

/// Frame: in `update`, consumes the `Plan` and produces `SliceCount(plan)`, which drives the
/// slice loop; at record it checks the plan is still readable.
pub struct Count;

impl PassType for Count {
    const NAME: &'static str = "Count";
    const SCOPE: PassScope = PassScope::Frame;
    const SUMMARY: &'static str = "slice count = plan";
    type Params = NoParams;

    fn new(_: NoParams, _: &BuildContext<'_>) -> Result<Self, ParamError> {
        Ok(Count)
    }
}

impl Pass for Count {
    fn slots(&self) -> Vec<Slot> {
        vec![
            Slot::consume::<Plan>("plan"),
            Slot::produce::<SliceCount>("slice_count").sink(),
        ]
    }

    fn prepare(&self, _: &PrepareContext<'_>) -> Result<Box<dyn PreparedPass>, PassError> {
        Ok(Box::new(Count))
    }
}

impl PreparedPass for Count {
    fn update(&mut self, ctx: &mut UpdateContext<'_>) -> Result<(), PassError> {
        let plan = ctx.get::<Plan>()?.0;
        ctx.put(SliceCount(plan))
    }

    fn record(&self, ctx: &mut RecordContext<'_>) -> Result<(), PassError> {
        ctx.get::<Plan>().map(|_| ())
    }
}

/// A light loop's sweeps: sweep `k` plans `budgets[k]` slices, the second run of a split
/// sweep one more.
pub struct Budgets(pub Vec<u32>);

impl SweepSource for Budgets {
    fn count(&self) -> usize {
        self.0.len()
    }

    fn begin(&self, step: &SweepStep, data: &mut lightprop_frame_graph::FrameData) {
        data.insert(Budget(self.0[step.sweep] + u32::from(step.second)));
    }
}

/// Frame, in a light loop: splits sweep 1 (a quarter for its first run), no other.
pub struct Split;

impl PassType for Split {
    const NAME: &'static str = "Split";
    const SCOPE: PassScope = PassScope::Frame;
    const SUMMARY: &'static str = "splits sweep 1 at 0.25";
    type Params = NoParams;

    fn new(_: NoParams, _: &BuildContext<'_>) -> Result<Self, ParamError> {
        Ok(Split)
    }
}

impl Pass for Split {
    fn slots(&self) -> Vec<Slot> {
        vec![
            Slot::input::<SweepStep>("sweep_step"),
            Slot::produce::<SweepSplit>("split").sink(),
        ]
    }

    fn prepare(&self, _: &PrepareContext<'_>) -> Result<Box<dyn PreparedPass>, PassError> {
        Ok(Box::new(Split))
    }
}

impl PreparedPass for Split {
    fn update(&mut self, ctx: &mut UpdateContext<'_>) -> Result<(), PassError> {
        let sweep = ctx.get::<SweepStep>()?.sweep;
        ctx.put(SweepSplit((sweep == 1).then_some(0.25)))
    }

    fn record(&self, _: &mut RecordContext<'_>) -> Result<(), PassError> {
        Ok(())
    }
}

/// GPU, frame, in a light loop: `total += weight * light_next` (blend constant), `total`
/// accumulated (cleared to 0).
pub struct WeightedSum {
    slots: Vec<Slot>,
}

impl PassType for WeightedSum {
    const NAME: &'static str = "WeightedSum";
    const SCOPE: PassScope = PassScope::Frame;
    const SUMMARY: &'static str = "total += weight * light_next";
    type Params = NoParams;

    fn new(_: NoParams, ctx: &BuildContext<'_>) -> Result<Self, ParamError> {
        let light = light_desc(ctx);
        Ok(WeightedSum {
            slots: vec![
                Slot::input::<SweepStep>("sweep_step"),
                Slot::read("light_next", light),
                Slot::accumulate("total", light, wgpu::Color::TRANSPARENT),
            ],
        })
    }
}

impl Pass for WeightedSum {
    fn slots(&self) -> Vec<Slot> {
        self.slots.clone()
    }

    fn prepare(&self, ctx: &PrepareContext<'_>) -> Result<Box<dyn PreparedPass>, PassError> {
        let layout = input_layout(ctx.device());
        let format = ctx
            .format("total")
            .ok_or_else(|| PassError::new("no total"))?;
        let add = wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::Constant,
            dst_factor: wgpu::BlendFactor::One,
            operation: wgpu::BlendOperation::Add,
        };
        let blend = wgpu::BlendState {
            color: add,
            alpha: add,
        };
        Ok(Box::new(SumPrepared {
            pipeline: pipeline(ctx, &[Some(&layout)], "copy", format, Some(blend)),
            layout,
            input: ctx.texture("light_next")?,
            total: ctx.texture("total")?,
        }))
    }
}

struct SumPrepared {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    input: TextureHandle,
    total: TextureHandle,
}

impl PreparedPass for SumPrepared {
    fn record(&self, ctx: &mut RecordContext<'_>) -> Result<(), PassError> {
        let w = f64::from(ctx.get::<SweepStep>()?.weight);
        let input = input_group(ctx, &self.layout, self.input)?;
        let view = ctx.view(self.total)?;
        let (label, timestamp_writes) = (ctx.node(), ctx.timestamp_writes());
        let mut pass = ctx
            .encoder()
            .begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some(label),
                color_attachments: &[Some(attachment(view, wgpu::LoadOp::Load))],
                timestamp_writes,
                ..Default::default()
            });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &input, &[]);
        pass.set_blend_constant(wgpu::Color {
            r: w,
            g: w,
            b: w,
            a: w,
        });
        pass.draw(0..3, 0..1);
        Ok(())
    }
}
