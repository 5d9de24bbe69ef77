use crate::passes::PipelineFile;
use lightprop_frame_graph::{
    External, ExternalLayouts, Externals, FrameInputs, FrameReport, GraphConfig, GraphError,
    PreparedGraph, SpacingSpec, compile_keeping,
};
use lightprop_gpu::GpuContext;
use lightprop_metrics::HdrImage;
use lightprop_prepass::PolygonPrepassParams;
use lightprop_regions::{ClusteredMeshes, RegionInputs, RegionPlan, classify_frame};
use lightprop_scene::{Aabb, Medium, Scene, SceneError};
use lightprop_slicing::gpu::{FrameData, FrameUniforms, MeshData, SceneGpu, SliceUniforms};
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
    /// Which slices ran and where each polygon cluster lies (regions 1, 2, 3).
    pub regions: RegionPlan,
}

/// A scene and a compiled pipeline, prepared on a device: call [`Renderer::render`] per frame.
pub struct Renderer {
    scene: Scene,
    medium: Medium,
    /// The medium's non-empty extent (from its brick grid), found once: the medium does not
    /// change while the renderer lives.
    nonempty: Option<Aabb>,
    /// World boxes of the medium's occupied bricks, for slice skipping.
    occupied: Vec<Aabb>,
    /// The scene's meshes, clustered for the region classifier (empty without meshes).
    meshes: ClusteredMeshes,
    /// The prepass's parameters, or the defaults for pipelines without one.
    prepass: PolygonPrepassParams,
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
        let prepass = pipeline.prepass().cloned();
        if !scene.meshes.is_empty() && prepass.is_none() {
            return Err(RendererError::Unsupported {
                scene: scene.source_name.clone(),
                pipeline: pipeline.spec.name.clone(),
                what: format!(
                    "{} mesh(es) and the pipeline has no PolygonPrepass node (mixed_hard.ron has one)",
                    scene.meshes.len()
                ),
            });
        }
        let prepass = prepass.unwrap_or_default();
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
        let meshes = ClusteredMeshes::new(&scene.meshes_world()?, prepass.cluster_triangles);
        if meshes.has_transparent() && pipeline.light_occluders() {
            let format = compiled.settings().light_format;
            let blends = format
                .guaranteed_format_features(gpu.device.features())
                .flags
                .contains(wgpu::TextureFormatFeatureFlags::BLENDABLE);
            if !blends {
                return Err(RendererError::Unsupported {
                    scene: scene.source_name.clone(),
                    pipeline: pipeline.spec.name.clone(),
                    what: format!(
                        "semi-transparent meshes, which the light pass blends into a {format:?} light buffer; this adapter cannot blend that format: set `light_buffer: (format: Rgba16Float)`"
                    ),
                });
            }
        }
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
        );
        let mut layouts = ExternalLayouts::new();
        layouts
            .insert("scene", scene_gpu.scene_layout.clone())
            .insert("slice", scene_gpu.slice_layout.clone());
        let graph = compiled.prepare(&gpu.device, &gpu.queue, &layouts)?;
        Ok(Renderer {
            scene,
            nonempty: medium.nonempty_bounds(),
            occupied: lightprop_regions::occupied_boxes(&medium),
            meshes,
            prepass,
            medium,
            graph,
            scene_gpu,
            options,
            spacing,
            light_size,
            medium_seconds,
        })
    }

    /// The box slices cover: the medium's non-empty extent and the semi-transparent meshes
    /// (they are drawn slice by slice; without region classification, every mesh). Without either, the meshes' box (no slice runs; it
    /// only orients the light plane), else the medium's whole box or a unit box.
    fn extent(&self) -> Aabb {
        let polygons = if self.prepass.regions {
            self.meshes.transparent_bounds()
        } else {
            self.meshes.bounds()
        };
        let sliced = match (self.nonempty, polygons) {
            (Some(a), Some(b)) => Some(a.union(&b)),
            (a, b) => a.or(b),
        };
        sliced
            .or_else(|| self.meshes.bounds())
            .or_else(|| self.medium.bounds())
            .unwrap_or(Aabb {
                min: glam::Vec3::splat(-0.5),
                max: glam::Vec3::splat(0.5),
            })
    }

    /// The box everything visible lies in: sliced extent and every mesh.
    fn scene_bounds(&self) -> Aabb {
        let e = self.extent();
        self.meshes.bounds().map_or(e, |m| m.union(&e))
    }

    /// Eye near and far planes of the polygon prepass, around every mesh.
    fn eye_depth_range(&self) -> (f32, f32) {
        let cam = &self.scene.camera;
        let (_, _, fwd) = cam.basis();
        let eye = cam.eye();
        let (lo, hi) = self
            .scene_bounds()
            .corners()
            .iter()
            .map(|c| (*c - eye).dot(fwd))
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), z| {
                (a.min(z), b.max(z))
            });
        let far = (hi * 1.01).max(1e-3);
        let near = match cam {
            lightprop_scene::Camera::Orthographic { .. } => lo.min(0.0) - 0.01 * far,
            lightprop_scene::Camera::Perspective { .. } => (lo * 0.99).max(far * 1e-5),
        };
        (near, far)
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
        let regions = classify_frame(&RegionInputs {
            plan: &plan,
            camera: &self.scene.camera,
            image: self.options.size,
            occupied: &self.occupied,
            volume_extent: self.nonempty,
            meshes: &self.meshes,
            skip_empty: self.prepass.skip_empty_slices && self.prepass.regions,
        });
        let mut frame = FrameUniforms::new(&self.scene, &plan, self.options.size, self.light_size);
        let depth = lightprop_regions::light_depth_frame(&plan, &self.scene_bounds());
        let side = self.prepass.light_depth_size;
        frame.depth_rect = depth.rect_uniform();
        frame.depth_size = [
            side as f32,
            side as f32,
            1.0 / side as f32,
            1.0 / side as f32,
        ];
        let shadows = self.prepass.shadows && self.meshes.opaque_vertices > 0;
        frame.depth_params = [
            depth.texel_size((side, side)),
            self.prepass.depth_bias,
            self.prepass.normal_offset,
            if shadows { 1.0 } else { 0.0 },
        ];
        let (near, far) = self.eye_depth_range();
        let (lo, hi) = regions.surface_range().unwrap_or((f32::MAX, f32::MAX));
        frame.surface_range = [lo, hi, near, far];
        frame.depth_range = [depth.z_lo, depth.z_hi, 0.0, 0.0];
        let records: Vec<SliceUniforms> = regions
            .slices
            .iter()
            .map(|s| SliceUniforms {
                z: s.z,
                index: s.k,
                lo: s.lo,
                hi: s.hi,
            })
            .collect();
        self.scene_gpu
            .write_frame_slices(&gpu.device, &gpu.queue, &frame, &records);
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
        let data = FrameData {
            plan: plan.clone(),
            slice_stride: self.scene_gpu.slice_stride,
            eye_rects: regions.slices.iter().map(|s| s.eye_rect).collect(),
            opaque_vertices: self.meshes.opaque_vertices,
            transparent: regions
                .slices
                .iter()
                .map(|s| s.transparent.clone())
                .collect(),
        };
        let slice_count = records.len() as u32;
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
            regions,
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

    /// The scene's meshes as clustered for the region classifier.
    pub fn meshes(&self) -> &ClusteredMeshes {
        &self.meshes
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
