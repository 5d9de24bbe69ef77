use lightprop_compositor::{
    EyeComposite, EyeCompositeParams, LightAttenuate, LightAttenuateParams, LightSeed,
    LightSeedParams, Resolve, ResolveParams, SurfaceShade, SurfaceShadeParams,
};
use lightprop_frame_graph::{
    GraphError, ParamError, Pass, PassScope, PipelineSettings, PipelineSpec, SliceLoopSpec, Source,
    parse_pipeline,
};
use lightprop_prepass::{PolygonPrepass, PolygonPrepassParams};
use serde::Deserialize;
use std::path::Path;

/// Every pass kind a pipeline file can name, with its parameters.
#[derive(Debug, Deserialize)]
pub enum PassKind {
    /// Frame: rasterize opaque meshes into the eye G-buffer and the light-depth map.
    PolygonPrepass(PolygonPrepassParams),
    /// Frame: fill the light buffer with full transmittance (and region-1 polygon shadows).
    LightSeed(LightSeedParams),
    /// Frame: run the per-slice subgraph once per slice.
    SliceLoop(SliceLoopSpec<PassKind>),
    /// Per slice: composite the slab into the eye buffer.
    EyeComposite(EyeCompositeParams),
    /// Per slice: attenuate the light buffer by the slab.
    LightAttenuate(LightAttenuateParams),
    /// Frame: shade region-1 and region-3 surfaces after the slices.
    SurfaceShade(SurfaceShadeParams),
    /// Frame: background, exposure, tonemap.
    Resolve(ResolveParams),
}

impl PipelineFile {
    /// The polygon prepass's parameters, if the pipeline has one.
    pub fn prepass(&self) -> Option<&PolygonPrepassParams> {
        self.spec.frame.iter().find_map(|n| match &n.pass {
            PassKind::PolygonPrepass(p) => Some(p),
            _ => None,
        })
    }

    /// Whether some node composites semi-transparent polygons into the light buffer.
    pub fn light_occluders(&self) -> bool {
        self.spec.frame.iter().any(|n| match &n.pass {
            PassKind::SliceLoop(l) => l
                .per_slice
                .iter()
                .any(|n| matches!(&n.pass, PassKind::LightAttenuate(p) if p.occluders)),
            _ => false,
        })
    }
}

impl lightprop_frame_graph::PassKind for PassKind {
    fn kind_name(&self) -> &'static str {
        match self {
            PassKind::PolygonPrepass(_) => "PolygonPrepass",
            PassKind::SurfaceShade(_) => "SurfaceShade",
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
            PassKind::LightSeed(_)
            | PassKind::Resolve(_)
            | PassKind::PolygonPrepass(_)
            | PassKind::SurfaceShade(_) => PassScope::Frame,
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
            PassKind::PolygonPrepass(p) => {
                p.validate()?;
                Box::new(PolygonPrepass::new(p, settings))
            }
            PassKind::SurfaceShade(p) => Box::new(SurfaceShade::new(p, settings)),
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
    (
        "mixed_hard.ron",
        include_str!("../pipelines/mixed_hard.ron"),
    ),
    (
        "mixed_unshadowed.ron",
        include_str!("../pipelines/mixed_unshadowed.ron"),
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

    /// The default pipeline for `scene`: mixed_hard.ron when it has meshes, else
    /// volume_hard.ron (both embedded).
    pub fn default_for(scene: &lightprop_scene::Scene) -> PipelineFile {
        if scene.meshes.is_empty() {
            return Self::default_pipeline();
        }
        let (name, text) = EMBEDDED_PIPELINES
            .iter()
            .find(|(n, _)| *n == "mixed_hard.ron")
            .copied()
            .unwrap_or(EMBEDDED_PIPELINES[0]);
        Self::parse(&format!("<embedded pipelines/{name}>"), text)
            .unwrap_or_else(|e| unreachable!("embedded pipelines are tested to parse: {e}"))
    }

    /// The volume-only default pipeline (volume_hard.ron, embedded).
    pub fn default_pipeline() -> PipelineFile {
        Self::parse(
            "<embedded pipelines/volume_hard.ron>",
            EMBEDDED_PIPELINES[0].1,
        )
        .unwrap_or_else(|e| unreachable!("embedded pipelines are tested to parse: {e}"))
    }
}
