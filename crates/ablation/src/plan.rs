//! From a sweep to its rows: the grid's points, the pipelines they make, the reference ladder,
//! each row's key and index, and shards.

use crate::error::SweepError;
use crate::spec::{Sweep, Unsupported};
use lightprop_scene::Scene;
use std::fmt;

/// Why a configuration cannot run, as the backend's check says.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CheckFailure {
    /// The scene has something the pipeline does not render (meshes without a prepass).
    Unsupported(String),
    /// The pipeline with these parameters does not compile (a bad value, an unknown field).
    Invalid(String),
}

/// The `method` column: the slicer's pipelines or the path tracer.
pub const REFERENCE: &str = "reference";

/// What identifies a row: resuming skips rows whose key is done; merging joins by it.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct RowKey {
    /// The scene as the sweep file names it.
    pub scene: String,
    /// The pipeline as the sweep file names it, or `reference`.
    pub pipeline: String,
    /// `path=value` pairs in grid order (`spp=N` for the reference).
    pub parameters: Vec<(String, String)>,
}

impl RowKey {
    /// `path=value; path=value`.
    pub fn parameters_text(&self) -> String {
        format_parameters(&self.parameters)
    }
}

/// `path=value; path=value` (empty for none).
pub fn format_parameters(parameters: &[(String, String)]) -> String {
    parameters
        .iter()
        .map(|(p, v)| format!("{p}={v}"))
        .collect::<Vec<_>>()
        .join("; ")
}

impl fmt::Display for RowKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} | {}", self.scene, self.pipeline)?;
        if !self.parameters.is_empty() {
            write!(f, " | {}", self.parameters_text())?;
        }
        Ok(())
    }
}

/// The work of one row.
#[derive(Clone, Debug)]
pub enum Work {
    /// Render with a pipeline whose text has the point's parameters set.
    Slicer {
        /// Index into `Sweep::pipelines`.
        pipeline: usize,
        /// The patched pipeline text.
        text: String,
    },
    /// Render the path tracer at `spp`.
    Reference {
        /// Samples per pixel.
        spp: u32,
    },
}

/// One row to run.
#[derive(Clone, Debug)]
pub struct PlannedRow {
    /// Position in the whole sweep (shards take `index % count == shard`).
    pub index: usize,
    /// Index into `Sweep::scenes`.
    pub scene: usize,
    /// Its key.
    pub key: RowKey,
    /// What to run.
    pub work: Work,
}

/// Every row of a sweep, and the notes of what was left out.
#[derive(Debug)]
pub struct Plan {
    /// Scenes loaded (not yet evaluated), in sweep order.
    pub scenes: Vec<Scene>,
    /// The rows in sweep order: per scene, the reference ladder, then per pipeline the grid's
    /// points (last axis fastest).
    pub rows: Vec<PlannedRow>,
    /// Scene/pipeline pairs left out (`unsupported: Skip`).
    pub skipped: Vec<String>,
}

/// The grid's points: value indices per axis, the last axis fastest. No axes: one empty point.
pub fn grid_points(sizes: &[usize]) -> Vec<Vec<usize>> {
    let mut points = vec![Vec::new()];
    for &n in sizes {
        points = points
            .into_iter()
            .flat_map(|p| {
                (0..n).map(move |i| {
                    let mut q = p.clone();
                    q.push(i);
                    q
                })
            })
            .collect();
    }
    points
}

impl Plan {
    /// Loads the scenes and builds every row; `check` compiles a patched pipeline for a scene
    /// without rendering (the backend's).
    pub fn new(
        sweep: &Sweep,
        check: &dyn Fn(&Scene, &str, &str) -> Result<(), CheckFailure>,
    ) -> Result<Plan, SweepError> {
        let mut scenes = Vec::new();
        for s in &sweep.scenes {
            scenes.push(
                Scene::load(&s.path)
                    .map_err(|e| SweepError::new(format!("{}: scene `{}`: {e}", s.at, s.given)))?,
            );
        }
        let sizes: Vec<usize> = sweep.grid.iter().map(|a| a.values.len()).collect();
        let points = grid_points(&sizes);
        let mut texts = Vec::new();
        for p in &sweep.pipelines {
            let mut per_point = Vec::new();
            for point in &points {
                let mut text = p.text.clone();
                let mut params = Vec::new();
                for (axis, &vi) in sweep.grid.iter().zip(point) {
                    let value = &axis.values[vi];
                    text = axis.path.apply(&text, value).map_err(|e| {
                        SweepError::new(format!(
                            "{}: grid path `{}` = `{value}` in pipeline `{}`: {e}",
                            axis.at, axis.key, p.file.given
                        ))
                    })?;
                    params.push((axis.key.clone(), value.clone()));
                }
                per_point.push((params, text));
            }
            texts.push(per_point);
        }
        let mut rows = Vec::new();
        let mut skipped = Vec::new();
        for (si, scene) in scenes.iter().enumerate() {
            let given = &sweep.scenes[si].given;
            for &spp in &sweep.reference.ladder {
                rows.push(PlannedRow {
                    index: rows.len(),
                    scene: si,
                    key: RowKey {
                        scene: given.clone(),
                        pipeline: REFERENCE.to_owned(),
                        parameters: vec![("spp".to_owned(), spp.to_string())],
                    },
                    work: Work::Reference { spp },
                });
            }
            'pipelines: for (pi, p) in sweep.pipelines.iter().enumerate() {
                for (params, text) in &texts[pi] {
                    match check(scene, &p.file.given, text) {
                        Ok(()) => {}
                        Err(CheckFailure::Unsupported(why)) => match sweep.unsupported {
                            Unsupported::Skip => {
                                skipped.push(format!(
                                    "scene `{given}` with pipeline `{}`: {why}",
                                    p.file.given
                                ));
                                continue 'pipelines;
                            }
                            Unsupported::Error => {
                                return Err(SweepError::new(format!(
                                    "{}: scene `{given}` cannot render with pipeline `{}`: {why}; set `unsupported: Skip` in the sweep to leave such pairs out",
                                    p.file.at, p.file.given
                                )));
                            }
                        },
                        Err(CheckFailure::Invalid(why)) => {
                            let at = sweep
                                .grid
                                .first()
                                .map_or(p.file.at.as_str(), |a| a.at.as_str());
                            return Err(SweepError::new(format!(
                                "{at}: pipeline `{}` with {} does not compile: {why}",
                                p.file.given,
                                if params.is_empty() {
                                    "no parameters set".to_owned()
                                } else {
                                    format_parameters(params)
                                }
                            )));
                        }
                    }
                    rows.push(PlannedRow {
                        index: rows.len(),
                        scene: si,
                        key: RowKey {
                            scene: given.clone(),
                            pipeline: p.file.given.clone(),
                            parameters: params.clone(),
                        },
                        work: Work::Slicer {
                            pipeline: pi,
                            text: text.clone(),
                        },
                    });
                }
            }
        }
        Ok(Plan {
            scenes,
            rows,
            skipped,
        })
    }
}

/// One of N deterministic parts of a sweep: the rows whose index is `index` mod `count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// 0-based.
    pub index: usize,
    /// At least 1.
    pub count: usize,
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    /// Whether row `index` is in this shard.
    pub fn contains(&self, index: usize) -> bool {
        index % self.count == self.index
    }

    /// The folder name a shard writes under the output folder: `shard-<i>-of-<N>`.
    pub fn dir_name(&self) -> String {
        format!("shard-{}-of-{}", self.index, self.count)
    }

    /// `i/N` (0 <= i < N), or `env`: the index from `SLURM_ARRAY_TASK_ID` (less
    /// `SLURM_ARRAY_TASK_MIN`) or `JOB_COMPLETION_INDEX` (Kubernetes Indexed Jobs), the count
    /// from `SLURM_ARRAY_TASK_COUNT` or `LIGHTPROP_SHARD_COUNT`.
    pub fn parse(text: &str, env: &dyn Fn(&str) -> Option<String>) -> Result<Shard, String> {
        if text == "env" {
            return Self::from_env(env);
        }
        let (i, n) = text
            .split_once('/')
            .ok_or_else(|| format!("--shard `{text}`: write i/N, e.g. 0/4, or `env`"))?;
        let index: usize = i
            .trim()
            .parse()
            .map_err(|_| format!("--shard `{text}`: `{i}` is not a shard index (0, 1, ...)"))?;
        let count: usize = n
            .trim()
            .parse()
            .map_err(|_| format!("--shard `{text}`: `{n}` is not a shard count"))?;
        if count == 0 || index >= count {
            return Err(format!(
                "--shard `{text}`: the index must be in 0..{count} (0-based) and the count at least 1"
            ));
        }
        Ok(Shard { index, count })
    }

    fn from_env(env: &dyn Fn(&str) -> Option<String>) -> Result<Shard, String> {
        let num = |name: &str| -> Result<Option<usize>, String> {
            match env(name) {
                None => Ok(None),
                Some(v) => v
                    .trim()
                    .parse()
                    .map(Some)
                    .map_err(|_| format!("{name}=`{v}` is not a whole number")),
            }
        };
        let (index, count) = if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let count = num("SLURM_ARRAY_TASK_COUNT")?.ok_or(
                "SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not; submit with sbatch --array",
            )?;
            let max = num("SLURM_ARRAY_TASK_MAX")?;
            if max.is_some_and(|m| m + 1 - min != count) {
                return Err(format!(
                    "the Slurm array is not contiguous (min {min}, max {}, count {count}); use --array=0-{} with no step",
                    max.unwrap_or(0),
                    count - 1
                ));
            }
            (
                id.checked_sub(min)
                    .ok_or("SLURM_ARRAY_TASK_ID is below SLURM_ARRAY_TASK_MIN")?,
                count,
            )
        } else if let Some(i) = num("JOB_COMPLETION_INDEX")? {
            let count = num("LIGHTPROP_SHARD_COUNT")?.ok_or(
                "JOB_COMPLETION_INDEX is set but LIGHTPROP_SHARD_COUNT is not; set it to the Job's completions",
            )?;
            (i, count)
        } else {
            return Err("--shard env: neither SLURM_ARRAY_TASK_ID (a Slurm job array) nor JOB_COMPLETION_INDEX (a Kubernetes Indexed Job) is set; give --shard i/N".into());
        };
        if count == 0 || index >= count {
            return Err(format!("--shard env: index {index} is not in 0..{count}"));
        }
        Ok(Shard { index, count })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::{BTreeSet, HashMap};

    #[test]
    fn grid_points_are_the_product_last_axis_fastest() {
        assert_eq!(grid_points(&[]), vec![Vec::<usize>::new()]);
        assert_eq!(
            grid_points(&[2, 3]),
            vec![
                vec![0, 0],
                vec![0, 1],
                vec![0, 2],
                vec![1, 0],
                vec![1, 1],
                vec![1, 2]
            ]
        );
        assert_eq!(grid_points(&[3, 1, 2]).len(), 6);
        assert!(grid_points(&[2, 0]).is_empty());
    }

    #[test]
    fn shards_partition_the_rows() {
        for count in 1..7 {
            let mut union = BTreeSet::new();
            let mut total = 0;
            for index in 0..count {
                let s = Shard { index, count };
                let mine: Vec<usize> = (0..23).filter(|&r| s.contains(r)).collect();
                total += mine.len();
                union.extend(mine);
            }
            assert_eq!(total, 23, "shards overlap for N = {count}");
            assert_eq!(union, (0..23).collect(), "shards miss rows for N = {count}");
        }
    }

    #[test]
    fn parses_shards() {
        let none = |_: &str| None;
        assert_eq!(Shard::parse("1/4", &none), Ok(Shard { index: 1, count: 4 }));
        for bad in ["4/4", "1/0", "x/2", "2", "env"] {
            assert!(Shard::parse(bad, &none).is_err(), "{bad}");
        }
        let vars = |pairs: &'static [(&'static str, &'static str)]| {
            let m: HashMap<&str, &str> = pairs.iter().copied().collect();
            move |k: &str| m.get(k).map(|v| v.to_string())
        };
        let slurm = vars(&[
            ("SLURM_ARRAY_TASK_ID", "6"),
            ("SLURM_ARRAY_TASK_MIN", "5"),
            ("SLURM_ARRAY_TASK_MAX", "8"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]);
        assert_eq!(
            Shard::parse("env", &slurm),
            Ok(Shard { index: 1, count: 4 })
        );
        let gaps = vars(&[
            ("SLURM_ARRAY_TASK_ID", "0"),
            ("SLURM_ARRAY_TASK_MAX", "6"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]);
        assert!(
            Shard::parse("env", &gaps)
                .unwrap_err()
                .contains("contiguous")
        );
        let k8s = vars(&[
            ("JOB_COMPLETION_INDEX", "2"),
            ("LIGHTPROP_SHARD_COUNT", "3"),
        ]);
        assert_eq!(Shard::parse("env", &k8s), Ok(Shard { index: 2, count: 3 }));
        let k8s_no_count = vars(&[("JOB_COMPLETION_INDEX", "2")]);
        assert!(
            Shard::parse("env", &k8s_no_count)
                .unwrap_err()
                .contains("LIGHTPROP_SHARD_COUNT")
        );
    }
}
