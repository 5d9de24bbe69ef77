//! A mock `PassKind` enum: generic passes whose reads and writes are parameters (for compile
//! tests), and four small GPU passes (seed, add-one, accumulate, resolve) for the execute test.

use lightprop_frame_graph::{
    CompiledGraph, GraphConfig, GraphError, ParamError, Pass, PassError, PassKind, PassScope,
    PipelineSettings, PrepareContext, RecordContext, ResourceDesc, SizeRule, SliceLoopSpec, Slot,
    Source, TextureFormatSpec, compile, parse_pipeline,
};
use serde::Deserialize;
use std::collections::BTreeMap;

/// The pass kinds of the test pipelines.
#[derive(Debug, Deserialize)]
pub enum MockKind {
    /// A frame pass with parameterized slots.
    Frame(Generic),
    /// A per-slice pass with parameterized slots.
    Slice(Generic),
    /// The slice loop.
    SliceLoop(SliceLoopSpec<MockKind>),
    /// GPU: clears `light_buffer` to 0.
    Seed(NoParams),
    /// GPU: `light_out` (default `light_next`) = `light_buffer` + 1.
    AddOne(NoParams),
    /// GPU: adds 1 into `eye_buffer` (cleared to 0.5) by additive blending.
    Accum(NoParams),
    /// GPU: `output` = `light_next` + the `scene` external's offset; also reads `eye_buffer`.
    Resolve(NoParams),
    /// GPU: a frame pass whose shader does not compile (a device error in prepare).
    BadShader(NoParams),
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
    pub sinks: Vec<String>,
    pub externals: Vec<String>,
    /// Slots that (wrongly) write a resource they declare External.
    pub external_writes: Vec<String>,
    /// Texel format of every texture slot (default Rgba16Float).
    pub format: Option<TextureFormatSpec>,
    /// Per-resource format overrides.
    pub formats: BTreeMap<String, TextureFormatSpec>,
    /// Fixed size of every texture slot, instead of the image size.
    pub size: Option<(u32, u32)>,
    /// Per-resource fixed-size overrides.
    pub sizes: BTreeMap<String, (u32, u32)>,
    /// Size texture slots like the light buffer instead of the image.
    pub light: bool,
    /// A parameter with a range, to test `InvalidParam` (must be at least 1).
    pub samples: Option<u32>,
}

impl PassKind for MockKind {
    fn kind_name(&self) -> &'static str {
        match self {
            MockKind::Frame(_) => "Frame",
            MockKind::Slice(_) => "Slice",
            MockKind::SliceLoop(_) => "SliceLoop",
            MockKind::Seed(_) => "Seed",
            MockKind::AddOne(_) => "AddOne",
            MockKind::Accum(_) => "Accum",
            MockKind::Resolve(_) => "Resolve",
            MockKind::BadShader(_) => "BadShader",
        }
    }

    fn scope(&self) -> PassScope {
        match self {
            MockKind::Frame(_)
            | MockKind::Seed(_)
            | MockKind::Resolve(_)
            | MockKind::BadShader(_) => PassScope::Frame,
            MockKind::Slice(_) | MockKind::AddOne(_) | MockKind::Accum(_) => PassScope::PerSlice,
            MockKind::SliceLoop(_) => PassScope::Loop,
        }
    }

    fn slice_loop(&self) -> Option<&SliceLoopSpec<Self>> {
        match self {
            MockKind::SliceLoop(spec) => Some(spec),
            _ => None,
        }
    }

    fn instantiate(&self, settings: &PipelineSettings) -> Result<Box<dyn Pass>, ParamError> {
        let light = light_desc(settings);
        let eye = ResourceDesc::Texture2d {
            format: settings.eye_format,
            size: SizeRule::Image { scale: 1.0 },
        };
        Ok(match self {
            MockKind::Frame(params) | MockKind::Slice(params) => Box::new(generic(params)?),
            MockKind::SliceLoop(_) => return Err(ParamError::new("pass", "SliceLoop has no pass")),
            MockKind::Seed(_) => Box::new(Seed {
                slots: vec![Slot::write("light_buffer", light)],
            }),
            MockKind::AddOne(_) => Box::new(Offset {
                slots: vec![
                    Slot::read("light_buffer", light),
                    Slot::write("light_out", light).resource("light_next"),
                ],
                input: "light_buffer",
                output: "light_out",
                scene: false,
                pipeline: None,
            }),
            MockKind::Accum(_) => Box::new(Accum {
                slots: vec![Slot::accumulate(
                    "eye_buffer",
                    eye,
                    wgpu::Color {
                        r: 0.5,
                        g: 0.5,
                        b: 0.5,
                        a: 0.5,
                    },
                )],
                pipeline: None,
            }),
            MockKind::BadShader(_) => Box::new(BadShader {
                slots: vec![
                    Slot::read("light_next", light),
                    Slot::write("debug", light).sink(),
                ],
            }),
            MockKind::Resolve(_) => Box::new(Offset {
                slots: vec![
                    Slot::read("light_next", light),
                    Slot::read("eye_buffer", eye),
                    Slot::external("scene"),
                    Slot::write("output", light).sink(),
                ],
                input: "light_next",
                output: "output",
                scene: true,
                pipeline: None,
            }),
        })
    }
}

fn light_desc(settings: &PipelineSettings) -> ResourceDesc {
    ResourceDesc::Texture2d {
        format: settings.light_format,
        size: SizeRule::LightBuffer { scale: 1.0 },
    }
}

fn leak(name: &str) -> &'static str {
    Box::leak(name.to_owned().into_boxed_str())
}

fn generic(params: &Generic) -> Result<GenericPass, ParamError> {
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
            .unwrap_or_default();
        let size = match (
            params.sizes.get(name).copied().or(params.size),
            params.light,
        ) {
            (Some((width, height)), _) => SizeRule::Fixed { width, height },
            (None, true) => SizeRule::LightBuffer { scale: 1.0 },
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
    Ok(GenericPass { slots })
}

/// A pass that only declares slots.
struct GenericPass {
    slots: Vec<Slot>,
}

impl Pass for GenericPass {
    fn slots(&self) -> Vec<Slot> {
        self.slots.clone()
    }

    fn prepare(&mut self, _: &PrepareContext<'_>) -> Result<(), PassError> {
        Ok(())
    }

    fn record(&self, _: &mut RecordContext<'_>) {}
}

/// The caller-side sizes of every test compile.
pub const CONFIG: GraphConfig = GraphConfig {
    image_size: (64, 64),
    light_size: (32, 32),
};

/// Parses and compiles `text` as file `test.ron`.
pub fn compile_text(text: &str, prunes: &[(&str, &str)]) -> Result<CompiledGraph, GraphError> {
    let spec = parse_pipeline::<MockKind>("test.ron", text)?;
    let prunes: Vec<(String, String)> = prunes
        .iter()
        .map(|&(n, r)| (n.to_owned(), r.to_owned()))
        .collect();
    compile(&spec, &Source::new("test.ron", text), &CONFIG, &prunes)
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

/// Clears `light_buffer` to 0: the carried state's initial value.
struct Seed {
    slots: Vec<Slot>,
}

impl Pass for Seed {
    fn slots(&self) -> Vec<Slot> {
        self.slots.clone()
    }

    fn prepare(&mut self, _: &PrepareContext<'_>) -> Result<(), PassError> {
        Ok(())
    }

    fn record(&self, ctx: &mut RecordContext<'_>) {
        let view = ctx.view("light_buffer");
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
    }
}

/// `output` = `input` + 1 (add-one) or + the scene offset (resolve), by a fullscreen triangle.
struct Offset {
    slots: Vec<Slot>,
    input: &'static str,
    output: &'static str,
    scene: bool,
    pipeline: Option<(wgpu::RenderPipeline, wgpu::BindGroupLayout)>,
}

impl Pass for Offset {
    fn slots(&self) -> Vec<Slot> {
        self.slots.clone()
    }

    fn prepare(&mut self, ctx: &PrepareContext<'_>) -> Result<(), PassError> {
        let input = ctx
            .device()
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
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
            });
        let format = ctx
            .format(self.output)
            .ok_or_else(|| PassError::new(format!("slot `{}` is not a texture", self.output)))?;
        let pipeline = if self.scene {
            let scene = ctx.external_layout("scene").ok_or_else(|| {
                PassError::new(
                    "no bind group layout for external `scene`: add it to ExternalLayouts",
                )
            })?;
            pipeline(ctx, &[Some(&input), Some(scene)], "resolve", format, None)
        } else {
            pipeline(ctx, &[Some(&input)], "add_one", format, None)
        };
        self.pipeline = Some((pipeline, input));
        Ok(())
    }

    fn record(&self, ctx: &mut RecordContext<'_>) {
        let Some((pipeline, layout)) = &self.pipeline else {
            return;
        };
        let input = ctx.device().create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("mock input"),
            layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(ctx.view(self.input)),
            }],
        });
        let scene = self
            .scene
            .then(|| ctx.external("scene").bind_group.as_ref())
            .flatten();
        let output = ctx.view(self.output);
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
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &input, &[]);
        if let Some(scene) = scene {
            pass.set_bind_group(1, scene, &[]);
        }
        pass.draw(0..3, 0..1);
    }
}

/// Adds 1 into `eye_buffer` with additive blending (the executor clears it to 0.5 first).
struct Accum {
    slots: Vec<Slot>,
    pipeline: Option<wgpu::RenderPipeline>,
}

impl Pass for Accum {
    fn slots(&self) -> Vec<Slot> {
        self.slots.clone()
    }

    fn prepare(&mut self, ctx: &PrepareContext<'_>) -> Result<(), PassError> {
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
        self.pipeline = Some(pipeline(ctx, &[], "one", format, Some(blend)));
        Ok(())
    }

    fn record(&self, ctx: &mut RecordContext<'_>) {
        let Some(pipeline) = &self.pipeline else {
            return;
        };
        let view = ctx.view("eye_buffer");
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
    }
}

/// Compiles WGSL with a syntax error in `prepare`: wgpu reports a validation error.
struct BadShader {
    slots: Vec<Slot>,
}

impl Pass for BadShader {
    fn slots(&self) -> Vec<Slot> {
        self.slots.clone()
    }

    fn prepare(&mut self, ctx: &PrepareContext<'_>) -> Result<(), PassError> {
        let _broken = ctx
            .device()
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("broken"),
                source: wgpu::ShaderSource::Wgsl("fn broken( {".into()),
            });
        Ok(())
    }

    fn record(&self, _: &mut RecordContext<'_>) {}
}
