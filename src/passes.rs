use lightprop_compositor::{
    EyeComposite, EyeCompositeParams, LightAttenuate, LightAttenuateParams, LightSeed,
    LightSeedParams, Resolve, ResolveParams,
};
use lightprop_frame_graph::{
    GraphError, ParamError, Pass, PassScope, PipelineSettings, PipelineSpec, SliceLoopSpec, Source,
    parse_pipeline,
};
use serde::Deserialize;
use std::path::Path;

/// Every pass kind a pipeline file can name, with its parameters.
#[derive(Debug, Deserialize)]
pub enum PassKind {
    /// Frame: fill the light buffer with full transmittance.
    LightSeed(LightSeedParams),
    /// Frame: run the per-slice subgraph once per slice.
    SliceLoop(SliceLoopSpec<PassKind>),
    /// Per slice: composite the slab into the eye buffer.
    EyeComposite(EyeCompositeParams),
    /// Per slice: attenuate the light buffer by the slab.
    LightAttenuate(LightAttenuateParams),
    /// Frame: background, exposure, tonemap.
    Resolve(ResolveParams),
}

impl lightprop_frame_graph::PassKind for PassKind {
    fn kind_name(&self) -> &'static str {
        match self {
            PassKind::LightSeed(_) => "LightSeed",
            PassKind::SliceLoop(_) => "SliceLoop",
            PassKind::EyeComposite(_) => "EyeComposite",
            PassKind::LightAttenuate(_) => "LightAttenuate",
            PassKind::Resolve(_) => "Resolve",
        }
    }

    fn scope(&self) -> PassScope {
        match self {
            PassKind::SliceLoop(_) => PassScope::Loop,
            PassKind::EyeComposite(_) | PassKind::LightAttenuate(_) => PassScope::PerSlice,
            PassKind::LightSeed(_) | PassKind::Resolve(_) => PassScope::Frame,
        }
    }

    fn slice_loop(&self) -> Option<&SliceLoopSpec<Self>> {
        match self {
            PassKind::SliceLoop(s) => Some(s),
            _ => None,
        }
    }

    fn instantiate(&self, settings: &PipelineSettings) -> Result<Box<dyn Pass>, ParamError> {
        Ok(match self {
            PassKind::LightSeed(p) => Box::new(LightSeed::new(p, settings)),
            PassKind::EyeComposite(p) => Box::new(EyeComposite::new(p, settings)),
            PassKind::LightAttenuate(p) => Box::new(LightAttenuate::new(p, settings)),
            PassKind::Resolve(p) => {
                p.validate()?;
                Box::new(Resolve::new(p, settings))
            }
            PassKind::SliceLoop(_) => {
                return Err(ParamError::new(
                    "pass",
                    "SliceLoop is structural and has no pass object",
                ));
            }
        })
    }
}

/// The pipelines compiled into the binary, by file name under `pipelines/`.
pub const EMBEDDED_PIPELINES: &[(&str, &str)] = &[
    (
        "volume_hard.ron",
        include_str!("../pipelines/volume_hard.ron"),
    ),
    (
        "volume_unshadowed.ron",
        include_str!("../pipelines/volume_unshadowed.ron"),
    ),
];

/// A parsed pipeline file and its source text (kept for error positions).
#[derive(Debug)]
pub struct PipelineFile {
    pub spec: PipelineSpec<PassKind>,
    pub source: Source,
}

impl PipelineFile {
    /// Parse pipeline text; `file` names it in messages.
    pub fn parse(file: &str, text: &str) -> Result<PipelineFile, GraphError> {
        Ok(PipelineFile {
            spec: parse_pipeline(file, text)?,
            source: Source::new(file, text),
        })
    }

    /// Read and parse a pipeline file. A bare name of an embedded pipeline (for example
    /// `volume_hard.ron`) that does not exist on disk resolves to the embedded copy.
    pub fn load(path: &Path) -> Result<PipelineFile, GraphError> {
        match std::fs::read_to_string(path) {
            Ok(text) => Self::parse(&path.display().to_string(), &text),
            Err(e) => {
                let name = path
                    .file_name()
                    .and_then(|n| n.to_str())
                    .unwrap_or_default();
                let embedded = EMBEDDED_PIPELINES
                    .iter()
                    .find(|(n, _)| *n == name && path.components().count() <= 2);
                match embedded {
                    Some((n, text)) if e.kind() == std::io::ErrorKind::NotFound => {
                        Self::parse(&format!("<embedded pipelines/{n}>"), text)
                    }
                    _ => Err(GraphError::Io {
                        file: path.display().to_string().into(),
                        message: e.to_string().into(),
                    }),
                }
            }
        }
    }

    /// The default pipeline (volume_hard.ron, embedded).
    pub fn default_pipeline() -> PipelineFile {
        Self::parse(
            "<embedded pipelines/volume_hard.ron>",
            EMBEDDED_PIPELINES[0].1,
        )
        .unwrap_or_else(|e| unreachable!("embedded pipelines are tested to parse: {e}"))
    }
}
