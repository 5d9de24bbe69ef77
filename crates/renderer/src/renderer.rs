use crate::passes::{PipelineFile, registry};
use lightprop_frame_graph::{
    CompiledGraph, External, ExternalLayouts, Externals, FrameData, FrameReport, GraphConfig,
    GraphError, PreparedGraph, compile_keeping,
};
use lightprop_gpu::GpuContext;
use lightprop_kit::bricks::Bricking;
use lightprop_kit::gpu::{MeshData, SceneGpu};
use lightprop_metrics::HdrImage;
use lightprop_regions::{ClusteredMeshes, RegionPlan, SceneMeshes};
use lightprop_scene::{Medium, Scene, SceneError};
use lightprop_slicing::{SceneInputs, SlicePlan};
use std::sync::Arc;
use std::time::Instant;

/// What a render is asked for beyond the scene and pipeline.
#[derive(Clone, Debug)]
pub struct RenderOptions {
    /// Image size in pixels.
    pub size: (u32, u32),
    /// Fail instead of warning when slicing is not valid for the view and light.
    pub strict: bool,
    /// Graph resources kept alive to the frame's end so [`Renderer::read`] can read their
    /// final value (the allocator would otherwise let later resources reuse their texture).
    pub keep_alive: Vec<String>,
    /// Which volumes are stored in bricks: by default those past the adapter's 3D texture
    /// limit (`lightprop_kit::bricks`).
    pub volume_bricks: Bricking,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            size: (512, 512),
            strict: false,
            keep_alive: Vec::new(),
            volume_bricks: Bricking::Auto,
        }
    }
}

/// Failures of a render.
#[derive(Debug, thiserror::Error)]
pub enum RendererError {
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Graph(#[from] GraphError),
    #[error("reading back `{resource}`: {message}")]
    Readback { resource: String, message: String },
    #[error(
        "{scene}: the scene has {what}, which pipeline `{pipeline}` does not render; use a pipeline that does, or remove them"
    )]
    Unsupported {
        scene: String,
        pipeline: String,
        what: String,
    },
    #[error("{scene}: {source}")]
    SceneStorage {
        scene: String,
        source: lightprop_kit::gpu::SceneStorageError,
    },
    #[error(
        "pipeline `{pipeline}` on {adapter}: the device reported an error outside any node \
         ({message}); the frame is not trusted"
    )]
    Uncaptured {
        adapter: String,
        pipeline: String,
        message: String,
    },
    #[error(
        "the renderer's shaders were specialised for its scene's lights at construction ({was}), \
         and these lights are {now}: build a new Renderer for them"
    )]
    LightsChanged { was: String, now: String },
    #[error(
        "the renderer's shaders were specialised for a{was} camera at construction, and this \
         camera is {now}: build a new Renderer for it"
    )]
    CameraChanged {
        was: &'static str,
        now: &'static str,
    },
    #[error("pipeline `{pipeline}` ({file}): {message}")]
    Limits {
        pipeline: String,
        file: String,
        message: String,
    },
    #[error(
        "the device ({adapter}) was lost while pipeline `{pipeline}` rendered ({reason}); the \
         failing step said: {during}. Open the device again (a new process or GpuContext) \
         and render again"
    )]
    DeviceLost {
        adapter: String,
        pipeline: String,
        reason: String,
        during: String,
    },
    #[error(
        "pipeline `{pipeline}`: {pixels} pixel(s) of the image are NaN or infinite (the first at \
         ({x}, {y})); {origin}. No image is written: lower the scene's extreme values (light \
         power, density scale) or report the node"
    )]
    NonFinite {
        pipeline: String,
        pixels: usize,
        x: u32,
        y: u32,
        /// Which node first wrote a non-finite value, as found.
        origin: String,
    },
    #[error(
        "{file}: pipeline `{pipeline}` renders one light per frame, and the scene has {lights} \
         lights that emit differently: put the nodes that run per light (all but Resolve) in \
         `Node(name: \"lights\", pass: LightLoop(per_light: [...]))` with a `LightSum` node \
         among them, and bind Resolve's `eye` to `light_sum` (pipelines/volume_hard.ron is an \
         example)"
    )]
    NoLightLoop {
        file: String,
        pipeline: String,
        lights: usize,
    },
    #[error("pipeline `{pipeline}` produced no {what}: it needs a {node} node")]
    MissingOutput {
        pipeline: String,
        what: &'static str,
        node: &'static str,
    },
}

/// One rendered frame.
#[derive(Debug)]
pub struct RenderOutput {
    /// Linear radiance.
    pub hdr: HdrImage,
    /// Display image (sRGB, 8 bits, RGBA).
    pub display: image::RgbaImage,
    /// Per-node timings and memory.
    pub report: FrameReport,
    /// The slicing used.
    pub plan: SlicePlan,
    /// Which slices ran and where each polygon cluster lies (regions 1, 2, 3).
    pub regions: RegionPlan,
    /// The multiple-scattering model with its constants (a `Scattering` node's), or `None`
    /// for single scattering.
    pub scattering: Option<String>,
    /// The soft-shadow model (a `SoftShadows` node's), or `None` for hard shadows.
    pub soft_shadows: Option<String>,
    /// One entry per light sweep: each light (or group of lights that emit identically)
    /// gets its own slicing and light buffer, and the eye images add.
    pub lights: Vec<LightCost>,
}

/// What one light's sweep cost.
#[derive(Clone, Debug, PartialEq)]
pub struct LightCost {
    /// The scene's lights this sweep renders (indices into `lights`): one, or several that
    /// differ only in power.
    pub members: Vec<usize>,
    /// The light's kind and where it is.
    pub description: String,
    /// Wall time of the sweep's graph execution.
    pub frame_ms: f64,
    /// Slices that ran.
    pub slices: usize,
}

/// The scene's lights grouped into sweeps: lights that emit from the same place in the same
/// way (only their power differs) add exactly into one light and share one sweep.
pub fn light_sweeps(
    lights: &[lightprop_scene::Light],
) -> Vec<(lightprop_scene::Light, Vec<usize>)> {
    let mut sweeps: Vec<(lightprop_scene::Light, Vec<usize>)> = Vec::new();
    for (i, l) in lights.iter().enumerate() {
        match sweeps.iter_mut().find(|(s, _)| s.same_emitter(l)) {
            Some((s, members)) => {
                *s = s.with_color(s.color() + l.color());
                members.push(i);
            }
            None => sweeps.push((l.clone(), vec![i])),
        }
    }
    sweeps
}

/// What the shaders are specialised on in a scene's lights (pipeline constants).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct LightSpecialisation {
    /// The kind all lights share (`gpu::light_kind`), or `None` when they differ.
    kind: Option<u32>,
    /// Whether a spot light projects a texture.
    projects_texture: bool,
}

impl LightSpecialisation {
    fn of(lights: &[lightprop_scene::Light]) -> Self {
        let kinds: Vec<u32> = lights.iter().map(lightprop_kit::gpu::light_kind).collect();
        LightSpecialisation {
            kind: kinds
                .first()
                .copied()
                .filter(|&k| kinds.iter().all(|&o| o == k)),
            projects_texture: lights.iter().any(|l| {
                matches!(
                    l,
                    lightprop_scene::Light::Spot {
                        texture: Some(_),
                        ..
                    }
                )
            }),
        }
    }

    /// Whether shaders specialised for `self` render lights of `other` correctly.
    fn admits(&self, other: &LightSpecialisation) -> bool {
        (self.kind.is_none() || self.kind == other.kind)
            && (self.projects_texture || !other.projects_texture)
    }

    fn describe(&self) -> String {
        let kind = match self.kind {
            Some(0) => "all directional",
            Some(1) => "all point",
            Some(2) => "all spot",
            Some(_) => "all area",
            None => "of several kinds",
        };
        let texture = if self.projects_texture {
            "a projected texture"
        } else {
            "no projected texture"
        };
        format!("{kind}, {texture}")
    }
}

fn describe_light(l: &lightprop_scene::Light) -> String {
    use lightprop_scene::Light as L;
    match l {
        L::Directional { direction, .. } => format!("directional along {direction}"),
        L::Point { position, .. } => format!("point at {position}"),
        L::Spot { position, .. } => format!("spot at {position}"),
        L::RectArea { center, size, .. } => {
            format!("rect {} x {} at {center}", size.0, size.1)
        }
        L::DiskArea { center, radius, .. } => format!("disk r {radius} at {center}"),
    }
}

/// A scene loaded onto a device and a compiled, prepared pipeline: call [`Renderer::render`]
/// per frame. The renderer only loads: planning, classification and every uniform are the
/// graph's nodes' work.
pub struct Renderer {
    graph: PreparedGraph,
    /// The pipeline `graph` was compiled from (its file name and text) and the image size.
    graph_key: GraphKey,
    /// Graphs prepared before for other pipelines or sizes, most recent last, kept so that
    /// switching back ([`Renderer::set_pipeline`], [`Renderer::set_size`]) costs no compile.
    prepared: Vec<(GraphKey, PreparedGraph)>,
    /// What the externals hold that the shaders specialise on, for graphs prepared later.
    layouts: ExternalLayouts,
    scene_gpu: SceneGpu,
    /// The frame data: the loaded scene and GPU frame buffers (inputs), then what the nodes
    /// produce each frame.
    data: FrameData,
    externals: Externals,
    /// The loaded scene with every light; each sweep renders a copy holding one light.
    inputs: SceneInputs,
    /// The light sweeps: a light with the scene lights it stands for.
    sweeps: Vec<(lightprop_scene::Light, Vec<usize>)>,
    /// What the shaders were specialised on in the lights ([`Renderer::set_lights`]).
    lights: LightSpecialisation,
    medium: Arc<Medium>,
    /// The meshes' triangles in upload order (one cluster per mesh).
    meshes: Arc<ClusteredMeshes>,
    options: RenderOptions,
    pipeline: String,
    /// Seconds spent generating or loading the medium.
    pub medium_seconds: f64,
}

impl std::fmt::Debug for Renderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Renderer")
            .field("pipeline", &self.pipeline)
            .finish()
    }
}

/// What a prepared graph was made from: the pipeline's file name and text, the image size.
#[derive(Clone, Debug, PartialEq, Eq)]
struct GraphKey {
    file: String,
    text: String,
    size: (u32, u32),
}

/// Prepared graphs a renderer keeps beside the current one.
const KEEP_PREPARED: usize = 3;

/// Refuses a scene the compiled pipeline cannot show: meshes without a node that draws them.
pub fn check_supported(
    scene: &Scene,
    pipeline: &str,
    graph: &CompiledGraph,
) -> Result<(), RendererError> {
    let draws_meshes = graph.features().has(lightprop_slicing::features::POLYGONS);
    if !scene.meshes.is_empty() && !draws_meshes {
        return Err(RendererError::Unsupported {
            scene: scene.source_name.clone(),
            pipeline: pipeline.to_owned(),
            what: format!(
                "{} mesh(es) and the pipeline has no PolygonPrepass node (mixed_hard.ron has one)",
                scene.meshes.len()
            ),
        });
    }
    if let Some(i) = scene.lights.iter().skip(1).position(|l| {
        matches!(
            l,
            lightprop_scene::Light::Spot {
                texture: Some(_),
                ..
            }
        )
    }) {
        return Err(RendererError::Unsupported {
            scene: scene.source_name.clone(),
            pipeline: pipeline.to_owned(),
            what: format!(
                "a projected texture on lights[{}]; only the first light (lights[0]) may \
                 project one: move that light first or remove the texture",
                i + 1
            ),
        });
    }
    Ok(())
}

/// Compiles `pipeline` for an image of `size` with the binary's pass registry, for an adapter
/// that renders every format (`lightprop graph`, `validate`).
pub fn compile_pipeline(
    pipeline: &PipelineFile,
    size: (u32, u32),
    keep_alive: &[&str],
) -> Result<CompiledGraph, GraphError> {
    compile_for(pipeline, &GraphConfig::new(size), keep_alive)
}

/// Compiles `pipeline` for `options` on `gpu`'s adapter and checks it for `scene`.
fn compile_checked(
    gpu: &GpuContext,
    scene: &Scene,
    pipeline: &PipelineFile,
    options: &RenderOptions,
) -> Result<CompiledGraph, RendererError> {
    let keep: Vec<&str> = options.keep_alive.iter().map(String::as_str).collect();
    let config = GraphConfig {
        image_size: options.size,
        cannot_render: unrenderable_formats(gpu),
    };
    let compiled = compile_for(pipeline, &config, &keep)?;
    check_graph(&compiled, &gpu.device.limits())?;
    check_supported(scene, &pipeline.spec.name, &compiled)?;
    check_light_loop(&compiled, light_sweeps(&scene.lights).len())?;
    Ok(compiled)
}

/// A graph without a light loop renders one light sweep: refused for more.
fn check_light_loop(graph: &CompiledGraph, sweeps: usize) -> Result<(), RendererError> {
    if sweeps > 1 && graph.light_loop().is_none() {
        return Err(RendererError::NoLightLoop {
            file: graph.file().to_owned(),
            pipeline: graph.name().to_owned(),
            lights: sweeps,
        });
    }
    Ok(())
}

/// What the light loop iterates: the scene with each sweep's one light (the ambient light in
/// the scene's first sweep only, so that the sweeps' radiance adds; Resolve puts the
/// background behind the sum once, `LightSum`), the second run of a flip blend in the other
/// slice order. Keeps the first sweep's slicing and regions, which the render reports.
struct LightSweeps {
    /// The scene with all its lights.
    base: SceneInputs,
    /// Each sweep's light, and whether it is the scene's first sweep.
    lights: Vec<(lightprop_scene::Light, bool)>,
    first: std::sync::Mutex<Option<(SlicePlan, RegionPlan)>>,
}

impl LightSweeps {
    /// The scene as sweep `k` renders it.
    fn inputs(&self, k: usize) -> SceneInputs {
        let (light, first) = &self.lights[k];
        let mut inputs = self.base.clone();
        inputs.scene.lights = vec![light.clone()];
        if !first {
            inputs.scene.ambient = glam::Vec3::ZERO;
        }
        inputs
    }
}

impl lightprop_frame_graph::SweepSource for LightSweeps {
    fn count(&self) -> usize {
        self.lights.len()
    }

    fn begin(&self, step: &lightprop_frame_graph::SweepStep, data: &mut FrameData) {
        use lightprop_slicing::SliceOrder;
        let mut inputs = self.inputs(step.sweep);
        if step.second {
            // The data still holds the first run's plan.
            inputs.order = data.get::<SlicePlan>().map(|p| match p.order {
                SliceOrder::FrontToBack => SliceOrder::BackToFront,
                SliceOrder::BackToFront => SliceOrder::FrontToBack,
            });
        }
        data.insert(inputs);
    }

    fn end(&self, step: &lightprop_frame_graph::SweepStep, data: &FrameData) {
        if step.sweep == 0
            && !step.second
            && let (Some(plan), Ok(mut first)) = (data.get::<SlicePlan>(), self.first.lock())
        {
            let regions = data.get::<RegionPlan>().cloned().unwrap_or_default();
            *first = Some((plan.clone(), regions));
        }
    }
}

fn compile_for(
    pipeline: &PipelineFile,
    config: &GraphConfig,
    keep_alive: &[&str],
) -> Result<CompiledGraph, GraphError> {
    compile_keeping(
        &pipeline.spec,
        &pipeline.source,
        &registry(),
        config,
        &[],
        keep_alive,
    )
}

/// Checks a compiled graph as a render needs it, before anything is created on a device: a
/// node writes the image (`hdr`, a Resolve node), and every texture and buffer fits `limits`
/// (the adapter's). `validate` and `Renderer::new` both call it.
pub fn check_graph(graph: &CompiledGraph, limits: &wgpu::Limits) -> Result<(), RendererError> {
    let fail = |message: String| RendererError::Limits {
        pipeline: graph.name().to_owned(),
        file: graph.file().to_owned(),
        message,
    };
    if graph.resource("hdr").is_none_or(|r| r.writer.is_none()) {
        return Err(fail(
            "no node writes the image (`hdr`): add a Resolve node at the end of the frame, e.g. \
             `Node(name: \"resolve\", pass: Resolve(tonemap: Aces, exposure: 0.0))`"
                .into(),
        ));
    }
    for r in graph.resources() {
        match r.resolved {
            Some(lightprop_frame_graph::PhysicalDesc::Texture {
                dimension, size, ..
            }) => {
                let (limit, what) = match dimension {
                    wgpu::TextureDimension::D3 => (limits.max_texture_dimension_3d, "3D"),
                    _ => (limits.max_texture_dimension_2d, "2D"),
                };
                let biggest = size.width.max(size.height).max(match dimension {
                    wgpu::TextureDimension::D3 => size.depth_or_array_layers,
                    _ => 1,
                });
                if biggest > limit {
                    return Err(fail(format!(
                        "resource `{}` is {}x{}, over the adapter's {what} texture limit of \
                         {limit} texels per side: lower its buffer class's `size` or `scale`, \
                         or the image size",
                        r.name, size.width, size.height
                    )));
                }
            }
            Some(lightprop_frame_graph::PhysicalDesc::Buffer { size, .. })
                if size > limits.max_buffer_size =>
            {
                return Err(fail(format!(
                    "buffer `{}` takes {size} bytes, over the adapter's limit of {}",
                    r.name, limits.max_buffer_size
                )));
            }
            _ => {}
        }
    }
    Ok(())
}

/// The 32-bit float colour formats `gpu` cannot render to (GL llvmpipe, say): the graph gives
/// their render targets the 16-bit fallback and the summary says so.
pub fn unrenderable_formats(gpu: &GpuContext) -> Vec<wgpu::TextureFormat> {
    use wgpu::TextureFormat as F;
    [F::Rgba32Float, F::Rg32Float, F::R32Float]
        .into_iter()
        .filter(|&f| {
            !gpu.adapter
                .get_texture_format_features(f)
                .allowed_usages
                .contains(wgpu::TextureUsages::RENDER_ATTACHMENT)
        })
        .collect()
}

impl Renderer {
    /// Load the scene onto the device, compile the pipeline for the image size and prepare it.
    pub fn new(
        gpu: &GpuContext,
        scene: Scene,
        pipeline: &PipelineFile,
        options: RenderOptions,
    ) -> Result<Renderer, RendererError> {
        let compiled = compile_checked(gpu, &scene, pipeline, &options)?;
        let started = Instant::now();
        let medium = Arc::new(Medium::from_scene(&scene)?);
        let medium_seconds = started.elapsed().as_secs_f64();
        let world = scene.meshes_world()?;
        // One cluster per mesh, in the order of the vertex buffer; the region classifier
        // re-cuts it into its own cluster size (`ClusteredMeshes::rechunk`).
        let meshes = Arc::new(ClusteredMeshes::new(&world, u32::MAX));
        let spot = scene.spot_texture()?;
        let spot_data = spot
            .as_ref()
            .map(|t| (t.width, t.height, t.rgba.as_slice()));
        let scene_gpu = SceneGpu::new(
            &gpu.device,
            &gpu.queue,
            &medium,
            spot_data,
            MeshData {
                vertices: &meshes.vertices,
                materials: &meshes.materials,
            },
            options.volume_bricks,
        )
        .map_err(|source| RendererError::SceneStorage {
            scene: scene.source_name.clone(),
            source,
        })?;
        let mut layouts = ExternalLayouts::new();
        layouts
            .insert("scene", scene_gpu.scene_layout.clone())
            .insert("slice", scene_gpu.slice_layout.clone());
        // What the scene holds, for the shaders to compile out the rest (frame.wgsl).
        let lights = LightSpecialisation::of(&scene.lights);
        let projects_texture = lights.projects_texture;
        layouts
            .constant(
                "VOLUMES",
                medium.volumes.len().min(lightprop_scene::MAX_VOLUMES) as f64,
            )
            .constant(
                "GRADIENT",
                f64::from(u8::from(medium.volumes.iter().any(|v| v.shading.is_some()))),
            )
            .constant("SPOT_TEXTURE", f64::from(u8::from(projects_texture)))
            .constant("BRICKED", f64::from(u8::from(scene_gpu.bricked())));
        if let Some(k) = lights.kind {
            layouts.constant("LIGHT_KIND", f64::from(k));
        }
        layouts.constant(
            "ORTHOGRAPHIC",
            f64::from(u8::from(matches!(
                scene.camera,
                lightprop_scene::Camera::Orthographic { .. }
            ))),
        );
        let graph = compiled.prepare(&gpu.device, &gpu.queue, &layouts)?;
        let graph_key = GraphKey {
            file: pipeline.source.file.clone(),
            text: pipeline.source.text.clone(),
            size: options.size,
        };
        let mut externals = Externals::new();
        externals
            .insert("scene", External::bind_group(scene_gpu.scene_group.clone()))
            .insert("slice", External::bind_group(scene_gpu.slice_group.clone()));
        let sweeps = light_sweeps(&scene.lights);
        let inputs = SceneInputs {
            nonempty: medium.nonempty_bounds(),
            medium: medium.clone(),
            mesh_bounds: meshes.bounds(),
            transparent_bounds: meshes.transparent_bounds(),
            strict: options.strict,
            order: None,
            scene,
        };
        let mut data = FrameData::new();
        data.insert(SceneMeshes(meshes.clone()))
            .insert(scene_gpu.frame_buffers());
        Ok(Renderer {
            graph,
            graph_key,
            prepared: Vec::new(),
            layouts,
            scene_gpu,
            data,
            externals,
            inputs,
            sweeps,
            lights,
            medium,
            meshes,
            options,
            pipeline: pipeline.spec.name.clone(),
            medium_seconds,
        })
    }

    /// Puts what the next frame iterates on the frame data: the light loop's sweeps (all of
    /// them, or only `only`), or, without a light loop, the one sweep's inputs.
    fn put_sweeps(&mut self, only: Option<usize>) -> Result<Arc<LightSweeps>, RendererError> {
        check_light_loop(self.graph.graph(), self.sweeps.len())?;
        let which: Vec<usize> = match only {
            Some(i) => vec![i],
            None => (0..self.sweeps.len()).collect(),
        };
        let sweeps = Arc::new(LightSweeps {
            base: self.inputs.clone(),
            lights: which
                .iter()
                .map(|&i| (self.sweeps[i].0.clone(), i == 0))
                .collect(),
            first: std::sync::Mutex::new(None),
        });
        if self.graph.graph().light_loop().is_some() {
            self.data
                .insert(lightprop_frame_graph::Sweeps(sweeps.clone()));
        } else if !sweeps.lights.is_empty() {
            self.data.insert(sweeps.inputs(0));
        }
        Ok(sweeps)
    }

    /// Render one frame: execute the graph (its light loop renders each light's sweep and sums
    /// them), read the outputs (the slicing and regions reported are the first light's). An image holding
    /// NaN or Inf is refused ([`RendererError::NonFinite`], naming the node that first wrote
    /// one), and a failure on a lost device says so ([`RendererError::DeviceLost`]).
    pub fn render(&mut self, gpu: &GpuContext) -> Result<RenderOutput, RendererError> {
        let out = self.render_frame(gpu);
        match (out, gpu.lost(), gpu.take_uncaptured()) {
            (Err(e), Some(reason), _) => Err(RendererError::DeviceLost {
                adapter: gpu.describe(),
                pipeline: self.pipeline.clone(),
                reason,
                during: e.to_string(),
            }),
            (Ok(_), _, Some(message)) => Err(RendererError::Uncaptured {
                adapter: gpu.describe(),
                pipeline: self.pipeline.clone(),
                message,
            }),
            (out, _, _) => out,
        }
    }

    fn render_frame(&mut self, gpu: &GpuContext) -> Result<RenderOutput, RendererError> {
        let (w, h) = self.options.size;
        if self.sweeps.is_empty() {
            return Err(RendererError::MissingOutput {
                pipeline: self.pipeline.clone(),
                what: "light sweep (the scene has no light)",
                node: "SlicePlanner",
            });
        }
        let sweeps = self.put_sweeps(None)?;
        let report =
            self.graph
                .execute(&gpu.device, &gpu.queue, &mut self.data, &self.externals)?;
        let first = sweeps.first.lock().ok().and_then(|mut f| f.take());
        let (plan, regions) = match first {
            Some(first) => first,
            None => (
                self.data.get::<SlicePlan>().cloned().ok_or_else(|| {
                    RendererError::MissingOutput {
                        pipeline: self.pipeline.clone(),
                        what: "slice plan",
                        node: "SlicePlanner",
                    }
                })?,
                self.data.get::<RegionPlan>().cloned().unwrap_or_default(),
            ),
        };
        let hdr = HdrImage::from_rgba_f32(w, h, &self.read("hdr", gpu)?).map_err(|e| {
            RendererError::Readback {
                resource: "hdr".into(),
                message: e.to_string(),
            }
        })?;
        // Each light's cost: its runs (two in a flip blend) from the light loop's report.
        let lights = if report.sweeps.is_empty() {
            vec![LightCost {
                members: self.sweeps[0].1.clone(),
                description: describe_light(&self.sweeps[0].0),
                frame_ms: report.frame_ms,
                slices: regions.slices.len(),
            }]
        } else {
            self.sweeps
                .iter()
                .enumerate()
                .map(|(i, (light, members))| {
                    let runs = || report.sweeps.iter().filter(move |s| s.sweep == i);
                    LightCost {
                        members: members.clone(),
                        description: describe_light(light),
                        frame_ms: runs().map(|s| s.ms).sum(),
                        slices: runs().find(|s| !s.second).map_or(0, |s| s.slices as usize),
                    }
                })
                .collect()
        };
        if let Some(bad) = hdr
            .data
            .iter()
            .position(|p| !p.iter().all(|c| c.is_finite()))
        {
            let origin = match self.first_non_finite(gpu) {
                Ok(Some((node, resource, sweep))) => format!(
                    "node `{node}` wrote the first non-finite value, into `{resource}` (light \
                     sweep {sweep})"
                ),
                Ok(None) => "every sweep's image is finite: their sum overflowed".to_owned(),
                Err(e) => format!("looking for the node that made them failed: {e}"),
            };
            return Err(RendererError::NonFinite {
                pipeline: self.pipeline.clone(),
                pixels: hdr
                    .data
                    .iter()
                    .filter(|p| !p.iter().all(|c| c.is_finite()))
                    .count(),
                x: bad as u32 % w,
                y: bad as u32 / w,
                origin,
            });
        }
        let scattering = self
            .data
            .get::<lightprop_scatter::ScatterModel>()
            .map(|m| m.description.clone());
        let soft_shadows = self
            .data
            .get::<lightprop_soft_shadow::SoftShadowModel>()
            .map(|m| m.description.clone());
        // Resolve is the only tonemapper: the display image is its output.
        let bytes: Vec<u8> = self
            .read("output", gpu)?
            .iter()
            .map(|v| (v * 255.0).round().clamp(0.0, 255.0) as u8)
            .collect();
        let display =
            image::RgbaImage::from_raw(w, h, bytes).ok_or_else(|| RendererError::Readback {
                resource: "output".into(),
                message: "size mismatch".into(),
            })?;
        Ok(RenderOutput {
            hdr,
            display,
            report,
            plan,
            regions,
            scattering,
            soft_shadows,
            lights,
        })
    }

    /// Which node first writes a non-finite value: the frame run again, sweep by sweep, with
    /// every frame-scope texture kept to the frame's end, each read back in the order its
    /// writer runs. `(node, resource, sweep)`, or `None` when every texture stays finite.
    fn first_non_finite(
        &mut self,
        gpu: &GpuContext,
    ) -> Result<Option<(String, String, usize)>, RendererError> {
        let compiled = self.graph.graph();
        // The order nodes run in, the slice loop's nodes at the loop's place.
        let mut rank: Vec<&str> = Vec::new();
        let per_slice = compiled.per_slice_order();
        for name in compiled.frame_order() {
            if compiled.slice_loop().is_some_and(|l| l.name == name) {
                rank.extend(per_slice.iter().copied());
            } else {
                rank.push(name);
            }
        }
        let mut written: Vec<(usize, String, String)> = compiled
            .resources()
            .iter()
            .filter(|r| {
                r.scope == lightprop_frame_graph::ResourceScope::Frame
                    && matches!(
                        r.resolved,
                        Some(lightprop_frame_graph::PhysicalDesc::Texture { .. })
                    )
            })
            .filter_map(|r| {
                let node = &compiled.nodes()[r.writer?].name;
                let at = rank.iter().position(|n| n == node)?;
                Some((at, node.clone(), r.name.clone()))
            })
            .collect();
        written.sort();
        let keep: Vec<String> = written.iter().map(|w| w.2.clone()).collect();
        let options = RenderOptions {
            keep_alive: keep,
            ..self.options.clone()
        };
        let pipeline = PipelineFile::parse(&self.graph_key.file, &self.graph_key.text)?;
        let probe = compile_checked(gpu, &self.inputs.scene, &pipeline, &options)?.prepare(
            &gpu.device,
            &gpu.queue,
            &self.layouts,
        )?;
        let normal = std::mem::replace(&mut self.graph, probe);
        let found = (|| {
            for sweep in 0..self.sweeps.len() {
                self.put_sweeps(Some(sweep))?;
                self.graph
                    .execute(&gpu.device, &gpu.queue, &mut self.data, &self.externals)?;
                for (_, node, resource) in &written {
                    // Formats readback cannot convert (depth) are passed over.
                    let Ok(values) = self.read(resource, gpu) else {
                        continue;
                    };
                    if values.iter().any(|v| !v.is_finite()) {
                        return Ok(Some((node.clone(), resource.clone(), sweep)));
                    }
                }
            }
            Ok(None)
        })();
        self.graph = normal;
        found
    }

    /// Read a graph resource's final value back as RGBA f32 (tests inspect the light buffer).
    pub fn read(&self, resource: &str, gpu: &GpuContext) -> Result<Vec<f32>, RendererError> {
        let tex = self
            .graph
            .texture(resource)
            .ok_or_else(|| RendererError::Readback {
                resource: resource.into(),
                message: "the compiled graph has no such texture (pruned or never declared)".into(),
            })?;
        lightprop_gpu::read_texture_f32(&gpu.device, &gpu.queue, tex).map_err(|e| {
            RendererError::Readback {
                resource: resource.into(),
                message: e.to_string(),
            }
        })
    }

    /// Replaces the scene's lights for the next frames, the medium, meshes and graph staying
    /// as they are (a light moving through an animation; `lightprop stability` sweeps one).
    /// A spot light's projected texture stays the one uploaded by [`Renderer::new`].
    ///
    /// The shaders were specialised for the lights the renderer was built with (one kind for
    /// all, a projected texture or none: `LIGHT_KIND` and `SPOT_TEXTURE` in frame.wgsl), so
    /// lights that need other code are refused with [`RendererError::LightsChanged`].
    pub fn set_lights(&mut self, lights: Vec<lightprop_scene::Light>) -> Result<(), RendererError> {
        let now = LightSpecialisation::of(&lights);
        if !self.lights.admits(&now) {
            return Err(RendererError::LightsChanged {
                was: self.lights.describe(),
                now: now.describe(),
            });
        }
        self.sweeps = light_sweeps(&lights);
        self.inputs.scene.lights = lights;
        Ok(())
    }

    /// Replaces the scene's camera for the next frames, the medium, meshes and graph staying
    /// as they are (a camera moving through an animation, or a notebook orbiting a volume):
    /// the slicing is planned anew every frame, so nothing else changes.
    ///
    /// The shaders were specialised on the projection at construction (`ORTHOGRAPHIC` in
    /// frame.wgsl), so a camera of the other kind is refused with
    /// [`RendererError::CameraChanged`], and one that does not validate (a zero field of
    /// view, the eye on the target) with the scene's located error.
    pub fn set_camera(&mut self, camera: lightprop_scene::Camera) -> Result<(), RendererError> {
        use lightprop_scene::Camera;
        let kind = |c: &Camera| match c {
            Camera::Perspective { .. } => "perspective",
            Camera::Orthographic { .. } => "orthographic",
        };
        let (was, now) = (kind(&self.inputs.scene.camera), kind(&camera));
        if was != now {
            return Err(RendererError::CameraChanged {
                was: if was == "orthographic" {
                    "n orthographic"
                } else {
                    " perspective"
                },
                now,
            });
        }
        let mut scene = self.inputs.scene.clone();
        scene.camera = camera;
        scene.validate()?;
        self.inputs.scene = scene;
        Ok(())
    }

    /// Renders the next frames with `pipeline`, the scene, medium and meshes staying on the
    /// device: the graph is compiled and prepared anew (or taken from the few kept from
    /// earlier switches, so switching back compiles nothing). A pipeline the scene cannot
    /// use (meshes without a PolygonPrepass, a texture over the limits) is refused and the
    /// renderer keeps its pipeline.
    pub fn set_pipeline(
        &mut self,
        gpu: &GpuContext,
        pipeline: &PipelineFile,
    ) -> Result<(), RendererError> {
        self.switch_graph(gpu, pipeline, self.options.size)
    }

    /// Renders the next frames at `size` pixels with the current pipeline (a resized
    /// window, a screenshot at another size). The graph is recompiled for the size.
    pub fn set_size(&mut self, gpu: &GpuContext, size: (u32, u32)) -> Result<(), RendererError> {
        if size == self.options.size {
            return Ok(());
        }
        let pipeline = PipelineFile::parse(&self.graph_key.file, &self.graph_key.text)?;
        self.switch_graph(gpu, &pipeline, size)
    }

    /// Renders the next frames with `pipeline` at `size` pixels: [`Renderer::set_pipeline`]
    /// and [`Renderer::set_size`] in one switch (one compile at most, and none for a pipeline
    /// and size among the last few used).
    pub fn set_pipeline_at(
        &mut self,
        gpu: &GpuContext,
        pipeline: &PipelineFile,
        size: (u32, u32),
    ) -> Result<(), RendererError> {
        self.switch_graph(gpu, pipeline, size)
    }

    fn switch_graph(
        &mut self,
        gpu: &GpuContext,
        pipeline: &PipelineFile,
        size: (u32, u32),
    ) -> Result<(), RendererError> {
        let is = |k: &GraphKey| {
            k.size == size && k.file == pipeline.source.file && k.text == pipeline.source.text
        };
        // The frame's own pipeline and size, every frame of a view at rest: nothing to copy.
        if is(&self.graph_key) {
            return Ok(());
        }
        let key = GraphKey {
            file: pipeline.source.file.clone(),
            text: pipeline.source.text.clone(),
            size,
        };
        let graph = match self.prepared.iter().position(|(k, _)| is(k)) {
            Some(i) => self.prepared.remove(i).1,
            None => {
                let options = RenderOptions {
                    size,
                    ..self.options.clone()
                };
                let compiled = compile_checked(gpu, &self.inputs.scene, pipeline, &options)?;
                compiled.prepare(&gpu.device, &gpu.queue, &self.layouts)?
            }
        };
        let old = std::mem::replace(&mut self.graph, graph);
        let old_key = std::mem::replace(&mut self.graph_key, key);
        self.prepared.push((old_key, old));
        if self.prepared.len() > KEEP_PREPARED {
            self.prepared.remove(0);
        }
        self.options.size = size;
        self.pipeline = pipeline.spec.name.clone();
        // What the old graph's nodes left (a scattering model, a flip weight) is not this
        // graph's: start the frame data afresh, as a new renderer would.
        let mut data = FrameData::new();
        data.insert(SceneMeshes(self.meshes.clone()))
            .insert(self.scene_gpu.frame_buffers());
        self.data = data;
        Ok(())
    }

    /// Replaces volume `volume`'s transfer function for the next frames (as a scene file
    /// writes it: a file volume's normalization window is folded in as at load). The grids,
    /// meshes and graph stay on the device; only the medium's uniforms and the transfer
    /// table are rewritten. A function that does not validate gets the scene's located
    /// error and changes nothing.
    pub fn set_transfer(
        &mut self,
        gpu: &GpuContext,
        volume: usize,
        transfer: lightprop_scene::TransferFunction,
    ) -> Result<(), RendererError> {
        let mut scene = self.inputs.scene.clone();
        let Some(spec) = scene.volumes.get_mut(volume) else {
            return Err(RendererError::Scene(SceneError::invalid(
                &scene.source_name,
                format!("volumes[{volume}]"),
                format!(
                    "the scene has {} volume(s); give an index below that",
                    scene.volumes.len()
                ),
            )));
        };
        spec.transfer = transfer.clone();
        scene.validate()?;
        let mut medium = (*self.medium).clone();
        medium.volumes[volume] = medium.volumes[volume].with_transfer(&transfer);
        let medium = Arc::new(medium);
        self.scene_gpu.write_transfer(&gpu.queue, &medium);
        self.inputs.nonempty = medium.nonempty_bounds();
        self.inputs.medium = medium.clone();
        self.inputs.scene = scene;
        self.medium = medium;
        Ok(())
    }

    /// The name of the pipeline the next frame runs (its `name:`).
    pub fn pipeline_name(&self) -> &str {
        &self.pipeline
    }

    /// The pipeline the next frame runs: its file name and text.
    pub fn pipeline_source(&self) -> (&str, &str) {
        (&self.graph_key.file, &self.graph_key.text)
    }

    /// The image size of the next frame.
    pub fn size(&self) -> (u32, u32) {
        self.options.size
    }

    /// The scene as the next frame renders it (its camera and lights as last set).
    pub fn scene(&self) -> &Scene {
        &self.inputs.scene
    }

    /// The light-buffer size in texels.
    pub fn light_size(&self) -> (u32, u32) {
        self.graph
            .graph()
            .buffer_size(lightprop_slicing::LIGHT_BUFFER)
    }

    /// The eye passes' size in texels: the image's, times the eye class's supersampling.
    pub fn eye_size(&self) -> (u32, u32) {
        self.graph
            .graph()
            .buffer_size(lightprop_slicing::EYE_BUFFER)
    }

    /// The prepared graph (for its compiled form and timings).
    pub fn graph(&self) -> &PreparedGraph {
        &self.graph
    }

    /// The scene's meshes as uploaded (triangles in cluster order, one cluster per mesh).
    pub fn meshes(&self) -> &ClusteredMeshes {
        &self.meshes
    }

    /// The scene's evaluated medium.
    pub fn medium(&self) -> &Medium {
        &self.medium
    }

    /// How each volume was stored on the GPU.
    pub fn uploads(&self) -> &[lightprop_kit::gpu::VolumeUpload] {
        &self.scene_gpu.uploads
    }
}
