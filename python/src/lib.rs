//! `lightprop._lightprop`, the extension module under the `lightprop` Python package
//! (python/lightprop/): scenes, the renderer kept alive across frames, the reference path
//! tracer, the metrics and sweeps. Values cross as JSON text (scene parts, reports, rows) and
//! images as native-endian f32 bytes; the Python side turns them into dicts and numpy arrays
//! (docs/python.md). Every failure is a `LightpropError` with the message the CLI prints.

use lightprop_gpu::{AdapterChoice, GpuContext};
use lightprop_metrics::{HdrImage, Tonemap};
use lightprop_renderer::Bricking;
use lightprop_renderer::{EMBEDDED_PIPELINES, PipelineFile, RenderOptions, Renderer};
use lightprop_scene::{Camera, Light, Scene};
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyByteArray;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::Mutex;

create_exception!(
    _lightprop,
    LightpropError,
    PyException,
    "A lightprop failure: the message names the file, line:column or field, and what would fix it, as the CLI's does."
);

/// The error and its causes, each cause once (the CLI's `error_text`).
fn error_text(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let c_text = c.to_string();
        if !text.contains(&c_text) {
            text.push_str(": ");
            text.push_str(&c_text);
        }
        cause = c.source();
    }
    text
}

fn fail(e: impl std::error::Error) -> PyErr {
    LightpropError::new_err(error_text(&e))
}

fn fail_msg(message: impl Into<String>) -> PyErr {
    LightpropError::new_err(message.into())
}

/// Deserializes JSON text into `T`; a mistake names `what` and the path to the field.
fn from_json<T: serde::de::DeserializeOwned>(text: &str, what: &str) -> PyResult<T> {
    let de = &mut serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        // The JSON text is generated from a dict: its line and column say nothing.
        let inner = e.inner().to_string();
        let inner = match inner.rfind(" at line ") {
            Some(at) => inner[..at].to_owned(),
            None => inner,
        };
        if path == "." {
            fail_msg(format!("{what}: {inner}"))
        } else {
            fail_msg(format!("{what}: field `{path}`: {inner}"))
        }
    })
}

fn to_json<T: serde::Serialize>(value: &T) -> PyResult<String> {
    serde_json::to_string(value).map_err(|e| fail_msg(format!("to JSON: {e}")))
}

fn f32_bytes(pixels: &[[f32; 3]]) -> Vec<u8> {
    let mut out = Vec::with_capacity(pixels.len() * 12);
    for p in pixels {
        for c in p {
            out.extend_from_slice(&c.to_ne_bytes());
        }
    }
    out
}

fn image_from_bytes(
    bytes: &[u8],
    width: u32,
    height: u32,
    channels: u32,
    what: &str,
) -> PyResult<HdrImage> {
    if !(channels == 3 || channels == 4) {
        return Err(fail_msg(format!(
            "{what}: {channels} channels; give RGB or RGBA (H, W, 3 or 4)"
        )));
    }
    let n = width as usize * height as usize;
    if bytes.len() != n * channels as usize * 4 {
        return Err(fail_msg(format!(
            "{what}: {} bytes for a {width}x{height} image of {channels} f32 channels",
            bytes.len()
        )));
    }
    let mut image = HdrImage::new(width, height);
    for (i, px) in image.data.iter_mut().enumerate() {
        for (c, v) in px.iter_mut().enumerate() {
            let at = (i * channels as usize + c) * 4;
            *v = f32::from_ne_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]);
        }
    }
    Ok(image)
}

fn adapter_choice(adapter: &str) -> PyResult<AdapterChoice> {
    AdapterChoice::from_str(adapter).map_err(|e| fail_msg(format!("adapter `{adapter}`: {e}")))
}

fn tonemap(name: &str) -> PyResult<Tonemap> {
    match name.to_ascii_lowercase().as_str() {
        "linear" => Ok(Tonemap::Linear),
        "reinhard" => Ok(Tonemap::Reinhard),
        "aces" => Ok(Tonemap::Aces),
        other => Err(fail_msg(format!(
            "tonemap `{other}`: use linear, reinhard or aces"
        ))),
    }
}

/// A scene: its fields as RON or JSON, validated at every change.
#[pyclass(name = "Scene", module = "lightprop._lightprop")]
#[derive(Clone)]
struct PyScene {
    scene: Scene,
}

/// The scene's fields that `get` and `set` reach.
const SCENE_FIELDS: &[&str] = &[
    "camera",
    "lights",
    "volumes",
    "meshes",
    "phase_g",
    "ambient",
    "background",
];

#[pymethods]
impl PyScene {
    /// Reads and validates a RON scene file.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        Scene::load(&path)
            .map(|scene| PyScene { scene })
            .map_err(fail)
    }

    /// Parses RON scene text; `name` appears in messages, `base_dir` resolves relative paths.
    #[staticmethod]
    #[pyo3(signature = (text, name = "<text>", base_dir = PathBuf::from(".")))]
    fn parse(text: &str, name: &str, base_dir: PathBuf) -> PyResult<Self> {
        Scene::parse(text, name, &base_dir)
            .map(|scene| PyScene { scene })
            .map_err(fail)
    }

    /// Builds a scene from JSON text of the RON file's structure (enums as `{"Variant":
    /// {...}}`, vectors as lists); a mistake names the field's path.
    #[staticmethod]
    #[pyo3(signature = (text, name = "<dict>", base_dir = PathBuf::from(".")))]
    fn from_json(text: &str, name: &str, base_dir: PathBuf) -> PyResult<Self> {
        let mut scene: Scene = from_json(text, name)?;
        scene.base_dir = base_dir;
        scene.source_name = name.to_owned();
        scene.validate().map_err(fail)?;
        Ok(PyScene { scene })
    }

    /// The embedded default scene (`lightprop render` without a scene).
    #[staticmethod]
    fn default_scene() -> Self {
        PyScene {
            scene: Scene::default_scene(),
        }
    }

    /// The whole scene as JSON text.
    fn to_json(&self) -> PyResult<String> {
        to_json(&self.scene)
    }

    /// The scene as RON text, relative paths made absolute.
    fn to_ron(&self) -> PyResult<String> {
        let pretty = ron::ser::PrettyConfig::default()
            .struct_names(true)
            .extensions(ron::extensions::Extensions::IMPLICIT_SOME);
        ron::ser::to_string_pretty(&Scene::with_absolute_paths(&self.scene), pretty)
            .map_err(|e| fail_msg(format!("to RON: {e}")))
    }

    /// One field as JSON text.
    fn get(&self, field: &str) -> PyResult<String> {
        let Value::Object(map) =
            serde_json::to_value(&self.scene).map_err(|e| fail_msg(format!("to JSON: {e}")))?
        else {
            unreachable!("a scene serializes to a map")
        };
        map.get(field).map(Value::to_string).ok_or_else(|| {
            fail_msg(format!(
                "no scene field `{field}`; fields: {}",
                SCENE_FIELDS.join(", ")
            ))
        })
    }

    /// Replaces one field with JSON text; the scene is validated and left as it was if the
    /// value is wrong.
    fn set(&mut self, field: &str, text: &str) -> PyResult<()> {
        if !SCENE_FIELDS.contains(&field) {
            return Err(fail_msg(format!(
                "no scene field `{field}`; fields: {}",
                SCENE_FIELDS.join(", ")
            )));
        }
        let value: Value = from_json(text, &self.scene.source_name)?;
        let Value::Object(mut map) =
            serde_json::to_value(&self.scene).map_err(|e| fail_msg(format!("to JSON: {e}")))?
        else {
            unreachable!("a scene serializes to a map")
        };
        map.insert(field.to_owned(), value);
        let text = Value::Object(map).to_string();
        let mut scene: Scene = from_json(&text, &self.scene.source_name)?;
        scene.base_dir = self.scene.base_dir.clone();
        scene.source_name = self.scene.source_name.clone();
        scene.validate().map_err(fail)?;
        self.scene = scene;
        Ok(())
    }

    /// The name messages use for the scene.
    #[getter]
    fn name(&self) -> String {
        self.scene.source_name.clone()
    }

    /// The folder relative paths resolve against.
    #[getter]
    fn base_dir(&self) -> PathBuf {
        self.scene.base_dir.clone()
    }
}

/// A pipeline by embedded name (`volume_hard` or `volume_hard.ron`), by file, or as text.
fn pipeline_for(
    scene: &Scene,
    pipeline: Option<&str>,
    text: Option<&str>,
) -> PyResult<PipelineFile> {
    match (pipeline, text) {
        (_, Some(text)) => PipelineFile::parse(pipeline.unwrap_or("<text>"), text).map_err(fail),
        (Some(name), None) => {
            let file = if name.ends_with(".ron") {
                name.to_owned()
            } else {
                format!("{name}.ron")
            };
            let exists = Path::new(name).exists();
            match EMBEDDED_PIPELINES.iter().find(|(n, _)| *n == file) {
                Some((n, text)) if !exists => {
                    PipelineFile::parse(&format!("<embedded pipelines/{n}>"), text).map_err(fail)
                }
                None if !exists && !name.contains(['/', '\\']) => {
                    let names: Vec<&str> = EMBEDDED_PIPELINES
                        .iter()
                        .map(|(n, _)| n.trim_end_matches(".ron"))
                        .collect();
                    Err(fail_msg(format!(
                        "pipeline `{name}`: no such file, and no embedded pipeline of that \
                         name; the embedded ones: {}",
                        names.join(", ")
                    )))
                }
                _ => PipelineFile::load(Path::new(name)).map_err(fail),
            }
        }
        (None, None) => Ok(PipelineFile::default_for(scene)),
    }
}

struct Loaded {
    gpu: GpuContext,
    renderer: Renderer,
}

/// A scene loaded onto a device with its compiled pipeline: frames render without loading
/// the volume again; the camera and lights can move between them.
#[pyclass(name = "Renderer", module = "lightprop._lightprop")]
struct PyRenderer {
    loaded: Mutex<Loaded>,
    size: (u32, u32),
}

impl PyRenderer {
    fn lock(&self) -> PyResult<std::sync::MutexGuard<'_, Loaded>> {
        self.loaded
            .lock()
            .map_err(|_| fail_msg("the renderer failed in another thread; build a new one"))
    }
}

fn report_json(
    out: &lightprop_renderer::RenderOutput,
    r: &Renderer,
    gpu: &GpuContext,
    pipeline: &str,
) -> Value {
    let rep = &out.report;
    json!({
        "pipeline": pipeline,
        "adapter": gpu.describe(),
        "size": [out.hdr.width, out.hdr.height],
        "frame_ms": rep.frame_ms,
        "update_ms": rep.update_ms,
        "record_ms": rep.record_ms,
        "overhead_ms": rep.overhead_ms,
        "timing_source": format!("{:?}", rep.timing_source),
        "nodes": rep.timings.iter().map(|t| json!({
            "node": t.node,
            "ms": t.gpu_ms,
            "update_ms": t.update_ms,
            "invocations": t.invocations,
        })).collect::<Vec<_>>(),
        "memory_bytes": rep.memory_bytes,
        "slices": out.regions.slices.len(),
        "slices_planned": out.plan.count,
        "slices_skipped": out.regions.skipped,
        "slice_spacing": out.plan.spacing,
        "slice_order": format!("{:?}", out.plan.order),
        "slice_axis": [out.plan.axis.x, out.plan.axis.y, out.plan.axis.z],
        "light_size": [r.light_size().0, r.light_size().1],
        "eye_size": [r.eye_size().0, r.eye_size().1],
        "lights": out.lights.iter().map(|l| json!({
            "members": l.members,
            "description": l.description,
            "frame_ms": l.frame_ms,
            "slices": l.slices,
        })).collect::<Vec<_>>(),
        "scattering": out.scattering,
        "soft_shadows": out.soft_shadows,
        "warnings": out.plan.warnings.iter().map(|w| w.to_string()).collect::<Vec<_>>(),
        "medium_seconds": r.medium_seconds,
    })
}

#[pymethods]
impl PyRenderer {
    /// Opens the adapter, loads the scene and compiles the pipeline for `size` (W, H).
    /// `volume_bricks=N` stores every volume in bricks of N voxels (as `render
    /// --volume-bricks`); by default only volumes past the adapter's 3D texture limit are.
    #[new]
    #[pyo3(signature = (scene, pipeline = None, pipeline_text = None, size = (512, 512), adapter = "auto", strict = false, volume_bricks = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        scene: &PyScene,
        pipeline: Option<&str>,
        pipeline_text: Option<&str>,
        size: (u32, u32),
        adapter: &str,
        strict: bool,
        volume_bricks: Option<u32>,
    ) -> PyResult<Self> {
        if volume_bricks.is_some_and(|n| !(2..=1024).contains(&n)) {
            return Err(fail_msg(format!(
                "volume_bricks={}: a brick side must be in 2..=1024",
                volume_bricks.unwrap_or_default()
            )));
        }
        if size.0 == 0 || size.1 == 0 || size.0 > 16384 || size.1 > 16384 {
            return Err(fail_msg(format!(
                "size ({}, {}): each side must be in 1..=16384",
                size.0, size.1
            )));
        }
        let pipeline_file = pipeline_for(&scene.scene, pipeline, pipeline_text)?;
        let choice = adapter_choice(adapter)?;
        let scene = scene.scene.clone();
        let loaded = py.detach(move || -> Result<Loaded, String> {
            let gpu = GpuContext::new(&choice).map_err(|e| error_text(&e))?;
            let renderer = Renderer::new(
                &gpu,
                scene,
                &pipeline_file,
                RenderOptions {
                    size,
                    strict,
                    keep_alive: Vec::new(),
                    volume_bricks: volume_bricks.map_or(Bricking::Auto, Bricking::Always),
                },
            )
            .map_err(|e| error_text(&e))?;
            Ok(Loaded { gpu, renderer })
        });
        let loaded = loaded.map_err(fail_msg)?;
        Ok(PyRenderer {
            loaded: Mutex::new(loaded),
            size,
        })
    }

    /// Renders one frame: (f32 RGB bytes, width, height, report as JSON text). The GIL is
    /// released while the frame renders.
    fn render<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyByteArray>, u32, u32, String)> {
        let result = py.detach(|| -> PyResult<(Vec<u8>, u32, u32, String)> {
            let mut guard = self.lock()?;
            let Loaded { gpu, renderer } = &mut *guard;
            let pipeline = renderer.pipeline_name().to_owned();
            let out = renderer.render(gpu).map_err(fail)?;
            let report = report_json(&out, renderer, gpu, &pipeline).to_string();
            Ok((
                f32_bytes(&out.hdr.data),
                out.hdr.width,
                out.hdr.height,
                report,
            ))
        })?;
        Ok((
            PyByteArray::new(py, &result.0),
            result.1,
            result.2,
            result.3,
        ))
    }

    /// Replaces the camera (JSON of a `Camera`) for the next frames.
    fn set_camera(&self, text: &str) -> PyResult<()> {
        let mut guard = self.lock()?;
        let camera: Camera = from_json(text, "camera")?;
        guard.renderer.set_camera(camera).map_err(fail)
    }

    /// Replaces the lights (JSON of a list of `Light`s) for the next frames.
    fn set_lights(&self, text: &str) -> PyResult<()> {
        let mut guard = self.lock()?;
        let lights: Vec<Light> = from_json(text, "lights")?;
        let mut check = guard.renderer.scene().clone();
        check.lights = lights.clone();
        check.validate().map_err(fail)?;
        guard.renderer.set_lights(lights).map_err(fail)
    }

    /// Replaces volume `volume`'s transfer function (JSON of a `TransferFunction`) for the
    /// next frames; the grids stay on the device.
    fn set_transfer(&self, volume: usize, text: &str) -> PyResult<()> {
        let mut guard = self.lock()?;
        let transfer: lightprop_scene::TransferFunction = from_json(text, "transfer")?;
        let Loaded { gpu, renderer } = &mut *guard;
        renderer.set_transfer(gpu, volume, transfer).map_err(fail)
    }

    /// The scene as the next frame renders it.
    fn scene(&self) -> PyResult<PyScene> {
        Ok(PyScene {
            scene: self.lock()?.renderer.scene().clone(),
        })
    }

    /// The pipeline's name.
    #[getter]
    fn pipeline(&self) -> PyResult<String> {
        Ok(self.lock()?.renderer.pipeline_name().to_owned())
    }

    /// Where the pipeline came from (a file, or `<embedded pipelines/...>`).
    #[getter]
    fn pipeline_file(&self) -> PyResult<String> {
        Ok(self.lock()?.renderer.pipeline_source().0.to_owned())
    }

    /// Switches to another pipeline (an embedded name or a file, or RON text) for the next
    /// frames; the scene stays on the device and the last few graphs stay prepared.
    #[pyo3(signature = (pipeline = None, pipeline_text = None))]
    fn set_pipeline(&self, pipeline: Option<&str>, pipeline_text: Option<&str>) -> PyResult<()> {
        let mut guard = self.lock()?;
        let Loaded { gpu, renderer } = &mut *guard;
        let file = pipeline_for(renderer.scene(), pipeline, pipeline_text)?;
        renderer.set_pipeline(gpu, &file).map_err(fail)
    }

    /// The image size (W, H).
    #[getter]
    fn size(&self) -> (u32, u32) {
        self.size
    }

    /// The adapter rendering.
    #[getter]
    fn adapter(&self) -> PyResult<String> {
        Ok(self.lock()?.gpu.describe())
    }
}

/// The path tracer's image of `scene`: (f32 RGB bytes, width, height, summary JSON).
#[pyfunction]
#[pyo3(signature = (scene, size = (512, 512), mode = "single", spp = 64, seed = 0, time = None, target_error = None, max_depth = 256, surface_bounces = None))]
#[allow(clippy::too_many_arguments)]
fn reference<'py>(
    py: Python<'py>,
    scene: &PyScene,
    size: (u32, u32),
    mode: &str,
    spp: u32,
    seed: u64,
    time: Option<f64>,
    target_error: Option<f32>,
    max_depth: u32,
    surface_bounces: Option<u32>,
) -> PyResult<(Bound<'py, PyByteArray>, u32, u32, String)> {
    let mode = lightprop_reference::Mode::from_str(mode)
        .map_err(|e| fail_msg(format!("mode `{mode}`: {e}")))?;
    let time_budget = match time {
        None => None,
        Some(t) if t > 0.0 && t <= 3.2e7 => Some(std::time::Duration::from_secs_f64(t)),
        Some(t) => {
            return Err(fail_msg(format!(
                "time {t}: give a positive number of seconds, at most a year"
            )));
        }
    };
    let settings = lightprop_reference::RenderSettings {
        width: size.0,
        height: size.1,
        mode,
        spp,
        time_budget,
        target_rel_error: target_error,
        seed,
        max_depth,
        // None: full transport in multiple mode; Some(0): surfaces lit directly only.
        surface_bounces,
    };
    let scene = scene.scene.clone();
    let (bytes, w, h, info) = py
        .detach(move || -> Result<_, String> {
            let medium = lightprop_scene::Medium::from_scene(&scene).map_err(|e| error_text(&e))?;
            let out = lightprop_reference::render(&scene, &medium, &settings, None)
                .map_err(|e| error_text(&e))?;
            let info = json!({
                "mode": mode.to_string(),
                "spp": out.spp_done,
                "mean_rel_std_error": out.mean_rel_std_error,
                "seconds": out.elapsed.as_secs_f64(),
                "paths_per_sec": out.paths_per_sec,
                "stopped_by": format!("{:?}", out.stopped_by),
                "nonfinite_samples": out.nonfinite_samples,
            });
            Ok((
                f32_bytes(&out.image.data),
                out.image.width,
                out.image.height,
                info.to_string(),
            ))
        })
        .map_err(fail_msg)?;
    Ok((PyByteArray::new(py, &bytes), w, h, info))
}

/// RMSE and relMSE of the linear images, SSIM and FLIP of both tonemapped alike (JSON).
#[pyfunction]
#[pyo3(signature = (test, reference, width, height, channels, tonemap_name = "aces", exposure = 0.0))]
#[allow(clippy::too_many_arguments)]
fn compare(
    py: Python<'_>,
    test: &[u8],
    reference: &[u8],
    width: u32,
    height: u32,
    channels: u32,
    tonemap_name: &str,
    exposure: f32,
) -> PyResult<String> {
    let t = image_from_bytes(test, width, height, channels, "the test image")?;
    let r = image_from_bytes(reference, width, height, channels, "the reference image")?;
    let tm = tonemap(tonemap_name)?;
    if !exposure.is_finite() {
        return Err(fail_msg(format!("exposure {exposure}: must be finite")));
    }
    let report = py
        .detach(|| lightprop_metrics::compare(&t, &r, tm, exposure))
        .map_err(fail)?;
    Ok(json!({
        "rmse": report.rmse,
        "rel_mse": report.rel_mse,
        "ssim": report.ssim,
        "flip": report.flip_mean,
    })
    .to_string())
}

/// Runs a sweep file into `out` and returns its results (JSON: rows, notes, folder).
#[pyfunction]
#[pyo3(signature = (path, out, repeats = None, force = false, batch = 8, adapter = "auto"))]
fn sweep(
    py: Python<'_>,
    path: PathBuf,
    out: PathBuf,
    repeats: Option<u32>,
    force: bool,
    batch: usize,
    adapter: &str,
) -> PyResult<String> {
    use lightprop_ablation::{Results, RunOptions, Sweep};
    let choice = adapter_choice(adapter)?;
    if repeats == Some(0) {
        return Err(fail_msg("repeats must be at least 1"));
    }
    if batch == 0 {
        return Err(fail_msg("batch must be at least 1"));
    }
    py.detach(move || -> Result<String, String> {
        let sweep = Sweep::load(&path).map_err(|e| error_text(&e))?;
        let gpu = GpuContext::new(&choice).map_err(|e| error_text(&e))?;
        let backend = lightprop_renderer::GpuBackend::new(&gpu);
        let opts = RunOptions {
            out,
            shard: None,
            repeats,
            force,
            batch,
            progress: false,
        };
        let summary =
            lightprop_ablation::run(&sweep, &backend, &opts).map_err(|e| error_text(&e))?;
        let results = Results::read(&summary.dir)
            .map_err(|e| error_text(&e))?
            .ok_or_else(|| format!("{}: the sweep wrote no results.json", summary.dir.display()))?;
        Ok(json!({
            "dir": summary.dir,
            "adapter": summary.adapter,
            "ran": summary.ran,
            "resumed": summary.resumed,
            "notes": summary.notes,
            "rows": results.rows,
        })
        .to_string())
    })
    .map_err(fail_msg)
}

/// The pipelines compiled in: (file name, RON text).
#[pyfunction]
fn embedded_pipelines() -> Vec<(String, String)> {
    EMBEDDED_PIPELINES
        .iter()
        .map(|(n, t)| ((*n).to_owned(), (*t).to_owned()))
        .collect()
}

#[pymodule]
fn _lightprop(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("LightpropError", m.py().get_type::<LightpropError>())?;
    m.add_class::<PyScene>()?;
    m.add_class::<PyRenderer>()?;
    m.add_function(wrap_pyfunction!(reference, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(embedded_pipelines, m)?)?;
    Ok(())
}
