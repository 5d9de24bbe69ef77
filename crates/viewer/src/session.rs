//! The viewer's state without its window: a loaded scene on the device, the camera orbit, the
//! pipeline text, the last good frame and the error shown. Every change the window's widgets
//! and a script make is an [`Action`] applied here, so a scripted run goes through exactly
//! the code a person's clicks do.

use crate::orbit::{Orbit, Preset};
use crate::params::{self, Value};
use anyhow::{Context, Result, anyhow, bail};
use glam::Vec3;
use lightprop_frame_graph::FrameReport;
use lightprop_gpu::GpuContext;
use lightprop_renderer::{
    EMBEDDED_PIPELINES, PipelineFile, RenderOptions, RenderOutput, Renderer, compile_pipeline,
};
use lightprop_scene::{Aabb, Light, Scene, TransferFunction};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// How long after the last camera or light change the view counts as moving (and renders
/// the coarse pipeline).
pub const SETTLE: Duration = Duration::from_millis(300);

/// One change to what the viewer shows, from a widget or a script line.
#[derive(Clone, Debug, serde::Deserialize, serde::Serialize)]
pub enum Action {
    /// Turn the camera about its target, degrees (yaw about up, pitch towards it).
    Orbit(f32, f32),
    /// Move the target across the view, in half view heights.
    Pan(f32, f32),
    /// Scale the distance to the target (0.5 halves it).
    Zoom(f32),
    /// Frame the whole scene.
    Fit,
    Preset(Preset),
    /// Change light `index`: its direction, its position (centre), its power scaled.
    Light {
        index: usize,
        #[serde(default)]
        direction: Option<Vec3>,
        #[serde(default)]
        position: Option<Vec3>,
        #[serde(default)]
        scale: Option<f32>,
    },
    /// Replace volume `volume`'s transfer function (as the scene file writes it).
    Transfer {
        volume: usize,
        transfer: TransferFunction,
    },
    /// Switch to a pipeline: an embedded one by name (`volume_soft.ron`) or a file.
    Pipeline(String),
    /// Set one parameter of one node: the `index`-th literal labelled `label` (0 for the
    /// first) of node `node`, to `value` as RON writes it (`2.0`, `true`, `Reinhard`).
    Param {
        node: String,
        label: String,
        #[serde(default)]
        index: usize,
        value: String,
    },
}

/// The frame on screen and what it cost.
#[derive(Debug)]
pub struct Frame {
    pub output: RenderOutput,
    /// Rendered with the coarse pipeline while the view moved.
    pub coarse: bool,
    /// Wall milliseconds of the whole render call.
    pub wall_ms: f64,
}

/// Where the pipeline came from, for live reload and the picker.
#[derive(Clone, Debug, PartialEq)]
pub enum PipelineOrigin {
    Embedded(String),
    File(PathBuf),
    /// Edited in the viewer (from either), not saved.
    Edited,
}

pub struct Session {
    pub gpu: GpuContext,
    pub renderer: Renderer,
    /// The scene file, if not the embedded default (watched for live reload).
    pub scene_path: Option<PathBuf>,
    /// The scene as loaded (the file's camera, lights and transfer functions).
    pub scene_file: Scene,
    pub pipeline_origin: PipelineOrigin,
    /// The pipeline at rest, parsed (its file name and text are [`Session::pipeline_name`]
    /// and [`Session::pipeline_text`]), and its coarse twin for moving views.
    rest: PipelineFile,
    coarse: PipelineFile,
    pub orbit: Orbit,
    /// The view's size at rest.
    pub size: (u32, u32),
    /// Render the coarse pipeline while the view moves.
    pub progressive: bool,
    /// The error shown (a located parse error, a refused pipeline), if the last change failed.
    pub error: Option<String>,
    pub frame: Option<Frame>,
    last_move: Option<Instant>,
    /// Frame times of the last frames, for the graph.
    pub history: Vec<f64>,
}

impl std::fmt::Debug for Session {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Session")
            .field("pipeline", &self.pipeline_name())
            .field("size", &self.size)
            .finish()
    }
}

/// Loads `scene` (the embedded default without one).
pub fn load_scene(scene: Option<&Path>) -> Result<Scene> {
    Ok(match scene {
        Some(p) => Scene::load(p)?,
        None => Scene::default_scene(),
    })
}

/// Resolves a pipeline argument: an embedded name or a file (the same rule as `render`).
pub fn load_pipeline(arg: &str) -> Result<(PipelineFile, PipelineOrigin)> {
    let path = Path::new(arg);
    if !path.exists()
        && let Some((name, text)) = EMBEDDED_PIPELINES.iter().find(|(n, _)| *n == arg)
    {
        let file = PipelineFile::parse(&format!("<embedded pipelines/{name}>"), text)?;
        return Ok((file, PipelineOrigin::Embedded((*name).to_owned())));
    }
    Ok((
        PipelineFile::load(path)?,
        PipelineOrigin::File(path.to_path_buf()),
    ))
}

/// The pipeline's text with the slice planner's spacing doubled (half the slices): what the
/// view renders while it moves, at half the size.
pub fn coarse_text(pipeline: &PipelineFile) -> String {
    let text = &pipeline.source.text;
    let mut out = text.clone();
    // Edit from the end, so earlier ranges stay valid.
    let mut found = params::params(&pipeline.spec, text);
    found.retain(|p| p.kind == "SlicePlanner" && p.label.starts_with("spacing."));
    for p in found.iter().rev() {
        let value = match (&p.value, p.label.as_str()) {
            (Value::Float(v), _) => Value::Float(v * 2.0),
            (Value::Int(n), l) if l.ends_with("Count") => Value::Int((n / 2).max(2)),
            _ => continue,
        };
        out = params::edit(&out, p, &value);
    }
    out
}

/// The size the coarse twin renders at while the view moves: half the view's.
fn coarse_size(size: (u32, u32)) -> (u32, u32) {
    ((size.0 / 2).max(16), (size.1 / 2).max(16))
}

/// The coarse twin of `rest` ([`coarse_text`]), checked to compile at `size`.
fn coarse_twin(rest: &PipelineFile, size: (u32, u32)) -> Result<PipelineFile> {
    let text = coarse_text(rest);
    let coarse = PipelineFile::parse(&format!("{} (coarse)", rest.source.file), &text)?;
    compile_pipeline(&coarse, size, &[])?;
    Ok(coarse)
}

/// The resident set of this process, KiB (Linux; 0 elsewhere).
pub fn rss_kib() -> u64 {
    std::fs::read_to_string("/proc/self/statm")
        .ok()
        .and_then(|s| s.split_whitespace().nth(1)?.parse::<u64>().ok())
        .map_or(0, |pages| pages * 4)
}

/// `light` with its direction, position and power changed as asked.
fn changed_light(
    light: &Light,
    direction: Option<Vec3>,
    position: Option<Vec3>,
    scale: Option<f32>,
) -> Result<Light> {
    let mut l = light.clone();
    if let Some(d) = direction {
        let d = d
            .try_normalize()
            .ok_or_else(|| anyhow!("a light direction must be a non-zero vector, not {d}"))?;
        match &mut l {
            Light::Directional { direction, .. }
            | Light::Spot { direction, .. }
            | Light::RectArea { direction, .. }
            | Light::DiskArea { direction, .. } => *direction = d,
            Light::Point { .. } => bail!("a point light has no direction; give its position"),
        }
    }
    if let Some(p) = position {
        if !p.is_finite() {
            bail!("a light position must be finite, not {p}");
        }
        match &mut l {
            Light::Point { position, .. } | Light::Spot { position, .. } => *position = p,
            Light::RectArea { center, .. } | Light::DiskArea { center, .. } => *center = p,
            Light::Directional { .. } => {
                bail!("a directional light has no position; give its direction")
            }
        }
    }
    if let Some(s) = scale {
        if !(s.is_finite() && s >= 0.0) {
            bail!("a light's power scale must be finite and not negative, not {s}");
        }
        l = l.with_color(l.color() * s);
    }
    Ok(l)
}

/// The direction a light shines along, if it has one.
pub fn light_direction(l: &Light) -> Option<Vec3> {
    match l {
        Light::Directional { direction, .. }
        | Light::Spot { direction, .. }
        | Light::RectArea { direction, .. }
        | Light::DiskArea { direction, .. } => Some(*direction),
        Light::Point { .. } => None,
    }
}

/// Where a light sits, if it has a place.
pub fn light_position(l: &Light) -> Option<Vec3> {
    match l {
        Light::Point { position, .. } | Light::Spot { position, .. } => Some(*position),
        Light::RectArea { center, .. } | Light::DiskArea { center, .. } => Some(*center),
        Light::Directional { .. } => None,
    }
}

impl Session {
    /// Loads `scene` onto `gpu` with `pipeline` (the scene's default without one) at `size`.
    pub fn new(
        gpu: GpuContext,
        scene_path: Option<PathBuf>,
        pipeline: Option<&str>,
        size: (u32, u32),
    ) -> Result<Session> {
        let scene = load_scene(scene_path.as_deref())?;
        let (pipeline, origin) = match pipeline {
            Some(p) => load_pipeline(p)?,
            None => {
                let p = PipelineFile::default_for(&scene);
                let name = p
                    .source
                    .file
                    .trim_start_matches("<embedded pipelines/")
                    .trim_end_matches('>')
                    .to_owned();
                (p, PipelineOrigin::Embedded(name))
            }
        };
        let renderer = Renderer::new(
            &gpu,
            scene.clone(),
            &pipeline,
            RenderOptions {
                size,
                ..RenderOptions::default()
            },
        )?;
        let coarse = coarse_twin(&pipeline, coarse_size(size))?;
        Ok(Session {
            orbit: Orbit::from_camera(&scene.camera),
            gpu,
            renderer,
            scene_path,
            scene_file: scene,
            pipeline_origin: origin,
            rest: pipeline,
            coarse,
            size,
            progressive: true,
            error: None,
            frame: None,
            last_move: None,
            history: Vec::new(),
        })
    }

    /// The rest pipeline, parsed.
    pub fn pipeline(&self) -> &PipelineFile {
        &self.rest
    }

    /// The rest pipeline's file name (`<embedded pipelines/...>` for an embedded one).
    pub fn pipeline_name(&self) -> &str {
        &self.rest.source.file
    }

    /// The rest pipeline's text.
    pub fn pipeline_text(&self) -> &str {
        &self.rest.source.text
    }

    /// Whether the view changed within [`SETTLE`].
    pub fn moving(&self) -> bool {
        self.progressive && self.last_move.is_some_and(|t| t.elapsed() < SETTLE)
    }

    /// Forgets the last move, so the next frame renders at rest.
    pub fn settle(&mut self) {
        self.last_move = None;
    }

    /// The union of the medium's and the meshes' boxes.
    pub fn bounds(&self) -> Option<Aabb> {
        let m = self.renderer.medium().bounds();
        let p = self.renderer.meshes().bounds();
        match (m, p) {
            (Some(a), Some(b)) => Some(a.union(&b)),
            (a, b) => a.or(b),
        }
    }

    /// Applies `action`. A failure is kept as the error shown and returned; what was shown
    /// before stays.
    pub fn apply(&mut self, action: &Action) -> Result<()> {
        let r = self.try_apply(action);
        match &r {
            Ok(()) => self.error = None,
            Err(e) => self.error = Some(format!("{e:#}")),
        }
        r
    }

    fn try_apply(&mut self, action: &Action) -> Result<()> {
        match action {
            Action::Orbit(y, p) => self.move_camera(|o| o.rotate(*y, *p)),
            Action::Pan(x, y) => self.move_camera(|o| o.pan(*x, *y)),
            Action::Zoom(f) => self.move_camera(|o| o.zoom(*f)),
            Action::Preset(p) => self.move_camera(|o| o.preset(*p)),
            Action::Fit => {
                let b = self
                    .bounds()
                    .ok_or_else(|| anyhow!("the scene is empty: nothing to fit"))?;
                self.move_camera(|o| o.fit(&b))
            }
            Action::Light {
                index,
                direction,
                position,
                scale,
            } => {
                let mut lights = self.renderer.scene().lights.clone();
                let n = lights.len();
                let l = lights.get_mut(*index).ok_or_else(|| {
                    anyhow!("lights[{index}]: the scene has {n} light(s); pick one below {n}")
                })?;
                *l = changed_light(l, *direction, *position, *scale)
                    .with_context(|| format!("lights[{index}]"))?;
                self.renderer.set_lights(lights)?;
                self.last_move = Some(Instant::now());
                Ok(())
            }
            Action::Transfer { volume, transfer } => {
                self.renderer
                    .set_transfer(&self.gpu, *volume, transfer.clone())?;
                Ok(())
            }
            Action::Pipeline(arg) => {
                let (file, origin) = load_pipeline(arg)?;
                self.use_pipeline(&file)?;
                self.pipeline_origin = origin;
                Ok(())
            }
            Action::Param {
                node,
                label,
                index,
                value,
            } => {
                let all = params::params(&self.rest.spec, self.pipeline_text());
                let p = all
                    .iter()
                    .filter(|p| p.node == *node && p.label == *label)
                    .nth(*index)
                    .ok_or_else(|| {
                        anyhow!(
                            "node `{node}` has no parameter `{label}` (#{index}); it has: {}",
                            all.iter()
                                .filter(|p| p.node == *node)
                                .map(|p| p.label.as_str())
                                .collect::<Vec<_>>()
                                .join(", ")
                        )
                    })?;
                let v = match &p.value {
                    Value::Int(_) => Value::Int(value.parse().with_context(|| {
                        format!("`{node}.{label}` takes a whole number, not `{value}`")
                    })?),
                    Value::Float(_) => Value::Float(value.parse().with_context(|| {
                        format!("`{node}.{label}` takes a number, not `{value}`")
                    })?),
                    Value::Bool(_) => Value::Bool(value.parse().with_context(|| {
                        format!("`{node}.{label}` takes true or false, not `{value}`")
                    })?),
                    Value::Variant { payload, .. } => Value::Variant {
                        name: value.clone(),
                        payload: *payload,
                    },
                };
                let text = params::edit(self.pipeline_text(), p, &v);
                let name = self.pipeline_name().to_owned();
                self.use_text(&name, &text)?;
                self.pipeline_origin = PipelineOrigin::Edited;
                Ok(())
            }
        }
    }

    fn move_camera(&mut self, f: impl FnOnce(&mut Orbit)) -> Result<()> {
        let mut o = self.orbit.clone();
        f(&mut o);
        self.renderer.set_camera(o.camera())?;
        self.orbit = o;
        self.last_move = Some(Instant::now());
        Ok(())
    }

    /// Parses and switches to pipeline text `text` named `name`.
    pub fn use_text(&mut self, name: &str, text: &str) -> Result<()> {
        let file = PipelineFile::parse(name, text)?;
        self.use_pipeline(&file)
    }

    fn use_pipeline(&mut self, file: &PipelineFile) -> Result<()> {
        // Both checked before either is used: the pipeline itself (its errors point into its
        // file), then its coarse twin, so that a refusal comes now, not mid-drag.
        compile_pipeline(file, self.size, &[])?;
        let coarse = coarse_twin(file, coarse_size(self.size))
            .map_err(|e| e.context("the coarse pipeline made from it for moving views"))?;
        self.renderer.set_pipeline_at(&self.gpu, file, self.size)?;
        self.rest = PipelineFile::parse(&file.source.file, &file.source.text)?;
        self.coarse = coarse;
        Ok(())
    }

    /// The view's rest size changed (the window was resized).
    pub fn resize(&mut self, size: (u32, u32)) {
        self.size = (size.0.clamp(16, 8192), size.1.clamp(16, 8192));
    }

    /// Renders the frame the view shows now: the coarse pipeline at half size while moving,
    /// the pipeline's own at the view size at rest. A failure is kept as the error shown and
    /// the last frame stays.
    pub fn render(&mut self) -> Result<()> {
        let coarse = self.moving();
        let started = Instant::now();
        let result = (|| -> Result<RenderOutput> {
            let (file, size) = if coarse {
                (&self.coarse, coarse_size(self.size))
            } else {
                (&self.rest, self.size)
            };
            self.renderer.set_pipeline_at(&self.gpu, file, size)?;
            Ok(self.renderer.render(&self.gpu)?)
        })();
        match result {
            Ok(output) => {
                let wall_ms = started.elapsed().as_secs_f64() * 1e3;
                self.history.push(wall_ms);
                if self.history.len() > 240 {
                    self.history.remove(0);
                }
                self.frame = Some(Frame {
                    output,
                    coarse,
                    wall_ms,
                });
                Ok(())
            }
            Err(e) => {
                self.error = Some(format!("{e:#}"));
                Err(e)
            }
        }
    }

    /// Prepares the coarse twin and renders one frame of it, unshown, so that the first
    /// move does not pay for its compile (about 250 ms at 256² on lavapipe). The next frame
    /// renders at rest as before.
    pub fn prewarm(&mut self) -> Result<()> {
        if !self.progressive {
            return Ok(());
        }
        self.renderer
            .set_pipeline_at(&self.gpu, &self.coarse, coarse_size(self.size))?;
        let r = self.renderer.render(&self.gpu).map(drop);
        self.renderer
            .set_pipeline_at(&self.gpu, &self.rest, self.size)?;
        Ok(r?)
    }

    /// The scene as shown now (camera, lights, transfer functions), paths made absolute.
    pub fn state_scene(&self) -> Scene {
        self.renderer.scene().with_absolute_paths()
    }

    /// Writes the state shown now beside `image`: `<image>.scene.ron` and
    /// `<image>.pipeline.ron`, which `lightprop render` renders to the same image.
    pub fn write_state(&self, image: &Path, force: bool) -> Result<(PathBuf, PathBuf)> {
        let scene_path = PathBuf::from(format!("{}.scene.ron", image.display()));
        let pipeline_path = PathBuf::from(format!("{}.pipeline.ron", image.display()));
        let text = ron::ser::to_string_pretty(&self.state_scene(), Default::default())
            .context("writing the scene as RON")?;
        let scene_text = format!(
            "// The state `lightprop view` showed for {}.\n{text}\n",
            image.display()
        );
        lightprop_io::write_atomic(&scene_path, force, |w| w.write_all(scene_text.as_bytes()))?;
        lightprop_io::write_atomic(&pipeline_path, force, |w| {
            w.write_all(self.pipeline_text().as_bytes())
        })?;
        Ok((scene_path, pipeline_path))
    }

    /// Renders the state shown now at `size` with the pipeline at rest, as `lightprop render`
    /// would, and writes it to `path` (.png tonemapped, .exr linear) with its state files.
    pub fn screenshot(&mut self, path: &Path, size: (u32, u32), force: bool) -> Result<()> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        if !matches!(ext.as_deref(), Some("png" | "exr")) {
            bail!("{}: a screenshot must end in .png or .exr", path.display());
        }
        lightprop_io::check_output(path, force)?;
        self.renderer.set_pipeline_at(&self.gpu, &self.rest, size)?;
        let out = self.renderer.render(&self.gpu);
        // The view goes on at its own size whatever happened.
        let back = self
            .renderer
            .set_pipeline_at(&self.gpu, &self.rest, self.size);
        let out = out?;
        back?;
        self.write_image(&out, path, force)?;
        self.write_state(path, force)?;
        Ok(())
    }

    /// Writes the frame on screen to `path` (its size is the view's, or half while moving).
    pub fn capture(&self, path: &Path, force: bool) -> Result<()> {
        let frame = self
            .frame
            .as_ref()
            .ok_or_else(|| anyhow!("no frame has been shown yet"))?;
        lightprop_io::check_output(path, force)?;
        self.write_image(&frame.output, path, force)?;
        self.write_state(path, force)?;
        Ok(())
    }

    fn write_image(&self, out: &RenderOutput, path: &Path, force: bool) -> Result<()> {
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("exr") => out.hdr.write_exr_to(path, force)?,
            _ => lightprop_metrics::save_png(&out.display, path, force)?,
        }
        Ok(())
    }

    /// Reloads the scene file after an edit on disk. The camera the file gives replaces the
    /// orbit only when it changed in the file. On error the last scene and frame stay.
    pub fn reload_scene(&mut self) -> Result<()> {
        let r = (|| -> Result<()> {
            let Some(path) = self.scene_path.clone() else {
                return Ok(());
            };
            let scene = Scene::load(&path)?;
            let mut shown = scene.clone();
            if scene.camera == self.scene_file.camera {
                shown.camera = self.orbit.camera();
            }
            let renderer = Renderer::new(
                &self.gpu,
                shown,
                &self.rest,
                RenderOptions {
                    size: self.size,
                    ..RenderOptions::default()
                },
            )?;
            if scene.camera != self.scene_file.camera {
                self.orbit = Orbit::from_camera(&scene.camera);
            }
            self.renderer = renderer;
            self.scene_file = scene;
            Ok(())
        })();
        self.record(r)
    }

    /// Reloads the pipeline file after an edit on disk.
    pub fn reload_pipeline(&mut self) -> Result<()> {
        let r = (|| -> Result<()> {
            let PipelineOrigin::File(path) = &self.pipeline_origin else {
                return Ok(());
            };
            let file = PipelineFile::load(path)?;
            self.use_pipeline(&file)
        })();
        self.record(r)
    }

    fn record(&mut self, r: Result<()>) -> Result<()> {
        match &r {
            Ok(()) => self.error = None,
            Err(e) => self.error = Some(format!("{e:#}")),
        }
        r
    }

    /// The last frame's report, if any.
    pub fn report(&self) -> Option<&FrameReport> {
        self.frame.as_ref().map(|f| &f.output.report)
    }
}
