//! The `lightprop` command line: render, inspect and validate pipelines, reference renders and
//! image comparison.
use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use lightprop::Bricking;
use lightprop::gpu::{AdapterChoice, GpuContext};
use lightprop::scene::Scene;
use lightprop::{PipelineFile, RenderOptions, Renderer};
use std::path::{Path, PathBuf};

#[derive(Parser)]
#[command(
    name = "lightprop",
    version,
    about = "Renders mixed volume and polygon scenes with light transport between them"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// The most memory a declared size (a volume file's voxels, a procedural grid's
    /// resolution) may need, e.g. 4G or 512M; default: LIGHTPROP_MEMORY_BUDGET, else half the
    /// machine's memory. Sizes over it are refused before anything is allocated.
    #[arg(long, global = true, value_name = "SIZE", value_parser = lightprop_io::parse_bytes)]
    memory_budget: Option<u64>,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene (the embedded default scene when none is given).
    Render {
        /// Scene file (RON).
        scene: Option<PathBuf>,
        /// Pipeline file (RON); default: the embedded pipelines/mixed_hard.ron for scenes with
        /// meshes, pipelines/volume_hard.ron for volumes alone, and their soft twins
        /// (mixed_soft.ron, volume_soft.ron) when the key light is a rect or disk light.
        #[arg(long)]
        pipeline: Option<PathBuf>,
        /// Output image: .png (tonemapped sRGB) or .exr (linear HDR). Without -o the image goes
        /// to lightprop.png, replaced on every run; a file named with -o that exists is only
        /// replaced with --force.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Image size, WxH (the same default as `reference`, so their outputs compare).
        #[arg(long, default_value = DEFAULT_SIZE, value_parser = parse_size)]
        size: (u32, u32),
        /// auto, gpu, cpu, or part of an adapter's name.
        #[arg(long, default_value = "auto")]
        adapter: AdapterChoice,
        /// Overwrite the output if it exists.
        #[arg(long)]
        force: bool,
        /// Treat slicing-validity warnings as errors.
        #[arg(long)]
        strict: bool,
        /// Render this many frames and report the median warm frame (the first frame pays for
        /// the driver's lazy shader compiles and is reported apart); the image is the last.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=10000))]
        frames: u32,
        /// Plan the pipeline and its parameters for the scene (`lightprop plan`), print the
        /// plan and render with it.
        #[arg(long, conflicts_with = "pipeline")]
        auto: bool,
        /// With --auto: the most mean FLIP against the path tracer (default 0.02).
        #[arg(long, requires = "auto", value_name = "FLIP", allow_hyphen_values = true, value_parser = parse_error_budget)]
        error_budget: Option<f64>,
        /// With --auto: the most frame ms (on the adapter the planner's model was measured on).
        #[arg(long, requires = "auto", value_name = "MS", allow_hyphen_values = true, value_parser = parse_time_budget)]
        time_budget: Option<f64>,
        /// Store every volume in bricks of N voxels a side (a sparse atlas: bricks that hold
        /// one value are not stored). Without it only volumes past the adapter's 3D texture
        /// limit are bricked, in bricks of 32. docs/volumes.md.
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(2..=1024))]
        volume_bricks: Option<u32>,
    },
    /// Open the interactive viewer on a scene (the embedded default scene when none is
    /// given): orbit, move the lights, edit the transfer function and the pipeline's
    /// parameters live; edits to the scene or pipeline file on disk are picked up. Needs a
    /// display (under `xvfb-run` on a headless machine). docs/viewer.md.
    View {
        /// Scene file (RON).
        scene: Option<PathBuf>,
        /// Pipeline: an embedded one by name (volume_soft.ron) or a file; default: as `render`.
        #[arg(long)]
        pipeline: Option<String>,
        /// The view's size, WxH (the window adds its side panel).
        #[arg(long, default_value = DEFAULT_SIZE, value_parser = parse_size)]
        size: (u32, u32),
        /// auto, gpu, cpu, or part of an adapter's name.
        #[arg(long, default_value = "auto")]
        adapter: AdapterChoice,
        /// Run the steps of this script (RON, one step per frame) and close.
        #[arg(long)]
        script: Option<PathBuf>,
        /// With --script: write each step's outcome and every frame's cost and memory (JSON).
        #[arg(long, requires = "script")]
        report: Option<PathBuf>,
        /// Screenshots replace existing files.
        #[arg(long)]
        force: bool,
    },
    /// Choose a pipeline and its parameters for a scene from its features and the measured
    /// sweep (docs/planner.md): prints each choice and why, writes the pipeline with -o. With
    /// --fit, fit the planner's model from a sweep's results instead.
    Plan(PlanArgs),
    /// Print a compiled pipeline: nodes, resources with sizes, order.
    Graph {
        pipeline: PathBuf,
        /// Emit Graphviz DOT instead.
        #[arg(long)]
        dot: bool,
        /// Image size the resource sizes are computed for.
        #[arg(long, default_value = "512x512", value_parser = parse_size)]
        size: (u32, u32),
    },
    /// Check a pipeline (and optionally a scene) without rendering; non-zero exit on error.
    Validate {
        pipeline: PathBuf,
        scene: Option<PathBuf>,
    },
    /// List the pass kinds pipeline files can name, with their scope.
    Passes,
    /// Render the ground truth with the CPU path tracer (same optical model).
    Reference {
        scene: PathBuf,
        /// single: one medium scattering event (what the single-scattering pipelines converge
        /// to); multiple: full transport.
        #[arg(long, default_value = "single")]
        mode: lightprop_reference::Mode,
        /// With --mode multiple: the most surface bounces per path. 0: full medium multiple
        /// scattering, surfaces lit by direct light only (no light reflected off a surface
        /// goes on): the truth of a scattering model apart from surface interreflection.
        #[arg(long, value_name = "N")]
        surface_bounces: Option<u32>,
        /// Samples per pixel (at most).
        #[arg(long, default_value_t = 256)]
        spp: u32,
        /// Stop after this many seconds (positive, at most a year).
        #[arg(long, allow_hyphen_values = true, value_parser = parse_seconds)]
        time: Option<f64>,
        /// Stop once the mean relative standard error is below this fraction (e.g. 0.01).
        #[arg(long)]
        target_error: Option<f32>,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Image size, WxH (the same default as `render`).
        #[arg(long, default_value = DEFAULT_SIZE, value_parser = parse_size)]
        size: (u32, u32),
        /// Output: .exr (linear HDR) or .png. Without -o the image goes to reference.exr,
        /// replaced on every run; a file named with -o that exists is only replaced with
        /// --force.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Reuse and fill the reference cache ($LIGHTPROP_CACHE or target/lightprop-cache/reference).
        #[arg(long)]
        cache: bool,
        #[arg(long)]
        force: bool,
    },
    /// Write a scene for another renderer, to measure lightprop against its peers on the same
    /// scenes.
    Export {
        #[command(subcommand)]
        target: ExportTarget,
    },
    /// Run an ablation sweep (scenes x pipelines x a parameter grid, timed and scored against
    /// the path tracer), or merge shards of one, or write its report.
    Sweep(SweepArgs),
    /// Run the stability suite: every known failure mode of slicing rendered, measured against
    /// a stated bound (pass or fail), with report.md, results.json, charts and pictures
    /// (docs/stability.md). Exits non-zero when a case fails.
    Stability {
        /// Output folder (created); default target/stability.
        #[arg(short, long, default_value = "target/stability")]
        output: PathBuf,
        /// Write into a folder holding files that `lightprop stability` did not write.
        #[arg(long)]
        force: bool,
        /// Fewer steps, slice counts and samples: well under a minute on lavapipe.
        #[arg(long)]
        quick: bool,
        /// auto, gpu, cpu, or part of an adapter's name.
        #[arg(long, default_value = "auto")]
        adapter: AdapterChoice,
    },
    /// Run the generalization suite: scenes drawn at random from a seed, every pipeline family
    /// that applies against the reference's truths (single, full transport, surface-bounces
    /// 0), every feature's claim checked on every scene; writes report.md, results.json,
    /// charts and the scenes (docs/accuracy.md). Exits non-zero when a claim fails.
    Accuracy {
        /// Seed of the draw.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Scenes to draw.
        #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u32).range(1..=10000))]
        count: u32,
        /// Image size of renders and truths, WxH.
        #[arg(long, default_value = "64x64", value_parser = parse_size)]
        size: (u32, u32),
        /// Samples per pixel of every truth.
        #[arg(long, default_value_t = 128, value_parser = clap::value_parser!(u32).range(1..))]
        spp: u32,
        /// Frames per render; the time per frame is the median after the first.
        #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=1000))]
        frames: u32,
        /// Also render each full-transport truth at a second seed and report the FLIP
        /// between the two (the truths' noise).
        #[arg(long)]
        noise: bool,
        /// Output folder (created); default target/accuracy.
        #[arg(short, long, default_value = "target/accuracy")]
        output: PathBuf,
        /// Write into a folder that holds files already (its report files are replaced).
        #[arg(long)]
        force: bool,
        /// Only write the drawn scenes as DIR/<id>.ron (renderable RON) and stop.
        #[arg(long, value_name = "DIR")]
        write_scenes: Option<PathBuf>,
        /// The folder with bunny.obj and mri_head_128x128x16.nrrd; default: ./assets, else
        /// the repository's.
        #[arg(long, value_name = "DIR")]
        assets: Option<PathBuf>,
        /// auto, gpu, cpu, or part of an adapter's name.
        #[arg(long, default_value = "auto")]
        adapter: AdapterChoice,
    },
    /// Compare two images (test first, reference second): RMSE, relMSE, SSIM, FLIP. Linear
    /// HDR (.exr) images are tonemapped for SSIM and FLIP; when either is an 8-bit sRGB image
    /// (.png, as render writes by default), both are compared as shown (an .exr through
    /// --tonemap and --exposure), with a warning that display values are not radiance.
    Compare {
        test: PathBuf,
        reference: PathBuf,
        /// Write the FLIP error map (magma) here.
        #[arg(long)]
        map: Option<PathBuf>,
        /// Display transform for SSIM and FLIP: linear, reinhard or aces.
        #[arg(long, default_value = "aces")]
        tonemap: String,
        /// Exposure in stops before the tonemap.
        #[arg(long, default_value_t = 0.0)]
        exposure: f32,
        #[arg(long)]
        force: bool,
    },
}

#[derive(clap::Args)]
struct PlanArgs {
    /// Scene file (RON).
    #[arg(required_unless_present_any = ["fit", "fit_gains"], conflicts_with_all = ["fit", "fit_gains"])]
    scene: Option<PathBuf>,
    /// Image size, WxH.
    #[arg(long, default_value = "512x512", value_parser = parse_size)]
    size: (u32, u32),
    /// The most mean FLIP against the path tracer (default 0.02 when no budget is given).
    #[arg(long, value_name = "FLIP", allow_hyphen_values = true, value_parser = parse_error_budget)]
    error_budget: Option<f64>,
    /// The most frame ms (on the adapter the planner's model was measured on).
    #[arg(long, value_name = "MS", allow_hyphen_values = true, value_parser = parse_time_budget)]
    time_budget: Option<f64>,
    /// auto, single or multiple.
    #[arg(long, value_enum, default_value = "auto")]
    scattering: lightprop::planner::Scattering,
    /// auto, hard or soft.
    #[arg(long, value_enum, default_value = "auto")]
    shadows: lightprop::planner::Shadows,
    /// Write the planned pipeline (RON) here; with --fit, the model (JSON).
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Overwrite the output if it exists.
    #[arg(long)]
    force: bool,
    /// Print the plan as JSON instead of the table.
    #[arg(long)]
    json: bool,
    /// Fit the model from this sweep results folder (or its results.json), reading the
    /// sweep's scene files relative to the current folder; needs -o.
    #[arg(long, value_name = "RESULTS")]
    fit: Option<PathBuf>,
    /// Fit what multiple scattering and soft shadows buy from this generalization-suite
    /// report folder (its results.json and scenes/, e.g. docs/accuracy); needs -o.
    #[arg(long, value_name = "REPORT", conflicts_with = "fit")]
    fit_gains: Option<PathBuf>,
}

#[derive(Subcommand)]
enum ExportTarget {
    /// Mitsuba 3: scene.xml, world-space OBJ meshes, the medium baked to σt and albedo .vol
    /// grids, background.txt, and README.txt listing every parameter and what Mitsuba cannot
    /// express (also printed).
    Mitsuba {
        /// Scene file (RON).
        scene: PathBuf,
        /// Output folder (created; a non-empty one needs --force).
        #[arg(short, long)]
        output: PathBuf,
        /// Samples per pixel (the `spp` default in scene.xml; `mitsuba -D spp=N` overrides it).
        #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..))]
        spp: u32,
        /// Film size, WxH (the `resx`/`resy` defaults in scene.xml).
        #[arg(long, default_value = "512x512", value_parser = parse_size)]
        size: (u32, u32),
        /// volpath max_depth 2: one scattering event lit by every emitter, ambient occluded
        /// (default: -1, full multiple scattering).
        #[arg(long, conflicts_with = "max_depth")]
        single: bool,
        /// volpath max_depth as Mitsuba counts it (1: emitters only, 2: single scattering, ...).
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
        max_depth: Option<u32>,
        /// Write into a folder that already holds files (replaces an earlier export's files).
        #[arg(long)]
        force: bool,
    },
}

#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
struct SweepArgs {
    #[command(subcommand)]
    action: Option<SweepAction>,
    /// Sweep file (RON): scenes, pipelines, grid, size, repeats, reference.
    #[arg(required = true)]
    sweep: Option<PathBuf>,
    /// Results folder (default target/sweeps/<sweep file stem>); a shard writes into
    /// shard-<i>-of-<N> under it.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Run one shard: i/N (rows whose index is i mod N), or `env` for SLURM_ARRAY_TASK_ID /
    /// SLURM_ARRAY_TASK_COUNT or JOB_COMPLETION_INDEX / LIGHTPROP_SHARD_COUNT.
    #[arg(long)]
    shard: Option<String>,
    /// Timed frames per configuration (overrides the sweep file's `repeats`).
    #[arg(long)]
    repeats: Option<u32>,
    /// Discard earlier results in the folder and start over.
    #[arg(long)]
    force: bool,
    /// Configurations prepared at once; their timed frames interleave in shuffled order.
    #[arg(long, default_value_t = 8)]
    batch: usize,
    /// auto, gpu, cpu, or part of an adapter's name.
    #[arg(long, default_value = "auto")]
    adapter: AdapterChoice,
    /// Write report.md and the charts into the folder when the sweep is done.
    #[arg(long)]
    report: bool,
}

#[derive(Subcommand)]
enum SweepAction {
    /// Join the results folders of a sweep's shards into one (sorted; conflicting duplicates
    /// are an error).
    Merge {
        /// Results folders, or folders holding shard-* results folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// The merged results folder.
        #[arg(short, long)]
        output: PathBuf,
        /// Overwrite results already in the output folder.
        #[arg(long)]
        force: bool,
    },
    /// Compare two results folders row by row, timing columns aside (exit 1 on a difference).
    Diff { first: PathBuf, second: PathBuf },
    /// Write report.md with Pareto and convergence charts (SVG and PNG) into a results folder.
    Report {
        dir: PathBuf,
        /// The command that regenerates the results, quoted in the report.
        #[arg(long)]
        command: Option<String>,
        /// Overwrite a report.md that `lightprop sweep report` did not write.
        #[arg(long)]
        force: bool,
    },
}

/// The image size `render` and `reference` default to, so their default outputs compare.
const DEFAULT_SIZE: &str = "512x512";

/// Where `render` and `reference` write without -o, and whether that may replace an existing
/// file: the default output is replaced on every run (a repeated command just works), a path
/// given with -o only with --force.
fn output_or_default(output: &Option<PathBuf>, default: &str, force: bool) -> (PathBuf, bool) {
    match output {
        Some(p) => (p.clone(), force),
        None => (PathBuf::from(default), true),
    }
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("`{s}` is not WxH, e.g. 512x512"))?;
    let w: u32 = w
        .trim()
        .parse()
        .map_err(|_| format!("width `{w}` is not a positive integer"))?;
    let h: u32 = h
        .trim()
        .parse()
        .map_err(|_| format!("height `{h}` is not a positive integer"))?;
    if w == 0 || h == 0 || w > 16384 || h > 16384 {
        return Err(format!("{w}x{h}: each side must be in 1..=16384"));
    }
    Ok((w, h))
}

fn parse_budget(s: &str, what: &str, example: &str, max: f64) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a number; give {what}, e.g. {example}"))?;
    if !(v > 0.0 && v <= max) {
        return Err(format!(
            "{} is not in (0, {max}]; give {what}, e.g. {example}",
            s.trim()
        ));
    }
    Ok(v)
}

fn parse_seconds(s: &str) -> Result<f64, String> {
    parse_budget(
        s,
        "a positive number of seconds (at most a year)",
        "60",
        365.0 * 86400.0,
    )
}

fn parse_error_budget(s: &str) -> Result<f64, String> {
    parse_budget(s, "a mean FLIP above 0 and at most 1", "0.03", 1.0)
}

fn parse_time_budget(s: &str) -> Result<f64, String> {
    parse_budget(s, "a positive frame time in ms", "200", f64::MAX)
}

/// Plans `scene_path` and prints the plan (table or JSON).
fn make_plan(
    scene_path: &Path,
    request: &lightprop::planner::Request,
    json: bool,
) -> Result<(Scene, lightprop::planner::Plan)> {
    let scene = Scene::load(scene_path)?;
    let medium = lightprop::scene::Medium::from_scene(&scene)?;
    let features = lightprop::planner::Features::of(&scene, &medium, request.size);
    let model = lightprop::planner::embedded_model();
    let gains = lightprop::planner::embedded_gains();
    let plan = lightprop::planner::plan(&scene, &features, &model, &gains, request)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&plan)?);
    } else {
        print!("{}", plan.table());
    }
    Ok((scene, plan))
}

fn plan_command(args: &PlanArgs) -> Result<()> {
    if let Some(dir) = &args.fit_gains {
        let Some(output) = &args.output else {
            bail!(
                "--fit-gains needs -o GAINS.json (the committed gains are crates/planner/src/gains.json)"
            );
        };
        lightprop_io::check_output(output, args.force)?;
        let gains = lightprop::planner::fit_suite(dir, &dir.display().to_string())
            .map_err(anyhow::Error::msg)?;
        lightprop_io::write_file(output, gains.to_json().as_bytes(), args.force)?;
        for g in [&gains.single_gap, &gains.multiple, &gains.soft] {
            println!(
                "{}: ln ratio = {:.3} {:+.3} ln({}) {:+.3} [meshes]; {} scenes, rms {:.3}, leave-one-out {:.3} (mean alone {:.3}), side right on {}; time x{:.2}",
                g.what,
                g.intercept,
                g.slope,
                g.x,
                g.meshes,
                g.scenes,
                g.rms_ln,
                g.loo_rms_ln,
                g.loo_rms_ln_mean,
                g.loo_side_agrees,
                g.time_ratio
            );
        }
        println!("wrote {}", output.display());
        return Ok(());
    }
    if let Some(fit) = &args.fit {
        let Some(output) = &args.output else {
            bail!(
                "--fit needs -o MODEL.json (the committed model is crates/planner/src/model.json)"
            );
        };
        lightprop_io::check_output(output, args.force)?;
        let dir = if fit.is_dir() {
            fit.clone()
        } else {
            fit.parent().map(Path::to_path_buf).unwrap_or_default()
        };
        let results = lightprop::ablation::Results::read(&dir)?.ok_or_else(|| {
            anyhow::anyhow!(
                "{}: no {} there; run the sweep first (lightprop sweep sweeps/planner.ron -o docs/ablations/planner)",
                dir.display(),
                lightprop::ablation::RESULTS_JSON
            )
        })?;
        let root = std::env::current_dir()?;
        let features =
            lightprop::planner::sweep_features(&results, &root).map_err(anyhow::Error::msg)?;
        let source = dir.display().to_string();
        let model = lightprop::planner::fit(&results, &features, &source, &[])
            .map_err(anyhow::Error::msg)?;
        lightprop_io::write_file(output, model.to_json().as_bytes(), args.force)?;
        for t in &model.time {
            println!(
                "time  {:<12} {:.2} ms + {:.3} ms/slice + {:.3} ms/M(slice x covered eye px) + {:.3} ms/M(slice x light texel); {} rows, relative rms {:.3}",
                t.family,
                t.fixed_ms,
                t.slice_ms,
                t.eye_ms_per_mpx,
                t.light_ms_per_mtx,
                t.rows,
                t.rel_rms
            );
        }
        for e in &model.error {
            println!(
                "error {:<12} level ln FLIP {:.3} (FLIP {:.4}) over {}, {} configurations; rms {:.3} in ln FLIP",
                if e.meshes { "meshes" } else { "volume only" },
                e.level,
                e.level.exp(),
                e.scenes.join(", "),
                e.effects.len(),
                e.rms_ln
            );
        }
        println!("wrote {}", output.display());
        return Ok(());
    }
    let Some(scene) = &args.scene else {
        bail!("give a scene file, or --fit RESULTS");
    };
    if let Some(out) = &args.output {
        lightprop_io::check_output(out, args.force)?;
    }
    let request = lightprop::planner::Request {
        size: args.size,
        error_budget: args.error_budget,
        time_budget: args.time_budget,
        scattering: args.scattering,
        shadows: args.shadows,
    };
    let (_, plan) = make_plan(scene, &request, args.json)?;
    match &args.output {
        Some(out) => {
            lightprop_io::write_file(out, plan.text.as_bytes(), args.force)?;
            if !args.json {
                println!("  wrote     {}", out.display());
            }
        }
        None if !args.json => {
            println!("  (pass -o FILE.ron to write the pipeline)");
        }
        None => {}
    }
    Ok(())
}

fn load_scene(path: Option<&Path>) -> Result<Scene> {
    Ok(match path {
        Some(p) => Scene::load(p)?,
        None => Scene::default_scene(),
    })
}

fn load_pipeline(path: Option<&Path>, scene: &Scene) -> Result<PipelineFile> {
    Ok(match path {
        Some(p) => PipelineFile::load(p)?,
        None => PipelineFile::default_for(scene),
    })
}

/// How `render` runs: overwrite the output, treat warnings as errors, frames to render, and
/// the planner's budgets with --auto.
struct RenderRun {
    force: bool,
    strict: bool,
    frames: u32,
    auto: Option<(Option<f64>, Option<f64>)>,
    bricks: Option<u32>,
}

fn render(
    scene: Option<&Path>,
    pipeline: Option<&Path>,
    output: &Path,
    size: (u32, u32),
    adapter: &AdapterChoice,
    run: RenderRun,
) -> Result<()> {
    let RenderRun {
        force,
        strict,
        frames,
        auto,
        bricks,
    } = run;
    let ext = output
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if !matches!(ext.as_deref(), Some("png") | Some("exr")) {
        bail!("{}: the output must end in .png or .exr", output.display());
    }
    // Overwrite refusal, a missing or read-only folder: found before the render, not after.
    lightprop_io::check_output(output, force)?;
    let (scene, pipeline) = match auto {
        Some((error_budget, time_budget)) => {
            let Some(path) = scene else {
                bail!("--auto plans for a scene file: give one (e.g. scenes/smoke.ron)");
            };
            let request = lightprop::planner::Request {
                error_budget,
                time_budget,
                ..lightprop::planner::Request::new(size)
            };
            let (scene, plan) = make_plan(path, &request, false)?;
            let pipeline = PipelineFile::parse(
                &format!("<planned pipelines/{}>", plan.pipeline),
                &plan.text,
            )?;
            (scene, pipeline)
        }
        None => {
            let scene = load_scene(scene)?;
            let pipeline = load_pipeline(pipeline, &scene)?;
            (scene, pipeline)
        }
    };
    let gpu = GpuContext::new(adapter)?;
    let scene_name = scene.source_name.clone();
    let mut renderer = Renderer::new(
        &gpu,
        scene,
        &pipeline,
        RenderOptions {
            size,
            strict,
            keep_alive: Vec::new(),
            volume_bricks: bricks.map_or(Bricking::Auto, Bricking::Always),
        },
    )?;
    let mut out = renderer.render(&gpu)?;
    // Frame times: the first (cold) frame, then the warm ones; the report printed is the warm
    // frame of median time.
    let first_ms = out.report.frame_ms;
    let mut warm = Vec::new();
    for _ in 1..frames {
        out = renderer.render(&gpu)?;
        warm.push(out.report.clone());
    }
    let median_report = (!warm.is_empty()).then(|| {
        warm.sort_by(|a, b| a.frame_ms.total_cmp(&b.frame_ms));
        warm[warm.len() / 2].clone()
    });
    // Atomic: a failed write leaves no partial file and an existing one as it was.
    match ext.as_deref() {
        Some("exr") => out.hdr.write_exr_to(output, force)?,
        _ => lightprop::metrics::save_png(&out.display, output, force)?,
    }
    println!("lightprop render");
    println!("  scene     {scene_name}");
    println!(
        "  pipeline  {} ({})",
        pipeline.spec.name, pipeline.source.file
    );
    println!("  adapter   {}", gpu.describe());
    let eye = renderer.eye_size();
    let supersampled = if eye == size {
        String::new()
    } else {
        format!(
            ", eye passes {}x{} (area-filtered to the image)",
            eye.0, eye.1
        )
    };
    println!(
        "  size      {}x{}, light buffer {}x{}{supersampled}",
        size.0,
        size.1,
        renderer.light_size().0,
        renderer.light_size().1
    );
    println!(
        "  slices    {} of {} run, {} empty skipped ({:?}, spacing {:.4}, axis {:.3?})",
        out.regions.slices.len(),
        out.plan.count,
        out.regions.skipped,
        out.plan.order,
        out.plan.spacing,
        out.plan.axis
    );
    println!(
        "  scatter   {}",
        out.scattering
            .as_deref()
            .unwrap_or("single scattering (no Scattering node)")
    );
    println!(
        "  shadows   {}",
        out.soft_shadows
            .as_deref()
            .map_or("hard (no SoftShadows node)".to_owned(), |s| format!(
                "soft: {s}"
            ))
    );
    if out.lights.len() > 1 {
        for l in &out.lights {
            let who: Vec<String> = l.members.iter().map(|i| format!("lights[{i}]")).collect();
            println!(
                "  light     {}: {}, {:.1} ms, {} slices",
                who.join(" + "),
                l.description,
                l.frame_ms,
                l.slices
            );
        }
    }
    let m = renderer.meshes();
    if !m.clusters.is_empty() {
        let c = &out.regions.counts;
        let clusters: u32 = c.clusters.iter().sum();
        println!(
            "  meshes    {} triangles in {} clusters ({} degenerate dropped, {} clusters behind the eye)",
            m.triangles(),
            clusters,
            m.degenerate,
            out.regions.behind_camera
        );
        println!(
            "  regions   1: {} triangles ({} clusters), 2: {} ({}), 3: {} ({})",
            c.triangles[0],
            c.clusters[0],
            c.triangles[1],
            c.clusters[1],
            c.triangles[2],
            c.clusters[2]
        );
    }
    println!(
        "  medium    generated or read in {:.2} s",
        renderer.medium_seconds
    );
    for (i, u) in renderer.uploads().iter().enumerate() {
        let loaded = renderer.medium().volumes.get(i);
        let note: String = [
            loaded.and_then(|v| v.source_note.as_deref()),
            u.converted.as_deref(),
        ]
        .into_iter()
        .flatten()
        .map(|c| format!(" ({c})"))
        .collect();
        let mib = |b: u64| b as f64 / (1 << 20) as f64;
        let bricks = u.bricked.as_ref().map_or(String::new(), |b| {
            format!(
                ", in bricks of {}{}: {} of {} stored, against {:.1} MiB dense",
                b.brick,
                if b.past_limit {
                    " (past the adapter's 3D texture limit)"
                } else {
                    ""
                },
                b.stored,
                b.total,
                mib(b.dense_bytes)
            )
        });
        println!(
            "  volume {i}  {:?}, {:.1} MiB{bricks}{note}",
            u.format,
            mib(u.bytes)
        );
    }
    match &median_report {
        None => print!("{}", out.report),
        Some(median) => {
            println!(
                "  frames    {frames}: first {first_ms:.1} ms (with lazy shader compiles), warm median {:.1} ms (min {:.1}, max {:.1}); the table is the median warm frame's",
                median.frame_ms,
                warm[0].frame_ms,
                warm[warm.len() - 1].frame_ms
            );
            print!("{median}");
        }
    }
    for (target, (asked, used)) in renderer.graph().graph().format_fallbacks() {
        println!(
            "  format    {target}: {used:?} instead of {asked:?} (this adapter cannot render {asked:?})"
        );
    }
    // A node of the file that does not run is worth knowing: a Scattering node whose channels
    // no EyeComposite(scattering: true) reads leaves single scattering in the image.
    for (node, reason) in renderer.graph().graph().pruned() {
        println!("  pruned    node `{node}`: {reason}");
    }
    if out.plan.warnings.is_empty() {
        println!("  warnings  none");
    }
    for w in &out.plan.warnings {
        println!("  warning   {w}");
    }
    println!("  wrote     {}", output.display());
    Ok(())
}

fn graph(pipeline: &Path, dot: bool, size: (u32, u32)) -> Result<()> {
    let p = PipelineFile::load(pipeline)?;
    let compiled = lightprop::compile_pipeline(&p, size, &[])?;
    if dot {
        print!("{}", compiled.to_dot());
    } else {
        print!("{compiled}");
    }
    Ok(())
}

/// Compiles the pipeline (and checks the scene against it) as `render` would, without a
/// device.
fn validate(pipeline: &Path, scene: Option<&Path>) -> Result<()> {
    let p = PipelineFile::load(pipeline)?;
    let compiled = lightprop::compile_pipeline(&p, (512, 512), &[])?;
    // Scene errors come before the adapter is opened.
    let scene = scene.map(|s| Scene::load(s).map(|l| (s, l))).transpose()?;
    // The limits render checks. What fits wgpu's default limits fits every adapter, and no
    // device is opened; past them, the adapter's own limits decide (the defaults where none
    // opens).
    if lightprop::check_graph(&compiled, &wgpu::Limits::default()).is_err() {
        let limits = GpuContext::new(&AdapterChoice::Auto)
            .map(|gpu| gpu.device.limits())
            .unwrap_or_default();
        lightprop::check_graph(&compiled, &limits)?;
    }
    println!("{}: ok ({})", p.source.file, p.spec.name);
    if let Some((s, scene)) = scene {
        lightprop::check_supported(&scene, &p.spec.name, &compiled)?;
        println!("{}: ok", s.display());
    }
    Ok(())
}

/// Lists every pass kind a pipeline file can name.
fn passes() {
    println!("{:<18} {:<10} what it does", "pass", "scope");
    for (name, scope, summary) in lightprop::registry().kinds() {
        println!("{name:<18} {scope:<10} {summary}");
    }
}

#[allow(clippy::too_many_arguments)]
fn reference(
    scene: &Path,
    mode: lightprop_reference::Mode,
    surface_bounces: Option<u32>,
    spp: u32,
    time: Option<f64>,
    target_error: Option<f32>,
    seed: u64,
    size: (u32, u32),
    output: &Path,
    cache: bool,
    force: bool,
) -> Result<()> {
    let mut cmd = lightprop_reference::RenderCommand::new(scene, output);
    cmd.mode = mode;
    cmd.surface_bounces = surface_bounces;
    cmd.spp = spp;
    cmd.time_budget = time.map(std::time::Duration::from_secs_f64);
    cmd.target_rel_error = target_error;
    cmd.seed = seed;
    (cmd.width, cmd.height) = size;
    cmd.force = force;
    cmd.cache = cache.then(lightprop_reference::ReferenceCache::with_default_dir);
    let summary = lightprop_reference::render_command(&cmd)?;
    match surface_bounces {
        Some(n) => println!("lightprop reference ({mode}, surface bounces {n}): {summary}"),
        None => println!("lightprop reference ({mode}): {summary}"),
    }
    Ok(())
}

fn compare(
    test: &Path,
    reference: &Path,
    map: Option<&Path>,
    tonemap: &str,
    exposure: f32,
    force: bool,
) -> Result<()> {
    use lightprop::metrics::Tonemap;
    let tonemap = match tonemap.to_ascii_lowercase().as_str() {
        "linear" => Tonemap::Linear,
        "reinhard" => Tonemap::Reinhard,
        "aces" => Tonemap::Aces,
        other => bail!("--tonemap {other}: use linear, reinhard or aces"),
    };
    if let Some(m) = map {
        lightprop_io::check_output(m, force)?;
    }
    use lightprop::metrics::ImageFile;
    let (a, b) = (ImageFile::read(test)?, ImageFile::read(reference)?);
    let (w, h) = a.size();
    let (report, maps) = match (&a, &b) {
        (ImageFile::Linear(a), ImageFile::Linear(b)) => (
            lightprop::metrics::compare(a, b, tonemap, exposure)?,
            (
                lightprop::metrics::to_srgb8(a, tonemap, exposure),
                lightprop::metrics::to_srgb8(b, tonemap, exposure),
            ),
        ),
        _ => {
            // At least one image holds display values: compare both as they are shown.
            let display = |f: &ImageFile| matches!(f, ImageFile::Display { .. });
            let how = if display(&a) && display(&b) {
                format!(
                    "{} and {} are 8-bit sRGB images: tonemapped display values, not radiance. \
                     SSIM and FLIP compare them as shown (--tonemap and --exposure do not apply)",
                    test.display(),
                    reference.display()
                )
            } else {
                let (png, exr) = if display(&a) {
                    (test, reference)
                } else {
                    (reference, test)
                };
                format!(
                    "{} is an 8-bit sRGB image: tonemapped display values, not radiance. {} is \
                     shown with --tonemap {} --exposure {exposure} (the default pipelines' \
                     Resolve; give the pipeline's own if it differs) and both are compared as \
                     shown",
                    png.display(),
                    exr.display(),
                    format!("{tonemap:?}").to_ascii_lowercase()
                )
            };
            eprintln!(
                "warning: {how}; RMSE and relMSE are of the sRGB-decoded display values. For \
                 radiance metrics render both as .exr (-o out.exr)."
            );
            let (a8, al) = a.displayed(tonemap, exposure);
            let (b8, bl) = b.displayed(tonemap, exposure);
            (
                lightprop::metrics::compare_display((&a8, &al), (&b8, &bl))?,
                (a8, b8),
            )
        }
    };
    println!("{} vs {} ({w}x{h}):", test.display(), reference.display());
    println!("{report}");
    if let Some(m) = map {
        let map = lightprop::metrics::flip(&maps.0, &maps.1)?.error_map;
        lightprop::metrics::save_png(&map, m, force)?;
        println!("FLIP error map: {}", m.display());
    }
    Ok(())
}

fn export(target: &ExportTarget) -> Result<()> {
    use lightprop_export::{Depth, MitsubaOptions};
    let ExportTarget::Mitsuba {
        scene,
        output,
        spp,
        size,
        single,
        max_depth,
        force,
    } = target;
    let loaded = Scene::load(scene)?;
    let medium = lightprop::scene::Medium::from_scene(&loaded)?;
    let depth = match (single, max_depth) {
        (true, _) => Depth::Single,
        (false, Some(n)) => Depth::Max(*n),
        (false, None) => Depth::Unbounded,
    };
    let opts = MitsubaOptions {
        size: *size,
        spp: *spp,
        depth,
        force: *force,
    };
    let report = lightprop_export::export_mitsuba(&loaded, &medium, output, &opts)?;
    print!("{report}");
    Ok(())
}

fn stability(output: &Path, force: bool, quick: bool, adapter: &AdapterChoice) -> Result<()> {
    use lightprop::stability::{self, StabilityOptions};
    // A bad folder fails before the device opens.
    stability::prepare_output(output, force)?;
    let gpu = GpuContext::new(adapter)?;
    let command: Vec<String> = std::iter::once("lightprop".to_owned())
        .chain(std::env::args().skip(1))
        .collect();
    let report = stability::run(
        &gpu,
        &StabilityOptions {
            out: output.to_path_buf(),
            force,
            quick,
            command: Some(command.join(" ")),
            progress: true,
        },
    )?;
    println!("lightprop stability{}", if quick { " --quick" } else { "" });
    println!("  adapter   {}", report.adapter);
    for c in &report.cases {
        let failed: Vec<&str> = c
            .checks
            .iter()
            .filter(|k| !k.pass)
            .map(|k| k.name.as_str())
            .collect();
        println!(
            "  {:<14} {} ({} of {} checks, {:.1} s){}",
            c.id,
            if c.pass { "pass" } else { "FAIL" },
            c.checks.len() - failed.len(),
            c.checks.len(),
            c.seconds,
            if failed.is_empty() {
                String::new()
            } else {
                format!(": failed {}", failed.join("; "))
            }
        );
        for n in c.notes.iter().filter(|n| n.starts_with("error")) {
            println!("                 {n}");
        }
    }
    println!(
        "  result    {} of {} cases pass in {:.1} s",
        report.passed,
        report.cases.len(),
        report.seconds
    );
    println!("  wrote     {}", output.join("report.md").display());
    if report.failed > 0 {
        bail!(
            "{} stability case(s) failed; see {}",
            report.failed,
            output.join("report.md").display()
        );
    }
    Ok(())
}

/// What `lightprop accuracy` was asked (one struct, as clap gives it).
struct AccuracyArgs<'a> {
    seed: u64,
    count: u32,
    size: (u32, u32),
    spp: u32,
    frames: u32,
    noise: bool,
    output: &'a Path,
    force: bool,
    write_scenes: Option<&'a Path>,
    assets: Option<&'a Path>,
    adapter: &'a AdapterChoice,
}

fn accuracy(a: &AccuracyArgs) -> Result<()> {
    use lightprop::accuracy;
    let assets = a
        .assets
        .map_or_else(accuracy::draw::default_assets_dir, Path::to_path_buf);
    if let Some(dir) = a.write_scenes {
        let scenes = accuracy::draw_scenes(a.seed, 0, a.count, &assets)?;
        let written = accuracy::write_scenes(&scenes, dir, a.force)?;
        println!(
            "lightprop accuracy: wrote {} scenes of seed {} to {}",
            written.len(),
            a.seed,
            dir.display()
        );
        return Ok(());
    }
    // A bad folder fails before the device opens.
    accuracy::prepare_output(a.output, a.force)?;
    let gpu = GpuContext::new(a.adapter)?;
    let command: Vec<String> = std::iter::once("lightprop".to_owned())
        .chain(std::env::args().skip(1))
        .collect();
    let report = accuracy::run(
        &gpu,
        &accuracy::AccuracyOptions {
            seed: a.seed,
            count: a.count,
            size: a.size,
            spp: a.spp,
            frames: a.frames,
            noise: a.noise,
            out: a.output.to_path_buf(),
            // prepare_output has checked the folder; the suite fills it.
            force: true,
            cache: lightprop_reference::ReferenceCache::with_default_dir(),
            assets,
            command: Some(command.join(" ")),
            progress: true,
        },
    )?;
    let failed: Vec<&lightprop::accuracy::Claim> = report.failed().collect();
    println!(
        "lightprop accuracy: seed {}, {} scenes at {}x{}, {:.0} s ({:.0} s truths) on {}",
        report.seed,
        report.count,
        report.size.0,
        report.size.1,
        report.seconds,
        report.reference_seconds,
        report.adapter
    );
    for f in accuracy::report::summaries(&report) {
        println!(
            "  {:<22} FLIP median {:.4}, p90 {:.4}, worst {:.4} ({}), radiance ratio {:.3}, {:.1} ms/frame",
            f.pipeline,
            f.flip_median,
            f.flip_p90,
            f.worst.0,
            f.worst.1,
            f.ratio_median,
            f.frame_ms_median
        );
    }
    println!(
        "  claims    {} of {} hold",
        report.claims.len() - failed.len(),
        report.claims.len()
    );
    for c in &failed {
        println!("  FAILED    {}: {}", c.id, c.detail);
    }
    println!("  wrote     {}", a.output.join("report.md").display());
    if !failed.is_empty() {
        bail!(
            "{} claim(s) failed; see {}",
            failed.len(),
            a.output.join("report.md").display()
        );
    }
    Ok(())
}

fn sweep(args: &SweepArgs) -> Result<()> {
    use lightprop::ablation::{self, Results, RunOptions, Shard, Sweep};
    match &args.action {
        Some(SweepAction::Merge {
            dirs,
            output,
            force,
        }) => {
            let dirs = ablation::result_dirs(dirs)?;
            let missing = ablation::missing_shards(&dirs);
            if !missing.is_empty() && !force {
                bail!(
                    "{} missing: the merge would hold only part of the sweep; merge every \
                     shard, or pass --force to merge these alone",
                    missing.join(", ")
                );
            }
            for m in &missing {
                eprintln!("warning: {m} is missing; the merge holds part of the sweep");
            }
            let mut parts = Vec::new();
            for d in &dirs {
                let r = Results::read(d)?
                    .with_context(|| format!("{}: no results.json", d.display()))?;
                parts.push((d.clone(), r));
            }
            let merged = ablation::merge(&parts)?;
            if Results::read(output)?.is_some() && !force {
                bail!(
                    "{} already holds results; pass --force to replace them with the merge",
                    output.display()
                );
            }
            merged.write(output)?;
            println!(
                "merged {} folder(s), {} rows into {}",
                dirs.len(),
                merged.rows.len(),
                output.display()
            );
            Ok(())
        }
        Some(SweepAction::Diff { first, second }) => {
            let read = |d: &Path| -> Result<Results> {
                Results::read(d)?.with_context(|| format!("{}: no results.json", d.display()))
            };
            let (a, b) = (read(first)?, read(second)?);
            let differences = ablation::diff(&a, &b);
            for d in &differences {
                println!("{d}");
            }
            if !differences.is_empty() {
                bail!(
                    "{} and {} differ in {} place(s) (timings aside)",
                    first.display(),
                    second.display(),
                    differences.len()
                );
            }
            println!(
                "{} and {} agree: {} rows, timings aside",
                first.display(),
                second.display(),
                a.rows.len()
            );
            Ok(())
        }
        Some(SweepAction::Report {
            dir,
            command,
            force,
        }) => {
            let results = Results::read(dir)?.with_context(|| {
                format!(
                    "{}: no results.json (run `lightprop sweep` first)",
                    dir.display()
                )
            })?;
            let path = ablation::write_report(&results, dir, command.as_deref(), *force)?;
            println!("wrote {}", path.display());
            Ok(())
        }
        None => {
            let Some(file) = &args.sweep else {
                bail!("give a sweep file: lightprop sweep SWEEP.ron");
            };
            let sweep = Sweep::load(file)?;
            let shard = args
                .shard
                .as_deref()
                .map(|s| Shard::parse(s, &|k| std::env::var(k).ok()))
                .transpose()
                .map_err(anyhow::Error::msg)?;
            let out = args.output.clone().unwrap_or_else(|| {
                let stem = file.file_stem().unwrap_or_default();
                Path::new("target/sweeps").join(stem)
            });
            let gpu = GpuContext::new(&args.adapter)?;
            let backend = lightprop::GpuBackend::new(&gpu);
            let opts = RunOptions {
                out,
                shard,
                repeats: args.repeats,
                force: args.force,
                batch: args.batch,
                progress: true,
            };
            let summary = ablation::run(&sweep, &backend, &opts)?;
            println!("lightprop sweep {}", file.display());
            println!("  adapter   {}", summary.adapter);
            if let Some(s) = shard {
                println!("  shard     {s}");
            }
            println!(
                "  rows      {} run, {} already done, {} in {}",
                summary.ran,
                summary.resumed,
                summary.rows_in_shard,
                if shard.is_some() {
                    "this shard"
                } else {
                    "the sweep"
                }
            );
            for n in &summary.notes {
                println!("  note      {n}");
            }
            println!(
                "  wrote     {} and {}",
                summary.dir.join(ablation::RESULTS_CSV).display(),
                summary.dir.join(ablation::RESULTS_JSON).display()
            );
            if args.report {
                let results = Results::read(&summary.dir)?
                    .with_context(|| format!("{}: no results.json", summary.dir.display()))?;
                let command: Vec<String> = std::iter::once("lightprop".to_owned())
                    .chain(std::env::args().skip(1))
                    .collect();
                let path = ablation::write_report(
                    &results,
                    &summary.dir,
                    Some(&command.join(" ")),
                    false,
                )?;
                println!("  report    {}", path.display());
            }
            Ok(())
        }
    }
}

/// Mesa's Vulkan device-select layer looks for a Wayland display while wgpu lists adapters,
/// and without a session libwayland prints `error: XDG_RUNTIME_DIR is invalid or not set in
/// the environment.` twice. lightprop opens no window, so where there is no session (no
/// absolute XDG_RUNTIME_DIR) and nobody asked the layer to pick a device
/// (MESA_VK_DEVICE_SELECT), the layer is switched off with NODEVICE_SELECT=1: wgpu lists and
/// picks adapters itself, so nothing else changes.
fn quiet_device_select() {
    let no_session =
        std::env::var_os("XDG_RUNTIME_DIR").is_none_or(|d| !std::path::Path::new(&d).is_absolute());
    let untouched = std::env::var_os("NODEVICE_SELECT").is_none()
        && std::env::var_os("MESA_VK_DEVICE_SELECT").is_none();
    if no_session && untouched {
        // SAFETY: `set_var` is unsound only while another thread may read or write the
        // environment. This runs first in `main`, before the logger, clap, wgpu, rayon or
        // anything else has started a thread, so the process has exactly one thread here.
        #[allow(unsafe_code)]
        unsafe {
            std::env::set_var("NODEVICE_SELECT", "1");
        }
    }
}

/// Rust ignores SIGPIPE, so printing to a pipe whose reader has gone (`lightprop plan | head`)
/// fails every later `println!` with a panic. A command-line tool ends quietly there, as the
/// shell's other tools do: the default action, which ends the process at the write.
fn default_sigpipe() {
    // SAFETY: `signal` with SIG_DFL replaces a disposition and touches no memory of ours; this
    // runs first in `main`, before any thread exists.
    #[cfg(unix)]
    #[allow(unsafe_code)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() {
    default_sigpipe();
    quiet_device_select();
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let cli = Cli::parse();
    if let Some(b) = cli.memory_budget {
        lightprop_io::set_memory_budget(b);
    }
    let result = match &cli.command {
        Command::Render {
            scene,
            pipeline,
            output,
            size,
            adapter,
            force,
            strict,
            frames,
            auto,
            error_budget,
            time_budget,
            volume_bricks,
        } => {
            let (output, force) = output_or_default(output, "lightprop.png", *force);
            render(
                scene.as_deref(),
                pipeline.as_deref(),
                &output,
                *size,
                adapter,
                RenderRun {
                    force,
                    strict: *strict,
                    frames: *frames,
                    auto: auto.then_some((*error_budget, *time_budget)),
                    bricks: *volume_bricks,
                },
            )
        }
        Command::View {
            scene,
            pipeline,
            size,
            adapter,
            script,
            report,
            force,
        } => lightprop_viewer::run(lightprop_viewer::ViewOptions {
            scene: scene.clone(),
            pipeline: pipeline.clone(),
            size: *size,
            adapter: adapter.clone(),
            script: script.clone(),
            report: report.clone(),
            force: *force,
        }),
        Command::Plan(args) => plan_command(args),
        Command::Graph {
            pipeline,
            dot,
            size,
        } => graph(pipeline, *dot, *size),
        Command::Validate { pipeline, scene } => validate(pipeline, scene.as_deref()),
        Command::Passes => {
            passes();
            Ok(())
        }
        Command::Reference {
            scene,
            mode,
            surface_bounces,
            spp,
            time,
            target_error,
            seed,
            size,
            output,
            cache,
            force,
        } => {
            let (output, force) = output_or_default(output, "reference.exr", *force);
            reference(
                scene,
                *mode,
                *surface_bounces,
                *spp,
                *time,
                *target_error,
                *seed,
                *size,
                &output,
                *cache,
                force,
            )
        }
        Command::Compare {
            test,
            reference,
            map,
            tonemap,
            exposure,
            force,
        } => compare(test, reference, map.as_deref(), tonemap, *exposure, *force),
        Command::Export { target } => export(target),
        Command::Accuracy {
            seed,
            count,
            size,
            spp,
            frames,
            noise,
            output,
            force,
            write_scenes,
            assets,
            adapter,
        } => accuracy(&AccuracyArgs {
            seed: *seed,
            count: *count,
            size: *size,
            spp: *spp,
            frames: *frames,
            noise: *noise,
            output,
            force: *force,
            write_scenes: write_scenes.as_deref(),
            assets: assets.as_deref(),
            adapter,
        }),
        Command::Sweep(args) => sweep(args),
        Command::Stability {
            output,
            force,
            quick,
            adapter,
        } => stability(output, *force, *quick, adapter),
    };
    if let Err(e) = result {
        eprintln!("error: {}", error_text(&e));
        std::process::exit(1);
    }
}

/// The error and its causes, each cause once: a cause whose text the message already holds
/// (an OS or image error quoted by the error that wraps it) is not repeated.
fn error_text(e: &anyhow::Error) -> String {
    let mut text = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !text.contains(&c) {
            text.push_str(": ");
            text.push_str(&c);
        }
    }
    text
}
