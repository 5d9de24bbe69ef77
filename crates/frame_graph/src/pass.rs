//! The two traits the rest of lightprop implements: `PassKind` (the enum of pass kinds a pipeline
//! file names, defined in the root crate) and `Pass` (one concrete pass, defined in a pass crate).

use serde::de::DeserializeOwned;

use crate::context::{PrepareContext, RecordContext};
use crate::resource::Slot;
use crate::spec::SliceLoopSpec;

/// Where a pass kind may appear in a pipeline.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PassScope {
    /// In the `frame` list: runs once per frame.
    Frame,
    /// In a slice loop's `per_slice` list: runs once per slice.
    PerSlice,
    /// The slice loop itself (only in the `frame` list; loops do not nest).
    Loop,
}

/// The enum of pass kinds a pipeline file can name, with their parameters (`EyeComposite(...)`).
pub trait PassKind: DeserializeOwned + std::fmt::Debug {
    /// The variant's name as written in files, e.g. `"EyeComposite"`.
    fn kind_name(&self) -> &'static str;
    /// Which list the kind belongs in.
    fn scope(&self) -> PassScope;
    /// The loop's parameters, for the `SliceLoop` variant only.
    fn slice_loop(&self) -> Option<&SliceLoopSpec<Self>>;
    /// Validates the parameters and builds the pass (not called for the `SliceLoop` variant).
    fn instantiate(&self, settings: &PipelineSettings) -> Result<Box<dyn Pass>, ParamError>;
}

/// A pass parameter that is out of range (from the parameters' `validate()`).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("`{field}`: {message}")]
pub struct ParamError {
    /// The parameter's field name in the file.
    pub field: String,
    /// What is wrong and which values are accepted.
    pub message: String,
}

impl ParamError {
    /// An error about `field`.
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        ParamError {
            field: field.into(),
            message: message.into(),
        }
    }
}

/// Pipeline-wide settings a pass needs to declare its slots (formats of the shared buffers).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PipelineSettings {
    /// Format of light-buffer resources (`light_buffer.format` in the file).
    pub light_format: wgpu::TextureFormat,
    /// Format of eye-buffer resources (`eye_buffer.format` in the file).
    pub eye_format: wgpu::TextureFormat,
}

/// A failure of `Pass::prepare` (shader, pipeline or layout creation).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct PassError {
    /// What failed and, where possible, the fix.
    pub message: String,
}

impl PassError {
    /// An error with `message`.
    pub fn new(message: impl Into<String>) -> Self {
        PassError {
            message: message.into(),
        }
    }
}

/// One concrete pass: declares its slots, builds its GPU objects once, records work per invocation.
/// Pass objects are immutable after `prepare`; per-frame data comes through `RecordContext`.
pub trait Pass: Send + Sync {
    /// The resources the pass reads and writes; called once at compile time.
    fn slots(&self) -> Vec<Slot>;
    /// Build pipelines, layouts, samplers once per prepared graph.
    fn prepare(&mut self, ctx: &PrepareContext<'_>) -> Result<(), PassError>;
    /// Record GPU work for one invocation (once per frame, or once per slice).
    fn record(&self, ctx: &mut RecordContext<'_>);
}
