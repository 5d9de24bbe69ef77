//! The suite's report: `report.md` (per family, per claim, per scene), `results.json` (every
//! number) and charts (through `lightprop_ablation`'s line charts), each written atomically.
use crate::suite::{ACCURACY_MARKER, AccuracyReport, Row, Truth};
use anyhow::{Context, Result};
use lightprop_ablation::{LineChart, write_line_chart};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// The nearest-rank `q` quantile (0..=1) of sorted values.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let k = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[k - 1]
}

/// Summary of one pipeline over the draw.
#[derive(Clone, Debug, PartialEq)]
pub struct FamilySummary {
    pub pipeline: String,
    pub truth: Truth,
    pub scenes: usize,
    pub failed_renders: usize,
    pub flip_median: f64,
    pub flip_p90: f64,
    pub worst: (f64, String),
    /// Median FLIP against the surface-bounces-0 truth (multiple families).
    pub flip_surface_direct_median: Option<f64>,
    pub ratio_median: f64,
    pub ratio_range: (f64, f64),
    pub frame_ms_median: f64,
}

/// Per pipeline, in the order they first appear.
pub fn summaries(report: &AccuracyReport) -> Vec<FamilySummary> {
    let mut by: BTreeMap<(crate::Feature, String), Vec<&Row>> = BTreeMap::new();
    for s in &report.scenes {
        for r in &s.rows {
            by.entry((r.feature, r.pipeline.clone()))
                .or_default()
                .push(r);
        }
    }
    by.into_iter()
        .map(|((feature, pipeline), rows)| {
            let truth = rows[0].own_truth();
            let ok: Vec<&&Row> = rows.iter().filter(|r| r.score(truth).is_some()).collect();
            let mut flips: Vec<(f64, String)> = ok
                .iter()
                .map(|r| (r.score(truth).map_or(f64::NAN, |s| s.flip), r.scene.clone()))
                .collect();
            flips.sort_by(|a, b| a.0.total_cmp(&b.0));
            let sorted: Vec<f64> = flips.iter().map(|f| f.0).collect();
            let mut ratios: Vec<f64> = ok
                .iter()
                .filter_map(|r| r.score(truth).map(|s| s.mean_ratio))
                .filter(|v| v.is_finite())
                .collect();
            ratios.sort_by(f64::total_cmp);
            let mut sd: Vec<f64> = ok
                .iter()
                .filter_map(|r| r.surface_direct.map(|s| s.flip))
                .collect();
            sd.sort_by(f64::total_cmp);
            let mut ms: Vec<f64> = ok.iter().map(|r| r.frame_ms).collect();
            ms.sort_by(f64::total_cmp);
            FamilySummary {
                pipeline,
                truth,
                scenes: rows.len(),
                failed_renders: rows.len() - ok.len(),
                flip_median: quantile(&sorted, 0.5),
                flip_p90: quantile(&sorted, 0.9),
                worst: flips.last().cloned().unwrap_or((f64::NAN, String::new())),
                flip_surface_direct_median: feature.multiple().then(|| quantile(&sd, 0.5)),
                ratio_median: quantile(&ratios, 0.5),
                ratio_range: (
                    ratios.first().copied().unwrap_or(f64::NAN),
                    ratios.last().copied().unwrap_or(f64::NAN),
                ),
                frame_ms_median: quantile(&ms, 0.5),
            }
        })
        .collect()
}

/// The markdown report.
pub fn markdown(report: &AccuracyReport) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "{ACCURACY_MARKER}");
    let _ = writeln!(
        md,
        "# lightprop accuracy: seed {}, {} scenes at {}x{}\n",
        report.seed, report.count, report.size.0, report.size.1
    );
    if let Some(c) = &report.command {
        let _ = writeln!(md, "Command: `{c}`  ");
    }
    let _ = writeln!(
        md,
        "Adapter: {}. Truths: the reference at {} spp (seed 1). Time per frame: {}. The run \
         took {:.0} s, {:.0} s of it for the truths (near 0 where the reference cache had them). \
         The scenes are in `scenes/`, every number in `results.json`; `docs/accuracy.md` \
         explains the method.\n",
        report.adapter,
        report.spp,
        if report.frames > 1 {
            format!(
                "the median of the {} frames after the first of {} (which pays for lazy shader \
                 compiles)",
                report.frames - 1,
                report.frames
            )
        } else {
            "the one frame rendered (cold: it includes lazy shader compiles, so it is no \
             frame time to quote)"
                .to_owned()
        },
        report.seconds,
        report.reference_seconds
    );
    let _ = writeln!(md, "## Per pipeline family\n");
    let _ = writeln!(
        md,
        "FLIP against the family's own truth (single scattering for hard and soft, full transport \
         for the multiple families); the mean-radiance ratio is the image's mean luminance over \
         that truth's.\n"
    );
    let _ = writeln!(
        md,
        "| pipeline | truth | scenes | FLIP median | FLIP p90 | worst (scene) | FLIP vs surface-bounces 0 (median) | radiance ratio median (range) | ms/frame (median) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    for f in summaries(report) {
        let _ = writeln!(
            md,
            "| {} | {} | {}{} | {:.4} | {:.4} | {:.4} ({}) | {} | {:.3} ({:.3} to {:.3}) | {:.1} |",
            f.pipeline,
            f.truth.label(),
            f.scenes,
            if f.failed_renders > 0 {
                format!(" ({} failed)", f.failed_renders)
            } else {
                String::new()
            },
            f.flip_median,
            f.flip_p90,
            f.worst.0,
            f.worst.1,
            f.flip_surface_direct_median
                .map_or("-".to_owned(), |v| format!("{v:.4}")),
            f.ratio_median,
            f.ratio_range.0,
            f.ratio_range.1,
            f.frame_ms_median
        );
    }
    let _ = writeln!(md, "\n## Claims\n");
    let mut by: BTreeMap<&str, (usize, Vec<String>)> = BTreeMap::new();
    for c in &report.claims {
        let e = by.entry(c.claim.as_str()).or_default();
        e.0 += 1;
        if !c.pass {
            e.1.push(if c.claim == "finite" {
                format!("{} ({})", c.scene, c.detail)
            } else {
                format!("{} ({:.4} against {:.4})", c.scene, c.value, c.against)
            });
        }
    }
    let _ = writeln!(md, "| claim | held | failed on |\n|---|---|---|");
    for (claim, (n, failed)) in &by {
        let _ = writeln!(
            md,
            "| {claim} | {} of {n} | {} |",
            n - failed.len(),
            if failed.is_empty() {
                "-".to_owned()
            } else {
                failed.join(", ")
            }
        );
    }
    let _ = writeln!(
        md,
        "\nA claim compares two families against the same truth on the same scene: soft no \
         worse than hard (single-scattering truth; soft_multiple against multiple: full \
         transport), multiple no worse than single (full transport), and no NaN/Inf in any \
         render or truth.\n"
    );
    let _ = writeln!(md, "## Scenes\n");
    let _ = writeln!(
        md,
        "| scene | medium | optical depth | albedo | g | lights | camera | objects | regions (1/2/3) | truth noise | FLIP per pipeline (own truth) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|");
    for s in &report.scenes {
        let f = &s.facts;
        let lights: Vec<String> = f.lights.iter().map(|l| format!("{l:?}")).collect();
        let objects = if !f.floor {
            "none".to_owned()
        } else {
            let o: Vec<String> = f
                .objects
                .iter()
                .map(|o| {
                    format!(
                        "{} {:?}{}",
                        o.shape,
                        o.placement,
                        if o.opacity < 1.0 {
                            format!(" (opacity {:.2})", o.opacity)
                        } else {
                            String::new()
                        }
                    )
                })
                .collect();
            format!(
                "floor{}{}",
                if o.is_empty() { "" } else { ", " },
                o.join(", ")
            )
        };
        let regions = s
            .rows
            .iter()
            .find(|r| r.error.is_none())
            .map_or("-".to_owned(), |r| {
                format!("{}/{}/{}", r.regions[0], r.regions[1], r.regions[2])
            });
        let flips: Vec<String> = s
            .rows
            .iter()
            .map(|r| match r.score(r.own_truth()) {
                Some(sc) => format!("{} {:.4}", r.pipeline, sc.flip),
                None => format!(
                    "{} failed: {}",
                    r.pipeline,
                    r.error.as_deref().unwrap_or("?")
                ),
            })
            .collect();
        let _ = writeln!(
            md,
            "| {} | {:?} | {:.2} | {:.3} | {:.2} | {} | {} | {} | {} | {} | {} |",
            s.id,
            f.medium,
            f.optical_depth,
            f.albedo,
            f.phase_g,
            lights.join(", "),
            match f.fov_deg {
                Some(fov) => format!("perspective {fov:.0}°, elevation {:.0}°", f.elevation_deg),
                None => format!("orthographic, elevation {:.0}°", f.elevation_deg),
            },
            objects,
            regions,
            s.noise_flip.map_or("-".to_owned(), |v| format!("{v:.4}")),
            flips.join("; ")
        );
    }
    let _ = writeln!(
        md,
        "\n## Charts\n\n![FLIP distribution](charts/flip-distribution.png)\n\n\
         ![multiple against single](charts/multiple-gain.png)\n\n\
         ![mean radiance ratio](charts/radiance-ratio.png)"
    );
    md
}

fn charts(report: &AccuracyReport, dir: &Path) -> Result<()> {
    let mut flips: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let mut ratios: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
    let mut gains: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
    for s in &report.scenes {
        let x = f64::from(s.facts.optical_depth).log10();
        let hard = s
            .rows
            .iter()
            .find(|r| r.feature == crate::Feature::Hard)
            .and_then(|r| r.full);
        for r in &s.rows {
            if let Some(sc) = r.score(r.own_truth()) {
                flips.entry(r.pipeline.clone()).or_default().push(sc.flip);
                ratios
                    .entry(r.pipeline.clone())
                    .or_default()
                    .push((x, sc.mean_ratio));
            }
            if r.feature == crate::Feature::Multiple
                && let (Some(m), Some(h)) = (r.full, hard)
                && h.flip > 0.0
            {
                gains
                    .entry(r.pipeline.clone())
                    .or_default()
                    .push((x, m.flip / h.flip));
            }
        }
    }
    let sorted_by_x = |mut v: Vec<(f64, f64)>| {
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
        v
    };
    write_line_chart(
        dir,
        "flip-distribution",
        &LineChart {
            title: "FLIP against each family's own truth, sorted".into(),
            x_label: "fraction of scenes".into(),
            y_label: "mean FLIP".into(),
            log_y: true,
            lines: flips
                .into_iter()
                .map(|(p, mut v)| {
                    v.sort_by(f64::total_cmp);
                    let n = v.len() as f64;
                    let pts = v
                        .iter()
                        .enumerate()
                        .map(|(i, f)| ((i as f64 + 1.0) / n, *f))
                        .collect();
                    (p, pts)
                })
                .collect(),
            bounds: Vec::new(),
        },
    )?;
    write_line_chart(
        dir,
        "multiple-gain",
        &LineChart {
            title: "multiple scattering's FLIP over single's, against full transport".into(),
            x_label: "log10 optical depth".into(),
            y_label: "FLIP ratio (below 1: multiple is closer)".into(),
            log_y: false,
            lines: gains
                .into_iter()
                .map(|(p, v)| (p, sorted_by_x(v)))
                .collect(),
            bounds: vec![("no gain".into(), 1.0)],
        },
    )?;
    write_line_chart(
        dir,
        "radiance-ratio",
        &LineChart {
            title: "mean radiance over the family's own truth".into(),
            x_label: "log10 optical depth".into(),
            y_label: "mean-luminance ratio".into(),
            log_y: false,
            lines: ratios
                .into_iter()
                .map(|(p, v)| (p, sorted_by_x(v)))
                .collect(),
            bounds: vec![("truth".into(), 1.0)],
        },
    )?;
    Ok(())
}

/// The file of a report folder that holds every number.
pub const RESULTS_JSON: &str = "results.json";

/// Writes `report.md`, `results.json` and `charts/` into `dir` (which `prepare_output` has
/// checked), each file atomically.
pub fn write(report: &AccuracyReport, dir: &Path) -> Result<()> {
    charts(report, &dir.join("charts")).context("writing the charts")?;
    let json = serde_json::to_string_pretty(report).context("results as JSON")?;
    lightprop_io::write_file(&dir.join(RESULTS_JSON), json.as_bytes(), true)?;
    lightprop_io::write_file(&dir.join("report.md"), markdown(report).as_bytes(), true)?;
    Ok(())
}

/// Reads back the `results.json` that [`write`] put in `dir`; errors name the file (and the
/// line and column of bad JSON).
pub fn read(dir: &Path) -> Result<AccuracyReport> {
    let path = dir.join(RESULTS_JSON);
    let text = lightprop_io::read_text(&path, "generalization-suite report")
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| {
        anyhow::anyhow!(
            "{}:{}:{}: not a generalization-suite report: {e}",
            path.display(),
            e.line(),
            e.column()
        )
    })
}
