//! lightprop's generalization suite (`lightprop accuracy`, `cargo xtask accuracy`,
//! `docs/accuracy.md`): scenes drawn at random from a seed, so that nobody can tune to them,
//! rendered by every pipeline family that applies and scored against the reference's truths
//! (single scattering, full transport, and full medium transport with surfaces lit directly
//! only); every feature's claim is checked on every scene.
//!
//! - [`draw`]: the seeded scene generator ([`draw::draw`]): cameras, lights of every kind,
//!   procedural and file media at a drawn optical depth, a floor and objects in all three
//!   regions.
//! - [`suite`]: the run ([`run`]): families, truths through the `ReferenceCache`
//!   (`lightprop_reference`), scores and [`Claim`]s.
//! - [`report`]: report.md, results.json and the charts.

pub mod draw;
pub mod report;
pub mod suite;

pub use draw::{DrawFacts, DrawnScene, draw as draw_scenes, scene_ron};
pub use suite::{
    ACCURACY_MARKER, AccuracyOptions, AccuracyReport, Claim, Feature, Row, SceneResult, Score,
    Truth, families, pipeline_for, prefetch_truths, prepare_output, run, write_scenes,
};
