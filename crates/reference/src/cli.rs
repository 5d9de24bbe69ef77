//! What the `lightprop reference` command does, for the binary to call.
use crate::cache::ReferenceCache;
use crate::error::ReferenceError;
use crate::integrator::Mode;
use crate::render::{RenderSettings, StopReason, render};
use indicatif::{ProgressBar, ProgressStyle};
use lightprop_metrics::{HdrImage, Tonemap, to_srgb8};
use lightprop_scene::{Medium, Scene};
use std::fmt;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Arguments of one reference render from the command line.
#[derive(Clone, Debug)]
pub struct RenderCommand {
    pub scene: PathBuf,
    pub output: PathBuf,
    pub mode: Mode,
    pub spp: u32,
    pub width: u32,
    pub height: u32,
    pub seed: u64,
    /// Multiple mode: the most surface bounces per path (`None`: full transport).
    pub surface_bounces: Option<u32>,
    pub time_budget: Option<Duration>,
    pub target_rel_error: Option<f32>,
    /// Overwrite `output` if it exists.
    pub force: bool,
    /// Read from / store into this reference cache.
    pub cache: Option<ReferenceCache>,
}

impl RenderCommand {
    /// A command with the default settings for `scene` -> `output`.
    pub fn new(scene: impl Into<PathBuf>, output: impl Into<PathBuf>) -> Self {
        let d = RenderSettings::default();
        RenderCommand {
            scene: scene.into(),
            output: output.into(),
            mode: d.mode,
            spp: d.spp,
            width: d.width,
            height: d.height,
            seed: d.seed,
            surface_bounces: None,
            time_budget: None,
            target_rel_error: None,
            force: false,
            cache: None,
        }
    }
}

/// What a [`RenderCommand`] produced.
#[derive(Clone, Debug)]
pub struct RenderSummary {
    pub output: PathBuf,
    pub spp_done: u32,
    pub mean_rel_std_error: f32,
    pub elapsed: Duration,
    pub paths_per_sec: f64,
    pub stopped_by: StopReason,
    pub from_cache: bool,
}

impl fmt::Display for RenderSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "wrote {} ({} spp, mean rel. std. error {:.2}%, {:.1} s, {:.0} paths/s{}{})",
            self.output.display(),
            self.spp_done,
            self.mean_rel_std_error * 100.0,
            self.elapsed.as_secs_f64(),
            self.paths_per_sec,
            match self.stopped_by {
                StopReason::Samples => "",
                StopReason::TimeBudget => ", stopped by the time budget",
                StopReason::TargetError => ", reached the error target",
            },
            if self.from_cache { ", from cache" } else { "" },
        )
    }
}

enum OutputFormat {
    Exr,
    Png,
}

fn output_format(path: &Path) -> Result<OutputFormat, ReferenceError> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("exr") => Ok(OutputFormat::Exr),
        Some("png") => Ok(OutputFormat::Png),
        _ => Err(ReferenceError::UnsupportedOutput {
            path: path.to_path_buf(),
        }),
    }
}

/// A progress bar over paths, drawn on stderr (hidden when stderr is not a terminal).
pub fn progress_bar() -> ProgressBar {
    let pb = ProgressBar::new(0);
    if let Ok(style) = ProgressStyle::with_template(
        "{spinner} [{elapsed_precise}] {wide_bar} {percent}% eta {eta} {msg}",
    ) {
        pb.set_style(style);
    }
    pb
}

/// Render a scene file to `.exr` (linear HDR) or `.png` (ACES, 0 EV, sRGB) with a progress
/// bar. Refuses to overwrite an existing output unless `force`; checks that before rendering.
pub fn render_command(cmd: &RenderCommand) -> Result<RenderSummary, ReferenceError> {
    let format = output_format(&cmd.output)?;
    // Settings that cannot render fail before anything is read or written.
    let settings = RenderSettings {
        width: cmd.width,
        height: cmd.height,
        mode: cmd.mode,
        spp: cmd.spp,
        time_budget: cmd.time_budget,
        target_rel_error: cmd.target_rel_error,
        seed: cmd.seed,
        surface_bounces: cmd.surface_bounces,
        ..RenderSettings::default()
    };
    settings.validate()?;
    if cmd.output.exists() && !cmd.force {
        return Err(ReferenceError::OutputExists {
            path: cmd.output.clone(),
        });
    }
    // The output's folder (created if missing) must take a new file before the render.
    if let Some(dir) = cmd.output.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| ReferenceError::io(dir, e))?;
    }
    lightprop_io::check_output(&cmd.output, cmd.force)
        .map_err(lightprop_metrics::MetricsError::from)?;
    let scene = Scene::load(&cmd.scene)?;
    let pb = progress_bar();
    let (image, summary) = match &cmd.cache {
        Some(cache) => {
            let r = cache.get_or_render(&scene, &settings, Some(&pb))?;
            let e = &r.entry;
            let s = RenderSummary {
                output: cmd.output.clone(),
                spp_done: e.spp_done,
                mean_rel_std_error: e.mean_rel_std_error,
                elapsed: Duration::from_secs_f64(e.elapsed_s),
                paths_per_sec: e.paths_per_sec,
                stopped_by: e.stopped_by,
                from_cache: r.from_cache,
            };
            (r.image, s)
        }
        None => {
            let medium = Medium::from_scene(&scene)?;
            let out = render(&scene, &medium, &settings, Some(&pb))?;
            let s = RenderSummary {
                output: cmd.output.clone(),
                spp_done: out.spp_done,
                mean_rel_std_error: out.mean_rel_std_error,
                elapsed: out.elapsed,
                paths_per_sec: out.paths_per_sec,
                stopped_by: out.stopped_by,
                from_cache: false,
            };
            (out.image, s)
        }
    };
    pb.finish_and_clear();
    write_image(&image, &cmd.output, format, cmd.force)?;
    Ok(summary)
}

/// Writes the image atomically: a failure leaves no partial file and an existing file as
/// it was.
fn write_image(
    image: &HdrImage,
    path: &Path,
    format: OutputFormat,
    overwrite: bool,
) -> Result<(), ReferenceError> {
    match format {
        OutputFormat::Exr => Ok(image.write_exr_to(path, overwrite)?),
        OutputFormat::Png => Ok(lightprop_metrics::save_png(
            &to_srgb8(image, Tonemap::Aces, 0.0),
            path,
            overwrite,
        )?),
    }
}
