//! `report.md`: what was swept, on which adapter, the truth's noise, the charts and the table.

use crate::charts::{scene_name, write_charts};
use crate::error::SweepError;
use crate::pareto::pareto_front;
use crate::plan::format_parameters;
use crate::results::{Results, Row, write_atomic};
use crate::runner::noisy_truths;
use std::fmt::Write as _;
use std::path::Path;

/// The first line of every report this crate writes: a report without it is the user's and is
/// not overwritten without `--force`.
pub const REPORT_MARKER: &str =
    "<!-- written by `lightprop sweep report`; regenerate, do not edit -->";

fn ms(v: f64) -> String {
    if v >= 100.0 {
        format!("{v:.0}")
    } else if v >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

fn mib(bytes: u64) -> String {
    format!("{:.1}", bytes as f64 / (1 << 20) as f64)
}

/// Writes the charts and `report.md` into `dir` (the results folder); `command` is the line
/// that regenerates the results, quoted in the report when given.
pub fn write_report(
    results: &Results,
    dir: &Path,
    command: Option<&str>,
    force: bool,
) -> Result<std::path::PathBuf, SweepError> {
    let path = dir.join("report.md");
    if let Ok(old) = std::fs::read_to_string(&path)
        && !old.starts_with(REPORT_MARKER)
        && !force
    {
        return Err(SweepError::new(format!(
            "{} exists and was not written by `lightprop sweep report`; pass --force to overwrite it",
            path.display()
        )));
    }
    let charts = write_charts(results, dir)?;
    let mut md = String::new();
    let _ = writeln!(md, "{REPORT_MARKER}");
    let _ = writeln!(md, "# Sweep `{}`\n", results.sweep);
    let mut adapters: Vec<&str> = results
        .rows
        .iter()
        .filter(|r| !r.is_reference())
        .map(|r| r.adapter.as_str())
        .collect();
    adapters.sort();
    adapters.dedup();
    let s = &results.settings;
    let _ = writeln!(
        md,
        "- Adapter: {} (GPU rows); the path tracer runs on the CPU.",
        if adapters.is_empty() {
            "none".to_owned()
        } else {
            adapters.join(", ")
        }
    );
    let _ = writeln!(
        md,
        "- Image {}x{}; SSIM and FLIP after the {} tonemap at exposure {}.",
        s.size.0, s.size.1, s.tonemap, s.exposure
    );
    let repeats: Vec<u32> = results
        .rows
        .iter()
        .filter(|r| !r.is_reference())
        .map(|r| r.repeats)
        .collect();
    if let Some(&rep) = repeats.first() {
        let _ = writeln!(
            md,
            "- Times are medians of {rep} frames per configuration, run interleaved in shuffled order after one untimed frame; the path tracer's time is its render's wall time."
        );
    }
    let _ = writeln!(
        md,
        "- Truth: the path tracer in `{}` mode, the mean of two {}-spp renders (seeds {} and {}).",
        s.mode,
        s.truth_spp,
        s.truth_seed,
        s.truth_seed + 1
    );
    if let Some(c) = command {
        let _ = writeln!(md, "- Regenerate: `{c}`");
    }
    let _ = writeln!(md);
    let _ = writeln!(
        md,
        "| scene | truth noise RMSE | smallest RMSE measured | ratio |\n|---|---|---|---|"
    );
    for t in &results.truths {
        let least = results.least_rmse(&t.scene);
        let _ = writeln!(
            md,
            "| {} | {:.5} | {:.5} | {:.2} |",
            scene_name(&t.scene),
            t.noise_rmse,
            least,
            t.noise_rmse / least
        );
    }
    let noisy = noisy_truths(results, 0.5);
    if noisy.is_empty() {
        let _ = writeln!(
            md,
            "\nEvery truth's noise is below half the smallest RMSE measured against it."
        );
    } else {
        for n in noisy {
            let _ = writeln!(md, "\n> {n}");
        }
    }
    if !results.skipped.is_empty() {
        let _ = writeln!(md, "\nLeft out:\n");
        for s in &results.skipped {
            let _ = writeln!(md, "- {s}");
        }
    }
    let mut scenes: Vec<&str> = Vec::new();
    for r in &results.rows {
        if !scenes.contains(&r.scene.as_str()) {
            scenes.push(&r.scene);
        }
    }
    for scene in scenes {
        let _ = writeln!(md, "\n## {}\n", scene_name(scene));
        for (_, title, stem) in charts.charts.iter().filter(|(s, _, _)| s == scene) {
            let _ = writeln!(md, "![{title}]({stem}.svg)\n");
        }
        let rows: Vec<&Row> = results.rows.iter().filter(|r| r.scene == scene).collect();
        let points: Vec<(f64, f64)> = rows.iter().map(|r| (r.frame_ms, r.flip)).collect();
        let front = pareto_front(&points);
        let _ = writeln!(
            md,
            "| front | method | parameters | frame ms | GPU ms | memory MiB | slices | RMSE | relMSE | SSIM | FLIP |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|");
        for (i, r) in rows.iter().enumerate() {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} | {} | {:.5} | {:.5} | {:.4} | {:.4} |",
                if front.contains(&i) { "★" } else { "" },
                if r.is_reference() {
                    r.method.clone()
                } else {
                    format!("`{}`", scene_name(&r.pipeline))
                },
                format_parameters(&r.parameters).replace('|', "\\|"),
                ms(r.frame_ms),
                r.gpu_ms.map_or("-".into(), ms),
                if r.is_reference() {
                    "-".into()
                } else {
                    mib(r.memory_bytes)
                },
                r.slices.map_or("-".into(), |s| s.to_string()),
                r.rmse,
                r.rel_mse,
                r.ssim,
                r.flip
            );
        }
    }
    let _ = writeln!(
        md,
        "\nRows: {}. The full record, with per-node GPU times, is `results.json` / `results.csv` in this folder.",
        results.rows.len()
    );
    write_atomic(&path, &md)?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::results::tests::{results, row};

    #[test]
    fn report_embeds_charts_and_refuses_user_files() {
        let d = crate::testing::TempDir::new("report");
        let r = results(vec![
            row(0, "a.ron", "VoxelSpacing(1.0)", 0.05),
            row(1, "a.ron", "VoxelSpacing(2.0)", 0.08),
        ]);
        let p = write_report(&r, d.path(), Some("lightprop sweep s.ron"), false).unwrap();
        let md = std::fs::read_to_string(&p).unwrap();
        assert!(md.starts_with(REPORT_MARKER));
        assert!(
            md.contains("![a: time against FLIP, Pareto front](pareto-a.svg)"),
            "{md}"
        );
        assert!(md.contains("| ★ |"));
        // Regenerating our own report is fine; a user's file is not overwritten.
        write_report(&r, d.path(), None, false).unwrap();
        std::fs::write(&p, "my notes").unwrap();
        assert!(write_report(&r, d.path(), None, false).is_err());
        write_report(&r, d.path(), None, true).unwrap();
    }
}
