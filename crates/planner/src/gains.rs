//! What multiple scattering and soft shadows buy against the physical truth, and what they
//! cost, fitted from the generalization suite's full draw (`docs/accuracy/results.json` and
//! its scenes, docs/accuracy.md) by `lightprop plan --fit-gains docs/accuracy`.
//!
//! Three ratios, each per scene of the draw, each fitted as
//! `ln ratio = intercept + slope ln x + meshes [the scene has meshes]` by least squares:
//! - **single gap**: single scattering's FLIP against full transport over its FLIP against
//!   the single-scattering truth (`x` the scattering optical depth): how much of the physics
//!   single scattering leaves out;
//! - **multiple**: the multiple-scattering pipeline's FLIP over single scattering's, both
//!   against full transport (`x` the scattering optical depth);
//! - **soft**: the soft-shadow pipeline's FLIP over the hard one's, both against the
//!   area-light truth (`x` the widest light's angular size in degrees), on the scenes with an
//!   area light.
//!
//! Each carries its leave-one-out error (every scene predicted from a fit without it), the
//! same for the mean alone, so a reader sees what the predictor adds, and the median frame-time
//! ratio of the feature's pipeline over the plain one.

use crate::features::Features;
use crate::model::{check_format, pretty_json, read_json, solve};
use lightprop_accuracy::{AccuracyReport, Feature, Row};
use lightprop_scene::{Medium, Scene};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// Bump when the gains file's layout changes.
pub const GAINS_FORMAT: u32 = 1;

/// The gains compiled into the binary: fitted from `docs/accuracy/` by
/// `lightprop plan --fit-gains docs/accuracy -o crates/planner/src/gains.json --force`.
pub const EMBEDDED_GAINS: &str = include_str!("gains.json");

/// Predictor values under this are taken at it (ln x stays finite).
const X_FLOOR: f64 = 1e-3;

/// One fitted ratio.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GainFit {
    /// What the ratio is.
    pub what: String,
    /// Its predictor `x`.
    pub x: String,
    pub intercept: f64,
    pub slope: f64,
    /// Added for scenes with meshes.
    pub meshes: f64,
    /// Scenes fitted.
    pub scenes: usize,
    /// Root mean square of (predicted - measured) ln ratio over them.
    pub rms_ln: f64,
    /// The same with each scene predicted from the fit without it.
    pub loo_rms_ln: f64,
    /// The same for the mean alone (no predictor), left out alike.
    pub loo_rms_ln_mean: f64,
    /// Scenes whose left-out prediction is on the measured side of 1 (the feature helps or
    /// it does not).
    pub loo_side_agrees: usize,
    /// Median over the scenes of the feature pipeline's frame ms over the plain pipeline's
    /// (1 for the single gap).
    pub time_ratio: f64,
}

impl GainFit {
    /// The predicted ratio at `x` for a scene with or without meshes.
    pub fn ratio(&self, x: f64, meshes: bool) -> f64 {
        let m = if meshes { self.meshes } else { 0.0 };
        (self.intercept + self.slope * x.max(X_FLOOR).ln() + m).exp()
    }
}

/// The fitted gains: what `crates/planner/src/gains.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gains {
    /// [`GAINS_FORMAT`].
    pub format: u32,
    /// The suite report they were fitted from.
    pub source: String,
    /// The adapter that measured it.
    pub adapter: String,
    pub single_gap: GainFit,
    pub multiple: GainFit,
    pub soft: GainFit,
}

/// The embedded gains.
pub fn embedded_gains() -> Gains {
    Gains::parse(EMBEDDED_GAINS, "<embedded crates/planner/src/gains.json>")
        .unwrap_or_else(|e| unreachable!("the embedded gains are tested to parse: {e}"))
}

/// One scene's measured ratio.
#[derive(Clone, Debug, PartialEq)]
struct Point {
    x: f64,
    meshes: bool,
    ln_ratio: f64,
    time_ratio: f64,
}

fn terms(p: &Point) -> [f64; 3] {
    [1.0, p.x.max(X_FLOOR).ln(), if p.meshes { 1.0 } else { 0.0 }]
}

/// Least squares of ln ratio on [`terms`]; `None` when the points cannot fix all three (all
/// with meshes or none, or one predictor value).
fn least_squares(points: &[&Point]) -> Option<[f64; 3]> {
    let mut a = [[0.0; 3]; 3];
    let mut b = [0.0; 3];
    for p in points {
        let t = terms(p);
        for i in 0..3 {
            for j in 0..3 {
                a[i][j] += t[i] * t[j];
            }
            b[i] += t[i] * p.ln_ratio;
        }
    }
    solve(a, b)
}

fn predict(c: &[f64; 3], p: &Point) -> f64 {
    let t = terms(p);
    c[0] * t[0] + c[1] * t[1] + c[2] * t[2]
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), e| (s + e * e, n + 1));
    (s / n.max(1) as f64).sqrt()
}

fn fit_one(what: &str, x: &str, points: &[Point]) -> Result<GainFit, String> {
    let all: Vec<&Point> = points.iter().collect();
    let c = least_squares(&all).ok_or_else(|| {
        format!(
            "{what}: {} scene(s) cannot fix the fit (it needs scenes with and without meshes and more than one value of {x})",
            points.len()
        )
    })?;
    let mut loo = Vec::new();
    let mut loo_mean = Vec::new();
    let mut side = 0;
    for (i, p) in points.iter().enumerate() {
        let rest: Vec<&Point> = all
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != i)
            .map(|(_, q)| *q)
            .collect();
        let ci = least_squares(&rest).ok_or_else(|| {
            format!("{what}: the fit without one scene is singular; the draw needs more scenes")
        })?;
        let e = predict(&ci, p) - p.ln_ratio;
        loo.push(e);
        let mean = rest.iter().map(|q| q.ln_ratio).sum::<f64>() / rest.len() as f64;
        loo_mean.push(mean - p.ln_ratio);
        if (predict(&ci, p) < 0.0) == (p.ln_ratio < 0.0) {
            side += 1;
        }
    }
    Ok(GainFit {
        what: what.to_owned(),
        x: x.to_owned(),
        intercept: c[0],
        slope: c[1],
        meshes: c[2],
        scenes: points.len(),
        rms_ln: rms(points.iter().map(|p| predict(&c, p) - p.ln_ratio)),
        loo_rms_ln: rms(loo.into_iter()),
        loo_rms_ln_mean: rms(loo_mean.into_iter()),
        loo_side_agrees: side,
        time_ratio: median(points.iter().map(|p| p.time_ratio).collect()),
    })
}

fn row(rows: &[Row], f: Feature) -> Option<&Row> {
    rows.iter().find(|r| r.feature == f && r.error.is_none())
}

/// Features of each scene of a suite report, read from `scenes_dir/ID.ron` (the files the
/// suite writes beside its report).
pub fn suite_features(
    report: &AccuracyReport,
    scenes_dir: &Path,
) -> Result<BTreeMap<String, Features>, String> {
    let mut out = BTreeMap::new();
    for s in &report.scenes {
        let path = scenes_dir.join(format!("{}.ron", s.id));
        let scene = Scene::load(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let medium = Medium::from_scene(&scene).map_err(|e| format!("{}: {e}", path.display()))?;
        out.insert(s.id.clone(), Features::of(&scene, &medium, report.size));
    }
    Ok(out)
}

/// Fits the gains from the suite report in folder `dir` (its results.json and scenes/),
/// recording `source` as where they came from.
pub fn fit_suite(dir: &Path, source: &str) -> Result<Gains, String> {
    let report = lightprop_accuracy::report::read(dir).map_err(|e| format!("{e:#}"))?;
    let features = suite_features(&report, &dir.join("scenes"))?;
    fit_gains(&report, &features, source)
}

/// Fits the gains from a suite `report` whose scenes' features are `features`.
pub fn fit_gains(
    report: &AccuracyReport,
    features: &BTreeMap<String, Features>,
    source: &str,
) -> Result<Gains, String> {
    let (mut gap, mut multiple, mut soft) = (Vec::new(), Vec::new(), Vec::new());
    for s in &report.scenes {
        let f = features
            .get(&s.id)
            .ok_or_else(|| format!("scene {}: no features read", s.id))?;
        let Some(hard) = row(&s.rows, Feature::Hard) else {
            continue;
        };
        let meshes = f.has_meshes();
        let tau = f.scattering_depth();
        if let (Some(hs), Some(hf)) = (hard.single, hard.full) {
            gap.push(Point {
                x: tau,
                meshes,
                ln_ratio: (hf.flip / hs.flip).ln(),
                time_ratio: 1.0,
            });
        }
        if let (Some(m), Some(hf)) = (row(&s.rows, Feature::Multiple), hard.full)
            && let Some(mf) = m.full
        {
            multiple.push(Point {
                x: tau,
                meshes,
                ln_ratio: (mf.flip / hf.flip).ln(),
                time_ratio: m.frame_ms / hard.frame_ms,
            });
        }
        if let (Some(so), Some(hs)) = (row(&s.rows, Feature::Soft), hard.single)
            && let Some(ss) = so.single
            && f.largest_light_deg() > 0.0
        {
            soft.push(Point {
                x: f.largest_light_deg(),
                meshes,
                ln_ratio: (ss.flip / hs.flip).ln(),
                time_ratio: so.frame_ms / hard.frame_ms,
            });
        }
    }
    for p in gap.iter().chain(&multiple).chain(&soft) {
        if !p.ln_ratio.is_finite() || !p.time_ratio.is_finite() {
            return Err(format!(
                "{source}: a FLIP or frame time of 0 or non-finite; rerun the suite"
            ));
        }
    }
    let tau = "scattering optical depth";
    Ok(Gains {
        format: GAINS_FORMAT,
        source: source.to_owned(),
        adapter: report.adapter.clone(),
        single_gap: fit_one(
            "single scattering's FLIP against full transport / against single scattering",
            tau,
            &gap,
        )?,
        multiple: fit_one(
            "multiple scattering's FLIP / single scattering's, against full transport",
            tau,
            &multiple,
        )?,
        soft: fit_one(
            "soft shadows' FLIP / hard shadows', against the area-light truth",
            "widest light's angular size (degrees)",
            &soft,
        )?,
    })
}

impl Gains {
    /// Parses a gains file's text.
    pub fn parse(text: &str, file: &str) -> Result<Gains, String> {
        let g: Gains = read_json(text, file, "planner gains file")?;
        check_format(file, "planner gains", g.format, GAINS_FORMAT, "--fit-gains")?;
        Ok(g)
    }

    /// The gains' JSON text.
    pub fn to_json(&self) -> String {
        pretty_json(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(x: f64, meshes: bool, c: [f64; 3]) -> Point {
        let p = Point {
            x,
            meshes,
            ln_ratio: 0.0,
            time_ratio: 2.0,
        };
        Point {
            ln_ratio: predict(&c, &p),
            ..p
        }
    }

    #[test]
    fn an_exact_line_is_recovered_and_predicted_left_out() {
        let c = [-0.4, -0.15, 0.3];
        let pts: Vec<Point> = [0.5, 1.0, 3.0, 10.0, 20.0]
            .iter()
            .flat_map(|&x| [point(x, false, c), point(x * 1.3, true, c)])
            .collect();
        let g = fit_one("test", "x", &pts).expect("fits");
        assert!((g.intercept - c[0]).abs() < 1e-9, "{g:?}");
        assert!((g.slope - c[1]).abs() < 1e-9, "{g:?}");
        assert!((g.meshes - c[2]).abs() < 1e-9, "{g:?}");
        assert!(g.rms_ln < 1e-9 && g.loo_rms_ln < 1e-9, "{g:?}");
        // The mean alone cannot follow the line.
        assert!(g.loo_rms_ln_mean > 0.1, "{g:?}");
        assert_eq!(g.loo_side_agrees, pts.len());
        assert_eq!(g.time_ratio, 2.0);
        assert!((g.ratio(3.0, true) - (c[0] + c[1] * 3f64.ln() + c[2]).exp()).abs() < 1e-9);
    }

    #[test]
    fn a_draw_that_cannot_fix_the_meshes_term_is_refused() {
        let pts: Vec<Point> = [0.5, 1.0, 3.0]
            .iter()
            .map(|&x| point(x, true, [0.0, 1.0, 0.0]))
            .collect();
        let e = fit_one("test", "x", &pts).expect_err("singular");
        assert!(e.contains("with and without meshes"), "{e}");
    }
}
