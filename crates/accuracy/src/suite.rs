//! Runs a draw: every pipeline family that applies to each scene, against the reference's
//! three truths, and every feature's claim on every scene.
use crate::draw::{DrawFacts, DrawnScene, draw, scene_ron};
use anyhow::{Context, Result, bail};
use lightprop_gpu::GpuContext;
use lightprop_metrics::{HdrImage, Tonemap, compare};
use lightprop_reference::{Mode, ReferenceCache, RenderSettings};
use lightprop_renderer::{EMBEDDED_PIPELINES, PipelineFile, RenderOptions, Renderer};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The first line of every report `lightprop accuracy` writes.
pub const ACCURACY_MARKER: &str = "<!-- lightprop accuracy report (crates/accuracy) -->";

/// The feature families, in report order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Feature {
    Hard,
    Soft,
    Multiple,
    SoftMultiple,
    /// Multiple scattering without the light bounced off surfaces (mixed_multiple without
    /// its `SurfaceBounce` node); mixed scenes only.
    MultipleNoBounce,
}

pub const FEATURES: [Feature; 5] = [
    Feature::Hard,
    Feature::Soft,
    Feature::Multiple,
    Feature::SoftMultiple,
    Feature::MultipleNoBounce,
];

impl Feature {
    pub fn suffix(self) -> &'static str {
        match self {
            Feature::Hard => "hard",
            Feature::Soft => "soft",
            Feature::Multiple => "multiple",
            Feature::SoftMultiple => "soft_multiple",
            Feature::MultipleNoBounce => "multiple_no_bounce",
        }
    }
    /// Whether the family models multiple scattering (then its truth is full transport).
    pub fn multiple(self) -> bool {
        matches!(
            self,
            Feature::Multiple | Feature::SoftMultiple | Feature::MultipleNoBounce
        )
    }
    /// Whether the family models area lights.
    pub fn soft(self) -> bool {
        matches!(self, Feature::Soft | Feature::SoftMultiple)
    }
}

/// The pipeline of `feature` for a scene with or without meshes, if the project ships one
/// (`pipelines/<volume|mixed>_<feature>.ron`, as embedded in the binary).
pub fn pipeline_for(feature: Feature, mixed: bool) -> Option<&'static str> {
    let prefix = if mixed { "mixed" } else { "volume" };
    let file = format!("{prefix}_{}.ron", feature.suffix());
    EMBEDDED_PIPELINES
        .iter()
        .find(|(n, _)| *n == file)
        .map(|(n, _)| n.trim_end_matches(".ron"))
}

/// Which families run on a scene: hard and multiple always (every drawn scene has a medium),
/// the soft ones where a light has an area.
pub fn families(facts: &DrawFacts) -> Vec<(Feature, &'static str)> {
    FEATURES
        .iter()
        .filter(|f| !f.soft() || facts.has_area_light())
        .filter_map(|&f| pipeline_for(f, facts.has_meshes()).map(|p| (f, p)))
        .collect()
}

/// The reference's truths.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Truth {
    /// `reference --mode single`.
    Single,
    /// `reference --mode multiple`: full transport.
    Full,
    /// `reference --mode multiple --surface-bounces 0`.
    SurfaceDirect,
}

pub const TRUTHS: [Truth; 3] = [Truth::Single, Truth::Full, Truth::SurfaceDirect];

impl Truth {
    pub fn label(self) -> &'static str {
        match self {
            Truth::Single => "single",
            Truth::Full => "full",
            Truth::SurfaceDirect => "surface-bounces 0",
        }
    }
    /// The reference settings of this truth.
    pub fn settings(self, size: (u32, u32), spp: u32, seed: u64) -> RenderSettings {
        RenderSettings {
            width: size.0,
            height: size.1,
            mode: if self == Truth::Single {
                Mode::Single
            } else {
                Mode::Multiple
            },
            spp,
            seed,
            surface_bounces: (self == Truth::SurfaceDirect).then_some(0),
            ..RenderSettings::default()
        }
    }
}

/// What a suite run is asked to do.
#[derive(Clone, Debug)]
pub struct AccuracyOptions {
    pub seed: u64,
    pub count: u32,
    pub size: (u32, u32),
    /// Samples per pixel of every truth.
    pub spp: u32,
    /// Frames per pipeline render; the time per frame is the median of the frames after
    /// the first (which pays for lazy shader compiles), or the one frame.
    pub frames: u32,
    /// Render the full-transport truth a second time (seed 2) and report the FLIP between
    /// the two: the truths' own noise.
    pub noise: bool,
    pub out: PathBuf,
    pub force: bool,
    pub cache: ReferenceCache,
    pub assets: PathBuf,
    /// The command line, for the report.
    pub command: Option<String>,
    /// Print a line per scene on stderr.
    pub progress: bool,
}

impl AccuracyOptions {
    /// The small draw: 8 scenes at 64x64, 128 spp, seed 1, one frame per render.
    pub fn small(out: impl Into<PathBuf>) -> Self {
        AccuracyOptions {
            seed: 1,
            count: 8,
            size: (64, 64),
            spp: 128,
            frames: 1,
            noise: false,
            out: out.into(),
            force: false,
            cache: ReferenceCache::with_default_dir(),
            assets: crate::draw::default_assets_dir(),
            command: None,
            progress: false,
        }
    }
}

/// One image against one truth.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Score {
    pub flip: f64,
    pub rmse: f64,
    /// Mean luminance of the image over the truth's.
    pub mean_ratio: f64,
}

/// One pipeline on one scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    pub scene: String,
    pub feature: Feature,
    pub pipeline: String,
    /// Median warm frame, ms (wall clock of the frame graph's execute).
    pub frame_ms: f64,
    /// NaN or infinite values in the image.
    pub nonfinite: u64,
    /// Clusters of polygons in regions 1, 2 and 3 (before, inside, after the slices).
    pub regions: [u32; 3],
    /// Against each truth (`None` where the render failed).
    pub single: Option<Score>,
    pub full: Option<Score>,
    pub surface_direct: Option<Score>,
    /// Why the render failed, if it did.
    pub error: Option<String>,
}

impl Row {
    pub fn score(&self, t: Truth) -> Option<Score> {
        match t {
            Truth::Single => self.single,
            Truth::Full => self.full,
            Truth::SurfaceDirect => self.surface_direct,
        }
    }
    /// The truth the family models: full transport for the multiple families, single
    /// scattering for the others.
    pub fn own_truth(&self) -> Truth {
        if self.feature.multiple() {
            Truth::Full
        } else {
            Truth::Single
        }
    }
}

/// One truth of one scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TruthInfo {
    pub truth: Truth,
    pub seconds: f64,
    pub from_cache: bool,
    pub mean_rel_std_error: f32,
    pub nonfinite: u64,
    /// For the surface-bounces-0 truth of a scene without surfaces: it is the full one
    /// (identical by construction, `crates/reference` tests it), not rendered again.
    pub same_as_full: bool,
}

/// One scene of the draw.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneResult {
    pub id: String,
    pub facts: DrawFacts,
    pub truths: Vec<TruthInfo>,
    /// FLIP between the full-transport truth and the same at seed 2 (with `noise`).
    pub noise_flip: Option<f64>,
    pub rows: Vec<Row>,
}

/// A feature's claim on one scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Claim {
    /// `claim.scene`, e.g. `multiple_no_worse_than_single.s1-03`.
    pub id: String,
    pub claim: String,
    pub scene: String,
    pub pass: bool,
    /// The claimed side's value (a FLIP, or the count of non-finite values).
    pub value: f64,
    /// What it is held against (the other side's FLIP, or 0).
    pub against: f64,
    pub detail: String,
}

/// A whole run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AccuracyReport {
    pub seed: u64,
    pub count: u32,
    pub size: (u32, u32),
    pub spp: u32,
    pub frames: u32,
    pub adapter: String,
    pub command: Option<String>,
    pub seconds: f64,
    pub reference_seconds: f64,
    pub scenes: Vec<SceneResult>,
    pub claims: Vec<Claim>,
}

impl AccuracyReport {
    pub fn failed(&self) -> impl Iterator<Item = &Claim> {
        self.claims.iter().filter(|c| !c.pass)
    }
}

/// Refuses an output folder that exists and holds anything, unless `force`; creates it.
pub fn prepare_output(out: &Path, force: bool) -> Result<()> {
    if out.as_os_str().is_empty() {
        bail!("the output folder is empty; give -o a folder, e.g. -o target/accuracy");
    }
    if out.exists() && !out.is_dir() {
        bail!(
            "{} exists and is not a folder; give -o a folder (it is created when missing)",
            out.display()
        );
    }
    if out.is_dir() && !force {
        let mut entries = std::fs::read_dir(out)
            .with_context(|| format!("reading the folder {}", out.display()))?;
        if entries.next().is_some() {
            bail!(
                "{} holds files already; pick a new or empty folder, or pass --force to overwrite \
                 what the suite writes there",
                out.display()
            );
        }
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    Ok(())
}

/// Writes the draw's scenes as `<dir>/<id>.ron` (refusing to overwrite without `force`).
pub fn write_scenes(scenes: &[DrawnScene], dir: &Path, force: bool) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut written = Vec::new();
    for s in scenes {
        let path = dir.join(format!("{}.ron", s.id));
        let text = scene_ron(&s.scene, dir)?;
        lightprop_io::write_file(&path, text.as_bytes(), force)
            .with_context(|| format!("writing {}", path.display()))?;
        written.push(path);
    }
    Ok(written)
}

fn nonfinite(img: &HdrImage) -> u64 {
    img.data
        .iter()
        .flat_map(|p| p.iter())
        .filter(|v| !v.is_finite())
        .count() as u64
}

fn luminance_mean(img: &HdrImage) -> f64 {
    let m = img.mean();
    0.2126 * m[0] + 0.7152 * m[1] + 0.0722 * m[2]
}

fn score(img: &HdrImage, truth: &HdrImage) -> Result<Score> {
    let m = compare(img, truth, Tonemap::Aces, 0.0)?;
    let t = luminance_mean(truth);
    Ok(Score {
        flip: m.flip_mean,
        rmse: m.rmse,
        mean_ratio: if t > 0.0 {
            luminance_mean(img) / t
        } else {
            f64::NAN
        },
    })
}

/// Renders every truth the run would need into the cache (no GPU): lets a caller fill the
/// cache on the CPU before it takes the GPU. Returns the seconds each scene's truths took.
pub fn prefetch_truths(opts: &AccuracyOptions) -> Result<Vec<(String, f64)>> {
    let scenes = draw(opts.seed, 0, opts.count, &opts.assets)?;
    let mut out = Vec::new();
    for s in &scenes {
        let t0 = Instant::now();
        for t in TRUTHS {
            if t == Truth::SurfaceDirect && !s.facts.has_meshes() {
                continue;
            }
            opts.cache
                .get_or_render(&s.scene, &t.settings(opts.size, opts.spp, 1), None)
                .with_context(|| format!("{}: the {} truth", s.id, t.label()))?;
        }
        if opts.noise {
            opts.cache
                .get_or_render(
                    &s.scene,
                    &Truth::Full.settings(opts.size, opts.spp, 2),
                    None,
                )
                .with_context(|| format!("{}: the full truth at seed 2", s.id))?;
        }
        out.push((s.id.clone(), t0.elapsed().as_secs_f64()));
    }
    Ok(out)
}

/// Renders `pipeline` on the scene: the image, the median warm frame and the regions.
fn render_pipeline(
    gpu: &GpuContext,
    s: &DrawnScene,
    pipeline: &str,
    size: (u32, u32),
    frames: u32,
) -> Result<(HdrImage, f64, [u32; 3])> {
    let file = format!("{pipeline}.ron");
    let (_, text) = EMBEDDED_PIPELINES
        .iter()
        .find(|(n, _)| *n == file)
        .with_context(|| format!("no embedded pipeline {file}"))?;
    let pf = PipelineFile::parse(&format!("<embedded pipelines/{file}>"), text)?;
    let mut r = Renderer::new(
        gpu,
        s.scene.clone(),
        &pf,
        RenderOptions {
            size,
            strict: false,
            keep_alive: Vec::new(),
            volume_bricks: Default::default(),
        },
    )?;
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..frames.max(1) {
        let out = r.render(gpu)?;
        times.push(out.report.frame_ms);
        last = Some(out);
    }
    let out = last.context("no frame rendered")?;
    if times.len() > 1 {
        times.remove(0);
    }
    Ok((
        out.hdr,
        lightprop_ablation::median(&times),
        out.regions.counts.clusters,
    ))
}

/// Runs the draw and writes the report into `opts.out` (see `report`); failed claims are in
/// the report, not errors.
pub fn run(gpu: &GpuContext, opts: &AccuracyOptions) -> Result<AccuracyReport> {
    prepare_output(&opts.out, opts.force)?;
    if opts.count == 0 {
        bail!("--count must be at least 1");
    }
    let start = Instant::now();
    let scenes = draw(opts.seed, 0, opts.count, &opts.assets)?;
    write_scenes(&scenes, &opts.out.join("scenes"), true)?;
    let mut results = Vec::new();
    let mut reference_seconds = 0.0;
    for s in &scenes {
        let t0 = Instant::now();
        let mut truths: Vec<(Truth, HdrImage)> = Vec::new();
        let mut infos = Vec::new();
        for t in TRUTHS {
            if t == Truth::SurfaceDirect && !s.facts.has_meshes() {
                let full = truths
                    .iter()
                    .find(|(k, _)| *k == Truth::Full)
                    .map(|(_, i)| i.clone())
                    .context("the full truth comes first")?;
                infos.push(TruthInfo {
                    truth: t,
                    seconds: 0.0,
                    from_cache: true,
                    mean_rel_std_error: infos
                        .last()
                        .map_or(0.0, |i: &TruthInfo| i.mean_rel_std_error),
                    nonfinite: nonfinite(&full),
                    same_as_full: true,
                });
                truths.push((t, full));
                continue;
            }
            let r = opts
                .cache
                .get_or_render(&s.scene, &t.settings(opts.size, opts.spp, 1), None)
                .with_context(|| format!("{}: the {} truth", s.id, t.label()))?;
            infos.push(TruthInfo {
                truth: t,
                seconds: r.entry.elapsed_s,
                from_cache: r.from_cache,
                mean_rel_std_error: r.entry.mean_rel_std_error,
                nonfinite: nonfinite(&r.image),
                same_as_full: false,
            });
            truths.push((t, r.image));
        }
        let noise_flip = if opts.noise {
            let again = opts
                .cache
                .get_or_render(
                    &s.scene,
                    &Truth::Full.settings(opts.size, opts.spp, 2),
                    None,
                )
                .with_context(|| format!("{}: the full truth at seed 2", s.id))?;
            let full = &truths[1].1;
            Some(compare(&again.image, full, Tonemap::Aces, 0.0)?.flip_mean)
        } else {
            None
        };
        let ref_s = t0.elapsed().as_secs_f64();
        reference_seconds += ref_s;
        let mut rows = Vec::new();
        for (feature, pipeline) in families(&s.facts) {
            let mut row = Row {
                scene: s.id.clone(),
                feature,
                pipeline: pipeline.to_owned(),
                frame_ms: f64::NAN,
                nonfinite: 0,
                regions: [0; 3],
                single: None,
                full: None,
                surface_direct: None,
                error: None,
            };
            match render_pipeline(gpu, s, pipeline, opts.size, opts.frames) {
                Ok((img, ms, regions)) => {
                    row.frame_ms = ms;
                    row.nonfinite = nonfinite(&img);
                    row.regions = regions;
                    for (t, truth) in &truths {
                        let sc = score(&img, truth)?;
                        match t {
                            Truth::Single => row.single = Some(sc),
                            Truth::Full => row.full = Some(sc),
                            Truth::SurfaceDirect => row.surface_direct = Some(sc),
                        }
                    }
                }
                Err(e) => row.error = Some(format!("{e:#}")),
            }
            rows.push(row);
        }
        if opts.progress {
            let flips: Vec<String> = rows
                .iter()
                .map(|r| match r.score(r.own_truth()) {
                    Some(sc) => format!("{} {:.4}", r.pipeline, sc.flip),
                    None => format!("{} failed", r.pipeline),
                })
                .collect();
            eprintln!(
                "accuracy {}: {:?}, tau {:.2}, albedo {:.3}, {} light(s); truths {:.1} s; {}",
                s.id,
                s.facts.medium,
                s.facts.optical_depth,
                s.facts.albedo,
                s.facts.lights.len(),
                ref_s,
                flips.join(", ")
            );
        }
        results.push(SceneResult {
            id: s.id.clone(),
            facts: s.facts.clone(),
            truths: infos,
            noise_flip,
            rows,
        });
    }
    let claims = results.iter().flat_map(claims).collect();
    let report = AccuracyReport {
        seed: opts.seed,
        count: opts.count,
        size: opts.size,
        spp: opts.spp,
        frames: opts.frames,
        adapter: gpu.describe(),
        command: opts.command.clone(),
        seconds: start.elapsed().as_secs_f64(),
        reference_seconds,
        scenes: results,
        claims,
    };
    crate::report::write(&report, &opts.out)?;
    Ok(report)
}

/// Every claim on one scene.
pub fn claims(s: &SceneResult) -> Vec<Claim> {
    let mut out = Vec::new();
    let row = |f: Feature| s.rows.iter().find(|r| r.feature == f);
    let bad_truths: u64 = s.truths.iter().map(|t| t.nonfinite).sum();
    let bad_images: u64 = s.rows.iter().map(|r| r.nonfinite).sum();
    let failed: Vec<&str> = s
        .rows
        .iter()
        .filter(|r| r.error.is_some())
        .map(|r| r.pipeline.as_str())
        .collect();
    out.push(Claim {
        id: format!("finite.{}", s.id),
        claim: "finite".into(),
        scene: s.id.clone(),
        pass: bad_truths + bad_images == 0 && failed.is_empty(),
        value: (bad_truths + bad_images) as f64,
        against: 0.0,
        detail: if failed.is_empty() {
            format!("{bad_images} NaN/Inf values in the renders, {bad_truths} in the truths")
        } else {
            format!("failed to render: {}", failed.join(", "))
        },
    });
    // (claim, the claimed family, the one it must be no worse than, the truth)
    let pairs = [
        (
            "soft_no_worse_than_hard",
            Feature::Soft,
            Feature::Hard,
            Truth::Single,
        ),
        (
            "soft_multiple_no_worse_than_multiple",
            Feature::SoftMultiple,
            Feature::Multiple,
            Truth::Full,
        ),
        (
            "multiple_no_worse_than_single",
            Feature::Multiple,
            Feature::Hard,
            Truth::Full,
        ),
        (
            "soft_multiple_no_worse_than_soft",
            Feature::SoftMultiple,
            Feature::Soft,
            Truth::Full,
        ),
        (
            "bounce_no_worse_than_none",
            Feature::Multiple,
            Feature::MultipleNoBounce,
            Truth::Full,
        ),
    ];
    for (name, claimed, base, truth) in pairs {
        let (Some(a), Some(b)) = (row(claimed), row(base)) else {
            continue;
        };
        let (Some(sa), Some(sb)) = (a.score(truth), b.score(truth)) else {
            continue;
        };
        out.push(Claim {
            id: format!("{name}.{}", s.id),
            claim: name.into(),
            scene: s.id.clone(),
            pass: sa.flip <= sb.flip,
            value: sa.flip,
            against: sb.flip,
            detail: format!(
                "{} FLIP {:.4} against {} {:.4} ({} truth)",
                a.pipeline,
                sa.flip,
                b.pipeline,
                sb.flip,
                truth.label()
            ),
        });
    }
    out
}
