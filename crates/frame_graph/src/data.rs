//! The frame's blackboard: typed values that nodes produce and read (`Slot::produce`,
//! `Slot::consume`) and that the caller supplies (`Slot::input`), one value per type.

use std::any::{Any, TypeId};
use std::collections::HashMap;

use crate::pass::Datum;

/// Typed values by type: `insert(plan)`, `get::<SlicePlan>()`. It lives across frames, so
/// inputs inserted once stay; nodes overwrite what they produce every frame.
#[derive(Default)]
pub struct FrameData {
    entries: HashMap<TypeId, Box<dyn Any + Send + Sync>>,
}

impl std::fmt::Debug for FrameData {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FrameData")
            .field("entries", &self.entries.len())
            .finish()
    }
}

impl FrameData {
    /// An empty blackboard.
    pub fn new() -> Self {
        Self::default()
    }

    /// Puts `value` on the board, replacing the previous value of its type.
    pub fn insert<T: Datum>(&mut self, value: T) -> &mut Self {
        self.entries.insert(TypeId::of::<T>(), Box::new(value));
        self
    }

    /// The value of type `T`, if any.
    pub fn get<T: Datum>(&self) -> Option<&T> {
        self.entries
            .get(&TypeId::of::<T>())
            .and_then(|v| v.downcast_ref::<T>())
    }

    /// Takes the value of type `T` off the board.
    pub fn remove<T: Datum>(&mut self) -> Option<T> {
        self.entries
            .remove(&TypeId::of::<T>())
            .and_then(|v| v.downcast::<T>().ok())
            .map(|v| *v)
    }

    pub(crate) fn contains(&self, id: TypeId) -> bool {
        self.entries.contains_key(&id)
    }
}

/// How many times the slice loop runs this frame: produced by a frame node before the loop
/// (the region classifier, in lightprop), or inserted by the caller.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SliceCount(pub u32);

impl Datum for SliceCount {
    const PRODUCER: &'static str = "a frame node that plans the slices (RegionClassifier)";
}

/// Which run of the light loop is executing: the executor puts it on the frame data before
/// each run's nodes update. A sweep runs once, or twice when a node splits it
/// ([`SweepSplit`]): the runs' weights then add to one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SweepStep {
    /// The sweep, `0..count`.
    pub sweep: usize,
    /// How many sweeps the loop runs this frame.
    pub count: usize,
    /// Whether this is the second run of a split sweep.
    pub second: bool,
    /// This run's weight in the loop's sums. During the first run's `update` it is 1; a
    /// split made there sets it before the run records.
    pub weight: f32,
}

impl Datum for SweepStep {
    const PRODUCER: &'static str = "the executor (inside a LightLoop)";
}

/// A node inside the light loop asks for this sweep to run a second time: the first run keeps
/// weight `w` (in `[0, 1)`), the second `1 - w`. `None` (or a weight of 1) runs it once. Read
/// after the first run's nodes update; a second run's value is ignored.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SweepSplit(pub Option<f32>);

impl Datum for SweepSplit {
    const PRODUCER: &'static str = "a node that splits a light sweep in two runs (FlipBlend)";
}

/// What a light loop iterates: the caller's, put on the frame data as [`Sweeps`].
pub trait SweepSource: Send + Sync {
    /// How many sweeps the loop runs this frame.
    fn count(&self) -> usize;
    /// Puts run `step`'s inputs on the frame data, before the loop's nodes update. `data`
    /// still holds the previous run's products (a second run reads its first run's).
    fn begin(&self, step: &SweepStep, data: &mut FrameData);
    /// After run `step` recorded and the GPU finished it; its products are on `data`.
    fn end(&self, _step: &SweepStep, _data: &FrameData) {}
}

/// The light loop's sweeps (see [`SweepSource`]); a pipeline with a `LightLoop` needs it on
/// the frame data.
#[derive(Clone)]
pub struct Sweeps(pub std::sync::Arc<dyn SweepSource>);

impl std::fmt::Debug for Sweeps {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sweeps")
            .field("count", &self.0.count())
            .finish()
    }
}

impl Datum for Sweeps {
    const PRODUCER: &'static str = "the caller (the renderer's light sweeps)";
}
