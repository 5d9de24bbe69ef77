//! The planner's model, fitted from a sweep's measurements (`lightprop plan --fit`):
//!
//! - **time**, per pipeline family (`volume_hard`, `mixed_hard`): frame ms =
//!   `fixed + slice * slices + eye * slices * eye_pixels * coverage + light * slices * light_texels`,
//!   least squares
//!   on relative error, where `slices` is the slice planner's count for the configuration,
//!   `eye_pixels` the supersampled eye buffer's size and `coverage` the fraction of the image
//!   the medium's box covers (the slices' scissors);
//! - **error**, per scene class (with meshes, volume alone): `ln FLIP = level + effect(config)`,
//!   where `level` is the class's mean over its scenes of each scene's mean ln FLIP at eye scale
//!   1, and `effect` the ratios between configurations, measured: at eye scale 1 the mean over
//!   all scenes of ln FLIP minus the scene's mean (spacing and light-buffer scale act on the
//!   medium in every scene), plus for a supersampled configuration the class's mean ln FLIP
//!   change from eye scale 1 (supersampling acts on hard edges).

use super::features::Features;
use lightprop_ablation::{Results, Row};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// Bump when the model file's layout changes.
pub const MODEL_FORMAT: u32 = 1;

/// One configuration of the planner's grid.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Config {
    /// `VoxelSpacing(k)` of `nodes.plan.spacing`.
    pub spacing: f64,
    /// `buffers.light.scale`.
    pub light_scale: f64,
    /// `buffers.eye.scale`.
    pub eye_scale: f64,
}

impl Config {
    fn same(&self, o: &Config) -> bool {
        (self.spacing - o.spacing).abs() < 1e-9
            && (self.light_scale - o.light_scale).abs() < 1e-9
            && (self.eye_scale - o.eye_scale).abs() < 1e-9
    }
}

/// One measured row, as the fit reads it.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// The scene as the sweep names it.
    pub scene: String,
    /// The pipeline file's stem (`volume_hard`).
    pub family: String,
    /// Its configuration.
    pub config: Config,
    /// Image size.
    pub size: (u32, u32),
    /// Light-buffer texels.
    pub light_texels: f64,
    /// Median frame time.
    pub frame_ms: f64,
    /// FLIP against the truth.
    pub flip: f64,
}

impl Sample {
    /// Reads a GPU row of a sweep; `None` for the path tracer's rows.
    pub fn from_row(row: &Row) -> Result<Option<Sample>, String> {
        if row.is_reference() {
            return Ok(None);
        }
        let mut config = Config {
            spacing: 1.0,
            light_scale: 1.0,
            eye_scale: 1.0,
        };
        for (path, value) in &row.parameters {
            let number = || -> Result<f64, String> {
                let inner = value
                    .strip_prefix("VoxelSpacing(")
                    .and_then(|v| v.strip_suffix(')'))
                    .unwrap_or(value);
                inner.trim().parse::<f64>().map_err(|_| {
                    format!(
                        "row {} ({}): `{path}` = `{value}` is not a number or VoxelSpacing(k)",
                        row.index, row.scene
                    )
                })
            };
            match path.as_str() {
                "nodes.plan.spacing" => config.spacing = number()?,
                "buffers.light.scale" => config.light_scale = number()?,
                "buffers.eye.scale" => config.eye_scale = number()?,
                other => {
                    return Err(format!(
                        "row {} ({}): the planner reads only nodes.plan.spacing (VoxelSpacing), buffers.light.scale and buffers.eye.scale, not `{other}`",
                        row.index, row.scene
                    ));
                }
            }
        }
        let family = Path::new(&row.pipeline)
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or(&row.pipeline)
            .to_owned();
        let light = row.light_size.unwrap_or((row.width, row.height));
        Ok(Some(Sample {
            scene: row.scene.clone(),
            family,
            config,
            size: (row.width, row.height),
            light_texels: f64::from(light.0) * f64::from(light.1),
            frame_ms: row.frame_ms,
            flip: row.flip,
        }))
    }

    /// Every GPU row of `results`.
    pub fn all(results: &Results) -> Result<Vec<Sample>, String> {
        let mut out = Vec::new();
        for row in &results.rows {
            if let Some(s) = Sample::from_row(row)? {
                out.push(s);
            }
        }
        Ok(out)
    }
}

/// The time model of one pipeline family.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TimeFit {
    /// `volume_hard` or `mixed_hard`.
    pub family: String,
    /// Per-frame cost, ms.
    pub fixed_ms: f64,
    /// Per-slice cost (draws, state changes), ms.
    pub slice_ms: f64,
    /// ms per million (slice x covered eye pixel).
    pub eye_ms_per_mpx: f64,
    /// ms per million (slice x light texel).
    pub light_ms_per_mtx: f64,
    /// Rows fitted.
    pub rows: usize,
    /// Root mean square of (predicted - measured) / measured over them.
    pub rel_rms: f64,
}

/// The error model of one scene class.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ErrorFit {
    /// Scenes with meshes (`true`) or volumes alone.
    pub meshes: bool,
    /// The class's scenes that were fitted.
    pub scenes: Vec<String>,
    /// Mean over them of each scene's mean ln FLIP at eye scale 1.
    pub level: f64,
    /// Per configuration, ln FLIP minus the level (see the module's notes).
    pub effects: Vec<(Config, f64)>,
    /// Root mean square of (predicted - measured) ln FLIP over the fitted rows.
    pub rms_ln: f64,
}

/// A fitted model: what `crates/planner/src/model.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Model {
    /// [`MODEL_FORMAT`].
    pub format: u32,
    /// The results it was fitted from.
    pub source: String,
    /// The adapter that measured them.
    pub adapter: String,
    /// Their image size.
    pub size: (u32, u32),
    /// Time models.
    pub time: Vec<TimeFit>,
    /// Error models.
    pub error: Vec<ErrorFit>,
}

/// A planner file's JSON (`what`: "planner model"), its errors at `file`'s line and column.
pub(crate) fn read_json<T: serde::de::DeserializeOwned>(
    text: &str,
    file: &str,
    what: &str,
) -> Result<T, String> {
    serde_json::from_str(text).map_err(|e| {
        format!(
            "{file}:{}:{}: not a lightprop {what}: {e}",
            e.line(),
            e.column()
        )
    })
}

/// Refuses a planner file of another layout than this build reads; `flag` refits it.
pub(crate) fn check_format(
    file: &str,
    what: &str,
    format: u32,
    reads: u32,
    flag: &str,
) -> Result<(), String> {
    if format == reads {
        Ok(())
    } else {
        Err(format!(
            "{file}: {what} format {format} (this lightprop reads {reads}); refit it with `lightprop plan {flag}`"
        ))
    }
}

/// A planner file's text: pretty JSON with a final newline.
pub(crate) fn pretty_json<T: Serialize>(value: &T) -> String {
    let mut s = serde_json::to_string_pretty(value).unwrap_or_default();
    s.push('\n');
    s
}

/// The family whose measurements stand for a pipeline: `volume_*` pipelines are timed as
/// `volume_hard`, `mixed_*` ones as `mixed_hard`.
pub fn base_family(meshes: bool) -> &'static str {
    if meshes { "mixed_hard" } else { "volume_hard" }
}

/// Slices at `spacing` voxels from the count at one voxel.
pub fn slices_at(features: &Features, spacing: f64) -> f64 {
    (f64::from(features.slices_at_voxel) / spacing)
        .ceil()
        .max(1.0)
}

/// The time model's terms: 1, slices, slices x covered eye pixels (millions), slices x light
/// texels (millions).
fn time_terms(f: &Features, c: &Config, size: (u32, u32), light_texels: f64) -> [f64; 4] {
    let n = slices_at(f, c.spacing);
    let eye = f64::from(size.0) * f64::from(size.1) * c.eye_scale * c.eye_scale * f.coverage;
    [1.0, n, n * eye * 1e-6, n * light_texels * 1e-6]
}

/// Light-buffer texels for an image of `size` at `scale`.
pub fn light_texels(size: (u32, u32), scale: f64) -> f64 {
    let side = |s: u32| (f64::from(s) * scale).round().max(1.0);
    side(size.0) * side(size.1)
}

/// Solves the square system `a x = b` by Gaussian elimination with partial pivoting; `None`
/// when it is singular.
pub(crate) fn solve<const N: usize>(mut a: [[f64; N]; N], mut b: [f64; N]) -> Option<[f64; N]> {
    for col in 0..N {
        let p = (col..N).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[p][col].abs() < 1e-12 {
            return None;
        }
        a.swap(col, p);
        b.swap(col, p);
        let pivot = a[col];
        let bp = b[col];
        for (r, (row, br)) in a.iter_mut().zip(b.iter_mut()).enumerate() {
            if r != col {
                let k = row[col] / pivot[col];
                for (x, p) in row.iter_mut().zip(pivot.iter()) {
                    *x -= k * p;
                }
                *br -= k * bp;
            }
        }
    }
    let mut x = [0.0; N];
    for i in 0..N {
        x[i] = b[i] / a[i][i];
    }
    Some(x)
}

impl Model {
    /// Fits the model from `samples`, with each sample's scene's features in `features`.
    /// Scenes missing from `features` are an error.
    pub fn fit(
        samples: &[Sample],
        features: &BTreeMap<String, Features>,
        source: &str,
        adapter: &str,
    ) -> Result<Model, String> {
        let feature = |s: &Sample| {
            features.get(&s.scene).ok_or_else(|| {
                format!(
                    "no features for scene `{}` (the fit reads each scene file)",
                    s.scene
                )
            })
        };
        let size = samples.first().map(|s| s.size).ok_or_else(|| {
            "no GPU rows to fit: run the sweep first (docs/planner.md)".to_owned()
        })?;
        // Time, per family, least squares on relative error (each equation over its time).
        let mut time = Vec::new();
        let families: Vec<&str> = ["volume_hard", "mixed_hard"].into();
        for family in families {
            let rows: Vec<&Sample> = samples.iter().filter(|s| s.family == family).collect();
            if rows.len() < 3 {
                continue;
            }
            let (mut ata, mut atb) = ([[0.0; 4]; 4], [0.0; 4]);
            for s in &rows {
                let x = time_terms(feature(s)?, &s.config, s.size, s.light_texels);
                let w = 1.0 / s.frame_ms.max(1e-3);
                for i in 0..4 {
                    for j in 0..4 {
                        ata[i][j] += x[i] * x[j] * w * w;
                    }
                    atb[i] += x[i] * s.frame_ms * w * w;
                }
            }
            let [fixed, slice, eye, light] =
                solve(ata, atb).ok_or_else(|| format!("the time fit of `{family}` is singular"))?;
            let mut sq = 0.0;
            for s in &rows {
                let x = time_terms(feature(s)?, &s.config, s.size, s.light_texels);
                let p = fixed + slice * x[1] + eye * x[2] + light * x[3];
                sq += ((p - s.frame_ms) / s.frame_ms).powi(2);
            }
            time.push(TimeFit {
                family: family.to_owned(),
                fixed_ms: fixed,
                slice_ms: slice,
                eye_ms_per_mpx: eye,
                light_ms_per_mtx: light,
                rows: rows.len(),
                rel_rms: (sq / rows.len() as f64).sqrt(),
            });
        }
        // Error, from each scene's own family (volume_hard for volumes alone). Slice spacing
        // and light-buffer scale act on the medium in every scene: their effects (at eye scale
        // 1) are pooled over all scenes. Supersampling acts on hard edges: its effect is the
        // class's own.
        let own: Vec<(&Sample, bool)> = samples
            .iter()
            .filter_map(|s| {
                let meshes = feature(s).ok()?.has_meshes();
                (s.family == base_family(meshes) && s.flip > 0.0).then_some((s, meshes))
            })
            .collect();
        let mut scenes: Vec<(String, bool)> =
            own.iter().map(|(s, m)| (s.scene.clone(), *m)).collect();
        scenes.sort();
        scenes.dedup();
        // Each scene's mean ln FLIP over its eye-scale-1 rows.
        let mut means: BTreeMap<&str, f64> = BTreeMap::new();
        for (scene, _) in &scenes {
            let v: Vec<f64> = own
                .iter()
                .filter(|(s, _)| &s.scene == scene && s.config.eye_scale == 1.0)
                .map(|(s, _)| s.flip.ln())
                .collect();
            if !v.is_empty() {
                means.insert(scene.as_str(), v.iter().sum::<f64>() / v.len() as f64);
            }
        }
        // Pooled: per (spacing, light scale) the mean of ln FLIP minus the scene's mean, over
        // the configurations every scene measured.
        let mut pooled: Vec<(Config, Vec<f64>)> = Vec::new();
        for (s, _) in own.iter().filter(|(s, _)| s.config.eye_scale == 1.0) {
            let Some(mean) = means.get(s.scene.as_str()) else {
                continue;
            };
            let d = s.flip.ln() - mean;
            match pooled.iter_mut().find(|(c, _)| c.same(&s.config)) {
                Some((_, v)) => v.push(d),
                None => pooled.push((s.config, vec![d])),
            }
        }
        let pooled: Vec<(Config, f64)> = pooled
            .into_iter()
            .filter(|(_, v)| v.len() == means.len())
            .map(|(c, v)| (c, v.iter().sum::<f64>() / v.len() as f64))
            .collect();
        let mut error = Vec::new();
        for meshes in [false, true] {
            let class: Vec<&str> = scenes
                .iter()
                .filter(|(n, m)| *m == meshes && means.contains_key(n.as_str()))
                .map(|(n, _)| n.as_str())
                .collect();
            if class.is_empty() || pooled.is_empty() {
                continue;
            }
            let level = class.iter().map(|n| means[n]).sum::<f64>() / class.len() as f64;
            let mut effects = pooled.clone();
            // Supersampled configurations: the pooled effect plus the class's mean change from
            // eye scale 1 to this eye scale at the same spacing and light scale.
            let mut eye: Vec<(Config, Vec<f64>)> = Vec::new();
            for (s, m) in &own {
                if *m != meshes || s.config.eye_scale == 1.0 {
                    continue;
                }
                let at_one = Config {
                    eye_scale: 1.0,
                    ..s.config
                };
                let Some(one) = own
                    .iter()
                    .find(|(o, _)| o.scene == s.scene && o.config.same(&at_one))
                else {
                    continue;
                };
                let d = s.flip.ln() - one.0.flip.ln();
                match eye.iter_mut().find(|(c, _)| c.same(&s.config)) {
                    Some((_, v)) => v.push(d),
                    None => eye.push((s.config, vec![d])),
                }
            }
            for (c, v) in eye.into_iter().filter(|(_, v)| v.len() == class.len()) {
                let at_one = Config {
                    eye_scale: 1.0,
                    ..c
                };
                if let Some((_, base)) = pooled.iter().find(|(p, _)| p.same(&at_one)) {
                    effects.push((c, base + v.iter().sum::<f64>() / v.len() as f64));
                }
            }
            let mut sq = 0.0;
            let mut n = 0usize;
            for (s, m) in &own {
                if *m != meshes {
                    continue;
                }
                if let Some((_, e)) = effects.iter().find(|(c, _)| c.same(&s.config)) {
                    sq += (level + e - s.flip.ln()).powi(2);
                    n += 1;
                }
            }
            error.push(ErrorFit {
                meshes,
                scenes: class.iter().map(|n| (*n).to_owned()).collect(),
                level,
                effects,
                rms_ln: (sq / n.max(1) as f64).sqrt(),
            });
        }
        Ok(Model {
            format: MODEL_FORMAT,
            source: source.to_owned(),
            adapter: adapter.to_owned(),
            size,
            time,
            error,
        })
    }

    /// Parses a model file's text.
    pub fn parse(text: &str, file: &str) -> Result<Model, String> {
        let m: Model = read_json(text, file, "planner model")?;
        check_format(file, "planner model", m.format, MODEL_FORMAT, "--fit")?;
        Ok(m)
    }

    /// The model's JSON text.
    pub fn to_json(&self) -> String {
        pretty_json(self)
    }

    /// The time model of `family`.
    pub fn time_fit(&self, family: &str) -> Option<&TimeFit> {
        self.time.iter().find(|t| t.family == family)
    }

    /// The error model of a class.
    pub fn error_fit(&self, meshes: bool) -> Option<&ErrorFit> {
        self.error.iter().find(|e| e.meshes == meshes)
    }

    /// Predicted frame ms of `config` on a scene with `features` at `size`.
    pub fn predict_ms(
        &self,
        features: &Features,
        config: &Config,
        size: (u32, u32),
    ) -> Option<f64> {
        let t = self.time_fit(base_family(features.has_meshes()))?;
        let x = time_terms(
            features,
            config,
            size,
            light_texels(size, config.light_scale),
        );
        let per_light =
            t.fixed_ms + t.slice_ms * x[1] + t.eye_ms_per_mpx * x[2] + t.light_ms_per_mtx * x[3];
        Some(per_light.max(0.0) * features.lights.len().max(1) as f64)
    }

    /// Predicted FLIP of `config` on a scene with `features`.
    pub fn predict_flip(&self, features: &Features, config: &Config) -> Option<f64> {
        let e = self.error_fit(features.has_meshes())?;
        let (_, effect) = e.effects.iter().find(|(c, _)| c.same(config))?;
        Some((e.level + effect).exp())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solve_solves_and_refuses_a_singular_system() {
        let a = [[2.0, 1.0, 0.0], [1.0, 3.0, 1.0], [0.0, 1.0, 4.0]];
        let x = [1.0, -2.0, 0.5];
        let b = [
            a[0][0] * x[0] + a[0][1] * x[1] + a[0][2] * x[2],
            a[1][0] * x[0] + a[1][1] * x[1] + a[1][2] * x[2],
            a[2][0] * x[0] + a[2][1] * x[1] + a[2][2] * x[2],
        ];
        let got = solve(a, b).expect("regular");
        for i in 0..3 {
            assert!((got[i] - x[i]).abs() < 1e-9, "{got:?}");
        }
        assert!(
            solve(
                [[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 1.0]],
                [1.0, 2.0, 3.0]
            )
            .is_none()
        );
    }

    #[test]
    fn light_texels_round_the_scaled_sides() {
        assert_eq!(light_texels((128, 128), 0.5), 64.0 * 64.0);
        assert_eq!(light_texels((100, 50), 1.0), 5000.0);
    }
}
