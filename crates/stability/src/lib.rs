//! `lightprop stability`: the known failure modes of half-angle slicing, each rendered on the
//! GPU, measured (a number), held to a stated bound (pass or fail) and pictured where a person
//! would rather look. Writes `report.md`, `results.json`, charts (SVG and PNG) and pictures
//! into one folder; docs/stability.md describes every case.

use anyhow::{Context, Result, anyhow, bail};
use glam::{Quat, Vec3};
use lightprop_ablation::{LineChart, write_atomic, write_line_chart};
use lightprop_gpu::GpuContext;
use lightprop_metrics::{HdrImage, Tonemap, to_srgb8};
use lightprop_reference::{Mode, RenderSettings};
use lightprop_renderer::{EMBEDDED_PIPELINES, PipelineFile};
use lightprop_renderer::{RenderOptions, RenderOutput, Renderer};
use lightprop_scene::{Light, Medium, Scene};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The first line of every report `lightprop stability` writes: a `report.md` without it is
/// the user's, and the folder is not written into without `--force`.
pub const STABILITY_MARKER: &str =
    "<!-- written by `lightprop stability`; regenerate, do not edit -->";

/// `format` of `results.json`.
pub const STABILITY_FORMAT: &str = "lightprop-stability/1";

/// The image side of every case (pixels).
pub const STABILITY_SIZE: u32 = 64;

/// How to run the suite.
#[derive(Clone, Debug)]
pub struct StabilityOptions {
    /// Output folder (created).
    pub out: PathBuf,
    /// Write into a folder that holds files `lightprop stability` did not write.
    pub force: bool,
    /// Fewer steps, counts and samples (well under a minute on lavapipe).
    pub quick: bool,
    /// The command line that regenerates the report, quoted in it.
    pub command: Option<String>,
    /// Print each case as it finishes (stderr).
    pub progress: bool,
}

/// Which way a bound goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Op {
    /// The value must be at most the bound.
    AtMost,
    /// The value must be at least the bound.
    AtLeast,
}

/// One measured number held to a bound.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Check {
    pub name: String,
    pub value: f64,
    pub op: Op,
    pub bound: f64,
    /// Why the bound is where it is.
    pub reason: String,
    /// `value op bound` (a value that is not finite fails).
    pub pass: bool,
}

impl Check {
    /// A check of `value` against `bound`; `pass` follows from them.
    pub fn new(name: impl Into<String>, value: f64, op: Op, bound: f64, reason: &str) -> Check {
        let pass = value.is_finite()
            && match op {
                Op::AtMost => value <= bound,
                Op::AtLeast => value >= bound,
            };
        Check {
            name: name.into(),
            value,
            op,
            bound,
            reason: reason.to_owned(),
            pass,
        }
    }
}

/// A picture of a case: a PNG in the output folder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Picture {
    pub file: String,
    pub caption: String,
}

/// A table of a case's measurements, as the report shows it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Table {
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

/// One case of the suite.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Case {
    /// Short key (`flip`, `banding`, ...).
    pub id: String,
    pub title: String,
    /// What is rendered and what is measured.
    pub what: String,
    /// Every measured number by name.
    pub values: BTreeMap<String, f64>,
    pub checks: Vec<Check>,
    pub table: Table,
    pub pictures: Vec<Picture>,
    /// Chart stems (`<stem>.svg` and `<stem>.png`).
    pub charts: Vec<String>,
    /// Planner warnings seen, errors, remarks.
    pub notes: Vec<String>,
    pub seconds: f64,
    /// Every check passes (and the case ran).
    pub pass: bool,
}

impl Case {
    fn new(id: &str, title: &str, what: &str) -> Case {
        Case {
            id: id.into(),
            title: title.into(),
            what: what.into(),
            values: BTreeMap::new(),
            checks: Vec::new(),
            table: Table::default(),
            pictures: Vec::new(),
            charts: Vec::new(),
            notes: Vec::new(),
            seconds: 0.0,
            pass: false,
        }
    }

    fn check(&mut self, name: impl Into<String>, value: f64, op: Op, bound: f64, reason: &str) {
        self.checks.push(Check::new(name, value, op, bound, reason));
    }

    fn value(&mut self, name: impl Into<String>, v: f64) {
        self.values.insert(name.into(), v);
    }

    fn note(&mut self, n: impl Into<String>) {
        let n = n.into();
        if !self.notes.contains(&n) {
            self.notes.push(n);
        }
    }

    fn warnings(&mut self, what: &str, out: &RenderOutput) {
        for w in &out.plan.warnings {
            self.note(format!("{what}: planner warning: {w}"));
        }
    }
}

/// Everything `results.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StabilityReport {
    pub format: String,
    pub adapter: String,
    pub size: (u32, u32),
    pub quick: bool,
    pub command: Option<String>,
    pub seconds: f64,
    pub passed: usize,
    pub failed: usize,
    pub cases: Vec<Case>,
    /// Cases of the suite's brief that are not built, with why.
    pub left_out: Vec<String>,
}

impl StabilityReport {
    /// Reads `results.json` of a suite's folder.
    pub fn read(dir: &Path) -> Result<StabilityReport> {
        let path = dir.join("results.json");
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("reading {}", path.display()))?;
        let r: StabilityReport =
            serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
        if r.format != STABILITY_FORMAT {
            bail!(
                "{}: format `{}`, expected `{STABILITY_FORMAT}`",
                path.display(),
                r.format
            );
        }
        Ok(r)
    }

    /// The case with this id.
    pub fn case(&self, id: &str) -> Option<&Case> {
        self.cases.iter().find(|c| c.id == id)
    }
}

/// Checks that `out` can take the suite's files: it is a folder or can be created, and holds
/// no `report.md` that `lightprop stability` did not write and no other files unless `force`.
/// Needs no device, so a bad `-o` fails before anything renders.
pub fn prepare_output(out: &Path, force: bool) -> Result<()> {
    if out.as_os_str().is_empty() {
        bail!("the output folder is empty; give -o a folder, e.g. -o target/stability");
    }
    if out.exists() && !out.is_dir() {
        bail!(
            "{} exists and is not a folder; give -o a folder (it is created when missing)",
            out.display()
        );
    }
    if out.is_dir() && !force {
        let report = out.join("report.md");
        match std::fs::read_to_string(&report) {
            Ok(text) if text.starts_with(STABILITY_MARKER) => {}
            Ok(_) => bail!(
                "{} exists and was not written by `lightprop stability`; pass --force to overwrite it",
                report.display()
            ),
            Err(_) => {
                let mut entries = std::fs::read_dir(out)
                    .with_context(|| format!("reading the folder {}", out.display()))?;
                if entries.next().is_some() {
                    bail!(
                        "{} holds files and no report of `lightprop stability`; pick an empty or new folder, or pass --force to write into it",
                        out.display()
                    );
                }
            }
        }
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    Ok(())
}

/// Runs every case and writes the report; returns it (failing bounds are in it, not errors).
pub fn run(gpu: &GpuContext, opts: &StabilityOptions) -> Result<StabilityReport> {
    prepare_output(&opts.out, opts.force)?;
    let start = Instant::now();
    let ctx = Ctx {
        gpu,
        size: (STABILITY_SIZE, STABILITY_SIZE),
        quick: opts.quick,
        dir: opts.out.clone(),
    };
    type CaseFn = fn(&Ctx<'_>, &mut Case) -> Result<()>;
    let cases: [(&str, &str, &str, CaseFn); 9] = [
        (
            "flip",
            "Light across the axis flip (v.l = 0)",
            "A cloud lit by a directional light swept across v.l = 0 in 1 degree steps, the camera fixed: FLIP between neighbouring frames, single and multiple scattering, unmitigated, with the flip blend (a `FlipBlend(degrees: 3.0)` node) and as shipped. A pop is a neighbour FLIP at the flip above the steady change beside it.",
            case_flip,
        ),
        (
            "light",
            "Light grazing, near and inside the medium",
            "A slab of fog (3 x 0.4 x 3) lit at grazing elevations, and a sphere of fog with a point light just outside its box and inside it: FLIP against the path tracer (single scattering) and the planner's warnings.",
            case_light,
        ),
        (
            "optical_depth",
            "Optical depth 0 to 1e4",
            "A homogeneous box of optical depth tau (extinction per unit length, box 1 unit wide) from 0 to 1e4: every pixel finite, the empty medium exactly the background, FLIP against the path tracer.",
            case_optical_depth,
        ),
        (
            "albedo",
            "Albedo 1 with every multiple-scattering model",
            "A cloud of albedo 1 (phase g = -0.3, so back scattering too) through every embedded pipeline with a Scattering node: every pixel finite, no energy blow-up (mean radiance against the path tracer's full multiple scattering, and against the same cloud at albedo 0.99).",
            case_albedo,
        ),
        (
            "banding",
            "Hard-edged and thin media: wood-grain banding",
            "A homogeneous box lit obliquely, against slice count, without and with jittered slab offsets (`SlicePlanner(jitter: true)`): banding = RMS of the luminance error against a 1024-slice render, band-passed (3x3 box mean less 15x15 box mean: pixel noise and smooth bias go, bands stay), over the mean luminance, at 128x128. A slab thinner than the slice spacing: its brightness and banding against the many-slice render, with one and with 4 medium samples per slab (`SlicePlanner(slab_samples: 4)`).",
            case_banding,
        ),
        (
            "polygons",
            "Polygons coplanar with a slice, and thin",
            "A square in fog, perpendicular to the slice axis, moved through a slice plane in steps of D/8 (exactly coplanar in the middle): FLIP between neighbouring positions and against the path tracer when coplanar; a thin box (0.004 thick) in fog against the path tracer.",
            case_polygons,
        ),
        (
            "wide_fov",
            "A very wide field of view",
            "A cloud seen through a perspective camera of 120 to 170 degrees vertical field of view: every pixel finite, FLIP against the path tracer, the planner's warnings.",
            case_wide_fov,
        ),
        (
            "scale",
            "Scale x1e-3 and x1e3",
            "A scene of fog, a floor, a box, a directional and a point light, scaled by 1e-3 and 1e3 (lengths times k, extinction over k, point intensity times k^2): FLIP against the unscaled render, with single and multiple scattering.",
            case_scale,
        ),
        (
            "edges",
            "Polygon edge aliasing",
            "Opaque meshes (a torus over a floor, a thin post) in a cloud at 64x64, the eye passes supersampled 1x, 2x and 3x (the eye buffer class's `scale`; `Resolve` area-filters to the image): FLIP against the path tracer, which averages each pixel over its area, and the frame time against 1x.",
            case_edges,
        ),
    ];
    let mut done = Vec::new();
    for (id, title, what, f) in cases {
        let t = Instant::now();
        let mut case = Case::new(id, title, what);
        let result = f(&ctx, &mut case);
        case.seconds = t.elapsed().as_secs_f64();
        match result {
            Ok(()) => case.pass = !case.checks.is_empty() && case.checks.iter().all(|c| c.pass),
            Err(e) => {
                case.note(format!("error: {e:#}"));
                case.pass = false;
            }
        }
        if opts.progress {
            eprintln!(
                "stability: {:<14} {} ({:.1} s)",
                id,
                if case.pass { "pass" } else { "FAIL" },
                case.seconds
            );
        }
        done.push(case);
    }
    let passed = done.iter().filter(|c| c.pass).count();
    let report = StabilityReport {
        format: STABILITY_FORMAT.into(),
        adapter: gpu.describe(),
        size: ctx.size,
        quick: opts.quick,
        command: opts.command.clone(),
        seconds: start.elapsed().as_secs_f64(),
        passed,
        failed: done.len() - passed,
        cases: done,
        left_out: vec![
            "MSAA of the eye pass: supersampling (the eye class's scale) is built and measured instead; MSAA would shade each medium sample once per pixel but needs a multisampled eye buffer that every per-slice blend and the G-buffer share.".into(),
        ],
    };
    write_outputs(&report, &opts.out)?;
    Ok(report)
}

fn write_outputs(report: &StabilityReport, dir: &Path) -> Result<()> {
    let json = serde_json::to_string_pretty(report)?;
    write_atomic(&dir.join("results.json"), &json)?;
    write_atomic(&dir.join("report.md"), &markdown(report))?;
    Ok(())
}

fn fmt_num(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if !v.is_finite() {
        format!("{v}")
    } else if v.abs() >= 1e4 || v.abs() < 1e-3 {
        format!("{v:.3e}")
    } else if v.abs() >= 100.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.4}")
    }
}

/// The report: the sweep report's style (marker line, settings list, sections with charts and
/// tables).
pub fn markdown(r: &StabilityReport) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "{STABILITY_MARKER}");
    let _ = writeln!(
        md,
        "# Stability suite{}\n",
        if r.quick { " (quick)" } else { "" }
    );
    let _ = writeln!(
        md,
        "- Adapter: {}; the path tracer runs on the CPU.",
        r.adapter
    );
    let _ = writeln!(
        md,
        "- Image {}x{}; FLIP after the ACES tonemap at exposure 0.",
        r.size.0, r.size.1
    );
    let _ = writeln!(
        md,
        "- {} of {} cases pass; {:.1} s in all.",
        r.passed,
        r.cases.len(),
        r.seconds
    );
    if let Some(c) = &r.command {
        let _ = writeln!(md, "- Regenerate: `{c}`");
    }
    let _ = writeln!(
        md,
        "\n| case | result | checks passed | seconds |\n|---|---|---|---|"
    );
    for c in &r.cases {
        let _ = writeln!(
            md,
            "| [{}](#{}) | {} | {} of {} | {:.1} |",
            c.title,
            c.id,
            if c.pass { "pass" } else { "**FAIL**" },
            c.checks.iter().filter(|k| k.pass).count(),
            c.checks.len(),
            c.seconds
        );
    }
    if !r.left_out.is_empty() {
        let _ = writeln!(md, "\nLeft out:\n");
        for l in &r.left_out {
            let _ = writeln!(md, "- {l}");
        }
    }
    for c in &r.cases {
        let _ = writeln!(md, "\n<a id=\"{}\"></a>\n## {}\n", c.id, c.title);
        let _ = writeln!(md, "{}\n", c.what);
        let _ = writeln!(
            md,
            "Result: {}.\n",
            if c.pass { "pass" } else { "**FAIL**" }
        );
        if !c.checks.is_empty() {
            let _ = writeln!(
                md,
                "| check | measured | bound | result | why this bound |\n|---|---|---|---|---|"
            );
            for k in &c.checks {
                let _ = writeln!(
                    md,
                    "| {} | {} | {} {} | {} | {} |",
                    k.name.replace('|', "\\|"),
                    fmt_num(k.value),
                    match k.op {
                        Op::AtMost => "≤",
                        Op::AtLeast => "≥",
                    },
                    fmt_num(k.bound),
                    if k.pass { "pass" } else { "**FAIL**" },
                    k.reason.replace('|', "\\|")
                );
            }
            let _ = writeln!(md);
        }
        for stem in &c.charts {
            let _ = writeln!(md, "![{stem}]({stem}.svg)\n");
        }
        if !c.table.header.is_empty() {
            let _ = writeln!(md, "| {} |", c.table.header.join(" | "));
            let _ = writeln!(md, "|{}", "---|".repeat(c.table.header.len()));
            for row in &c.table.rows {
                let _ = writeln!(md, "| {} |", row.join(" | "));
            }
            let _ = writeln!(md);
        }
        for p in &c.pictures {
            let _ = writeln!(md, "![{}]({})\n\n{}\n", p.caption, p.file, p.caption);
        }
        for n in &c.notes {
            let _ = writeln!(md, "> {}\n", n.replace('\n', " "));
        }
    }
    let _ = writeln!(
        md,
        "The full record, every number by name, is `results.json` in this folder."
    );
    md
}

struct Ctx<'g> {
    gpu: &'g GpuContext,
    size: (u32, u32),
    quick: bool,
    dir: PathBuf,
}

impl Ctx<'_> {
    fn renderer(&self, scene: &Scene, pipeline: &PipelineFile) -> Result<Renderer> {
        self.renderer_at(scene, pipeline, self.size)
    }

    fn renderer_at(
        &self,
        scene: &Scene,
        pipeline: &PipelineFile,
        size: (u32, u32),
    ) -> Result<Renderer> {
        Ok(Renderer::new(
            self.gpu,
            scene.clone(),
            pipeline,
            RenderOptions {
                size,
                strict: false,
                keep_alive: Vec::new(),
                volume_bricks: Default::default(),
            },
        )?)
    }

    fn render(&self, scene: &Scene, pipeline: &PipelineFile) -> Result<RenderOutput> {
        let mut r = self.renderer(scene, pipeline)?;
        Ok(r.render(self.gpu)?)
    }

    /// Path-traced truth of `scene` at the suite's size.
    fn truth(&self, scene: &Scene, mode: Mode, spp: u32) -> Result<HdrImage> {
        let medium = Medium::from_scene(scene)?;
        let settings = RenderSettings {
            width: self.size.0,
            height: self.size.1,
            mode,
            spp: if self.quick { spp / 4 } else { spp }.max(16),
            seed: 1,
            ..RenderSettings::default()
        };
        Ok(lightprop_reference::render(scene, &medium, &settings, None)?.image)
    }

    /// Writes a row of images (tonemapped, scaled up to about 192 pixels) as `file`.
    fn picture(
        &self,
        case: &mut Case,
        file: &str,
        images: &[&HdrImage],
        caption: String,
    ) -> Result<()> {
        if images.is_empty() {
            return Ok(());
        }
        let (w, h) = images.first().map_or(self.size, |i| (i.width, i.height));
        let up = (192 / w.max(1)).max(1);
        let mut strip = image::RgbImage::new(
            w * up * images.len() as u32 + 2 * (images.len() as u32 - 1),
            h * up,
        );
        for p in strip.pixels_mut() {
            *p = image::Rgb([255, 255, 255]);
        }
        for (i, img) in images.iter().enumerate() {
            let t = to_srgb8(img, Tonemap::Aces, 0.0);
            let x0 = i as u32 * (w * up + 2);
            for y in 0..h * up {
                for x in 0..w * up {
                    strip.put_pixel(x0 + x, y, *t.get_pixel(x / up, y / up));
                }
            }
        }
        let path = self.dir.join(file);
        lightprop_metrics::save_png(&strip, &path, true)?;
        case.pictures.push(Picture {
            file: file.into(),
            caption,
        });
        Ok(())
    }

    fn chart(&self, case: &mut Case, stem: &str, chart: &LineChart) -> Result<()> {
        write_line_chart(&self.dir, stem, chart)?;
        case.charts.push(stem.into());
        Ok(())
    }
}

/// An embedded pipeline with its `SlicePlanner(...)` parameters, whatever they are, replaced
/// by `planner`, and without a flip blend (its `FlipBlend` node, if any, removed): the
/// slicing as `planner` says and nothing else.
pub fn pipeline_with_planner(file: &str, planner: &str) -> Result<PipelineFile> {
    pipeline_with_flip_blend(file, planner, None)
}

/// [`pipeline_with_planner`] with a `FlipBlend(degrees: ...)` node after the planner when
/// `degrees` is given.
pub fn pipeline_with_flip_blend(
    file: &str,
    planner: &str,
    degrees: Option<f32>,
) -> Result<PipelineFile> {
    let text = embedded(file)?;
    let from = planner_params(text)
        .ok_or_else(|| anyhow!("{file}: no `SlicePlanner(...)` node to set the planner of"))?;
    let mut edited = String::with_capacity(text.len());
    for line in text
        .replace(from, &format!("SlicePlanner({planner})"))
        .lines()
    {
        if line.contains("pass: FlipBlend(") {
            continue;
        }
        edited.push_str(line);
        edited.push('\n');
        if let Some(d) = degrees.filter(|_| line.contains("pass: SlicePlanner(")) {
            edited.push_str(&format!(
                "        Node(name: \"flip\", pass: FlipBlend(degrees: {d:?})),\n"
            ));
        }
    }
    PipelineFile::parse(file, &edited).map_err(|e| anyhow!("{e}"))
}

/// An embedded pipeline as shipped (its flip blend and jitter kept), but for the planner's
/// `spacing`, which becomes `spacing`.
pub fn pipeline_with_spacing(file: &str, spacing: &str) -> Result<PipelineFile> {
    embedded_edited(
        file,
        "spacing: VoxelSpacing(1.0)",
        &format!("spacing: {spacing}"),
        "spacing to set",
    )
}

/// `SlicePlanner(...)` with its parameters, as written in `text` (parentheses matched).
fn planner_params(text: &str) -> Option<&str> {
    let start = text.find("SlicePlanner(")?;
    let mut depth = 0usize;
    for (i, c) in text[start..].char_indices() {
        match c {
            '(' => depth += 1,
            ')' => {
                depth -= 1;
                if depth == 0 {
                    return Some(&text[start..=start + i]);
                }
            }
            _ => {}
        }
    }
    None
}

fn embedded(file: &str) -> Result<&'static str> {
    EMBEDDED_PIPELINES
        .iter()
        .find(|(n, _)| *n == file)
        .map(|(_, t)| *t)
        .ok_or_else(|| anyhow!("no embedded pipeline {file}"))
}

/// The embedded pipeline `file` with `from` replaced by `to`; an error naming `what` when the
/// file does not hold `from`.
fn embedded_edited(file: &str, from: &str, to: &str, what: &str) -> Result<PipelineFile> {
    let text = embedded(file)?;
    if !text.contains(from) {
        bail!("{file}: no `{from}` {what}");
    }
    PipelineFile::parse(file, &text.replace(from, to)).map_err(|e| anyhow!("{e}"))
}

fn parse_scene(text: &str, name: &str) -> Result<Scene> {
    Scene::parse(text, name, Path::new(".")).map_err(|e| anyhow!("{name}: {e}"))
}

fn v3(p: Vec3) -> String {
    format!("({}, {}, {})", p.x, p.y, p.z)
}

/// Mean FLIP of two linear images after the ACES tonemap.
pub fn flip_between(a: &HdrImage, b: &HdrImage) -> Result<f64> {
    let a8 = to_srgb8(a, Tonemap::Aces, 0.0);
    let b8 = to_srgb8(b, Tonemap::Aces, 0.0);
    Ok(lightprop_metrics::flip(&a8, &b8)?.mean)
}

fn luminance(p: [f32; 3]) -> f64 {
    0.2126 * f64::from(p[0]) + 0.7152 * f64::from(p[1]) + 0.0722 * f64::from(p[2])
}

fn mean_luminance(img: &HdrImage) -> f64 {
    img.data.iter().map(|p| luminance(*p)).sum::<f64>() / img.data.len().max(1) as f64
}

fn nonfinite(img: &HdrImage) -> f64 {
    img.data
        .iter()
        .filter(|p| p.iter().any(|c| !c.is_finite()))
        .count() as f64
}

/// |a - b| times `gain`, as an image.
fn difference(a: &HdrImage, b: &HdrImage, gain: f32) -> HdrImage {
    let mut d = HdrImage::new(a.width, a.height);
    for ((o, p), q) in d.data.iter_mut().zip(&a.data).zip(&b.data) {
        for c in 0..3 {
            o[c] = (p[c] - q[c]).abs() * gain;
        }
    }
    d
}

/// The mean of `v` (a `w` x `h` image) over the `(2r+1)^2` box around (x, y), clamped at the
/// edges.
fn box_mean(v: &[f64], w: i32, h: i32, x: i32, y: i32, r: i32) -> f64 {
    let (mut s, mut n) = (0.0, 0.0);
    for yy in (y - r).max(0)..=(y + r).min(h - 1) {
        for xx in (x - r).max(0)..=(x + r).min(w - 1) {
            s += v[(yy * w + xx) as usize];
            n += 1.0;
        }
    }
    s / n
}

/// Banding: the luminance error against `truth`, band-passed (the mean over a 3x3 box, which
/// averages jitter's pixel noise away, less the mean over a 15x15 box, which holds the smooth
/// bias that any slice count has), RMS over the image, over the truth's mean luminance. Bands
/// a few pixels wide stay; noise and bias do not.
pub fn banding(img: &HdrImage, truth: &HdrImage) -> f64 {
    let (w, h) = (img.width as i32, img.height as i32);
    let err: Vec<f64> = img
        .data
        .iter()
        .zip(&truth.data)
        .map(|(a, b)| luminance(*a) - luminance(*b))
        .collect();
    let mut sum = 0.0;
    for y in 0..h {
        for x in 0..w {
            let m = box_mean(&err, w, h, x, y, 1) - box_mean(&err, w, h, x, y, 7);
            sum += m * m;
        }
    }
    (sum / f64::from((w * h).max(1))).sqrt() / mean_luminance(truth).max(1e-12)
}

/// The `q` quantile of the per-pixel |luminance error| against `truth`, over the truth's mean
/// luminance: where a mean hides a few bad pixels, this does not.
pub fn percentile_error(img: &HdrImage, truth: &HdrImage, q: f64) -> f64 {
    let mut e: Vec<f64> = img
        .data
        .iter()
        .zip(&truth.data)
        .map(|(a, b)| (luminance(*a) - luminance(*b)).abs())
        .collect();
    if e.is_empty() {
        return f64::NAN;
    }
    e.sort_by(f64::total_cmp);
    let i = ((e.len() - 1) as f64 * q.clamp(0.0, 1.0)).round() as usize;
    e[i] / mean_luminance(truth).max(1e-12)
}

fn median(v: &[f64]) -> f64 {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return f64::NAN;
    }
    s.sort_by(f64::total_cmp);
    let m = s.len() / 2;
    if s.len() % 2 == 1 {
        s[m]
    } else {
        0.5 * (s[m - 1] + s[m])
    }
}

fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::NAN, f64::max)
}

// ---------------------------------------------------------------------------------------
// Flip

fn cloud_volume(bounds: (Vec3, Vec3), density: f32, albedo: f32, seed: u32) -> String {
    format!(
        "Volume(bounds: (min: {}, max: {}), data: Procedural((kind: Clouds(seed: {seed}), resolution: (32, 32, 32))), transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, ({albedo}, {albedo}, {albedo}))], density_scale: {density}))",
        v3(bounds.0),
        v3(bounds.1)
    )
}

/// Light propagation direction `deg` degrees past the flip: v.l = sin(deg) for the view
/// direction (0, 0, -1).
fn flip_light(deg: f64) -> Vec3 {
    let v = Vec3::new(0.0, 0.0, -1.0);
    let u = Vec3::new(-1.0, -0.6, 0.0).normalize();
    let a = deg.to_radians() as f32;
    u * a.cos() + v * a.sin()
}

fn case_flip(ctx: &Ctx<'_>, case: &mut Case) -> Result<()> {
    const BLEND: f32 = 6.0;
    let half = if ctx.quick { 3 } else { 6 };
    // Half-degree offsets: no frame sits exactly on the flip; the pair (-0.5, +0.5) straddles.
    let angles: Vec<f64> = (-half..half).map(|k| f64::from(k) + 0.5).collect();
    let at_flip = angles.len() / 2 - 1;
    let text = format!(
        "Scene(camera: Perspective(eye: (0, 0, 3.2), target: (0, 0, 0), fov_y_deg: 40), lights: [Directional(direction: {}, irradiance: (3, 3, 3))], volumes: [{}], phase_g: 0.3, ambient: (0.02, 0.02, 0.02), background: (0.05, 0.05, 0.08))",
        v3(flip_light(0.5)),
        cloud_volume((Vec3::splat(-1.0), Vec3::ONE), 6.0, 0.9, 7)
    );
    let scene = parse_scene(&text, "flip")?;
    let pipelines = [
        ("single", "volume_hard.ron"),
        ("multiple", "volume_multiple.ron"),
    ];
    let mut chart = LineChart {
        title: "FLIP between neighbouring frames, light swept across v.l = 0".into(),
        x_label: "light past the flip, degrees (pair midpoint)".into(),
        y_label: "neighbour FLIP".into(),
        ..LineChart::default()
    };
    case.table.header = [
        "pipeline",
        "mitigation",
        "at the flip",
        "median beside",
        "max beside",
        "pop ratio",
        "frame ms",
    ]
    .map(String::from)
    .to_vec();
    let mut worst: Option<(f64, Vec<HdrImage>, Vec<HdrImage>)> = None;
    for (label, file) in pipelines {
        let mut frames_of = Vec::new();
        let mut stats = Vec::new();
        for variant in ["off", "blend", "shipped"] {
            let p = match variant {
                "off" => pipeline_with_planner(file, "spacing: Count(48)")?,
                "blend" => pipeline_with_flip_blend(file, "spacing: Count(48)", Some(BLEND))?,
                _ => pipeline_with_spacing(file, "Count(48)")?,
            };
            let mut r = ctx.renderer(&scene, &p)?;
            let mut frames = Vec::new();
            let mut ms = Vec::new();
            for &a in &angles {
                r.set_lights(vec![Light::Directional {
                    direction: flip_light(a),
                    irradiance: Vec3::splat(3.0),
                }])?;
                let out = r.render(ctx.gpu)?;
                case.warnings(&format!("{label}, {a:+} deg"), &out);
                ms.push(out.report.frame_ms);
                frames.push(out.hdr);
            }
            let flips: Vec<f64> = frames
                .windows(2)
                .map(|w| flip_between(&w[0], &w[1]))
                .collect::<Result<_>>()?;
            let beside: Vec<f64> = flips
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != at_flip)
                .map(|(_, f)| *f)
                .collect();
            let key = format!("{label}/{variant}");
            let (f0, med, mx) = (flips[at_flip], median(&beside), max(&beside));
            case.value(format!("{key}/at_flip"), f0);
            case.value(format!("{key}/median_beside"), med);
            case.value(format!("{key}/max_beside"), mx);
            case.value(format!("{key}/max"), max(&flips));
            case.value(format!("{key}/pop_ratio"), f0 / med);
            case.table.rows.push(vec![
                format!("`{file}`"),
                match variant {
                    "off" => "none".into(),
                    "blend" => format!("flip blend ±{BLEND}°"),
                    _ => "as shipped".into(),
                },
                fmt_num(f0),
                fmt_num(med),
                fmt_num(mx),
                fmt_num(f0 / med),
                fmt_num(median(&ms)),
            ]);
            chart.lines.push((
                format!("{label}, {variant}"),
                angles
                    .windows(2)
                    .zip(&flips)
                    .map(|(a, f)| (0.5 * (a[0] + a[1]), *f))
                    .collect(),
            ));
            stats.push((med, max(&flips), f0));
            if variant != "shipped" {
                frames_of.push(frames);
            }
        }
        let (off_med, off_max, off_f0) = stats[0];
        let (_, blend_max, _) = stats[1];
        let (shipped_med, _, shipped_f0) = stats[2];
        case.check(
            format!("{label}: pop ratio of `{file}` as shipped"),
            shipped_f0 / shipped_med,
            Op::AtMost,
            1.3,
            "users render with the pipelines as shipped: the pair of frames straddling the flip may differ at most 1.3x more than the steady change beside it",
        );
        case.check(
            format!("{label}: largest neighbour FLIP with the blend / median unmitigated neighbour FLIP beside the flip"),
            blend_max / off_med,
            Op::AtMost,
            1.5,
            "a pop is a jump between neighbouring frames well above the steady change that moving the light 1° makes anyway; with the blend no pair of frames, at the flip or in the blend's ramp, may change 1.5x more than that",
        );
        case.check(
            format!("{label}: largest neighbour FLIP, blend / unmitigated"),
            blend_max / off_max,
            Op::AtMost,
            1.05,
            "the mitigation must not make the worst frame-to-frame change worse (5% for the spread between runs of neighbouring frames)",
        );
        let pop = off_f0 / off_med;
        if worst.as_ref().is_none_or(|w| pop > w.0) {
            let mut it = frames_of.into_iter();
            let off = it.next().unwrap_or_default();
            let blend = it.next().unwrap_or_default();
            worst = Some((pop, off, blend));
        }
        case.note(format!(
            "{label}: unmitigated, the pair straddling the flip differs by {} against a median {} beside it (pop ratio {:.2}).",
            fmt_num(off_f0),
            fmt_num(off_med),
            pop
        ));
    }
    ctx.chart(case, "flip_neighbour_flip", &chart)?;
    if let Some((pop, off, blend)) = worst {
        let (a, b) = (at_flip, at_flip + 1);
        ctx.picture(
            case,
            "flip_unmitigated.png",
            &[&off[a], &off[b], &difference(&off[a], &off[b], 10.0)],
            format!(
                "Unmitigated, the worst pipeline (pop ratio {pop:.2}): light {:+}° and {:+}° past the flip, and their difference x10.",
                angles[a], angles[b]
            ),
        )?;
        ctx.picture(
            case,
            "flip_blend.png",
            &[
                &blend[a],
                &blend[b],
                &difference(&blend[a], &blend[b], 10.0),
            ],
            format!("Flip blend ±{BLEND}°, the same frames and their difference x10."),
        )?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Light placement

fn case_light(ctx: &Ctx<'_>, case: &mut Case) -> Result<()> {
    let p = pipeline_with_planner("volume_hard.ron", "spacing: Count(64)")?;
    let slab = |elev: f64| {
        let e = elev.to_radians();
        let dir = Vec3::new(
            -(e.cos() as f32) * 0.9,
            -(e.sin() as f32),
            -(e.cos() as f32) * 0.436,
        );
        format!(
            "Scene(camera: Perspective(eye: (0, 2.0, 3.2), target: (0, 0.1, 0), fov_y_deg: 40), lights: [Directional(direction: {}, irradiance: (4, 4, 4))], volumes: [Volume(bounds: (min: (-1.5, 0, -1.5), max: (1.5, 0.4, 1.5)), data: Procedural((kind: Homogeneous, resolution: (8, 8, 8))), transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, (0.9, 0.9, 0.9))], density_scale: 3.0))], ambient: (0.02, 0.02, 0.02), background: (0.05, 0.05, 0.08))",
            v3(dir)
        )
    };
    let sphere = |light: Vec3| {
        format!(
            "Scene(camera: Perspective(eye: (0, 0.8, 3.4), target: (0, 0, 0), fov_y_deg: 40), lights: [Point(position: {}, intensity: (3, 3, 3))], volumes: [Volume(bounds: (min: (-1, -1, -1), max: (1, 1, 1)), data: Procedural((kind: Sphere(center: (0.5, 0.5, 0.5), radius: 0.45), resolution: (32, 32, 32))), transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, (0.9, 0.8, 0.7))], density_scale: 2.0))], ambient: (0.02, 0.02, 0.02), background: (0.05, 0.05, 0.08))",
            v3(light)
        )
    };
    let mut subcases: Vec<(String, String, f64, &str)> = Vec::new();
    let correct = "lit from well outside at a fair angle the slicer converges to the path tracer's single scattering; 0.1 leaves room for 64 slices, the light buffer's resolution and the truth's noise at 64x64";
    let graceful = "graceful degradation: light rays running nearly along the slices cross many texels of the light buffer per slab, so shadows smear along the light; the picture must stay recognisably the same (FLIP 0.2)";
    let elevations: &[f64] = if ctx.quick {
        &[3.0, 30.0]
    } else {
        &[3.0, 10.0, 30.0]
    };
    for &e in elevations {
        subcases.push((
            format!("slab, light {e}° above it"),
            slab(e),
            if e >= 10.0 { 0.1 } else { 0.2 },
            if e >= 10.0 { correct } else { graceful },
        ));
    }
    let among = "graceful degradation with a warning: a light among the slices lights some slabs out of order (the planner says so), so the picture is brighter and smoother than the truth on the far side; it must keep the light's place and the medium's shape (FLIP 0.4)";
    subcases.push((
        "sphere, point light 0.1 outside its box".into(),
        sphere(Vec3::new(1.1, 0.4, 0.3)),
        0.4,
        among,
    ));
    subcases.push((
        "sphere, point light inside the medium".into(),
        sphere(Vec3::new(0.2, 0.1, 0.0)),
        0.4,
        among,
    ));
    case.table.header = [
        "setting",
        "FLIP vs truth",
        "non-finite pixels",
        "planner warnings",
    ]
    .map(String::from)
    .to_vec();
    let mut pics: Vec<(HdrImage, HdrImage)> = Vec::new();
    for (i, (name, text, bound, reason)) in subcases.iter().enumerate() {
        let scene = parse_scene(text, name)?;
        let truth = ctx.truth(&scene, Mode::Single, 1024)?;
        let out = ctx.render(&scene, &p)?;
        case.warnings(name, &out);
        let f = flip_between(&out.hdr, &truth)?;
        let nf = nonfinite(&out.hdr);
        case.value(format!("{i}/flip"), f);
        case.value(format!("{i}/nonfinite"), nf);
        case.value(format!("{i}/warnings"), out.plan.warnings.len() as f64);
        case.check(
            format!("{name}: FLIP vs truth"),
            f,
            Op::AtMost,
            *bound,
            reason,
        );
        case.check(
            format!("{name}: non-finite pixels"),
            nf,
            Op::AtMost,
            0.0,
            "a NaN or infinity anywhere is a failure whatever the light does",
        );
        if *reason == among {
            case.check(
                format!("{name}: planner warnings"),
                out.plan.warnings.len() as f64,
                Op::AtLeast,
                1.0,
                "a light the slicing cannot order must be reported, not rendered silently",
            );
        }
        case.table.rows.push(vec![
            name.clone(),
            fmt_num(f),
            fmt_num(nf),
            out.plan.warnings.len().to_string(),
        ]);
        pics.push((out.hdr, truth));
    }
    let gpu: Vec<&HdrImage> = pics.iter().map(|p| &p.0).collect();
    let truth: Vec<&HdrImage> = pics.iter().map(|p| &p.1).collect();
    let names: Vec<&str> = subcases.iter().map(|s| s.0.as_str()).collect();
    ctx.picture(
        case,
        "light_gpu.png",
        &gpu,
        format!("The slicer, left to right: {}.", names.join("; ")),
    )?;
    ctx.picture(
        case,
        "light_truth.png",
        &truth,
        "The path tracer, the same settings.".into(),
    )?;
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Optical depth

fn case_optical_depth(ctx: &Ctx<'_>, case: &mut Case) -> Result<()> {
    let taus: &[f64] = if ctx.quick {
        &[0.0, 1.0, 100.0, 1e4]
    } else {
        &[0.0, 0.01, 0.1, 1.0, 10.0, 100.0, 1e3, 1e4]
    };
    let p = pipeline_with_planner("volume_hard.ron", "spacing: Count(64)")?;
    let background = [0.1f32, 0.1, 0.15];
    case.table.header = [
        "tau",
        "FLIP vs truth",
        "non-finite pixels",
        "mean luminance",
        "truth mean luminance",
    ]
    .map(String::from)
    .to_vec();
    let mut line = Vec::new();
    let mut gpu_images = Vec::new();
    let mut truths = Vec::new();
    for &tau in taus {
        let text = format!(
            "Scene(camera: Perspective(eye: (1.2, 0.9, 2.2), target: (0, 0, 0), fov_y_deg: 40), lights: [Directional(direction: (-0.5, -1.0, -0.3), irradiance: (3, 3, 3))], volumes: [Volume(bounds: (min: (-0.5, -0.5, -0.5), max: (0.5, 0.5, 0.5)), data: Procedural((kind: Homogeneous, resolution: (16, 16, 16))), transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, (0.8, 0.8, 0.8))], density_scale: {tau}))], ambient: (0.0, 0.0, 0.0), background: {})",
            v3(Vec3::from(background))
        );
        let scene = parse_scene(&text, &format!("tau {tau}"))?;
        let key = format!("tau={tau}");
        let out = match ctx.render(&scene, &p) {
            Ok(o) => o,
            Err(e) => {
                case.note(format!("tau {tau}: the slicer reports: {e:#}"));
                case.check(
                    format!("tau {tau}: renders"),
                    0.0,
                    Op::AtLeast,
                    1.0,
                    "every optical depth must render",
                );
                continue;
            }
        };
        case.warnings(&key, &out);
        let nf = nonfinite(&out.hdr);
        case.check(
            format!("tau {tau}: non-finite pixels"),
            nf,
            Op::AtMost,
            0.0,
            "no NaN or infinity at any density",
        );
        case.value(format!("{key}/nonfinite"), nf);
        if tau == 0.0 {
            let off = out
                .hdr
                .data
                .iter()
                .flat_map(|p| (0..3).map(move |c| (p[c] - background[c]).abs()))
                .fold(0.0f32, f32::max);
            case.value(format!("{key}/max_off_background"), f64::from(off));
            case.check(
                "tau 0: largest difference from the background",
                f64::from(off),
                Op::AtMost,
                1e-6,
                "an empty medium must leave the background as it is (float rounding only)",
            );
            case.table.rows.push(vec![
                "0".into(),
                "-".into(),
                fmt_num(nf),
                fmt_num(mean_luminance(&out.hdr)),
                "background".into(),
            ]);
            gpu_images.push(out.hdr.clone());
            truths.push(out.hdr);
            continue;
        }
        let truth = ctx.truth(&scene, Mode::Single, 512)?;
        let f = flip_between(&out.hdr, &truth)?;
        case.value(format!("{key}/flip"), f);
        let (bound, reason) = if tau <= 10.0 {
            (
                0.1,
                "up to tau 10 a slab of 64 absorbs smoothly and the slicer converges to the truth; 0.1 covers slice count, light buffer and truth noise at 64x64",
            )
        } else {
            (
                0.2,
                "graceful degradation: beyond tau 10 a slab is opaque, the lit surface layer is thinner than a slab and its brightness is a slab average; the box must keep its look (FLIP 0.2)",
            )
        };
        case.check(
            format!("tau {tau}: FLIP vs truth"),
            f,
            Op::AtMost,
            bound,
            reason,
        );
        line.push((tau.log10(), f));
        case.table.rows.push(vec![
            fmt_num(tau),
            fmt_num(f),
            fmt_num(nf),
            fmt_num(mean_luminance(&out.hdr)),
            fmt_num(mean_luminance(&truth)),
        ]);
        gpu_images.push(out.hdr);
        truths.push(truth);
    }
    ctx.chart(
        case,
        "optical_depth_flip",
        &LineChart {
            title: "FLIP against the path tracer over optical depth".into(),
            x_label: "log10 tau".into(),
            y_label: "FLIP".into(),
            lines: vec![("volume_hard, 64 slices".into(), line)],
            bounds: vec![
                ("bound tau <= 10".into(), 0.1),
                ("bound tau > 10".into(), 0.2),
            ],
            ..LineChart::default()
        },
    )?;
    let labels: Vec<String> = taus.iter().map(|t| fmt_num(*t)).collect();
    ctx.picture(
        case,
        "optical_depth_gpu.png",
        &gpu_images.iter().collect::<Vec<_>>(),
        format!("The slicer at tau = {}.", labels.join(", ")),
    )?;
    ctx.picture(
        case,
        "optical_depth_truth.png",
        &truths.iter().collect::<Vec<_>>(),
        "The path tracer (the first is the slicer's own empty render).".into(),
    )?;
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Albedo 1

fn case_albedo(ctx: &Ctx<'_>, case: &mut Case) -> Result<()> {
    let scene_at = |albedo: f32| {
        parse_scene(
            &format!(
                "Scene(camera: Perspective(eye: (0, 0.5, 3.4), target: (0, 0, 0), fov_y_deg: 40), lights: [Directional(direction: (-0.6, -0.7, -0.4), irradiance: (2, 2, 2))], volumes: [{}], phase_g: -0.3, ambient: (0, 0, 0), background: (0.02, 0.02, 0.03))",
                cloud_volume((Vec3::splat(-1.0), Vec3::ONE), 4.0, albedo, 3)
            ),
            &format!("albedo {albedo}"),
        )
    };
    let one = scene_at(1.0)?;
    let near = scene_at(0.99)?;
    let truth = ctx.truth(&one, Mode::Multiple, 256)?;
    let truth_mean = mean_luminance(&truth);
    case.value("truth/mean", truth_mean);
    let files: Vec<&str> = EMBEDDED_PIPELINES
        .iter()
        .filter(|(_, t)| t.contains("Scattering("))
        .map(|(n, _)| *n)
        .collect();
    case.table.header = [
        "pipeline",
        "mean / truth",
        "albedo 1 / albedo 0.99",
        "largest pixel",
        "non-finite pixels",
        "FLIP vs truth",
    ]
    .map(String::from)
    .to_vec();
    let mut images = Vec::new();
    for file in &files {
        let p = pipeline_with_planner(file, "spacing: Count(64)")?;
        let a = ctx.render(&one, &p)?;
        let b = ctx.render(&near, &p)?;
        case.warnings(file, &a);
        let nf = nonfinite(&a.hdr) + nonfinite(&b.hdr);
        let ratio = mean_luminance(&a.hdr) / truth_mean;
        let cont = mean_luminance(&a.hdr) / mean_luminance(&b.hdr);
        let peak = a.hdr.data.iter().map(|p| luminance(*p)).fold(0.0, f64::max);
        let f = flip_between(&a.hdr, &truth)?;
        case.value(format!("{file}/mean_over_truth"), ratio);
        case.value(format!("{file}/albedo1_over_099"), cont);
        case.value(format!("{file}/peak"), peak);
        case.value(format!("{file}/flip"), f);
        case.check(
            format!("`{file}`: non-finite pixels"),
            nf,
            Op::AtMost,
            0.0,
            "no NaN or infinity at albedo 1",
        );
        case.check(
            format!("`{file}`: mean radiance / the path tracer's"),
            ratio,
            Op::AtMost,
            1.5,
            "with nothing absorbed a model may lose light but not make it: the image may not hold much more light than full multiple scattering does (50% for the models' approximations of the phase function and cone)",
        );
        case.check(
            format!("`{file}`: mean radiance at albedo 1 / at albedo 0.99"),
            cont,
            Op::AtMost,
            1.1,
            "energy blow-up shows as a jump at albedo 1; going from 0.99 to 1 raises scattering order n by 0.99^-n, 1.1 is ten orders' worth",
        );
        case.table.rows.push(vec![
            format!("`{file}`"),
            fmt_num(ratio),
            fmt_num(cont),
            fmt_num(peak),
            fmt_num(nf),
            fmt_num(f),
        ]);
        images.push(a.hdr);
    }
    images.push(truth);
    ctx.picture(
        case,
        "albedo_1.png",
        &images.iter().collect::<Vec<_>>(),
        format!(
            "Albedo 1, left to right: {}, then the path tracer (multiple scattering).",
            files.join(", ")
        ),
    )?;
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Banding and thin media

/// Medium samples per slab of the thin-slab part of the banding case.
const THIN_SAMPLES: u32 = 4;

/// The banding case's image size: bands of 16 slices are some 6 pixels apart on the box.
const BANDING_SIZE: (u32, u32) = (128, 128);

fn case_banding(ctx: &Ctx<'_>, case: &mut Case) -> Result<()> {
    let counts: &[u32] = if ctx.quick {
        &[8, 16, 32]
    } else {
        &[8, 16, 32, 64, 128]
    };
    let truth_count = if ctx.quick { 512 } else { 1024 };
    let scene = parse_scene(
        "Scene(camera: Perspective(eye: (1.6, 1.1, 2.0), target: (0, 0, 0), fov_y_deg: 38), lights: [Directional(direction: (-0.7, -0.6, -0.4), irradiance: (3, 3, 3))], volumes: [Volume(bounds: (min: (-0.6, -0.6, -0.6), max: (0.6, 0.6, 0.6)), data: Procedural((kind: Homogeneous, resolution: (16, 16, 16))), transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, (0.9, 0.9, 0.9))], density_scale: 3.0))], ambient: (0.02, 0.02, 0.02), background: (0.05, 0.05, 0.08))",
        "banding box",
    )?;
    let render = |count: u32, jitter: bool| -> Result<HdrImage> {
        let p = pipeline_with_planner(
            "volume_hard.ron",
            &format!("spacing: Count({count}), jitter: {jitter}"),
        )?;
        let mut r = ctx.renderer_at(&scene, &p, BANDING_SIZE)?;
        Ok(r.render(ctx.gpu)?.hdr)
    };
    let truth = render(truth_count, false)?;
    case.table.header = [
        "slices",
        "banding",
        "banding, jittered",
        "FLIP vs many slices",
        "FLIP, jittered",
    ]
    .map(String::from)
    .to_vec();
    let (mut off_line, mut on_line) = (Vec::new(), Vec::new());
    let mut shown = None;
    for &n in counts {
        let off = render(n, false)?;
        let on = render(n, true)?;
        let (b0, b1) = (banding(&off, &truth), banding(&on, &truth));
        let (f0, f1) = (flip_between(&off, &truth)?, flip_between(&on, &truth)?);
        case.value(format!("{n}/banding"), b0);
        case.value(format!("{n}/banding_jitter"), b1);
        case.value(format!("{n}/flip"), f0);
        case.value(format!("{n}/flip_jitter"), f1);
        if n <= 16 {
            case.check(
                format!("{n} slices: banding jittered / unjittered"),
                b1 / b0,
                Op::AtMost,
                0.7,
                "jitter must turn most of the band structure into pixel noise that the 3x3 filter averages away (30% less); checked up to 16 slices, where bands lie 6 pixels or more apart at 128x128 and the band-pass can tell them from noise",
            );
        }
        case.table.rows.push(vec![
            n.to_string(),
            fmt_num(b0),
            fmt_num(b1),
            fmt_num(f0),
            fmt_num(f1),
        ]);
        off_line.push((f64::from(n), b0));
        on_line.push((f64::from(n), b1));
        if n == 16 {
            shown = Some((off, on));
        }
    }
    ctx.chart(
        case,
        "banding",
        &LineChart {
            title: "Wood-grain banding on a homogeneous box against slice count".into(),
            x_label: "slices".into(),
            y_label: "banding (RMS of 5x5-filtered error / mean)".into(),
            log_y: true,
            lines: vec![
                ("unjittered".into(), off_line),
                ("jittered".into(), on_line),
            ],
            bounds: Vec::new(),
        },
    )?;
    if let Some((off, on)) = shown {
        ctx.picture(
            case,
            "banding_16.png",
            &[&off, &on, &truth, &difference(&off, &truth, 4.0), &difference(&on, &truth, 4.0)],
            format!("16 slices unjittered, jittered, {truth_count} slices; errors x4 unjittered and jittered."),
        )?;
    }

    // A slab of dense fog thinner than a slab, in a faint box (so the slices span the box).
    let thin = parse_scene(
        "Scene(camera: Perspective(eye: (1.4, 2.0, 2.6), target: (0, 0, 0), fov_y_deg: 40), lights: [Directional(direction: (-0.4, -1.0, -0.5), irradiance: (3, 3, 3))], volumes: [Volume(bounds: (min: (-1, -1, -1), max: (1, 1, 1)), data: Procedural((kind: Homogeneous, resolution: (8, 8, 8))), transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, (0.9, 0.9, 0.9))], density_scale: 0.05)), Volume(bounds: (min: (-1, -1, -1), max: (1, 1, 1)), data: Procedural((kind: Slab(axis: Y, from: 0.48, to: 0.52), resolution: (8, 128, 8))), transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, (0.9, 0.7, 0.5))], density_scale: 20.0))], ambient: (0.02, 0.02, 0.02), background: (0.05, 0.05, 0.08))",
        "thin slab",
    )?;
    let render_thin = |count: u32, jitter: bool, samples: u32| -> Result<(HdrImage, f32)> {
        let p = pipeline_with_planner(
            "volume_hard.ron",
            &format!("spacing: Count({count}), jitter: {jitter}, slab_samples: {samples}"),
        )?;
        let out = ctx.render(&thin, &p)?;
        Ok((out.hdr, out.plan.spacing))
    };
    let (thin_truth, _) = render_thin(truth_count, false, 1)?;
    let (off, d) = render_thin(12, false, 1)?;
    let (on, _) = render_thin(12, true, 1)?;
    let m = mean_luminance(&thin_truth);
    let (r0, r1) = (mean_luminance(&off) / m, mean_luminance(&on) / m);
    let (b0, b1) = (banding(&off, &thin_truth), banding(&on, &thin_truth));
    case.value("thin/spacing", f64::from(d));
    case.value("thin/mean_ratio", r0);
    case.value("thin/mean_ratio_jitter", r1);
    case.value("thin/banding", b0);
    case.value("thin/banding_jitter", b1);
    case.note(format!(
        "Thin slab (0.08 thick) at 12 slices (D = {d:.3}): mean luminance / {truth_count}-slice render {r0:.3} unjittered, {r1:.3} jittered; banding {} and {}.",
        fmt_num(b0),
        fmt_num(b1)
    ));
    case.check(
        "thin slab, 12 slices: banding jittered / unjittered",
        b1 / b0,
        Op::AtMost,
        0.7,
        "a slab thinner than the slice spacing shows as stripes where slice planes cut it; jitter must turn most of them into noise (30% less)",
    );
    case.check(
        "thin slab, 12 slices, jittered: |mean luminance / many-slice render - 1|",
        (r1 - 1.0).abs(),
        Op::AtMost,
        0.15,
        "a jittered slab samples the thin slab at a random depth, so on average every pixel sees it with its true weight; 15% for the 64x64 image's sampling",
    );
    // The same slabs sampled in THIN_SAMPLES strata each (SlicePlanner(slab_samples)): the
    // strata lie D / 4 = 0.07 apart, under the layer's thickness, so every ray meets it.
    let (off4, _) = render_thin(12, false, THIN_SAMPLES)?;
    let (on4, _) = render_thin(12, true, THIN_SAMPLES)?;
    let (r4, r4j) = (mean_luminance(&off4) / m, mean_luminance(&on4) / m);
    let (b4, b4j) = (banding(&off4, &thin_truth), banding(&on4, &thin_truth));
    case.value("thin/samples", f64::from(THIN_SAMPLES));
    case.value("thin/mean_ratio_samples", r4);
    case.value("thin/mean_ratio_samples_jitter", r4j);
    case.value("thin/banding_samples", b4);
    case.value("thin/banding_samples_jitter", b4j);
    case.note(format!(
        "With {THIN_SAMPLES} medium samples per slab: mean luminance / {truth_count}-slice render {r4:.3} unjittered, {r4j:.3} jittered; banding {} and {}.",
        fmt_num(b4),
        fmt_num(b4j)
    ));
    case.check(
        format!("thin slab, 12 slices: banding with {THIN_SAMPLES} samples per slab / with 1"),
        b4 / b0,
        Op::AtMost,
        0.5,
        "strata closer than the layer's thickness meet it on every ray, so the stripes of rays that miss it must go (half the banding at least); what remains is the slabs' light attenuation where the layer crosses a slab boundary",
    );
    case.check(
        format!(
            "thin slab, 12 slices, {THIN_SAMPLES} samples per slab, jittered: |mean luminance / many-slice render - 1|"
        ),
        (r4j - 1.0).abs(),
        Op::AtMost,
        0.05,
        "every ray meets the layer, so the one-sample estimate's darkening (a sample in the layer takes the whole slab for it, and 1 - e^-tau is concave) must go: within 5%",
    );
    ctx.picture(
        case,
        "thin_slab.png",
        &[&off, &on, &on4, &thin_truth],
        format!(
            "Thin slab at 12 slices unjittered, jittered, jittered with {THIN_SAMPLES} samples per slab, and {truth_count} slices."
        ),
    )?;
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Polygons

fn case_polygons(ctx: &Ctx<'_>, case: &mut Case) -> Result<()> {
    let p = pipeline_with_planner("mixed_hard.ron", "spacing: Count(24)")?;
    let eye = Vec3::new(0.4, 0.6, 3.4);
    let fog = "Volume(bounds: (min: (-1, -1, -1), max: (1, 1, 1)), data: Procedural((kind: Homogeneous, resolution: (8, 8, 8))), transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, (0.9, 0.9, 0.9))], density_scale: 0.8))";
    let scene_with = |mesh: &str| {
        parse_scene(
            &format!(
                "Scene(camera: Perspective(eye: {}, target: (0, 0, 0), fov_y_deg: 40), lights: [Directional(direction: (-0.3, -0.8, -0.5), irradiance: (3, 3, 3))], volumes: [{fog}], meshes: [{mesh}], ambient: (0.03, 0.03, 0.03), background: (0.05, 0.05, 0.08))",
                v3(eye)
            ),
            "polygons",
        )
    };
    // A square perpendicular to `n` through `c` (the Plane mesh faces +y).
    let square = |n: Vec3, c: Vec3| {
        let q = Quat::from_rotation_arc(Vec3::Y, n);
        let (x, y, z) = q.to_euler(glam::EulerRot::XYZ);
        format!(
            "Mesh(source: Plane(size: (1.0, 1.0)), transform: (translate: {}, rotate_deg: {}), material: (albedo: (0.8, 0.5, 0.3)))",
            v3(c),
            v3(Vec3::new(x.to_degrees(), y.to_degrees(), z.to_degrees()))
        )
    };
    // The plan of the fog alone fixes s, D and the slice planes (opaque meshes do not move them).
    let probe = ctx.render(&scene_with(&square(Vec3::Y, Vec3::ZERO))?, &p)?;
    let (s, d, z0) = (probe.plan.axis, probe.plan.spacing, probe.plan.z0);
    let n = if s.dot(eye) >= 0.0 { s } else { -s };
    let k = ((0.0 - z0) / d).round();
    let plane_z = z0 + k * d;
    let steps: Vec<f32> = if ctx.quick {
        vec![-0.5, -0.25, 0.0, 0.25, 0.5]
    } else {
        (-4..=4).map(|i| i as f32 / 8.0).collect()
    };
    case.value("spacing", f64::from(d));
    let mut frames = Vec::new();
    let mut coplanar = None;
    for &t in &steps {
        let c = s * (plane_z + t * d);
        let scene = scene_with(&square(n, c))?;
        let out = ctx.render(&scene, &p)?;
        case.warnings(&format!("offset {t} D"), &out);
        if t == 0.0 {
            coplanar = Some(scene);
        }
        frames.push(out.hdr);
    }
    let flips: Vec<f64> = frames
        .windows(2)
        .map(|w| flip_between(&w[0], &w[1]))
        .collect::<Result<_>>()?;
    let mid = steps.len() / 2;
    // The two pairs that touch the coplanar position, against the others.
    let touching = max(&[flips[mid - 1], flips[mid]]);
    let others: Vec<f64> = flips
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != mid - 1 && *i != mid)
        .map(|(_, f)| *f)
        .collect();
    let other_max = max(&others);
    case.value("neighbour_flip/coplanar", touching);
    case.value("neighbour_flip/others_max", other_max);
    case.check(
        "square through a slice plane: neighbour FLIP at the coplanar position / largest elsewhere",
        touching / other_max,
        Op::AtMost,
        1.5,
        "moving the square by D/8 changes the picture by about as much wherever it is; a polygon that drops out of or doubles in its slab when it lies in the plane would jump there",
    );
    let scene = coplanar.context("no coplanar position")?;
    let truth = ctx.truth(&scene, Mode::Single, 512)?;
    let f = flip_between(&frames[mid], &truth)?;
    case.value("coplanar/flip", f);
    case.check(
        "square coplanar with a slice: FLIP vs truth",
        f,
        Op::AtMost,
        0.1,
        "a polygon in a slice plane is still composited once, between the slabs before and after it (0.1 as for fog alone at this size)",
    );
    ctx.chart(
        case,
        "polygons_coplanar",
        &LineChart {
            title: "Square moved through a slice plane: neighbour FLIP".into(),
            x_label: "offset from the slice plane, D (pair midpoint)".into(),
            y_label: "neighbour FLIP".into(),
            lines: vec![(
                "mixed_hard, 24 slices".into(),
                steps
                    .windows(2)
                    .zip(&flips)
                    .map(|(t, f)| (f64::from(0.5 * (t[0] + t[1])), *f))
                    .collect(),
            )],
            ..LineChart::default()
        },
    )?;
    // A thin box, tilted, in the fog.
    let thin = scene_with(
        "Mesh(source: Box(size: (1.0, 0.004, 1.0)), transform: (translate: (0, 0.1, 0), rotate_deg: (20, 0, 10)), material: (albedo: (0.8, 0.5, 0.3)))",
    )?;
    let out = ctx.render(&thin, &p)?;
    let thin_truth = ctx.truth(&thin, Mode::Single, 512)?;
    let ft = flip_between(&out.hdr, &thin_truth)?;
    case.value("thin/flip", ft);
    case.check(
        "thin box (0.004 thick, thinner than a slab): FLIP vs truth",
        ft,
        Op::AtMost,
        0.1,
        "a polygon between two slice planes is composited between their slabs like any other; its shadow in the fog and its faces must match the truth (0.1 as for fog alone)",
    );
    case.table.header = ["position", "FLIP to the next position"]
        .map(String::from)
        .to_vec();
    for (t, f) in steps.iter().zip(&flips) {
        case.table.rows.push(vec![format!("{t:+} D"), fmt_num(*f)]);
    }
    ctx.picture(
        case,
        "polygons.png",
        &[&frames[mid], &truth, &out.hdr, &thin_truth],
        "Square coplanar with a slice and the path tracer; thin box and the path tracer.".into(),
    )?;
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Wide field of view

fn case_wide_fov(ctx: &Ctx<'_>, case: &mut Case) -> Result<()> {
    let fovs: &[f64] = if ctx.quick {
        &[160.0]
    } else {
        &[120.0, 150.0, 170.0]
    };
    let p = pipeline_with_planner("volume_hard.ron", "spacing: Count(64)")?;
    case.table.header = [
        "vertical fov",
        "FLIP vs truth",
        "non-finite pixels",
        "planner warnings",
        "99th percentile luminance error / mean",
    ]
    .map(String::from)
    .to_vec();
    let mut images = Vec::new();
    for &fov in fovs {
        let scene = parse_scene(
            &format!(
                "Scene(camera: Perspective(eye: (0, 0.1, 1.15), target: (0, 0, 0), fov_y_deg: {fov}), lights: [Directional(direction: (-0.6, -0.7, -0.4), irradiance: (3, 3, 3))], volumes: [{}], phase_g: 0.3, ambient: (0.02, 0.02, 0.02), background: (0.05, 0.05, 0.08))",
                cloud_volume((Vec3::splat(-1.0), Vec3::ONE), 6.0, 0.9, 7)
            ),
            "wide fov",
        )?;
        let out = ctx.render(&scene, &p)?;
        case.warnings(&format!("fov {fov}"), &out);
        let truth = ctx.truth(&scene, Mode::Single, 512)?;
        let f = flip_between(&out.hdr, &truth)?;
        let nf = nonfinite(&out.hdr);
        case.value(format!("{fov}/flip"), f);
        case.value(format!("{fov}/nonfinite"), nf);
        case.check(
            format!("fov {fov}°: FLIP vs truth"),
            f,
            Op::AtMost,
            0.1,
            "the slices are planes in world space, so a wide frustum only stretches them at the image edges; 0.1 as for the narrow views",
        );
        case.check(
            format!("fov {fov}°: non-finite pixels"),
            nf,
            Op::AtMost,
            0.0,
            "no NaN or infinity where eye rays run nearly along the slices",
        );
        case.check(
            format!("fov {fov}°: planner warnings"),
            out.plan.warnings.len() as f64,
            Op::AtLeast,
            1.0,
            "eye rays that meet the slices at grazing angles or out of order degrade the picture locally (specks and streaks the mean FLIP averages away); the planner must say so",
        );
        let p99 = percentile_error(&out.hdr, &truth, 0.99);
        case.value(format!("{fov}/p99_error"), p99);
        case.table.rows.push(vec![
            format!("{fov}°"),
            fmt_num(f),
            fmt_num(nf),
            out.plan.warnings.len().to_string(),
            fmt_num(p99),
        ]);
        images.push(out.hdr);
        images.push(truth);
    }
    ctx.picture(
        case,
        "wide_fov.png",
        &images.iter().collect::<Vec<_>>(),
        "Slicer and path tracer, pairwise, for each field of view.".into(),
    )?;
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Edges

/// The embedded `file` with its eye buffer class supersampled `scale` times.
fn pipeline_with_eye_scale(file: &str, scale: f32) -> Result<PipelineFile> {
    embedded_edited(
        file,
        "\"eye\": (format: Rgba32Float)",
        &format!("\"eye\": (scale: {scale}, format: Rgba32Float)"),
        "buffer class to supersample",
    )
}

fn case_edges(ctx: &Ctx<'_>, case: &mut Case) -> Result<()> {
    let scene = parse_scene(
        &format!(
            "Scene(camera: Perspective(eye: (0.3, 1.5, 3.0), target: (0, 0.3, 0), fov_y_deg: 40), lights: [Directional(direction: (-0.4, -1.0, -0.3), irradiance: (4, 4, 4))], volumes: [{}], meshes: [Mesh(source: Plane(size: (4.0, 4.0)), material: (albedo: (0.7, 0.7, 0.7))), Mesh(source: Torus(major: 0.3, minor: 0.08), transform: (translate: (0.25, 0.75, 0), rotate_deg: (60, 0, 0)), material: (albedo: (0.8, 0.5, 0.3))), Mesh(source: Box(size: (0.04, 1.2, 0.04)), transform: (translate: (-0.5, 0.6, 0.3)), material: (albedo: (0.9, 0.9, 0.9)))], ambient: (0.03, 0.03, 0.03), background: (0.1, 0.12, 0.15))",
            cloud_volume(
                (Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.0, 0.6, 1.0)),
                8.0,
                0.9,
                2
            )
        ),
        "edges",
    )?;
    let truth = ctx.truth(&scene, Mode::Single, 1024)?;
    let scales: &[f32] = if ctx.quick {
        &[1.0, 2.0]
    } else {
        &[1.0, 2.0, 3.0]
    };
    case.table.header = ["eye samples per pixel", "FLIP vs truth", "frame ms / 1x"]
        .map(String::from)
        .to_vec();
    let mut flips = Vec::new();
    let mut times = Vec::new();
    let mut images = Vec::new();
    for &k in scales {
        let p = pipeline_with_eye_scale("mixed_hard.ron", k)?;
        let mut r = ctx.renderer(&scene, &p)?;
        // The first frame pays the driver's shader compiles; time the second.
        r.render(ctx.gpu)?;
        let out = r.render(ctx.gpu)?;
        let f = flip_between(&out.hdr, &truth)?;
        case.value(format!("x{k}/flip"), f);
        case.value(format!("x{k}/frame_ms"), out.report.frame_ms);
        flips.push(f);
        times.push(out.report.frame_ms);
        images.push(out.hdr);
    }
    for ((k, f), t) in scales.iter().zip(&flips).zip(&times) {
        case.table.rows.push(vec![
            format!("{}", k * k),
            fmt_num(*f),
            fmt_num(t / times[0]),
        ]);
    }
    case.check(
        "FLIP vs truth, 2x2 eye samples / 1",
        flips[1] / flips[0],
        Op::AtMost,
        0.8,
        "edges are the largest part of this scene's error at one eye sample per pixel; four area-weighted samples must remove at least a fifth of it",
    );
    if let Some(f3) = flips.get(2) {
        case.check(
            "FLIP vs truth, 3x3 eye samples / 2x2",
            f3 / flips[1],
            Op::AtMost,
            1.0,
            "more samples per pixel must not raise the error (the resolve's area weights are exact for fractional and whole factors)",
        );
    }
    let mut row: Vec<&HdrImage> = images.iter().collect();
    row.push(&truth);
    ctx.picture(
        case,
        "edges.png",
        &row,
        format!(
            "Eye supersampling {}; the path tracer last.",
            scales
                .iter()
                .map(|k| format!("{k}x"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    )?;
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Scale

fn scaled_scene(k: f32) -> Result<Scene> {
    let s = |p: Vec3| v3(p * k);
    let text = format!(
        "Scene(camera: Perspective(eye: {}, target: {}, fov_y_deg: 40), lights: [Directional(direction: (-0.5, -1.0, -0.3), irradiance: (2, 2, 2)), Point(position: {}, intensity: {})], volumes: [Volume(bounds: (min: {}, max: {}), data: Procedural((kind: Sphere(center: (0.5, 0.5, 0.5), radius: 0.45), resolution: (32, 32, 32))), transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], albedo: [(0.0, (0.9, 0.8, 0.7))], density_scale: {}))], meshes: [Mesh(source: Plane(size: ({}, {})), transform: (translate: {}), material: (albedo: (0.7, 0.7, 0.7))), Mesh(source: Box(size: ({}, {}, {})), transform: (translate: {}), material: (albedo: (0.8, 0.4, 0.3)))], phase_g: 0.2, ambient: (0.03, 0.03, 0.03), background: (0.05, 0.05, 0.08))",
        s(Vec3::new(0.0, 1.4, 3.6)),
        s(Vec3::new(0.0, 0.2, 0.0)),
        s(Vec3::new(1.5, 2.0, 1.0)),
        v3(Vec3::splat(4.0 * k * k)),
        s(Vec3::new(-0.6, 0.0, -0.6)),
        s(Vec3::new(0.6, 1.2, 0.6)),
        3.0 / k,
        4.0 * k,
        4.0 * k,
        s(Vec3::ZERO),
        0.4 * k,
        0.4 * k,
        0.4 * k,
        s(Vec3::new(0.9, 0.2, 0.3)),
    );
    parse_scene(&text, &format!("scaled x{k}"))
}

fn case_scale(ctx: &Ctx<'_>, case: &mut Case) -> Result<()> {
    let files: &[&str] = if ctx.quick {
        &["mixed_hard.ron"]
    } else {
        &["mixed_hard.ron", "mixed_multiple.ron"]
    };
    case.table.header = [
        "pipeline",
        "scale",
        "FLIP vs x1",
        "mean luminance / x1",
        "non-finite pixels",
    ]
    .map(String::from)
    .to_vec();
    for file in files {
        let p = pipeline_with_planner(file, "spacing: Count(48)")?;
        let base = ctx.render(&scaled_scene(1.0)?, &p)?.hdr;
        let mut images = vec![base.clone()];
        for k in [1e-3f32, 1e3] {
            let out = ctx.render(&scaled_scene(k)?, &p)?;
            case.warnings(&format!("{file} x{k}"), &out);
            let f = flip_between(&out.hdr, &base)?;
            let ratio = mean_luminance(&out.hdr) / mean_luminance(&base);
            let nf = nonfinite(&out.hdr);
            case.value(format!("{file}/x{k}/flip"), f);
            case.value(format!("{file}/x{k}/mean_ratio"), ratio);
            case.check(
                format!("`{file}` x{k}: FLIP vs x1"),
                f,
                Op::AtMost,
                0.01,
                "every length the renderer uses scales with the scene and float32 keeps 7 digits at any scale, so only rounding may differ; 0.01 is a few 8-bit levels in a few pixels",
            );
            case.table.rows.push(vec![
                format!("`{file}`"),
                format!("x{k}"),
                fmt_num(f),
                fmt_num(ratio),
                fmt_num(nf),
            ]);
            images.push(out.hdr);
        }
        let stem = file.trim_end_matches(".ron");
        ctx.picture(
            case,
            &format!("scale_{stem}.png"),
            &images.iter().collect::<Vec<_>>(),
            format!("`{file}` at x1, x1e-3 and x1e3."),
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checks_fail_beyond_their_bound_and_on_nan() {
        assert!(Check::new("a", 0.1, Op::AtMost, 0.1, "").pass);
        assert!(!Check::new("a", 0.11, Op::AtMost, 0.1, "").pass);
        assert!(Check::new("a", 2.0, Op::AtLeast, 1.0, "").pass);
        assert!(!Check::new("a", 0.5, Op::AtLeast, 1.0, "").pass);
        assert!(!Check::new("a", f64::NAN, Op::AtMost, 1.0, "").pass);
        assert!(!Check::new("a", f64::INFINITY, Op::AtLeast, 1.0, "").pass);
    }

    #[test]
    fn banding_sees_bands_more_than_noise() {
        let (w, h) = (32, 32);
        let truth = HdrImage::filled(w, h, [0.5; 3]);
        let mut bands = truth.clone();
        let mut noise = truth.clone();
        let mut seed = 1u32;
        for y in 0..h {
            for x in 0..w {
                let b = if (x / 4) % 2 == 0 { 0.05 } else { -0.05 };
                bands.set(x, y, [0.5 + b; 3]);
                seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
                let n = if seed >> 31 == 0 { 0.05 } else { -0.05 };
                noise.set(x, y, [0.5 + n; 3]);
            }
        }
        // The same RMS error per pixel; the filter keeps the bands' and not the noise's.
        let (b, n) = (banding(&bands, &truth), banding(&noise, &truth));
        assert!(b > 2.0 * n, "bands {b}, noise {n}");
        assert_eq!(banding(&truth, &truth), 0.0);
    }

    #[test]
    fn flip_light_crosses_the_view_plane_at_zero() {
        let v = Vec3::new(0.0, 0.0, -1.0);
        assert!(v.dot(flip_light(0.0)).abs() < 1e-6);
        assert!(v.dot(flip_light(0.5)) > 0.0);
        assert!(v.dot(flip_light(-0.5)) < 0.0);
    }

    #[test]
    fn every_pipeline_the_suite_uses_takes_the_planner_parameters() {
        for (file, _) in EMBEDDED_PIPELINES {
            pipeline_with_flip_blend(file, "spacing: Count(16), jitter: true", Some(3.0))
                .unwrap_or_else(|e| panic!("{file}: {e}"));
        }
        assert!(pipeline_with_planner("nope.ron", "").is_err());
    }

    #[test]
    fn the_suite_sets_or_removes_the_flip_blend() {
        let nodes = |p: &PipelineFile| -> Vec<String> {
            let g = lightprop_renderer::compile_pipeline(p, (64, 64), &[]).unwrap();
            g.nodes()
                .iter()
                .filter(|n| &*n.kind == "FlipBlend")
                .map(|n| n.name.clone())
                .collect()
        };
        // volume_multiple.ron ships with one; the planner alone removes it.
        let shipped = pipeline_with_spacing("volume_multiple.ron", "Count(16)").unwrap();
        assert_eq!(nodes(&shipped), ["flip"]);
        let off = pipeline_with_planner("volume_multiple.ron", "spacing: Count(16)").unwrap();
        assert!(nodes(&off).is_empty());
        let on = pipeline_with_flip_blend("volume_hard.ron", "spacing: Count(16)", Some(3.0));
        assert_eq!(nodes(&on.unwrap()), ["flip"]);
    }

    #[test]
    fn planner_rejects_bad_flip_blend_and_jitter() {
        let compile = |planner: &str, degrees: Option<f32>| {
            let p = pipeline_with_flip_blend("volume_hard.ron", planner, degrees)
                .map_err(|e| e.to_string())?;
            lightprop_renderer::compile_pipeline(&p, (64, 64), &[])
                .map(|_| ())
                .map_err(|e| e.to_string())
        };
        compile("spacing: Count(16), jitter: true", Some(3.0)).unwrap();
        compile("spacing: Count(16)", Some(0.0)).unwrap();
        compile("spacing: Count(16)", Some(45.0)).unwrap();
        for bad in [-1.0, 45.5, f32::INFINITY, f32::NAN] {
            let e = compile("spacing: Count(16)", Some(bad)).unwrap_err();
            assert!(e.contains("degrees") && e.contains("flip"), "{bad}: {e}");
        }
        assert!(compile("spacing: Count(16), jitter: 1", None).is_err());
        // The flip blend is a node of its own now: the planner refuses the old field.
        assert!(compile("spacing: Count(16), flip_blend: 3.0", None).is_err());
        assert!(compile("spacing: Count(16), flip_blnd: 3.0", None).is_err());
    }

    #[test]
    fn output_folder_refuses_files_it_did_not_write() {
        let dir = std::env::temp_dir().join(format!("lightprop-stability-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        prepare_output(&dir, false).unwrap();
        // An empty folder, or one holding our own report, is fine.
        prepare_output(&dir, false).unwrap();
        std::fs::write(
            dir.join("report.md"),
            format!("{STABILITY_MARKER}\n# old\n"),
        )
        .unwrap();
        prepare_output(&dir, false).unwrap();
        // A user's report.md is not overwritten without force.
        std::fs::write(dir.join("report.md"), "# my notes\n").unwrap();
        let e = prepare_output(&dir, false).unwrap_err().to_string();
        assert!(e.contains("--force"), "{e}");
        prepare_output(&dir, true).unwrap();
        // Other files and no report: refused too.
        std::fs::remove_file(dir.join("report.md")).unwrap();
        std::fs::write(dir.join("mine.txt"), "x").unwrap();
        assert!(prepare_output(&dir, false).is_err());
        assert!(prepare_output(Path::new(""), true).is_err());
        // A file where the folder should be.
        let e = prepare_output(&dir.join("mine.txt"), true)
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a folder"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
