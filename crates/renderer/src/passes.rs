//! The pass registry of the lightprop binary: every pass crate adds its own kinds.

use lightprop_frame_graph::{GraphError, PassRegistry, PipelineSpec, Source, parse_pipeline};
use std::path::Path;

/// Every pass kind a pipeline file can name: the pass crates, each registering its own.
pub fn registry() -> PassRegistry {
    let mut registry = PassRegistry::new();
    lightprop_slicing::register(&mut registry);
    lightprop_regions::register(&mut registry);
    lightprop_prepass::register(&mut registry);
    lightprop_compositor::register(&mut registry);
    lightprop_scatter::register(&mut registry);
    lightprop_soft_shadow::register(&mut registry);
    registry
}

/// The pipelines compiled into the binary, by file name under `pipelines/`.
pub const EMBEDDED_PIPELINES: &[(&str, &str)] = &[
    (
        "volume_hard.ron",
        include_str!("../../../pipelines/volume_hard.ron"),
    ),
    (
        "volume_unshadowed.ron",
        include_str!("../../../pipelines/volume_unshadowed.ron"),
    ),
    (
        "mixed_hard.ron",
        include_str!("../../../pipelines/mixed_hard.ron"),
    ),
    (
        "mixed_unshadowed.ron",
        include_str!("../../../pipelines/mixed_unshadowed.ron"),
    ),
    (
        "volume_forward.ron",
        include_str!("../../../pipelines/volume_forward.ron"),
    ),
    (
        "volume_multiple.ron",
        include_str!("../../../pipelines/volume_multiple.ron"),
    ),
    (
        "volume_octaves.ron",
        include_str!("../../../pipelines/volume_octaves.ron"),
    ),
    (
        "mixed_multiple.ron",
        include_str!("../../../pipelines/mixed_multiple.ron"),
    ),
    (
        "mixed_multiple_no_bounce.ron",
        include_str!("../../../pipelines/mixed_multiple_no_bounce.ron"),
    ),
    (
        "volume_soft.ron",
        include_str!("../../../pipelines/volume_soft.ron"),
    ),
    (
        "mixed_soft.ron",
        include_str!("../../../pipelines/mixed_soft.ron"),
    ),
    (
        "mixed_soft_multiple.ron",
        include_str!("../../../pipelines/mixed_soft_multiple.ron"),
    ),
];

/// A parsed pipeline file and its source text (kept for error positions).
#[derive(Debug)]
pub struct PipelineFile {
    pub spec: PipelineSpec,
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
        match lightprop_io::read_text(path, "a pipeline file") {
            Ok(text) => Self::parse(&path.display().to_string(), &text),
            Err(e @ lightprop_io::TextError::NotUtf8 { .. }) => Err(GraphError::Io {
                file: path.display().to_string().into(),
                message: e.to_string().into(),
            }),
            Err(lightprop_io::TextError::Io(e)) => {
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

    /// The default pipeline for `scene`, embedded: what its meshes and key light need.
    /// mixed_hard.ron when it has meshes, else volume_hard.ron; the soft twins
    /// (mixed_soft.ron, volume_soft.ron) when the key light is a rect or disk light, whose
    /// shadows the hard pipelines would render as from its centre. Multiple scattering is not
    /// chosen by default (it costs about 3x); `render --auto` weighs it.
    pub fn default_for(scene: &lightprop_scene::Scene) -> PipelineFile {
        let area = matches!(
            scene.lights.first(),
            Some(lightprop_scene::Light::RectArea { .. } | lightprop_scene::Light::DiskArea { .. })
        );
        let name = match (scene.meshes.is_empty(), area) {
            (true, false) => return Self::default_pipeline(),
            (true, true) => "volume_soft.ron",
            (false, false) => "mixed_hard.ron",
            (false, true) => "mixed_soft.ron",
        };
        let (name, text) = EMBEDDED_PIPELINES
            .iter()
            .find(|(n, _)| *n == name)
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
