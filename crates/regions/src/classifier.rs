//! The `RegionClassifier` node: clusters the meshes once, then each frame decides which
//! slices run, their intervals, eye rectangles and semi-transparent draws, and where every
//! cluster lies (regions 1, 2, 3).

use lightprop_frame_graph::{
    BuildContext, Datum, ParamError, Pass, PassError, PassScope, PassType, PrepareContext,
    PreparedPass, RecordContext, SliceCount, Slot, UpdateContext,
};
use lightprop_kit::gpu::{GpuFrame, SliceDraws, SliceUniforms};
use lightprop_scene::Aabb;
use lightprop_slicing::{SceneInputs, SlicePlan};
use serde::Deserialize;
use std::sync::Arc;

use crate::{ClusteredMeshes, RegionInputs, RegionPlan, classify_frame, occupied_boxes};

impl Datum for RegionPlan {
    const PRODUCER: &'static str = "a RegionClassifier node";
}

/// The scene's meshes as the renderer uploaded them (its vertex buffer's order), an input the
/// classifier re-cuts into clusters of its own size ([`ClusteredMeshes::rechunk`]).
#[derive(Clone, Debug)]
pub struct SceneMeshes(pub Arc<ClusteredMeshes>);

impl Datum for SceneMeshes {
    const PRODUCER: &'static str = "the renderer (the uploaded meshes)";
}

/// Parameters of `RegionClassifier`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegionClassifierParams {
    /// Triangles per cluster (the unit of region classification and of semi-transparent
    /// draws); default 256.
    #[serde(default = "default_cluster")]
    pub cluster_triangles: u32,
    /// Skip slices whose slab holds no medium and no semi-transparent polygon (exact: such
    /// a slab changes nothing); default true. Never skipped when the planner slices every
    /// mesh (`SlicePlanner(meshes: All)`).
    #[serde(default = "yes")]
    pub skip_empty_slices: bool,
}

fn default_cluster() -> u32 {
    256
}

fn yes() -> bool {
    true
}

impl Default for RegionClassifierParams {
    fn default() -> Self {
        RegionClassifierParams {
            cluster_triangles: default_cluster(),
            skip_empty_slices: true,
        }
    }
}

/// The clusters and occupied bricks, built on the first frame (the scene does not change
/// while a graph runs it).
struct Static {
    meshes: ClusteredMeshes,
    occupied: Vec<Aabb>,
    /// `occupied` as `SliceDraws::occupied` has it.
    occupied_gpu: std::sync::Arc<Vec<[f32; 8]>>,
    /// The medium the boxes were made from: a new one (a transfer-function edit, which can
    /// fill or empty bricks) makes them again.
    medium: std::sync::Arc<lightprop_scene::Medium>,
    /// Nine in ten bricks or more are occupied: skipping empty space would drop too little to
    /// pay for drawing the boxes and testing every slab fragment (with every brick occupied
    /// it drops nothing: the slab polygons already keep to the non-empty bounds).
    mostly_full: bool,
}

/// Classifies polygons and slices each frame.
pub struct RegionClassifier {
    params: RegionClassifierParams,
    built: Option<Static>,
}

impl PassType for RegionClassifier {
    const NAME: &'static str = "RegionClassifier";
    const SCOPE: PassScope = PassScope::Frame;
    const SUMMARY: &'static str = "decides which slices run and where each polygon cluster lies \
                                   (regions 1, 2, 3); writes the slice records";
    type Params = RegionClassifierParams;

    fn new(params: RegionClassifierParams, _: &BuildContext<'_>) -> Result<Self, ParamError> {
        if !(1..=65536).contains(&params.cluster_triangles) {
            return Err(ParamError::new(
                "cluster_triangles",
                format!("{} must be between 1 and 65536", params.cluster_triangles),
            ));
        }
        Ok(RegionClassifier {
            params,
            built: None,
        })
    }
}

impl Pass for RegionClassifier {
    fn slots(&self) -> Vec<Slot> {
        vec![
            Slot::input::<SceneInputs>("scene_inputs"),
            Slot::input::<SceneMeshes>("scene_meshes"),
            Slot::input::<GpuFrame>("gpu_frame"),
            Slot::consume::<SlicePlan>("slice_plan"),
            Slot::produce::<SliceCount>("slice_count"),
            Slot::produce::<SliceDraws>("slice_draws"),
            Slot::produce::<RegionPlan>("region_plan").sink(),
        ]
    }

    fn prepare(&self, _: &PrepareContext<'_>) -> Result<Box<dyn PreparedPass>, PassError> {
        Ok(Box::new(RegionClassifier {
            params: self.params.clone(),
            built: None,
        }))
    }
}

impl PreparedPass for RegionClassifier {
    fn update(&mut self, ctx: &mut UpdateContext<'_>) -> Result<(), PassError> {
        // Eye rectangles are in the eye passes' pixels (supersampled where the eye class is).
        let image = ctx.buffer_size(lightprop_slicing::EYE_BUFFER);
        let inputs = ctx.get::<SceneInputs>()?;
        let plan = ctx.get::<SlicePlan>()?;
        let uploaded = ctx.get::<SceneMeshes>()?;
        let params = &self.params;
        if self
            .built
            .as_ref()
            .is_some_and(|b| !std::sync::Arc::ptr_eq(&b.medium, &inputs.medium))
        {
            self.built = None;
        }
        let built = self.built.get_or_insert_with(|| {
            let occupied = occupied_boxes(&inputs.medium);
            let occupied_gpu = occupied
                .iter()
                .map(|b| {
                    [
                        b.min.x, b.min.y, b.min.z, 0.0, b.max.x, b.max.y, b.max.z, 0.0,
                    ]
                })
                .collect();
            let bricks: u64 = inputs
                .medium
                .volumes
                .iter()
                .map(|v| v.bricks.bricks.as_u64vec3().element_product())
                .sum();
            let mostly_full = occupied.len() as u64 * 10 >= bricks * 9;
            Static {
                meshes: uploaded.0.rechunk(params.cluster_triangles),
                occupied,
                occupied_gpu: std::sync::Arc::new(occupied_gpu),
                mostly_full,
                medium: inputs.medium.clone(),
            }
        });
        let camera = &inputs.scene.camera;
        let (eye, forward) = (camera.eye(), camera.basis().2);
        let (q_lo, q_hi) = (
            plan.z0 - 0.99 * plan.spacing,
            plan.z0 + (plan.count as f32 - 0.01) * plan.spacing,
        );
        let skippable = !built.mostly_full
            && built.occupied.iter().all(|b| {
                b.corners().iter().all(|&c| {
                    let q = c.dot(plan.axis);
                    (c - eye).dot(forward) > 1e-4 && (q_lo..=q_hi).contains(&q)
                })
            });
        let regions = classify_frame(&RegionInputs {
            plan,
            camera: &inputs.scene.camera,
            image,
            occupied: &built.occupied,
            volume_extent: inputs.nonempty,
            meshes: &built.meshes,
            skip_empty: params.skip_empty_slices && !plan.all_meshes,
        });
        // The light pass meets medium only inside its non-empty bounds: padded by 1% so that
        // the polygon's rasterization never drops a texel whose ray the shader finds inside.
        let medium_box = inputs.nonempty.map(|b| {
            let pad = b.size() * 0.01 + glam::Vec3::splat(1e-6);
            lightprop_scene::Aabb {
                min: b.min - pad,
                max: b.max + pad,
            }
        });
        let records: Vec<SliceUniforms> = regions
            .slices
            .iter()
            .enumerate()
            .map(|(i, s)| {
                SliceUniforms {
                    z: s.z,
                    index: s.k,
                    lo: s.lo,
                    hi: s.hi,
                    next: regions
                        .slices
                        .get(i + 1)
                        .map_or(s.z + plan.spacing, |n| n.z),
                    corners: 0,
                    _pad: [0.0; 2],
                    polygon: [[0.0; 4]; 6],
                }
                .with_polygon(
                    &medium_box.map_or(Vec::new(), |b| plan.slice_polygon(s.k, &b)),
                    plan.axis,
                )
            })
            .collect();
        ctx.get::<GpuFrame>()?.write_slices(ctx.queue(), &records);
        let draws = SliceDraws {
            eye_rects: regions.slices.iter().map(|s| s.eye_rect).collect(),
            opaque_vertices: built.meshes.opaque_vertices,
            transparent: regions
                .slices
                .iter()
                .map(|s| s.transparent.clone())
                .collect(),
            surface_range: regions.surface_range(),
            occupied: built.occupied_gpu.clone(),
            skippable,
        };
        ctx.put(SliceCount(records.len() as u32))?;
        ctx.put(draws)?;
        ctx.put(regions)
    }

    fn record(&self, _: &mut RecordContext<'_>) -> Result<(), PassError> {
        Ok(())
    }
}
