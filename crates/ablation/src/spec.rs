//! The sweep file: scenes, pipelines, a parameter grid, image size, repeats and the reference.
//!
//! ```ron
//! Sweep(
//!     scenes: ["../scenes/clouds_backlit.ron"],            // relative to this file
//!     pipelines: ["../pipelines/volume_hard.ron"],
//!     grid: {
//!         "nodes.plan.spacing": [VoxelSpacing(1.0), VoxelSpacing(2.0)],
//!         "buffers.light.scale": [1.0, 0.5],
//!     },
//!     size: (64, 64),
//!     repeats: 3,
//!     reference: (truth_spp: 1024, ladder: [4, 16, 64]),
//! )
//! ```
//!
//! Parsed strictly: an unknown field is an error with the file's line and column, and so is
//! every semantic mistake found after parsing (a path no pipeline has, a missing file).

use crate::error::SweepError;
use crate::params::ParamPath;
use lightprop_metrics::Tonemap;
use lightprop_reference::Mode;
use lightprop_ron_span::{self as ron_span, Kind, Value};
use ron::value::RawValue;
use serde::Deserialize;
use serde::de::{MapAccess, Visitor};
use std::fmt;
use std::path::{Path, PathBuf};

/// What to do with a scene and pipeline that cannot render together (a scene with meshes and
/// a pipeline without a `PolygonPrepass`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
pub enum Unsupported {
    /// Stop with an error naming the pair (the default).
    #[default]
    Error,
    /// Leave the pair out of the sweep, with a note.
    Skip,
}

/// The path tracer as truth and as a method.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceSpec {
    /// `Single` (what the single-scattering pipelines converge to) or `Multiple`.
    #[serde(default = "single")]
    pub mode: Mode,
    /// Samples per pixel of the truth. It is rendered twice (two seeds) and the mean of both
    /// is the truth; their difference states its noise.
    pub truth_spp: u32,
    /// Samples per pixel of the path tracer as a method: one row per rung.
    #[serde(default)]
    pub ladder: Vec<u32>,
    /// Seed of the truth (the second render uses seed + 1, the ladder seed + 2).
    #[serde(default)]
    pub seed: u64,
    /// The truth's noise RMSE must stay below this fraction of the smallest RMSE measured
    /// against it, else the sweep warns (and `require_converged` makes it an error).
    #[serde(default = "half")]
    pub max_noise_ratio: f64,
    /// Make a truth that is too noisy an error instead of a warning.
    #[serde(default)]
    pub require_converged: bool,
    /// Most scattering events per path in `Multiple` mode.
    #[serde(default = "max_depth")]
    pub max_depth: u32,
    /// Reference cache folder (relative to the sweep file); default `$LIGHTPROP_CACHE`, else
    /// `target/lightprop-cache/reference` under the current directory.
    #[serde(default)]
    pub cache: Option<String>,
}

fn single() -> Mode {
    Mode::Single
}
fn half() -> f64 {
    0.5
}
fn max_depth() -> u32 {
    256
}
fn default_size() -> (u32, u32) {
    (64, 64)
}
fn three() -> u32 {
    3
}

/// The grid as written: paths in file order, each with its values' RON text.
#[derive(Clone, Debug, Default)]
struct RawGrid(Vec<(String, Vec<String>)>);

impl<'de> Deserialize<'de> for RawGrid {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawGrid;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a map from parameter path to a list of values, e.g. {\"nodes.plan.spacing\": [VoxelSpacing(1.0), VoxelSpacing(2.0)]}")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<RawGrid, A::Error> {
                let mut out = Vec::new();
                while let Some((k, v)) = map.next_entry::<String, Vec<&'de RawValue>>()? {
                    out.push((k, v.iter().map(|r| compact(r.get_ron())).collect()));
                }
                Ok(RawGrid(out))
            }
        }
        d.deserialize_map(V)
    }
}

#[derive(Deserialize)]
#[serde(rename = "Sweep", deny_unknown_fields)]
struct RawSweep {
    scenes: Vec<String>,
    pipelines: Vec<String>,
    #[serde(default)]
    grid: RawGrid,
    #[serde(default = "default_size")]
    size: (u32, u32),
    #[serde(default = "three")]
    repeats: u32,
    #[serde(default)]
    seed: u64,
    #[serde(default)]
    unsupported: Unsupported,
    #[serde(default)]
    tonemap: Tonemap,
    #[serde(default)]
    exposure: f32,
    reference: ReferenceSpec,
}

/// A scene or pipeline file named by the sweep.
#[derive(Clone, Debug)]
pub struct FileEntry {
    /// As written in the sweep file (the rows' `scene` / `pipeline` column).
    pub given: String,
    /// Resolved against the sweep file's folder.
    pub path: PathBuf,
    /// `file:line:col` of the entry, for messages.
    pub at: String,
}

/// A pipeline file with its text.
#[derive(Clone, Debug)]
pub struct PipelineEntry {
    /// Where it is named.
    pub file: FileEntry,
    /// The file's text.
    pub text: String,
}

/// One axis of the grid.
#[derive(Clone, Debug)]
pub struct Axis {
    /// The path as written.
    pub key: String,
    /// Parsed.
    pub path: ParamPath,
    /// The values' RON text, whitespace compacted.
    pub values: Vec<String>,
    /// `file:line:col` of the key.
    pub at: String,
}

/// A parsed, checked sweep file.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The sweep file as given.
    pub file: PathBuf,
    /// Its text.
    pub text: String,
    /// Scenes, in file order.
    pub scenes: Vec<FileEntry>,
    /// Pipelines, in file order, with their text.
    pub pipelines: Vec<PipelineEntry>,
    /// The grid's axes in file order; the points are their Cartesian product.
    pub grid: Vec<Axis>,
    /// Image size.
    pub size: (u32, u32),
    /// Timed frames per configuration (the median is reported).
    pub repeats: u32,
    /// Seed of the shuffled run order.
    pub seed: u64,
    /// What to do with scene/pipeline pairs that cannot render together.
    pub unsupported: Unsupported,
    /// Display transform for SSIM and FLIP.
    pub tonemap: Tonemap,
    /// Exposure (stops) before the tonemap.
    pub exposure: f32,
    /// The truth and the path tracer's ladder.
    pub reference: ReferenceSpec,
}

/// Collapses whitespace outside string literals to single spaces (`VoxelSpacing( 1.0 )`
/// stays readable in tables and keys), and drops spaces just inside brackets.
pub fn compact(text: &str) -> String {
    let mut out = String::new();
    let mut in_str = false;
    let mut escaped = false;
    let mut pending_space = false;
    for c in text.trim().chars() {
        if in_str {
            out.push(c);
            if escaped {
                escaped = false;
            } else if c == '\\' {
                escaped = true;
            } else if c == '"' {
                in_str = false;
            }
            continue;
        }
        if c.is_whitespace() {
            pending_space = true;
            continue;
        }
        if pending_space && !out.ends_with(['(', '[', '{']) && !matches!(c, ')' | ']' | '}' | ',') {
            out.push(' ');
        }
        pending_space = false;
        if c == '"' {
            in_str = true;
        }
        out.push(c);
    }
    out
}

impl Sweep {
    /// Reads and checks a sweep file.
    pub fn load(path: &Path) -> Result<Sweep, SweepError> {
        let text = lightprop_io::read_text(path, "a sweep file").map_err(|e| {
            SweepError::new(format!(
                "{}: cannot read the sweep file: {e}",
                path.display()
            ))
        })?;
        Sweep::parse(path, &text)
    }

    /// Parses and checks sweep text; `path` names it and anchors relative paths.
    pub fn parse(path: &Path, text: &str) -> Result<Sweep, SweepError> {
        let file = path.display().to_string();
        let raw: RawSweep = ron::Options::default()
            .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
            .from_str(text.strip_prefix('\u{feff}').unwrap_or(text))
            .map_err(|e| {
                SweepError::new(format!(
                    "{file}:{}:{}: {}{}",
                    e.span.start.line,
                    e.span.start.col,
                    e.code,
                    hint(&e.code.to_string())
                ))
            })?;
        let tree = ron_span::parse(text).map_err(|e| {
            let (l, c) = ron_span::line_col(text, e.at);
            SweepError::new(format!("{file}:{l}:{c}: {}", e.message))
        })?;
        let at = |v: Option<&Value>| -> String {
            match v {
                Some(v) => {
                    let (l, c) = ron_span::line_col(text, v.span.start);
                    format!("{file}:{l}:{c}")
                }
                None => file.clone(),
            }
        };
        let field = |name: &str| tree.field(name).map(|f| &f.value);
        let item = |name: &str, i: usize| match field(name).map(|v| &v.kind) {
            Some(Kind::List(items)) => items.get(i),
            _ => None,
        };
        let fail = |v: Option<&Value>, msg: String| SweepError::new(format!("{}: {msg}", at(v)));
        let dir = path.parent().unwrap_or(Path::new(""));

        if raw.scenes.is_empty() {
            return Err(fail(
                field("scenes"),
                "`scenes` is empty; list at least one scene file, e.g. [\"../scenes/smoke.ron\"]"
                    .into(),
            ));
        }
        if raw.pipelines.is_empty() {
            return Err(fail(
                field("pipelines"),
                "`pipelines` is empty; list at least one pipeline file, e.g. [\"../pipelines/volume_hard.ron\"]".into(),
            ));
        }
        let entry = |list: &str, i: usize, given: &str| -> Result<FileEntry, SweepError> {
            let p = dir.join(given);
            let e = FileEntry {
                given: given.to_owned(),
                path: p.clone(),
                at: at(item(list, i)),
            };
            if !p.is_file() {
                return Err(SweepError::new(format!(
                    "{}: {list}[{i}]: no file {} (paths are relative to the sweep file's folder{})",
                    e.at,
                    p.display(),
                    if dir.as_os_str().is_empty() {
                        String::new()
                    } else {
                        format!(", {}", dir.display())
                    }
                )));
            }
            Ok(e)
        };
        let mut scenes = Vec::new();
        for (i, s) in raw.scenes.iter().enumerate() {
            if raw.scenes[..i].contains(s) {
                return Err(fail(
                    item("scenes", i),
                    format!("scene `{s}` is listed twice"),
                ));
            }
            scenes.push(entry("scenes", i, s)?);
        }
        let mut pipelines = Vec::new();
        for (i, p) in raw.pipelines.iter().enumerate() {
            if raw.pipelines[..i].contains(p) {
                return Err(fail(
                    item("pipelines", i),
                    format!("pipeline `{p}` is listed twice"),
                ));
            }
            let file = entry("pipelines", i, p)?;
            let text = lightprop_io::read_text(&file.path, "a pipeline file")
                .map_err(|e| fail(item("pipelines", i), format!("reading {p}: {e}")))?;
            pipelines.push(PipelineEntry { file, text });
        }

        let grid_value = field("grid");
        let key_value = |key: &str| match grid_value.map(|v| &v.kind) {
            Some(Kind::Map(entries)) => entries
                .iter()
                .find(|(k, _)| k.as_str() == Some(key))
                .map(|(k, v)| (k, v)),
            _ => None,
        };
        let mut grid = Vec::new();
        for (key, values) in &raw.grid.0 {
            let (key_node, values_node) = key_value(key).unzip();
            let path = ParamPath::parse(key)
                .map_err(|e| fail(key_node, format!("grid path `{key}`: {e}")))?;
            if values.is_empty() {
                return Err(fail(
                    values_node,
                    format!("grid path `{key}` has no values; give at least one, e.g. [1.0, 0.5]"),
                ));
            }
            for (i, v) in values.iter().enumerate() {
                if values[..i].contains(v) {
                    return Err(fail(
                        values_node,
                        format!("grid path `{key}` lists the value `{v}` twice"),
                    ));
                }
            }
            if grid.iter().any(|a: &Axis| a.path == path) {
                return Err(fail(key_node, format!("grid path `{key}` is given twice")));
            }
            for p in &pipelines {
                path.apply(&p.text, &values[0]).map_err(|e| {
                    fail(
                        key_node,
                        format!(
                            "grid path `{key}` does not exist in pipeline `{}`: {e}; remove the path, or sweep that pipeline separately",
                            p.file.given
                        ),
                    )
                })?;
            }
            grid.push(Axis {
                key: key.clone(),
                path,
                values: values.clone(),
                at: at(key_node),
            });
        }

        let (w, h) = raw.size;
        if w == 0 || h == 0 || w > 16384 || h > 16384 {
            return Err(fail(
                field("size"),
                format!("size ({w}, {h}): each side must be in 1..=16384, e.g. (64, 64)"),
            ));
        }
        if raw.repeats == 0 {
            return Err(fail(
                field("repeats"),
                "repeats must be at least 1 (the median of that many timed frames is reported)"
                    .into(),
            ));
        }
        if !(raw.exposure.is_finite()) {
            return Err(fail(field("exposure"), "exposure must be finite".into()));
        }
        let reference = field("reference");
        let ref_field = |name: &str| reference.and_then(|r| r.field(name)).map(|f| &f.value);
        let r = &raw.reference;
        if r.truth_spp == 0 {
            return Err(fail(
                ref_field("truth_spp"),
                "truth_spp must be at least 1 (and well above the ladder's largest rung)".into(),
            ));
        }
        for (i, &spp) in r.ladder.iter().enumerate() {
            if spp == 0 || spp >= r.truth_spp || r.ladder[..i].contains(&spp) {
                return Err(fail(
                    ref_field("ladder"),
                    format!(
                        "ladder rung {spp} spp: every rung must be at least 1, below truth_spp ({}) and listed once",
                        r.truth_spp
                    ),
                ));
            }
        }
        if !(r.max_noise_ratio > 0.0 && r.max_noise_ratio.is_finite()) {
            return Err(fail(
                ref_field("max_noise_ratio"),
                "max_noise_ratio must be a positive fraction, e.g. 0.5".into(),
            ));
        }
        if r.max_depth == 0 {
            return Err(fail(
                ref_field("max_depth"),
                "max_depth must be at least 1".into(),
            ));
        }
        Ok(Sweep {
            file: path.to_owned(),
            text: text.to_owned(),
            scenes,
            pipelines,
            grid,
            size: raw.size,
            repeats: raw.repeats,
            seed: raw.seed,
            unsupported: raw.unsupported,
            tonemap: raw.tonemap,
            exposure: raw.exposure,
            reference: raw.reference,
        })
    }

    /// The reference cache folder: the sweep's `reference.cache` (relative to the sweep
    /// file), else `$LIGHTPROP_CACHE`, else `target/lightprop-cache/reference`.
    pub fn cache_dir(&self) -> PathBuf {
        match &self.reference.cache {
            Some(c) => self.file.parent().unwrap_or(Path::new("")).join(c),
            None => lightprop_reference::ReferenceCache::default_dir(),
        }
    }
}

/// A fix for serde's most common complaints.
fn hint(message: &str) -> &'static str {
    if message.contains("Unexpected field") || message.contains("unknown field") {
        "; the fields of Sweep are scenes, pipelines, grid, size, repeats, seed, unsupported, tonemap, exposure, reference; of reference: mode, truth_spp, ladder, seed, max_noise_ratio, require_converged, max_depth, cache"
    } else {
        ""
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::testing::TempDir;

    pub(crate) const PIPE: &str = "Pipeline(\n  name: \"p\",\n  buffers: {\"light\": (scale: 1.0)},\n  frame: [Node(name: \"plan\", pass: SlicePlanner(spacing: VoxelSpacing(1.0)))],\n)\n";

    fn dir() -> TempDir {
        let d = TempDir::new("spec");
        d.write("scenes/a.ron", "Scene()");
        d.write("pipes/p.ron", PIPE);
        d
    }

    fn sweep(d: &TempDir, body: &str) -> Result<Sweep, SweepError> {
        d.write("sweeps/s.ron", body);
        Sweep::load(&d.path().join("sweeps/s.ron"))
    }

    const OK: &str = "Sweep(\n  scenes: [\"../scenes/a.ron\"],\n  pipelines: [\"../pipes/p.ron\"],\n  grid: {\n    \"nodes.plan.spacing\": [VoxelSpacing(1.0), VoxelSpacing( 2.0 )],\n    \"buffers.light.scale\": [1.0, 0.5],\n  },\n  size: (32, 32),\n  reference: (truth_spp: 64, ladder: [4, 16]),\n)\n";

    #[test]
    fn reads_a_sweep() {
        let d = dir();
        let s = sweep(&d, OK).unwrap();
        assert_eq!(s.grid.len(), 2);
        assert_eq!(s.grid[0].key, "nodes.plan.spacing");
        assert_eq!(s.grid[0].values, ["VoxelSpacing(1.0)", "VoxelSpacing(2.0)"]);
        assert!(s.grid[1].at.ends_with("s.ron:6:5"), "{}", s.grid[1].at);
        assert_eq!(s.repeats, 3);
        assert_eq!(s.reference.mode, Mode::Single);
        assert_eq!(s.scenes[0].given, "../scenes/a.ron");
    }

    #[test]
    fn unknown_fields_are_located() {
        let d = dir();
        let e = sweep(&d, &OK.replace("size:", "sise:"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("s.ron:8:3"), "{e}");
        assert!(e.contains("sise"), "{e}");
        let e = sweep(&d, &OK.replace("ladder:", "laddr:"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("s.ron:9:"), "{e}");
    }

    #[test]
    fn bad_paths_name_line_col_and_the_path() {
        let d = dir();
        let e = sweep(
            &d,
            &OK.replace("nodes.plan.spacing", "nodes.planner.spacing"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("s.ron:5:5"), "{e}");
        assert!(
            e.contains("nodes.planner.spacing") && e.contains("`plan`"),
            "{e}"
        );
        let e = sweep(&d, &OK.replace("buffers.light.scale", "light_buffer.scale"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("s.ron:6:5") && e.contains("buffers.light.scale"),
            "{e}"
        );
        let e = sweep(&d, &OK.replace("buffers.light", "buffers.shadow"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("no buffer class `shadow`"), "{e}");
    }

    #[test]
    fn semantic_errors_are_located() {
        let d = dir();
        let e = sweep(&d, &OK.replace("a.ron", "b.ron"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("s.ron:2:12") && e.contains("no file"), "{e}");
        let e = sweep(&d, &OK.replace("[4, 16]", "[4, 64]"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("s.ron:9:") && e.contains("below truth_spp"),
            "{e}"
        );
        let e = sweep(&d, &OK.replace("[1.0, 0.5]", "[]"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("s.ron:6:") && e.contains("no values"), "{e}");
        let e = sweep(&d, &OK.replace("(32, 32)", "(0, 32)"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("s.ron:8:9"), "{e}");
    }

    #[test]
    fn compacts_values() {
        assert_eq!(compact(" VoxelSpacing( 1.0 ) "), "VoxelSpacing(1.0)");
        assert_eq!(compact("(512,\n 512)"), "(512, 512)");
        assert_eq!(compact("\"a  b\""), "\"a  b\"");
    }
}
