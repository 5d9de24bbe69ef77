//! Rows, the results folder (`results.json`, the record; `results.csv`, the same rows for
//! spreadsheets), resuming and merging shards.

use crate::error::SweepError;
use crate::plan::{RowKey, format_parameters};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Bump when the row layout changes.
pub const RESULTS_FORMAT: u32 = 1;
/// The record of a results folder.
pub const RESULTS_JSON: &str = "results.json";
/// The same rows as CSV.
pub const RESULTS_CSV: &str = "results.csv";

/// One run: a configuration (or a reference rung), its median timings and its errors against
/// the truth.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Position in the whole sweep.
    pub index: usize,
    /// The scene as the sweep names it.
    pub scene: String,
    /// The pipeline as the sweep names it, or `reference`.
    pub pipeline: String,
    /// `path=value` pairs in grid order; `spp=N` for the reference.
    pub parameters: Vec<(String, String)>,
    /// The pipeline's own name (`volume, hard shadows, ...`) or `path tracer (single)`.
    pub method: String,
    /// The adapter (GPU rows) or `CPU path tracer`.
    pub adapter: String,
    /// Image size.
    pub width: u32,
    /// Image size.
    pub height: u32,
    /// Timed frames behind the medians.
    pub repeats: u32,
    /// Median wall time of one frame (the graph's execute; for the reference, its render).
    pub frame_ms: f64,
    /// Fastest timed frame.
    pub frame_ms_min: f64,
    /// Slowest timed frame.
    pub frame_ms_max: f64,
    /// Median of the per-frame sum of node GPU times (none for the reference).
    pub gpu_ms: Option<f64>,
    /// Median GPU time per node, in execution order.
    pub node_gpu_ms: Vec<(String, f64)>,
    /// GPU memory of the graph's resources.
    pub memory_bytes: u64,
    /// Slices that ran.
    pub slices: Option<u32>,
    /// Slab spacing in world units.
    pub slice_spacing: Option<f64>,
    /// Light-buffer size in texels.
    pub light_size: Option<(u32, u32)>,
    /// RMSE against the truth (linear).
    pub rmse: f64,
    /// relMSE against the truth (linear).
    pub rel_mse: f64,
    /// SSIM against the truth (tonemapped; 1 = identical).
    pub ssim: f64,
    /// Mean FLIP against the truth (tonemapped; 0 = identical).
    pub flip: f64,
    /// The truth's own noise as RMSE (half the RMSE between its two seeds' renders).
    pub truth_noise_rmse: f64,
}

impl Row {
    /// Its key.
    pub fn key(&self) -> RowKey {
        RowKey {
            scene: self.scene.clone(),
            pipeline: self.pipeline.clone(),
            parameters: self.parameters.clone(),
        }
    }

    /// Whether this is a row of the path tracer.
    pub fn is_reference(&self) -> bool {
        self.pipeline == crate::plan::REFERENCE
    }

    /// The row with its timing columns cleared: what two runs of the same sweep must agree on.
    pub fn without_timings(&self) -> Row {
        Row {
            frame_ms: 0.0,
            frame_ms_min: 0.0,
            frame_ms_max: 0.0,
            gpu_ms: self.gpu_ms.map(|_| 0.0),
            node_gpu_ms: self
                .node_gpu_ms
                .iter()
                .map(|(n, _)| (n.clone(), 0.0))
                .collect(),
            ..self.clone()
        }
    }

    /// The first column (other than timings) where `self` and `other` differ.
    pub fn first_difference(&self, other: &Row) -> Option<String> {
        let (a, b) = (self.without_timings(), other.without_timings());
        if a == b {
            return None;
        }
        let (ja, jb) = (
            serde_json::to_value(&a).unwrap_or_default(),
            serde_json::to_value(&b).unwrap_or_default(),
        );
        if let (Some(ma), Some(mb)) = (ja.as_object(), jb.as_object()) {
            for (k, va) in ma {
                if mb.get(k) != Some(va) {
                    return Some(format!(
                        "{k}: {va} vs {}",
                        mb.get(k).cloned().unwrap_or_default()
                    ));
                }
            }
        }
        Some("rows differ".into())
    }
}

/// What every row of a results folder was made with; resuming and merging refuse to mix.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// Image size.
    pub size: (u32, u32),
    /// Tonemap of SSIM and FLIP.
    pub tonemap: String,
    /// Exposure before it.
    pub exposure: f32,
    /// Reference mode.
    pub mode: String,
    /// The truth's spp.
    pub truth_spp: u32,
    /// The truth's seed.
    pub truth_seed: u64,
    /// Reference max depth.
    pub max_depth: u32,
}

/// `results.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Results {
    /// [`RESULTS_FORMAT`].
    pub format: u32,
    /// The sweep file that made the rows (as given).
    pub sweep: String,
    /// What every row was made with.
    pub settings: Settings,
    /// Truths per scene: their noise and how they were made.
    pub truths: Vec<TruthInfo>,
    /// Scene/pipeline pairs the sweep left out.
    pub skipped: Vec<String>,
    /// The rows, sorted by index.
    pub rows: Vec<Row>,
}

/// One scene's truth.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TruthInfo {
    /// The scene.
    pub scene: String,
    /// Samples per pixel of each of its two renders.
    pub spp: u32,
    /// Half the RMSE between the two renders: the RMSE of their mean against the converged image.
    pub noise_rmse: f64,
    /// The path tracer's own mean relative standard error estimate of one render.
    pub mean_rel_std_error: f64,
    /// Cache keys of the two renders.
    pub keys: (String, String),
    /// Seconds the two renders took (when they were made).
    pub seconds: f64,
}

impl TruthInfo {
    /// Whether two records describe the same truth (the render time aside).
    pub fn same_truth(&self, other: &TruthInfo) -> bool {
        TruthInfo {
            seconds: 0.0,
            ..self.clone()
        } == TruthInfo {
            seconds: 0.0,
            ..other.clone()
        }
    }
}

impl Results {
    /// The smallest RMSE any row of `scene` measured against its truth (infinite without rows).
    pub fn least_rmse(&self, scene: &str) -> f64 {
        self.rows
            .iter()
            .filter(|r| r.scene == scene)
            .map(|r| r.rmse)
            .fold(f64::INFINITY, f64::min)
    }

    /// Sorts rows by index, then key.
    pub fn sort(&mut self) {
        self.rows.sort_by_key(|r| (r.index, r.key()));
        self.truths.sort_by(|a, b| a.scene.cmp(&b.scene));
        self.truths.dedup_by(|a, b| a.same_truth(b));
        self.skipped.sort();
        self.skipped.dedup();
    }

    /// Reads `dir/results.json`, or `None` when there is none.
    pub fn read(dir: &Path) -> Result<Option<Results>, SweepError> {
        let path = dir.join(RESULTS_JSON);
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(SweepError::io(&path, "reading results", e)),
        };
        let r: Results = serde_json::from_str(&text).map_err(|e| {
            SweepError::new(format!(
                "{}:{}:{}: not a lightprop sweep results file: {e}",
                path.display(),
                e.line(),
                e.column()
            ))
        })?;
        if r.format != RESULTS_FORMAT {
            return Err(SweepError::new(format!(
                "{}: results format {} (this lightprop reads {RESULTS_FORMAT}); rerun the sweep into a new folder",
                path.display(),
                r.format
            )));
        }
        Ok(Some(r))
    }

    /// Writes `results.json` and `results.csv` into `dir` (each to a temporary name, then
    /// renamed, so a crash never leaves half a file).
    pub fn write(&self, dir: &Path) -> Result<(), SweepError> {
        std::fs::create_dir_all(dir).map_err(|e| SweepError::io(dir, "creating", e))?;
        let json = serde_json::to_string_pretty(self)
            .map_err(|e| SweepError::new(format!("serializing results: {e}")))?;
        write_atomic(&dir.join(RESULTS_JSON), &(json + "\n"))?;
        write_atomic(&dir.join(RESULTS_CSV), &self.csv())
    }

    /// The rows as CSV: one column per grid path and per node as well as the fixed columns.
    pub fn csv(&self) -> String {
        let mut paths: Vec<&str> = Vec::new();
        let mut nodes: Vec<&str> = Vec::new();
        for r in &self.rows {
            for (p, _) in &r.parameters {
                if !paths.contains(&p.as_str()) {
                    paths.push(p);
                }
            }
            for (n, _) in &r.node_gpu_ms {
                if !nodes.contains(&n.as_str()) {
                    nodes.push(n);
                }
            }
        }
        let mut header: Vec<String> = [
            "index",
            "scene",
            "pipeline",
            "parameters",
            "method",
            "adapter",
            "width",
            "height",
            "repeats",
            "frame_ms",
            "frame_ms_min",
            "frame_ms_max",
            "gpu_ms",
            "memory_bytes",
            "slices",
            "slice_spacing",
            "light_width",
            "light_height",
            "rmse",
            "rel_mse",
            "ssim",
            "flip",
            "truth_noise_rmse",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        header.extend(paths.iter().map(|p| format!("param:{p}")));
        header.extend(nodes.iter().map(|n| format!("gpu_ms:{n}")));
        let mut out = csv_line(&header);
        let opt = |v: Option<String>| v.unwrap_or_default();
        for r in &self.rows {
            let mut cells = vec![
                r.index.to_string(),
                r.scene.clone(),
                r.pipeline.clone(),
                format_parameters(&r.parameters),
                r.method.clone(),
                r.adapter.clone(),
                r.width.to_string(),
                r.height.to_string(),
                r.repeats.to_string(),
                r.frame_ms.to_string(),
                r.frame_ms_min.to_string(),
                r.frame_ms_max.to_string(),
                opt(r.gpu_ms.map(|v| v.to_string())),
                r.memory_bytes.to_string(),
                opt(r.slices.map(|v| v.to_string())),
                opt(r.slice_spacing.map(|v| v.to_string())),
                opt(r.light_size.map(|v| v.0.to_string())),
                opt(r.light_size.map(|v| v.1.to_string())),
                r.rmse.to_string(),
                r.rel_mse.to_string(),
                r.ssim.to_string(),
                r.flip.to_string(),
                r.truth_noise_rmse.to_string(),
            ];
            for p in &paths {
                cells.push(opt(r
                    .parameters
                    .iter()
                    .find(|(k, _)| k == p)
                    .map(|(_, v)| v.clone())));
            }
            for n in &nodes {
                cells.push(opt(r
                    .node_gpu_ms
                    .iter()
                    .find(|(k, _)| k == n)
                    .map(|(_, v)| v.to_string())));
            }
            out += &csv_line(&cells);
        }
        out
    }
}

fn csv_line(cells: &[String]) -> String {
    let quoted: Vec<String> = cells
        .iter()
        .map(|c| {
            if c.contains([',', '"', '\n', '\r']) {
                format!("\"{}\"", c.replace('"', "\"\""))
            } else {
                c.clone()
            }
        })
        .collect();
    quoted.join(",") + "\n"
}

/// Writes `text` to `path` atomically (`lightprop_io::write_file`: a temporary file in the
/// same folder, fsynced, renamed into place; nothing partial is left on failure).
pub fn write_atomic(path: &Path, text: &str) -> Result<(), SweepError> {
    lightprop_io::write_file(path, text.as_bytes(), true)
        .map_err(|e| SweepError::new(e.to_string()))
}

/// The results folders under `inputs`: each input that holds `results.json`, else its
/// `shard-*` subfolders that do.
pub fn result_dirs(inputs: &[PathBuf]) -> Result<Vec<PathBuf>, SweepError> {
    let mut dirs = Vec::new();
    for input in inputs {
        if input.join(RESULTS_JSON).is_file() {
            dirs.push(input.clone());
            continue;
        }
        let mut shards: Vec<PathBuf> = std::fs::read_dir(input)
            .map_err(|e| SweepError::io(input, "reading the folder", e))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with("shard-"))
                    && p.join(RESULTS_JSON).is_file()
            })
            .collect();
        if shards.is_empty() {
            return Err(SweepError::new(format!(
                "{}: no {RESULTS_JSON} here nor in shard-* folders under it; give the folders `lightprop sweep` wrote",
                input.display()
            )));
        }
        shards.sort();
        dirs.extend(shards);
    }
    Ok(dirs)
}

/// The shards missing from `dirs` where they are named `shard-<i>-of-<N>` (as `lightprop
/// sweep --shard` writes them): for each N seen, every `shard-<i>-of-<N>` absent, by name.
pub fn missing_shards(dirs: &[PathBuf]) -> Vec<String> {
    let mut seen: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
    for d in dirs {
        let Some(name) = d.file_name().and_then(|n| n.to_str()) else {
            continue;
        };
        let parsed = name
            .strip_prefix("shard-")
            .and_then(|r| r.split_once("-of-"))
            .and_then(|(i, n)| Some((i.parse::<usize>().ok()?, n.parse::<usize>().ok()?)));
        if let Some((i, n)) = parsed {
            seen.entry(n).or_default().push(i);
        }
    }
    let mut missing = Vec::new();
    for (n, have) in seen {
        for i in 0..n.min(100_000) {
            if !have.contains(&i) {
                missing.push(format!("shard-{i}-of-{n}"));
            }
        }
    }
    missing
}

/// Joins results (shards of one sweep): the same settings, rows joined by key, duplicates
/// that agree (timings aside) kept once, duplicates that disagree an error; sorted by index.
pub fn merge(parts: &[(PathBuf, Results)]) -> Result<Results, SweepError> {
    let Some((first_dir, first)) = parts.first() else {
        return Err(SweepError::new(
            "nothing to merge: give at least one results folder",
        ));
    };
    let mut merged = Results {
        rows: Vec::new(),
        truths: Vec::new(),
        skipped: Vec::new(),
        ..first.clone()
    };
    let mut by_key: BTreeMap<RowKey, (usize, &Path)> = BTreeMap::new();
    let mut truths: BTreeMap<String, (&TruthInfo, &Path)> = BTreeMap::new();
    for (dir, part) in parts {
        if part.settings != first.settings {
            return Err(SweepError::new(format!(
                "{} and {} were made with different settings ({:?} vs {:?}); merge only shards of one sweep",
                first_dir.display(),
                dir.display(),
                first.settings,
                part.settings
            )));
        }
        for t in &part.truths {
            match truths.get(&t.scene) {
                Some((other, odir)) if !other.same_truth(t) => {
                    return Err(SweepError::new(format!(
                        "scene `{}` has different truths in {} and {} (keys {:?}, noise {} vs keys {:?}, noise {}); rerun one of them",
                        t.scene,
                        odir.display(),
                        dir.display(),
                        other.keys,
                        other.noise_rmse,
                        t.keys,
                        t.noise_rmse
                    )));
                }
                Some(_) => {}
                None => {
                    truths.insert(t.scene.clone(), (t, dir));
                }
            }
        }
        merged.skipped.extend(part.skipped.iter().cloned());
        for row in &part.rows {
            let key = row.key();
            match by_key.get(&key) {
                Some(&(i, odir)) => {
                    if let Some(diff) = merged.rows[i].first_difference(row) {
                        return Err(SweepError::new(format!(
                            "row `{key}` is in {} and {} with different results ({diff}); the shards do not come from the same sweep and machine, so rerun one of them",
                            odir.display(),
                            dir.display()
                        )));
                    }
                }
                None => {
                    by_key.insert(key, (merged.rows.len(), dir));
                    merged.rows.push(row.clone());
                }
            }
        }
    }
    merged.truths = truths.into_values().map(|(t, _)| t.clone()).collect();
    merged.sort();
    Ok(merged)
}

/// Row-by-row differences between two results, timing columns aside: rows only one side has,
/// and the first differing column of rows both have. Empty when they agree.
pub fn diff(a: &Results, b: &Results) -> Vec<String> {
    let mut out = Vec::new();
    if a.settings != b.settings {
        out.push(format!(
            "settings differ: {:?} vs {:?}",
            a.settings, b.settings
        ));
    }
    let left: BTreeMap<RowKey, &Row> = a.rows.iter().map(|r| (r.key(), r)).collect();
    let right: BTreeMap<RowKey, &Row> = b.rows.iter().map(|r| (r.key(), r)).collect();
    for (k, r) in &left {
        match right.get(k) {
            None => out.push(format!("only in the first: {k}")),
            Some(o) => {
                if let Some(d) = r.first_difference(o) {
                    out.push(format!("{k}: {d}"));
                }
            }
        }
    }
    for k in right.keys().filter(|k| !left.contains_key(*k)) {
        out.push(format!("only in the second: {k}"));
    }
    out
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    #[test]
    fn missing_shards_are_named() {
        let dirs: Vec<PathBuf> = ["out/shard-0-of-3", "out/shard-2-of-3", "other"]
            .iter()
            .map(PathBuf::from)
            .collect();
        assert_eq!(missing_shards(&dirs), vec!["shard-1-of-3".to_string()]);
        assert!(missing_shards(&dirs[..0]).is_empty());
    }

    pub(crate) fn row(index: usize, scene: &str, value: &str, flip: f64) -> Row {
        Row {
            index,
            scene: scene.into(),
            pipeline: "p.ron".into(),
            parameters: vec![("nodes.plan.spacing".into(), value.into())],
            method: "m".into(),
            adapter: "a".into(),
            width: 8,
            height: 8,
            repeats: 3,
            frame_ms: 10.0 + index as f64,
            frame_ms_min: 9.0,
            frame_ms_max: 11.0,
            gpu_ms: Some(5.0),
            node_gpu_ms: vec![("eye".into(), 4.0)],
            memory_bytes: 1024,
            slices: Some(10),
            slice_spacing: Some(0.1),
            light_size: Some((8, 8)),
            rmse: 0.1,
            rel_mse: 0.01,
            ssim: 0.9,
            flip,
            truth_noise_rmse: 0.001,
        }
    }

    pub(crate) fn results(rows: Vec<Row>) -> Results {
        Results {
            format: RESULTS_FORMAT,
            sweep: "s.ron".into(),
            settings: Settings {
                size: (8, 8),
                tonemap: "Aces".into(),
                exposure: 0.0,
                mode: "single".into(),
                truth_spp: 64,
                truth_seed: 0,
                max_depth: 256,
            },
            truths: Vec::new(),
            skipped: Vec::new(),
            rows,
        }
    }

    #[test]
    fn merge_joins_sorts_and_keeps_agreeing_duplicates_once() {
        let a = results(vec![row(2, "s", "C", 0.3), row(0, "s", "A", 0.1)]);
        let mut dup = row(2, "s", "C", 0.3);
        dup.frame_ms = 99.0; // timings may differ
        let b = results(vec![row(1, "s", "B", 0.2), dup]);
        let m = merge(&[("a".into(), a), ("b".into(), b)]).unwrap();
        let idx: Vec<usize> = m.rows.iter().map(|r| r.index).collect();
        assert_eq!(idx, [0, 1, 2]);
    }

    #[test]
    fn merge_rejects_conflicts_and_mixed_settings() {
        let a = results(vec![row(0, "s", "A", 0.1)]);
        let b = results(vec![row(0, "s", "A", 0.2)]);
        let e = merge(&[("a".into(), a.clone()), ("b".into(), b)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("flip") && e.contains("different results"), "{e}");
        let mut c = results(vec![row(1, "s", "B", 0.1)]);
        c.settings.size = (16, 16);
        let e = merge(&[("a".into(), a), ("c".into(), c)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("different settings"), "{e}");
    }

    #[test]
    fn diff_ignores_timings_only() {
        let a = results(vec![row(0, "s", "A", 0.1), row(1, "s", "B", 0.2)]);
        let mut b = a.clone();
        b.rows[0].frame_ms = 1e6;
        b.rows[0].node_gpu_ms[0].1 = 7.0;
        assert!(diff(&a, &b).is_empty());
        b.rows[1].ssim = 0.5;
        b.rows.remove(0);
        let d = diff(&a, &b);
        assert_eq!(d.len(), 2, "{d:?}");
        assert!(
            d[0].starts_with("only in the first") && d[1].contains("ssim"),
            "{d:?}"
        );
    }

    #[test]
    fn csv_has_a_column_per_path_and_node() {
        let mut r = results(vec![row(0, "s,1", "VoxelSpacing(1.0)", 0.1)]);
        r.rows[0]
            .parameters
            .push(("buffers.light.scale".into(), "0.5".into()));
        let csv = r.csv();
        let mut lines = csv.lines();
        let header = lines.next().unwrap();
        assert!(header.ends_with("param:nodes.plan.spacing,param:buffers.light.scale,gpu_ms:eye"));
        let line = lines.next().unwrap();
        assert!(line.contains("\"s,1\""), "{line}");
        assert!(line.ends_with(",VoxelSpacing(1.0),0.5,4"), "{line}");
    }

    #[test]
    fn results_round_trip_through_json() {
        let d = crate::testing::TempDir::new("results");
        let r = results(vec![row(0, "s", "A", 0.1)]);
        r.write(d.path()).unwrap();
        assert_eq!(Results::read(d.path()).unwrap(), Some(r));
        assert!(d.path().join(RESULTS_CSV).is_file());
    }
}
