//! What the rest of lightprop implements: `Pass` (one concrete pass object) and `PassType` (a
//! pass kind a pipeline file can name, with its parameter type), collected in a `PassRegistry`
//! that each pass crate fills with its own kinds.

use std::any::Any;
use std::cell::RefCell;
use std::collections::{BTreeMap, BTreeSet};
use std::marker::PhantomData;

use serde::de::DeserializeOwned;

use crate::context::{PrepareContext, RecordContext, UpdateContext};
use crate::error::{GraphError, Location};
use crate::resource::Slot;
use crate::spec::{BufferSpec, LIGHT_LOOP, PassCall, SLICE_LOOP};

/// Where a pass kind may appear in a pipeline.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PassScope {
    /// In the `frame` list: runs once per frame.
    Frame,
    /// In a slice loop's `per_slice` list: runs once per slice.
    PerSlice,
}

/// A pass parameter that is out of range (from a pass constructor).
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

/// A failure of a pass at prepare, update or record time (shader or pipeline creation, missing
/// frame data, an adapter that lacks a feature).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct PassError {
    /// What kind of failure it is.
    pub kind: PassErrorKind,
    /// What failed and, where possible, the fix.
    pub message: String,
}

/// What kind of failure a [`PassError`] is, for callers that react to some kinds (a tool
/// that retries with another pipeline on `Input`, say) and for tests.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PassErrorKind {
    /// A frame datum the pass reads is not on the frame data (nothing produced it).
    MissingDatum,
    /// A slot, handle or external that the pass asks for is not declared, not supplied or not
    /// of the kind asked for: a bug in the pass or in the caller.
    Binding,
    /// A shader does not fit its layouts, or a pipeline cannot be built.
    Shader,
    /// The scene or the pipeline asks for something this pass cannot render (invalid slicing
    /// under `--strict`, a model another node does not provide, a missing size).
    Input,
    /// Anything else.
    Other,
}

impl PassError {
    /// An error of kind [`PassErrorKind::Other`] with `message`.
    pub fn new(message: impl Into<String>) -> Self {
        PassError::of(PassErrorKind::Other, message)
    }

    /// An error of `kind` with `message`.
    pub fn of(kind: PassErrorKind, message: impl Into<String>) -> Self {
        PassError {
            kind,
            message: message.into(),
        }
    }
}

/// One concrete pass as a pipeline file builds it: declares its slots, and once the graph is
/// compiled turns itself into its [`PreparedPass`] (pipelines, layouts, own textures, resolved
/// slot handles). Only a prepared pass updates or records, so "recorded before prepared"
/// cannot be written.
pub trait Pass: Send + Sync {
    /// The resources and frame data the pass reads and writes; called once at compile time.
    fn slots(&self) -> Vec<Slot>;
    /// A per-slice pass's loop carries, as pairs of its own slot names `(state, next)`: the
    /// resource bound to `next` this slice is the one bound to `state` at the next slice
    /// (`ScatterPropagate` carries `scatter_buffer` to `scatter_next`, say). The slice loop
    /// adds them to its `carry` map, so a feature's nodes bring their carries with them.
    /// The default carries nothing.
    fn carries(&self) -> Vec<(&'static str, &'static str)> {
        Vec::new()
    }
    /// Builds the GPU objects and resolves slot handles, once per prepared graph.
    fn prepare(&self, ctx: &PrepareContext<'_>) -> Result<Box<dyn PreparedPass>, PassError>;
}

/// A pass with its GPU objects: what a frame runs.
pub trait PreparedPass: Send + Sync {
    /// Once per frame before anything is recorded, in graph order: read and produce frame
    /// data, write the uniforms the pass owns. The default does nothing.
    fn update(&mut self, ctx: &mut UpdateContext<'_>) -> Result<(), PassError> {
        let _ = ctx;
        Ok(())
    }
    /// Record GPU work for one invocation (once per frame, or once per slice).
    fn record(&self, ctx: &mut RecordContext<'_>) -> Result<(), PassError>;
}

/// The prepared form of a pass that records nothing and updates nothing (a pass that only
/// declares slots, say).
#[derive(Clone, Copy, Debug, Default)]
pub struct Idle;

impl PreparedPass for Idle {
    fn record(&self, _: &mut RecordContext<'_>) -> Result<(), PassError> {
        Ok(())
    }
}

/// A value kept on the frame's blackboard (`FrameData`): produced by one node, read by others.
/// `PRODUCER` names what makes it, for the error when nothing does.
pub trait Datum: Any + Send + Sync {
    /// The pass kind (or caller) that produces it, e.g. `"a SlicePlanner node"`.
    const PRODUCER: &'static str;
}

/// The features a pipeline's nodes provide (`PassType::provides`), each with the node that
/// provides it: what consuming passes adapt to when they are built
/// ([`BuildContext::has_feature`]). The graph knows no feature; the names belong to the
/// crates that provide and consume them.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Features {
    provided: BTreeMap<&'static str, String>,
}

impl Features {
    /// Whether some node provides `feature`.
    pub fn has(&self, feature: &str) -> bool {
        self.provided.contains_key(feature)
    }

    /// The node that provides `feature`.
    pub fn provider(&self, feature: &str) -> Option<&str> {
        self.provided.get(feature).map(String::as_str)
    }

    /// Every provided feature with its node, by name.
    pub fn iter(&self) -> impl Iterator<Item = (&'static str, &str)> + '_ {
        self.provided.iter().map(|(f, n)| (*f, n.as_str()))
    }

    /// Records that node `node` provides `feature` (the first provider is kept).
    pub fn insert(&mut self, feature: &'static str, node: &str) {
        self.provided
            .entry(feature)
            .or_insert_with(|| node.to_owned());
    }
}

/// What a pass constructor sees besides its parameters: the pipeline's buffer classes, the
/// formats the adapter can render and the features the pipeline's nodes provide.
pub struct BuildContext<'a> {
    pub(crate) features: &'a Features,
    pub(crate) buffers: &'a BTreeMap<String, BufferSpec>,
    pub(crate) used: &'a RefCell<BTreeSet<String>>,
    pub(crate) cannot_render: &'a [wgpu::TextureFormat],
    pub(crate) substituted:
        &'a RefCell<BTreeMap<String, (wgpu::TextureFormat, wgpu::TextureFormat)>>,
}

impl BuildContext<'_> {
    /// Whether a node of the pipeline provides `feature` (`PassType::provides`): a consuming
    /// pass builds the feature's contribution in (its slots, its shader code) exactly when
    /// the feature's node is there, so a pipeline cannot enable half a feature.
    pub fn has_feature(&self, feature: &str) -> bool {
        self.features.has(feature)
    }

    /// The features the pipeline's nodes provide.
    pub fn features(&self) -> &Features {
        self.features
    }

    /// The texel format of buffer class `class` (`buffers: {"light": (format: ...)}` in the
    /// file), or `default` when the file gives none; where the adapter cannot render it, its
    /// 16-bit fallback (listed in `CompiledGraph::format_fallbacks`).
    pub fn format(&self, class: &str, default: wgpu::TextureFormat) -> wgpu::TextureFormat {
        self.used.borrow_mut().insert(class.to_owned());
        let asked = self
            .buffers
            .get(class)
            .and_then(|b| b.format)
            .map_or(default, Into::into);
        self.renderable(class, asked)
    }

    /// `format` for the render target `what` (a buffer class or a pass's own texture, such as
    /// `gbuffer_position`), or its 16-bit fallback where the adapter cannot render it.
    pub fn renderable(&self, what: &str, format: wgpu::TextureFormat) -> wgpu::TextureFormat {
        match crate::resource::fallback_format(format) {
            Some(fallback) if self.cannot_render.contains(&format) => {
                self.substituted
                    .borrow_mut()
                    .insert(what.to_owned(), (format, fallback));
                fallback
            }
            _ => format,
        }
    }

    /// Marks buffer class `class` as used (size rules do so themselves).
    pub(crate) fn uses(&self, class: &str) {
        self.used.borrow_mut().insert(class.to_owned());
    }
}

/// A pass kind with its parameters, as pass crates define them: `NAME(params)` in RON builds
/// one pass object with `new`.
pub trait PassType: Pass + Sized + 'static {
    /// The kind as written in pipeline files, e.g. `"EyeComposite"`.
    const NAME: &'static str;
    /// Which list the kind belongs in.
    const SCOPE: PassScope;
    /// One line saying what the pass does (listed by `lightprop passes`).
    const SUMMARY: &'static str;
    /// The parameters, parsed from the call's text (`#[serde(deny_unknown_fields)]`).
    type Params: DeserializeOwned;
    /// Validates the parameters and builds the pass.
    fn new(params: Self::Params, ctx: &BuildContext<'_>) -> Result<Self, ParamError>;
    /// The features a node of this kind with `params` provides to the rest of the graph
    /// (`"scattering"`, `"soft_shadows"`): the passes that consume a feature learn of it
    /// through [`BuildContext::has_feature`] instead of a flag of their own. Called before any
    /// node is built. The default provides none.
    fn provides(params: &Self::Params) -> Vec<&'static str> {
        let _ = params;
        Vec::new()
    }
    /// Features this kind is part of and cannot work without, each with the fix to print
    /// when no node provides it (`ScatterPropagate` needs `scattering`: "add a Scattering
    /// node ..."). A node whose feature is missing is refused when it is built.
    const REQUIRES: &'static [(&'static str, &'static str)] = &[];
}

/// A registered pass kind with its parameter type erased.
trait Definition: Send + Sync {
    fn scope(&self) -> PassScope;
    fn summary(&self) -> &'static str;
    /// The features the call provides; none when its parameters do not parse (building the
    /// node reports that).
    fn provides(&self, call: &PassCall, file: &str) -> Vec<&'static str>;
    fn requires(&self) -> &'static [(&'static str, &'static str)];
    fn build(
        &self,
        call: &PassCall,
        file: &str,
        ctx: &BuildContext<'_>,
    ) -> Result<Box<dyn Pass>, BuildError>;
}

/// Why a node could not be built.
pub(crate) enum BuildError {
    /// The parameters did not parse (located already).
    Parse(GraphError),
    /// The constructor rejected a parameter.
    Param(ParamError),
}

struct Typed<T>(PhantomData<fn() -> T>);

impl<T: PassType> Definition for Typed<T> {
    fn scope(&self) -> PassScope {
        T::SCOPE
    }

    fn summary(&self) -> &'static str {
        T::SUMMARY
    }

    fn requires(&self) -> &'static [(&'static str, &'static str)] {
        T::REQUIRES
    }

    fn provides(&self, call: &PassCall, file: &str) -> Vec<&'static str> {
        call.parse_params::<T::Params>(file)
            .map(|params| T::provides(&params))
            .unwrap_or_default()
    }

    fn build(
        &self,
        call: &PassCall,
        file: &str,
        ctx: &BuildContext<'_>,
    ) -> Result<Box<dyn Pass>, BuildError> {
        let params = call
            .parse_params::<T::Params>(file)
            .map_err(BuildError::Parse)?;
        let pass = T::new(params, ctx).map_err(BuildError::Param)?;
        Ok(Box::new(pass))
    }
}

/// The pass kinds a pipeline file can name. Each pass crate adds its own (`register(&mut
/// registry)`); the application lists the crates.
#[derive(Default)]
pub struct PassRegistry {
    kinds: BTreeMap<&'static str, Box<dyn Definition>>,
    /// Per feature: its shader module's include name, and its text with the feature on and
    /// off ([`PassRegistry::feature_shader`]).
    feature_shaders: BTreeMap<&'static str, FeatureShader>,
}

/// What a feature adds to the shaders of the passes that consume it: one WGSL module, which
/// consumers include by `name` (`feature/soft_shadows.wgsl`), in two versions: `on` where a
/// node of the pipeline provides the feature, `off` (the consumers' defaults, without the
/// feature's data) where none does. The graph picks one when it compiles.
#[derive(Clone, Copy, Debug)]
pub struct FeatureShader {
    /// The include name.
    pub name: &'static str,
    /// The module with the feature on.
    pub on: &'static str,
    /// The module with the feature off.
    pub off: &'static str,
}

impl std::fmt::Debug for PassRegistry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list()
            .entries(self.kinds.keys())
            .entries(self.feature_shaders.keys())
            .finish()
    }
}

impl PassRegistry {
    /// An empty registry (the built-in `SliceLoop` and `LightLoop` are always known).
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds pass kind `T`.
    ///
    /// # Panics
    /// If a kind of the same name is registered already, or `T::NAME` is `SliceLoop`: two
    /// crates defining one name is a bug in the program, found by any test that builds the
    /// registry.
    pub fn add<T: PassType>(&mut self) -> &mut Self {
        assert!(
            T::NAME != SLICE_LOOP && T::NAME != LIGHT_LOOP && !self.kinds.contains_key(T::NAME),
            "pass kind `{}` is registered twice",
            T::NAME
        );
        self.kinds
            .insert(T::NAME, Box::new(Typed::<T>(PhantomData)));
        self
    }

    /// Registers the shader module of `feature` (its crate's `register` does, beside the
    /// kinds that provide it): shaders that include `shader.name` get `shader.on` where the
    /// pipeline has the feature and `shader.off` where it does not.
    ///
    /// # Panics
    /// If `feature` has a module already (a bug in the program, as for kinds).
    pub fn feature_shader(&mut self, feature: &'static str, shader: FeatureShader) -> &mut Self {
        assert!(
            self.feature_shaders.insert(feature, shader).is_none(),
            "feature `{feature}` has two shader modules"
        );
        self
    }

    /// The shader modules for a pipeline with `features`: each registered feature's include
    /// name with its on or off text.
    pub(crate) fn shaders_for(&self, features: &Features) -> Vec<(&'static str, &'static str)> {
        self.feature_shaders
            .iter()
            .map(|(f, s)| (s.name, if features.has(f) { s.on } else { s.off }))
            .collect()
    }

    /// Every kind a file can name, with its scope and summary (the slice loop included).
    pub fn kinds(&self) -> Vec<(&'static str, &'static str, &'static str)> {
        let mut kinds: Vec<_> = self
            .kinds
            .iter()
            .map(|(name, def)| {
                let scope = match def.scope() {
                    PassScope::Frame => "frame",
                    PassScope::PerSlice => "per slice",
                };
                (*name, scope, def.summary())
            })
            .collect();
        kinds.push((
            SLICE_LOOP,
            "frame",
            "runs its per_slice nodes once per slice, ping-ponging the carried resources",
        ));
        kinds.push((
            LIGHT_LOOP,
            "frame",
            "runs its per_light nodes once per light sweep; what they accumulate and nodes \
             after the loop read sums over the sweeps",
        ));
        kinds.sort_by_key(|k| k.0);
        kinds
    }

    /// Whether `name` is a registered kind (or one of the loops).
    pub fn contains(&self, name: &str) -> bool {
        name == SLICE_LOOP || name == LIGHT_LOOP || self.kinds.contains_key(name)
    }

    /// The features call `call` provides (none for unknown kinds or bad parameters).
    pub(crate) fn provides(&self, call: &PassCall, file: &str) -> Vec<&'static str> {
        self.kinds
            .get(call.kind.as_str())
            .map(|def| def.provides(call, file))
            .unwrap_or_default()
    }

    pub(crate) fn scope(&self, name: &str) -> Option<PassScope> {
        self.kinds.get(name).map(|d| d.scope())
    }

    /// Builds node `node`'s pass from `call`; unknown kinds list the known ones.
    pub(crate) fn build(
        &self,
        node: &str,
        call: &PassCall,
        file: &str,
        ctx: &BuildContext<'_>,
        location: &Location,
    ) -> Result<Box<dyn Pass>, GraphError> {
        let Some(def) = self.kinds.get(call.kind.as_str()) else {
            return Err(GraphError::UnknownPass {
                location: Location {
                    position: Some(call.kind_position),
                    ..Location::in_file(file)
                },
                node: node.into(),
                kind: call.kind.as_str().into(),
                known: self.kinds().iter().map(|k| k.0.into()).collect(),
            });
        };
        if let Some((feature, fix)) = def.requires().iter().find(|(f, _)| !ctx.has_feature(f)) {
            return Err(GraphError::MissingFeature {
                location: location.clone(),
                node: node.into(),
                kind: call.kind.as_str().into(),
                feature: (*feature).into(),
                fix: (*fix).into(),
            });
        }
        def.build(call, file, ctx).map_err(|e| match e {
            BuildError::Parse(GraphError::Parse {
                location, message, ..
            }) => GraphError::Parse {
                location,
                node: Some(node.into()),
                message,
            },
            BuildError::Parse(other) => other,
            BuildError::Param(error) => GraphError::InvalidParam {
                location: location.clone(),
                node: node.into(),
                field: error.field.into(),
                message: error.message.into(),
            },
        })
    }
}
