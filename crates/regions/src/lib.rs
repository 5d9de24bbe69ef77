//! The region classifier of mixed polygon and volume scenes (paper section 4.1).
//!
//! Meshes are cut into spatially coherent triangle [`Cluster`]s once ([`ClusteredMeshes`]).
//! Each frame, [`classify_frame`] projects the medium's occupied bricks and every cluster onto
//! the slice axis and decides:
//! - which slices run: those holding medium or a semi-transparent polygon (the others are
//!   empty air and are skipped);
//! - per running slice, the interval `(lo, hi]` of s.x whose opaque polygon fragments it
//!   composites (its slab, widened back over skipped slices), its eye rectangle, and the
//!   semi-transparent clusters it draws;
//! - per cluster, its [`Region`]: 1 before the slices, 2 overlapping them, 3 after them.
//!
//! The GPU passes apply the same boundaries per pixel (a fragment with s.x at or before the
//! first `lo` is region 1, after the last `hi` region 3), so a cluster that straddles a
//! boundary splits exactly where it crosses it. The classification here decides which work
//! exists at all: which slices run, which clusters each slice draws, and where it draws.
//!
//! The [`RegionClassifier`] node runs it each frame on the CPU and hands the result to the
//! passes as frame data ([`RegionPlan`], `SliceDraws`, `SliceCount`) and slice records.

mod classifier;
mod clusters;
mod depth;
mod plan;

pub use classifier::{RegionClassifier, RegionClassifierParams, SceneMeshes};
pub use clusters::{Cluster, ClusteredMeshes, bounds_of, is_degenerate};
pub use depth::{LightDepthFrame, light_depth_frame};
pub use plan::{
    ActiveSlice, Region, RegionCounts, RegionInputs, RegionPlan, classify, classify_frame,
    occupied_boxes, s_range,
};

#[cfg(test)]
mod tests;

/// Adds this crate's passes to `registry`.
pub fn register(registry: &mut lightprop_frame_graph::PassRegistry) {
    registry.add::<RegionClassifier>();
}
