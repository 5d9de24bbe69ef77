use crate::passes::PipelineFile;
use lightprop_frame_graph::{
    External, ExternalLayouts, Externals, FrameInputs, FrameReport, GraphConfig, GraphError,
    PreparedGraph, SpacingSpec, compile_keeping,
};
use lightprop_gpu::GpuContext;
use lightprop_metrics::HdrImage;
use lightprop_scene::{Aabb, Medium, Scene, SceneError};
use lightprop_slicing::gpu::{FrameData, FrameUniforms, SceneGpu};
use lightprop_slicing::{PlanInputs, SlicePlan, SlicePlanError, SliceSpacing};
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
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            size: (512, 512),
            strict: false,
            keep_alive: Vec::new(),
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
    #[error(transparent)]
    Slicing(#[from] SlicePlanError),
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
    #[error(
        "{scene}: volume {index} is {dims:?} voxels, over the adapter's 3D texture limit of {limit}; downsample it"
    )]
    VolumeTooLarge {
        scene: String,
        index: usize,
        dims: (u32, u32, u32),
        limit: u32,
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
}

/// A scene and a compiled pipeline, prepared on a device: call [`Renderer::render`] per frame.
pub struct Renderer {
    scene: Scene,
    medium: Medium,
    /// The medium's non-empty extent (from its brick grid), found once: the medium does not
    /// change while the renderer lives.
    nonempty: Option<Aabb>,
    graph: PreparedGraph,
    scene_gpu: SceneGpu,
    options: RenderOptions,
    spacing: SpacingSpec,
    light_size: (u32, u32),
    /// Seconds spent generating or loading the medium.
    pub medium_seconds: f64,
}

impl std::fmt::Debug for Renderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Renderer")
            .field("scene", &self.scene.source_name)
            .finish()
    }
}

fn spacing(s: &SpacingSpec) -> SliceSpacing {
    match *s {
        SpacingSpec::VoxelSpacing(f) => SliceSpacing::VoxelSpacing(f),
        SpacingSpec::Count(n) => SliceSpacing::Count(n),
        SpacingSpec::Spacing(d) => SliceSpacing::Spacing(d),
    }
}

impl Renderer {
    /// Load the scene's medium, compile the pipeline for the image size and prepare it.
    pub fn new(
        gpu: &GpuContext,
        scene: Scene,
        pipeline: &PipelineFile,
        options: RenderOptions,
    ) -> Result<Renderer, RendererError> {
        if !scene.meshes.is_empty() {
            return Err(RendererError::Unsupported {
                scene: scene.source_name.clone(),
                pipeline: pipeline.spec.name.clone(),
                what: format!("{} mesh(es)", scene.meshes.len()),
            });
        }
        if scene.lights.len() > 1 {
            return Err(RendererError::Unsupported {
                scene: scene.source_name.clone(),
                pipeline: pipeline.spec.name.clone(),
                what: format!(
                    "{} lights (the slicer renders lights[0] only)",
                    scene.lights.len()
                ),
            });
        }
        let started = Instant::now();
        let medium = Medium::from_scene(&scene)?;
        let medium_seconds = started.elapsed().as_secs_f64();
        let limit = gpu.device.limits().max_texture_dimension_3d;
        for (index, v) in medium.volumes.iter().enumerate() {
            let d = v.grid.dims;
            if d.max_element() > limit {
                return Err(RendererError::VolumeTooLarge {
                    scene: scene.source_name.clone(),
                    index,
                    dims: (d.x, d.y, d.z),
                    limit,
                });
            }
        }
        let config = GraphConfig {
            image_size: options.size,
            light_size: options.size,
        };
        let keep: Vec<&str> = options.keep_alive.iter().map(String::as_str).collect();
        let compiled = compile_keeping(&pipeline.spec, &pipeline.source, &config, &[], &keep)?;
        let light_size = compiled
            .resource("light_buffer")
            .and_then(|r| r.resolved)
            .and_then(|d| match d {
                lightprop_frame_graph::PhysicalDesc::Texture { size, .. } => {
                    Some((size.width, size.height))
                }
                _ => None,
            })
            .unwrap_or(options.size);
        let spacing = compiled.slice_loop().map(|l| l.spacing).unwrap_or_default();
        let spot = scene.spot_texture()?;
        let spot_data = spot
            .as_ref()
            .map(|t| (t.width, t.height, t.rgba.as_slice()));
        let scene_gpu = SceneGpu::new(&gpu.device, &gpu.queue, &medium, spot_data);
        let mut layouts = ExternalLayouts::new();
        layouts
            .insert("scene", scene_gpu.scene_layout.clone())
            .insert("slice", scene_gpu.slice_layout.clone());
        let graph = compiled.prepare(&gpu.device, &gpu.queue, &layouts)?;
        Ok(Renderer {
            scene,
            nonempty: medium.nonempty_bounds(),
            medium,
            graph,
            scene_gpu,
            options,
            spacing,
            light_size,
            medium_seconds,
        })
    }

    /// The box slices cover: the medium's non-empty extent, or its whole box when it is
    /// empty (then no slice runs).
    fn extent(&self) -> Aabb {
        self.nonempty
            .or_else(|| self.medium.bounds())
            .unwrap_or(Aabb {
                min: glam::Vec3::splat(-0.5),
                max: glam::Vec3::splat(0.5),
            })
    }

    /// Plan the slices for the current scene.
    pub fn plan(&self) -> Result<SlicePlan, RendererError> {
        let extent = self.extent();
        let voxel = self.medium.min_voxel_size().unwrap_or(extent.size() / 64.0);
        let plan = SlicePlan::new(&PlanInputs {
            camera: &self.scene.camera,
            aspect: self.options.size.0 as f32 / self.options.size.1 as f32,
            light: self.scene.key_light(),
            extent,
            voxel,
            spacing: spacing(&self.spacing),
        })?;
        if self.options.strict {
            plan.strict()?;
        }
        Ok(plan)
    }

    /// Render one frame.
    pub fn render(&mut self, gpu: &GpuContext) -> Result<RenderOutput, RendererError> {
        let plan = self.plan()?;
        let frame = FrameUniforms::new(&self.scene, &plan, self.options.size, self.light_size);
        self.scene_gpu
            .write_frame(&gpu.device, &gpu.queue, &frame, &plan);
        let mut externals = Externals::new();
        externals
            .insert(
                "scene",
                External::bind_group(self.scene_gpu.scene_group.clone()),
            )
            .insert(
                "slice",
                External::bind_group(self.scene_gpu.slice_group.clone()),
            );
        let eye_rects = plan.eye_rects(&self.scene.camera, &self.extent(), self.options.size);
        let data = FrameData {
            plan: plan.clone(),
            slice_stride: self.scene_gpu.slice_stride,
            eye_rects,
        };
        let slice_count = if self.nonempty.is_some() {
            plan.count
        } else {
            0
        };
        let report = self.graph.execute(
            &gpu.device,
            &gpu.queue,
            &FrameInputs {
                slice_count,
                data: &data,
                externals: &externals,
            },
        )?;
        let (w, h) = self.options.size;
        let hdr = HdrImage::from_rgba_f32(w, h, &self.read("hdr", gpu)?).map_err(|e| {
            RendererError::Readback {
                resource: "hdr".into(),
                message: e.to_string(),
            }
        })?;
        let display_f = self.read("output", gpu)?;
        let bytes: Vec<u8> = display_f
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
        })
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

    /// The light-buffer size in texels.
    pub fn light_size(&self) -> (u32, u32) {
        self.light_size
    }

    /// The prepared graph (for its compiled form and timings).
    pub fn graph(&self) -> &PreparedGraph {
        &self.graph
    }

    /// The scene's evaluated medium.
    pub fn medium(&self) -> &Medium {
        &self.medium
    }

    /// How each volume was stored on the GPU.
    pub fn uploads(&self) -> &[lightprop_slicing::gpu::VolumeUpload] {
        &self.scene_gpu.uploads
    }
}
