//! `lightprop plan`: picks a pipeline and its parameters for a scene from the scene's features
//! and a model fitted from measured sweeps (docs/planner.md).
//!
//! Rules prune what the scene cannot show (polygon passes without meshes, multiple scattering
//! in an optically thin medium, soft shadows without an area light, supersampling without
//! hard edges); the model predicts each remaining configuration's frame time and FLIP, and the
//! cheapest within the error budget (or the most accurate within the time budget) wins.

pub mod features;
pub mod gains;
pub mod model;

pub use features::{Features, LightFeature, MediumFeatures};
pub use gains::{
    EMBEDDED_GAINS, GAINS_FORMAT, GainFit, Gains, embedded_gains, fit_gains, fit_suite,
    suite_features,
};
pub use model::{Config, ErrorFit, MODEL_FORMAT, Model, Sample, TimeFit};

use lightprop_ablation::{ParamPath, Results};
use lightprop_renderer::{EMBEDDED_PIPELINES, PipelineFile};
use lightprop_scene::{Medium, Scene};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// The model compiled into the binary: fitted from `docs/ablations/planner/` by
/// `lightprop plan --fit docs/ablations/planner -o crates/planner/src/model.json --force`.
pub const EMBEDDED_MODEL: &str = include_str!("model.json");

/// Scattering optical depth (albedo x extinction x depth along the light) below which the
/// planner keeps single scattering: light scattered once at mid-depth meets about half the
/// depth again, so at 0.2 under 1 - exp(-0.1) = 10% of it scatters a second time.
pub const MULTIPLE_SCATTERING_MIN_DEPTH: f64 = 0.2;

/// Angular size of a light (degrees) from which soft shadows are a candidate: a penumbra is
/// about this angle times the occluder-receiver distance, 1.7% of it at 1 degree (the sun
/// subtends 0.53 degrees).
pub const SOFT_SHADOW_MIN_DEG: f64 = 1.0;

/// Predicted FLIPs within this fraction of the least are ties, and the fastest of them is
/// taken where the planner minimizes FLIP (a time budget, or an error budget nothing meets):
/// the sweep's differences that small are within its truths' noise (docs/planner.md).
pub const FLIP_TIE: f64 = 0.1;

/// The error budget (mean FLIP) when neither budget is given.
pub const DEFAULT_ERROR_BUDGET: f64 = 0.02;

/// The embedded model.
pub fn embedded_model() -> Model {
    Model::parse(EMBEDDED_MODEL, "<embedded crates/planner/src/model.json>")
        .unwrap_or_else(|e| unreachable!("the embedded model is tested to parse: {e}"))
}

/// The scattering model asked for.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum, Serialize)]
pub enum Scattering {
    /// Multiple scattering where the medium's scattering optical depth reaches
    /// [`MULTIPLE_SCATTERING_MIN_DEPTH`], else single.
    #[default]
    Auto,
    /// Single scattering (the pipelines the planner's sweep measured).
    Single,
    /// The cone model of multiple scattering.
    Multiple,
}

/// The shadows asked for.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum, Serialize)]
pub enum Shadows {
    /// Soft where a light subtends [`SOFT_SHADOW_MIN_DEG`] or more, else hard.
    #[default]
    Auto,
    /// Hard shadows.
    Hard,
    /// Soft shadows.
    Soft,
}

/// What to plan for.
#[derive(Clone, Debug, PartialEq)]
pub struct Request {
    /// Image size.
    pub size: (u32, u32),
    /// Most mean FLIP against the path tracer.
    pub error_budget: Option<f64>,
    /// Most frame ms (on the adapter the model was measured on).
    pub time_budget: Option<f64>,
    /// Scattering model.
    pub scattering: Scattering,
    /// Shadows.
    pub shadows: Shadows,
}

impl Request {
    /// Auto everything, no budget given, at `size`.
    pub fn new(size: (u32, u32)) -> Request {
        Request {
            size,
            error_budget: None,
            time_budget: None,
            scattering: Scattering::Auto,
            shadows: Shadows::Auto,
        }
    }
}

/// One choice and why.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Decision {
    /// What was chosen (`pipeline`, `scattering`, ...).
    pub what: &'static str,
    /// The choice.
    pub choice: String,
    /// Why.
    pub why: String,
}

/// One configuration the planner weighed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Candidate {
    /// Its parameters.
    pub config: Config,
    /// With multiple scattering.
    pub multiple: bool,
    /// With soft shadows.
    pub soft: bool,
    /// Predicted frame ms.
    pub predicted_ms: f64,
    /// Predicted mean FLIP.
    pub predicted_flip: f64,
    /// Why the scene rules it out, if it does.
    pub pruned: Option<String>,
}

/// A plan: the pipeline, its parameters and the reasons.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Plan {
    /// The scene's file.
    pub scene: String,
    /// The image size planned for.
    pub size: (u32, u32),
    /// What was read from the scene.
    pub features: Features,
    /// The embedded pipeline chosen (`mixed_hard.ron`).
    pub pipeline: &'static str,
    /// Its parameters.
    pub config: Config,
    /// With multiple scattering.
    pub multiple: bool,
    /// With soft shadows.
    pub soft: bool,
    /// Predicted frame ms.
    pub predicted_ms: f64,
    /// Predicted mean FLIP against the physical truth.
    pub predicted_flip: f64,
    /// Each choice and why.
    pub decisions: Vec<Decision>,
    /// Every configuration weighed, in the model's order.
    pub candidates: Vec<Candidate>,
    /// The pipeline file's text with the parameters set.
    pub text: String,
    /// The model's source and adapter.
    pub model: String,
}

/// Why a plan could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    #[error(
        "the planner model has no {0} measurements; refit it from a sweep with such scenes (lightprop plan --fit, docs/planner.md)"
    )]
    NoModel(&'static str),
    #[error("{0}")]
    Pipeline(String),
}

fn fmt_num(v: f64) -> String {
    // `1.0`, `0.5`: RON floats, as the pipeline files write them.
    format!("{v:?}")
}

/// The embedded pipeline for meshes / multiple scattering / soft shadows, and a note when the
/// combination has none.
fn pipeline_for(meshes: bool, multiple: bool, soft: bool) -> (&'static str, Option<&'static str>) {
    match (meshes, multiple, soft) {
        (false, false, false) => ("volume_hard.ron", None),
        (false, true, false) => ("volume_multiple.ron", None),
        (false, false, true) => ("volume_soft.ron", None),
        (false, true, true) => (
            "volume_soft.ron",
            Some(
                "no embedded pipeline has soft shadows and multiple scattering for volumes alone: soft shadows kept, single scattering",
            ),
        ),
        (true, false, false) => ("mixed_hard.ron", None),
        (true, true, false) => ("mixed_multiple.ron", None),
        (true, false, true) => ("mixed_soft.ron", None),
        (true, true, true) => ("mixed_soft_multiple.ron", None),
    }
}

/// Plans `scene` (with `features`) under `request` with `model` and the suite's `gains`.
pub fn plan(
    scene: &Scene,
    features: &Features,
    model: &Model,
    gains: &Gains,
    request: &Request,
) -> Result<Plan, PlanError> {
    let meshes = features.has_meshes();
    let mut decisions = Vec::new();
    decisions.push(Decision {
        what: "polygon passes",
        choice: if meshes { "mixed_*" } else { "volume_*" }.to_owned(),
        why: if meshes {
            format!(
                "{} opaque and {} semi-transparent mesh(es): the prepass and surface passes run",
                features.opaque_meshes, features.semi_transparent_meshes
            )
        } else {
            "no meshes: polygon passes pruned".to_owned()
        },
    });
    let tau = features.scattering_depth();
    let thick = tau >= MULTIPLE_SCATTERING_MIN_DEPTH;
    let widest = features.largest_light_deg();
    let soft_candidate = widest >= SOFT_SHADOW_MIN_DEG;
    // The variants the request and the rules leave: both where the feature is a candidate
    // and the request is auto, and the budget then decides between them below.
    let multiple_options: &[bool] = match request.scattering {
        Scattering::Single => &[false],
        Scattering::Multiple => &[true],
        Scattering::Auto if thick => &[false, true],
        Scattering::Auto => &[false],
    };
    let soft_options: &[bool] = match request.shadows {
        Shadows::Hard => &[false],
        Shadows::Soft => &[true],
        Shadows::Auto if soft_candidate => &[false, true],
        Shadows::Auto => &[false],
    };

    let class = if meshes {
        "scene-with-meshes"
    } else {
        "volume-only scene"
    };
    let err = model.error_fit(meshes).ok_or(PlanError::NoModel(class))?;
    if model.time_fit(model::base_family(meshes)).is_none() {
        return Err(PlanError::NoModel(class));
    }
    // Against the physical truth: where multiple scattering is a candidate, single
    // scattering leaves out the light scattered more than once (the suite's single gap).
    let gap = if thick {
        gains.single_gap.ratio(tau, meshes)
    } else {
        1.0
    };
    let (m_ratio, s_ratio) = (
        gains.multiple.ratio(tau, meshes),
        gains.soft.ratio(widest, meshes),
    );
    // The sweep model's prediction of each configuration, which every variant scales.
    let base: Vec<(Config, f64, f64)> = err
        .effects
        .iter()
        .map(|(config, _)| {
            let ms = model.predict_ms(features, config, request.size);
            let flip = model.predict_flip(features, config);
            ms.zip(flip)
                .map(|(ms, flip)| (*config, ms, flip))
                .ok_or(PlanError::NoModel(class))
        })
        .collect::<Result<_, _>>()?;
    // No embedded pipeline has both for volumes alone (pipeline_for): auto, weighing either,
    // does not weigh the combination (asked for both, it renders with the note).
    let weighing = multiple_options.len() > 1 || soft_options.len() > 1;
    let mut candidates = Vec::new();
    for &multiple in multiple_options {
        for &soft in soft_options {
            if !meshes && multiple && soft && weighing {
                continue;
            }
            for &(config, base_ms, base_flip) in &base {
                let pruned = (!meshes && config.eye_scale != 1.0)
                    .then(|| "no meshes, no hard edges: supersampling pruned".to_owned());
                let (mut ms, mut flip) = (base_ms, base_flip * gap);
                if multiple {
                    ms *= gains.multiple.time_ratio;
                    flip *= m_ratio;
                }
                if soft && soft_candidate {
                    ms *= gains.soft.time_ratio;
                    flip *= s_ratio;
                }
                candidates.push(Candidate {
                    config,
                    multiple,
                    soft,
                    predicted_ms: ms,
                    predicted_flip: flip,
                    pruned,
                });
            }
        }
    }
    let (chosen, why) = choose(&candidates, request).ok_or(PlanError::NoModel(class))?;
    let c = candidates[chosen].clone();
    let (multiple, soft) = (c.multiple, c.soft);
    // What a weighed feature is predicted to buy, and from what.
    let weighed = |ratio: f64, g: &GainFit, against: &str| {
        format!(
            "predicted at {ratio:.2}x {against} for {:.1}x the time (fitted on {} suite scenes, leave-one-out rms {:.2} in ln, the mean alone {:.2}); the budget chose between them with the parameters",
            g.time_ratio, g.scenes, g.loo_rms_ln, g.loo_rms_ln_mean
        )
    };
    decisions.push(Decision {
        what: "scattering",
        choice: if multiple { "multiple" } else { "single" }.into(),
        why: match request.scattering {
            Scattering::Single => {
                format!("asked (--scattering single); scattering optical depth {tau:.3}")
            }
            Scattering::Multiple => {
                format!("asked (--scattering multiple); scattering optical depth {tau:.3}")
            }
            Scattering::Auto if thick => format!(
                "scattering optical depth (albedo x extinction x depth along the light) {tau:.3} >= {MULTIPLE_SCATTERING_MIN_DEPTH}: multiple scattering is {}",
                weighed(
                    m_ratio,
                    &gains.multiple,
                    "single scattering's FLIP against full transport"
                )
            ),
            Scattering::Auto => format!(
                "scattering optical depth (albedo x extinction x depth along the light) {tau:.3} < {MULTIPLE_SCATTERING_MIN_DEPTH}: multiple scattering pruned, little light scatters twice"
            ),
        },
    });
    decisions.push(Decision {
        what: "shadows",
        choice: if soft { "soft" } else { "hard" }.into(),
        why: match request.shadows {
            Shadows::Hard => "asked (--shadows hard)".into(),
            Shadows::Soft if soft_candidate => {
                format!("asked (--shadows soft); widest light {widest:.2} deg")
            }
            Shadows::Soft => {
                "asked (--shadows soft); no light has extent, so it renders as hard shadows".into()
            }
            Shadows::Auto if features.lights.iter().all(|l| l.angular_deg == 0.0) => format!(
                "{} light(s) without extent ({}): soft shadows pruned",
                features.lights.len(),
                features
                    .lights
                    .iter()
                    .map(|l| l.kind)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            Shadows::Auto if soft_candidate => format!(
                "an area light subtends {widest:.2} deg >= {SOFT_SHADOW_MIN_DEG}: soft shadows are {}",
                weighed(
                    s_ratio,
                    &gains.soft,
                    "hard shadows' FLIP against the area-light truth"
                )
            ),
            Shadows::Auto => format!(
                "the widest area light subtends {widest:.2} deg < {SOFT_SHADOW_MIN_DEG}: soft shadows pruned"
            ),
        },
    });
    let (pipeline, note) = pipeline_for(meshes, multiple, soft);
    decisions.push(Decision {
        what: "pipeline",
        choice: pipeline.to_owned(),
        why: note.map_or_else(
            || "the embedded pipeline with these passes".to_owned(),
            str::to_owned,
        ),
    });
    decisions.push(Decision {
        what: "parameters",
        choice: format!(
            "spacing VoxelSpacing({}), light scale {}, eye scale {}",
            fmt_num(c.config.spacing),
            fmt_num(c.config.light_scale),
            fmt_num(c.config.eye_scale)
        ),
        why,
    });
    decisions.push(Decision {
        what: "prediction",
        choice: "against the physical truth".into(),
        why: format!(
            "the planner's sweep measured {} against single scattering; the suite's fitted ratios ({}) carry it to full transport{} and to the multiple-scattering and soft-shadow pipelines (their FLIP and time ratios)",
            model::base_family(meshes),
            gains.source,
            if thick {
                format!(" (single scattering predicted at {gap:.2}x its single-scattering FLIP)")
            } else {
                String::new()
            }
        ),
    });
    let text = pipeline_text(pipeline, &c.config, scene, model)?;
    Ok(Plan {
        scene: scene.source_name.clone(),
        size: request.size,
        features: features.clone(),
        pipeline,
        config: c.config,
        multiple,
        soft,
        predicted_ms: c.predicted_ms,
        predicted_flip: c.predicted_flip,
        decisions,
        candidates,
        text,
        model: format!("{} ({})", model.source, model.adapter),
    })
}

/// The index of the chosen candidate and why: the least predicted time within the error budget
/// (and the time budget, when given); with only a time budget, the least predicted FLIP
/// within it. When nothing fits, the most accurate (error budget) or the fastest (time budget).
/// "Least FLIP" takes the fastest of the candidates within [`FLIP_TIE`] of the least.
pub fn choose(candidates: &[Candidate], request: &Request) -> Option<(usize, String)> {
    let open: Vec<usize> = (0..candidates.len())
        .filter(|&i| candidates[i].pruned.is_none())
        .collect();
    let by = |key: fn(&Candidate) -> f64, set: &[usize]| {
        set.iter()
            .copied()
            .min_by(|&a, &b| key(&candidates[a]).total_cmp(&key(&candidates[b])))
    };
    let ms = |c: &Candidate| c.predicted_ms;
    // The least FLIP, ties (within FLIP_TIE) to the fastest.
    let least_flip = |set: &[usize]| {
        let least = set
            .iter()
            .map(|&i| candidates[i].predicted_flip)
            .fold(f64::INFINITY, f64::min);
        let ties: Vec<usize> = set
            .iter()
            .copied()
            .filter(|&i| candidates[i].predicted_flip <= least * (1.0 + FLIP_TIE))
            .collect();
        by(ms, &ties)
    };
    let in_time: Vec<usize> = match request.time_budget {
        Some(t) => open
            .iter()
            .copied()
            .filter(|&i| candidates[i].predicted_ms <= t)
            .collect(),
        None => open.clone(),
    };
    match (request.error_budget, request.time_budget) {
        (None, Some(t)) => match least_flip(&in_time) {
            Some(i) => Some((
                i,
                format!(
                    "the least predicted FLIP within the time budget {t} ms (ties within 10% to the fastest)"
                ),
            )),
            None => by(ms, &open).map(|i| {
                (
                    i,
                    format!("no candidate is predicted within {t} ms: the fastest"),
                )
            }),
        },
        (e, t) => {
            let budget = e.unwrap_or(DEFAULT_ERROR_BUDGET);
            let given = if e.is_some() { "" } else { " (the default)" };
            let fits: Vec<usize> = in_time
                .iter()
                .copied()
                .filter(|&i| candidates[i].predicted_flip <= budget)
                .collect();
            if let Some(i) = by(ms, &fits) {
                let t = t.map_or(String::new(), |t| format!(" and {t} ms"));
                return Some((
                    i,
                    format!("the least predicted time within FLIP {budget}{given}{t}"),
                ));
            }
            match t {
                Some(t) => least_flip(&in_time)
                    .map(|i| {
                        (
                            i,
                            format!(
                                "no candidate is predicted within FLIP {budget} and {t} ms: the least FLIP within {t} ms (ties within 10% to the fastest)"
                            ),
                        )
                    })
                    .or_else(|| {
                        by(ms, &open).map(|i| {
                            (i, format!("no candidate is predicted within {t} ms: the fastest"))
                        })
                    }),
                None => least_flip(&open).map(|i| {
                    (
                        i,
                        format!(
                            "no candidate is predicted within FLIP {budget}{given}: the least FLIP (ties within 10% to the fastest)"
                        ),
                    )
                }),
            }
        }
    }
}

/// The embedded `pipeline` with `config` set (`nodes.plan.spacing`, `buffers.light.scale`,
/// `buffers.eye.scale`), under a comment saying where it came from; checked to parse.
pub fn pipeline_text(
    pipeline: &str,
    config: &Config,
    scene: &Scene,
    model: &Model,
) -> Result<String, PlanError> {
    let (_, text) = EMBEDDED_PIPELINES
        .iter()
        .find(|(n, _)| *n == pipeline)
        .ok_or_else(|| PlanError::Pipeline(format!("no embedded pipeline `{pipeline}`")))?;
    let mut text = (*text).to_owned();
    for (path, value) in [
        (
            "nodes.plan.spacing",
            format!("VoxelSpacing({})", fmt_num(config.spacing)),
        ),
        ("buffers.light.scale", fmt_num(config.light_scale)),
        ("buffers.eye.scale", fmt_num(config.eye_scale)),
    ] {
        let p = ParamPath::parse(path).map_err(PlanError::Pipeline)?;
        text = p
            .apply(&text, &value)
            .map_err(|e| PlanError::Pipeline(format!("pipelines/{pipeline}: {path}: {e}")))?;
    }
    let header = format!(
        "// Written by `lightprop plan` for {}: pipelines/{pipeline} with nodes.plan.spacing,\n// buffers.light.scale and buffers.eye.scale set by the planner's model ({}).\n",
        scene.source_name, model.source
    );
    let text = header + &text;
    PipelineFile::parse(&format!("<planned pipelines/{pipeline}>"), &text)
        .map_err(|e| PlanError::Pipeline(e.to_string()))?;
    Ok(text)
}

impl Plan {
    /// The human-readable table: features, choices and why, the candidates.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let f = &self.features;
        let _ = writeln!(s, "lightprop plan");
        let _ = writeln!(s, "  scene     {}", self.scene);
        let _ = writeln!(s, "  size      {}x{}", self.size.0, self.size.1);
        let _ = writeln!(s, "  model     {}", self.model);
        let _ = writeln!(s, "features");
        let _ = writeln!(
            s,
            "  meshes    {} opaque, {} semi-transparent",
            f.opaque_meshes, f.semi_transparent_meshes
        );
        for (i, l) in f.lights.iter().enumerate() {
            let _ = writeln!(s, "  light {i}   {}, {:.2} deg", l.kind, l.angular_deg);
        }
        match &f.medium {
            None => {
                let _ = writeln!(s, "  medium    none");
            }
            Some(m) => {
                let _ = writeln!(
                    s,
                    "  medium    occupancy {:.3} of voxels ({:.3} of bricks), mean extinction {:.3}, mean albedo {:.3}, depth along the light {:.3}",
                    m.occupancy, m.brick_occupancy, m.mean_extinction, m.mean_albedo, m.depth
                );
                let _ = writeln!(
                    s,
                    "            scattering optical depth {:.3}, extinction cv {:.3}",
                    m.scattering_depth, m.extinction_cv
                );
            }
        }
        let _ = writeln!(
            s,
            "  slicing   {} of {} slices at VoxelSpacing(1.0) hold medium; their rectangles cover {:.1}% of the image",
            f.slices_at_voxel,
            f.planned_slices,
            100.0 * f.coverage
        );
        let _ = writeln!(s, "choices");
        let _ = writeln!(s, "  {:<15} {:<60} why", "what", "choice");
        for d in &self.decisions {
            let _ = writeln!(s, "  {:<15} {:<60} {}", d.what, d.choice, d.why);
        }
        let _ = writeln!(
            s,
            "  predicted       {:.1} ms, FLIP {:.4} (on the model's adapter)",
            self.predicted_ms, self.predicted_flip
        );
        let _ = writeln!(s, "candidates");
        let _ = writeln!(
            s,
            "    {:<10} {:<7} {:>8} {:>6} {:>6} {:>12} {:>9}  pruned",
            "scattering", "shadows", "spacing", "light", "eye", "predicted ms", "FLIP"
        );
        for c in &self.candidates {
            let chosen =
                c.config == self.config && c.multiple == self.multiple && c.soft == self.soft;
            let mark = if chosen { "*" } else { " " };
            let _ = writeln!(
                s,
                "  {mark} {:<10} {:<7} {:>8} {:>6} {:>6} {:>12.1} {:>9.4}  {}",
                if c.multiple { "multiple" } else { "single" },
                if c.soft { "soft" } else { "hard" },
                fmt_num(c.config.spacing),
                fmt_num(c.config.light_scale),
                fmt_num(c.config.eye_scale),
                c.predicted_ms,
                c.predicted_flip,
                c.pruned.as_deref().unwrap_or("")
            );
        }
        s
    }
}

/// Features of each scene of a sweep's `results`, read from the scene files (named relative
/// to the sweep file, which is relative to `root`: the folder the sweep ran in).
pub fn sweep_features(
    results: &Results,
    root: &Path,
) -> Result<BTreeMap<String, Features>, String> {
    let sweep_dir = root.join(Path::new(&results.sweep).parent().unwrap_or(Path::new("")));
    let mut out = BTreeMap::new();
    for row in &results.rows {
        if out.contains_key(&row.scene) {
            continue;
        }
        let path = sweep_dir.join(&row.scene);
        let scene = Scene::load(&path).map_err(|e| {
            format!(
                "scene `{}` of sweep `{}` (looked for at {}): {e}; run the fit from the folder the sweep ran in",
                row.scene,
                results.sweep,
                path.display()
            )
        })?;
        let medium = Medium::from_scene(&scene).map_err(|e| format!("{}: {e}", path.display()))?;
        out.insert(
            row.scene.clone(),
            Features::of(&scene, &medium, results.settings.size),
        );
    }
    Ok(out)
}

/// Fits a model from a sweep's results (scene files read from `root`), leaving out the scenes
/// in `leave_out`.
pub fn fit(
    results: &Results,
    features: &BTreeMap<String, Features>,
    source: &str,
    leave_out: &[&str],
) -> Result<Model, String> {
    let samples: Vec<Sample> = Sample::all(results)?
        .into_iter()
        .filter(|s| !leave_out.contains(&s.scene.as_str()))
        .collect();
    let adapter = results
        .rows
        .iter()
        .find(|r| !r.is_reference())
        .map_or_else(String::new, |r| r.adapter.clone());
    Model::fit(&samples, features, source, &adapter)
}

#[cfg(test)]
mod tests;
