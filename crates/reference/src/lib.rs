//! lightprop's ground truth: a CPU Monte Carlo path tracer of the optical model the GPU
//! renderer implements (see `docs/ARCHITECTURE.md` and the design notes).
//!
//! - Medium: delta tracking for free paths and ratio tracking for shadow rays, with
//!   majorants from a coarse max grid ([`MajorantGrid`]) walked cell by cell.
//! - Surfaces: a binned-SAH [`Bvh`] over all triangles; Lambertian, two-sided; opacity < 1
//!   passes 1 - opacity of the light.
//! - Lights: next-event estimation for every light at every vertex; area lights are
//!   sampled over their area, spot lights carry their projected texture. Emitters are not
//!   visible to rays and do not occlude.
//! - [`Mode::Single`]: one scattering event, ambient added per vertex (as on the GPU);
//!   [`Mode::Multiple`]: full transport, ambient is occluded environment light; with
//!   [`RenderSettings::surface_bounces`] `Some(0)`, medium multiple scattering with surfaces
//!   lit by direct light only (no light reflected off a surface goes on).
//! - [`render`] is progressive (spp, time or error budget) and deterministic: each path's
//!   random numbers depend only on (seed, pixel, sample index), not on threads.
//! - [`ReferenceCache`] stores images by a content hash of scene and settings and of the
//!   sources that render them ([`SOURCE_HASH`]).

mod bvh;
mod cache;
mod cli;
mod error;
mod integrator;
mod lights;
mod render;
mod sampler;
#[cfg(test)]
mod source_hash;
mod tracking;

pub use bvh::{Bvh, SurfaceHit};
pub use cache::{
    CACHE_FORMAT_VERSION, CacheEntry, CachedReference, Fnv1a, ReferenceCache, SOURCE_HASH,
};
pub use cli::{RenderCommand, RenderSummary, progress_bar, render_command};
pub use error::ReferenceError;
pub use integrator::{Depth, Mode, TraceScene, spot_textures};
pub use lights::{LightSampleAt, sample_light};
pub use render::{RenderOutput, RenderSettings, StopReason, render, render_prepared};
pub use sampler::{Rng, sample_cosine_hemisphere, sample_disk, sample_henyey_greenstein};
pub use tracking::{
    FreePath, MAX_TRACKING_STEPS, MajorantGrid, TRANSMITTANCE_CUTOFF, TrackedMedium, transmittance,
};
