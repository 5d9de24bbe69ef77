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
