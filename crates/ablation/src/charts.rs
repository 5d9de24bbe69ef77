//! Charts of a sweep's results (plotters, SVG and PNG): per scene, time against FLIP with the
//! Pareto front marked and labelled and the path tracer's spp ladder on the same axes; and per
//! scene and numeric grid path, FLIP and RMSE against the parameter.
//!
//! Labels need a TrueType font: `$LIGHTPROP_FONT`, else a common system font (DejaVu Sans,
//! Liberation Sans, ...). Without one the charts are not written and the error says how to
//! get one.

use crate::error::SweepError;
use crate::pareto::pareto_front;
use crate::results::{Results, Row};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The charts written for a results folder, by scene.
#[derive(Clone, Debug, Default)]
pub struct ChartFiles {
    /// (scene, chart title, file stem): each stem has a `.svg` and a `.png`.
    pub charts: Vec<(String, String, String)>,
}

const FONT_CANDIDATES: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation2/LiberationSans-Regular.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/liberation-sans/LiberationSans-Regular.ttf",
    "/System/Library/Fonts/Supplemental/Arial.ttf",
    "C:\\Windows\\Fonts\\arial.ttf",
];

/// Registers a font as plotters' `sans-serif`, once.
fn register_font() -> Result<(), SweepError> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        let mut tried: Vec<PathBuf> = Vec::new();
        if let Some(p) = std::env::var_os("LIGHTPROP_FONT") {
            tried.push(PathBuf::from(p));
        }
        tried.extend(FONT_CANDIDATES.iter().map(PathBuf::from));
        for p in &tried {
            let Ok(bytes) = std::fs::read(p) else {
                continue;
            };
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                return Ok(());
            }
        }
        Err(format!(
            "no TrueType font for chart labels (tried $LIGHTPROP_FONT and {}); install one (`apt-get install fonts-dejavu-core`) or set LIGHTPROP_FONT=/path/to/font.ttf",
            FONT_CANDIDATES[0]
        ))
    })
    .clone()
    .map_err(SweepError::new)
}

/// The first number in `text` (`VoxelSpacing(2.0)` is 2, `Count(64)` 64, `0.5` 0.5).
pub fn first_number(text: &str) -> Option<f64> {
    let start = text.find(|c: char| c.is_ascii_digit() || c == '.' || c == '-')?;
    let rest = &text[start..];
    let end = rest
        .find(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e' | 'E')))
        .unwrap_or(rest.len());
    rest[..end].parse().ok()
}

/// A file-name-safe form of `text`.
fn slug(text: &str) -> String {
    let s: String = text
        .chars()
        .map(|c| if c.is_alphanumeric() { c } else { '_' })
        .collect();
    s.trim_matches('_').to_owned()
}

/// A scene's short name: its file stem.
pub fn scene_name(scene: &str) -> String {
    Path::new(scene)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or(scene)
        .to_owned()
}

/// A short label of a row's parameter values (`VoxelSpacing(2.0), 0.5`).
pub fn short_label(row: &Row) -> String {
    if row.is_reference() {
        return row
            .parameters
            .first()
            .map_or_else(|| "reference".into(), |(_, v)| format!("{v} spp"));
    }
    row.parameters
        .iter()
        .map(|(_, v)| v.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

fn pipeline_name(p: &str) -> String {
    scene_name(p)
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

type Draw<DB> = DrawingArea<DB, Shift>;

fn err<E: std::fmt::Debug>(e: E) -> SweepError {
    SweepError::new(format!("drawing a chart: {e:?}"))
}

/// Axis range (log) covering `values` with a margin.
fn log_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for v in values.filter(|v| v.is_finite() && *v > 0.0) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (1e-3, 1.0);
    }
    if hi <= lo * 1.01 {
        return (lo / 2.0, hi * 2.0);
    }
    (lo / 1.4, hi * 1.4)
}

fn pareto<DB: DrawingBackend>(
    area: &Draw<DB>,
    scene: &str,
    rows: &[&Row],
    adapter: &str,
) -> Result<(), SweepError> {
    area.fill(&WHITE).map_err(err)?;
    let x = log_range(rows.iter().map(|r| r.frame_ms));
    let y = log_range(rows.iter().map(|r| r.flip));
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!("{scene}: time against FLIP ({adapter})"),
            ("sans-serif", 20),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d((x.0..x.1).log_scale(), (y.0..y.1).log_scale())
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("frame time, ms (median; reference: render wall time)")
        .y_desc("FLIP mean against the truth")
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(err)?;
    let mut pipelines: Vec<&str> = Vec::new();
    for r in rows.iter().filter(|r| !r.is_reference()) {
        if !pipelines.contains(&r.pipeline.as_str()) {
            pipelines.push(&r.pipeline);
        }
    }
    for (k, p) in pipelines.iter().enumerate() {
        let color = COLORS[k % COLORS.len()];
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.pipeline == *p)
            .map(|r| (r.frame_ms, r.flip))
            .collect();
        chart
            .draw_series(pts.iter().map(|&pt| Circle::new(pt, 4, color.filled())))
            .map_err(err)?
            .label(pipeline_name(p))
            .legend(move |(x, y)| Circle::new((x + 8, y), 4, color.filled()));
    }
    let mut ladder: Vec<&Row> = rows.iter().copied().filter(|r| r.is_reference()).collect();
    ladder.sort_by(|a, b| a.frame_ms.total_cmp(&b.frame_ms));
    if !ladder.is_empty() {
        let grey = RGBColor(90, 90, 90);
        chart
            .draw_series(LineSeries::new(
                ladder.iter().map(|r| (r.frame_ms, r.flip)),
                grey.stroke_width(1),
            ))
            .map_err(err)?;
        chart
            .draw_series(
                ladder
                    .iter()
                    .map(|r| TriangleMarker::new((r.frame_ms, r.flip), 6, grey.filled())),
            )
            .map_err(err)?
            .label("path tracer (spp ladder)")
            .legend(move |(x, y)| TriangleMarker::new((x + 8, y), 5, grey.filled()));
        chart
            .draw_series(ladder.iter().map(|r| {
                EmptyElement::at((r.frame_ms, r.flip))
                    + Text::new(
                        short_label(r),
                        (-10, 10),
                        ("sans-serif", 12).into_font().color(&grey),
                    )
            }))
            .map_err(err)?;
    }
    let points: Vec<(f64, f64)> = rows.iter().map(|r| (r.frame_ms, r.flip)).collect();
    let front = pareto_front(&points);
    chart
        .draw_series(LineSeries::new(
            front.iter().map(|&i| points[i]),
            BLACK.stroke_width(2),
        ))
        .map_err(err)?
        .label("Pareto front")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], BLACK.stroke_width(2)));
    chart
        .draw_series(
            front
                .iter()
                .map(|&i| Circle::new(points[i], 7, BLACK.stroke_width(2))),
        )
        .map_err(err)?;
    chart
        .draw_series(
            front
                .iter()
                .filter(|&&i| !rows[i].is_reference())
                .map(|&i| {
                    Text::new(
                        format!(" {}", short_label(rows[i])),
                        points[i],
                        ("sans-serif", 12).into_font(),
                    )
                }),
        )
        .map_err(err)?;
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(err)?;
    area.present().map_err(err)
}

/// One axis of a convergence chart: the grid path and the rows' x values.
struct Convergence<'a> {
    path: &'a str,
    rows: Vec<(&'a Row, f64)>,
}

fn convergence<DB: DrawingBackend>(
    area: &Draw<DB>,
    scene: &str,
    c: &Convergence<'_>,
    noise: Option<f64>,
) -> Result<(), SweepError> {
    area.fill(&WHITE).map_err(err)?;
    let (title, panels) = area.split_vertically(36);
    title
        .titled(
            &format!("{scene}: error against {}", c.path),
            ("sans-serif", 20),
        )
        .map_err(err)?;
    let halves = panels.split_evenly((1, 2));
    let xs = log_range(c.rows.iter().map(|(_, x)| *x));
    // Series: pipeline and the other parameters' values.
    let series_of = |r: &Row| -> String {
        let others: Vec<&str> = r
            .parameters
            .iter()
            .filter(|(p, _)| p != c.path)
            .map(|(_, v)| v.as_str())
            .collect();
        if others.is_empty() {
            pipeline_name(&r.pipeline)
        } else {
            format!("{} {}", pipeline_name(&r.pipeline), others.join(", "))
        }
    };
    let mut names: Vec<String> = Vec::new();
    for (r, _) in &c.rows {
        let n = series_of(r);
        if !names.contains(&n) {
            names.push(n);
        }
    }
    for (panel, (metric, get)) in halves.iter().zip([
        ("FLIP mean", (|r: &Row| r.flip) as fn(&Row) -> f64),
        ("RMSE (linear)", |r: &Row| r.rmse),
    ]) {
        let mut ys: Vec<f64> = c.rows.iter().map(|(r, _)| get(r)).collect();
        if metric.starts_with("RMSE")
            && let Some(n) = noise
        {
            ys.push(n);
        }
        let y = log_range(ys.into_iter());
        let mut chart = ChartBuilder::on(panel)
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d((xs.0..xs.1).log_scale(), (y.0..y.1).log_scale())
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(c.path)
            .y_desc(metric)
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(err)?;
        for (k, name) in names.iter().enumerate() {
            let color = COLORS[k % COLORS.len()];
            let mut pts: Vec<(f64, f64)> = c
                .rows
                .iter()
                .filter(|(r, _)| &series_of(r) == name)
                .map(|(r, x)| (*x, get(r)))
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            marked_line(&mut chart, name, &pts, color)?;
        }
        if metric.starts_with("RMSE")
            && let Some(n) = noise
        {
            let grey = RGBColor(120, 120, 120);
            chart
                .draw_series(LineSeries::new(
                    [(xs.0, n), (xs.1, n)],
                    grey.stroke_width(1),
                ))
                .map_err(err)?
                .label("truth's own noise")
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 16, y)], grey.stroke_width(1))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 12))
            .draw()
            .map_err(err)?;
    }
    area.present().map_err(err)
}

/// `pts` as a line with a dot at each point, in `color`, named `name` in the legend.
fn marked_line<DB, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    name: &str,
    pts: &[(f64, f64)],
    color: RGBColor,
) -> Result<(), SweepError>
where
    DB: DrawingBackend,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    chart
        .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
        .map_err(err)?
        .label(name)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2)));
    chart
        .draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
        .map_err(err)?;
    Ok(())
}

/// Draws one chart twice: `stem.svg` and `stem.png`.
fn both(
    dir: &Path,
    stem: &str,
    size: (u32, u32),
    draw: &dyn Fn(&Draw<SVGBackend<'_>>) -> Result<(), SweepError>,
    draw_png: &dyn Fn(&Draw<BitMapBackend<'_>>) -> Result<(), SweepError>,
) -> Result<(), SweepError> {
    // Drawn in memory, then written atomically (no partial chart is ever left).
    let io = |e: lightprop_io::WriteError| SweepError::new(e.to_string());
    let svg = dir.join(format!("{stem}.svg"));
    let mut text = String::new();
    {
        let area = SVGBackend::with_string(&mut text, size).into_drawing_area();
        draw(&area)?;
    }
    lightprop_io::write_file(&svg, text.as_bytes(), true).map_err(io)?;
    let png = dir.join(format!("{stem}.png"));
    let mut rgb = vec![0u8; size.0 as usize * size.1 as usize * 3];
    {
        let area = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        draw_png(&area)?;
    }
    let img = image::RgbImage::from_raw(size.0, size.1, rgb)
        .ok_or_else(|| SweepError::new(format!("{}: chart buffer size", png.display())))?;
    lightprop_metrics::save_png(&img, &png, true).map_err(|e| SweepError::new(e.to_string()))?;
    Ok(())
}

/// A chart of named lines (x, y) with optional horizontal bound lines, for reports other than a
/// sweep's (`lightprop stability`).
#[derive(Clone, Debug, Default)]
pub struct LineChart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    /// Log-scaled y axis (every y must then be positive; others are left out).
    pub log_y: bool,
    /// (name, points) per line.
    pub lines: Vec<(String, Vec<(f64, f64)>)>,
    /// (name, y) per horizontal line (a stated bound, say), drawn dashed grey.
    pub bounds: Vec<(String, f64)>,
}

fn line_chart<DB: DrawingBackend>(area: &Draw<DB>, c: &LineChart) -> Result<(), SweepError> {
    area.fill(&WHITE).map_err(err)?;
    let ok = |y: f64| y.is_finite() && (!c.log_y || y > 0.0);
    let xs: Vec<f64> = c
        .lines
        .iter()
        .flat_map(|(_, p)| p.iter().map(|q| q.0))
        .filter(|x| x.is_finite())
        .collect();
    let ys: Vec<f64> = c
        .lines
        .iter()
        .flat_map(|(_, p)| p.iter().map(|q| q.1))
        .chain(c.bounds.iter().map(|b| b.1))
        .filter(|y| ok(*y))
        .collect();
    let lo_hi = |v: &[f64]| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if !lo.is_finite() {
            (0.0, 1.0)
        } else if hi - lo < 1e-12 {
            (lo - 0.5, hi + 0.5)
        } else {
            let m = 0.05 * (hi - lo);
            (lo - m, hi + m)
        }
    };
    let (x0, x1) = lo_hi(&xs);
    let mut chart = ChartBuilder::on(area);
    chart
        .caption(&c.title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70);
    macro_rules! draw_lines {
        ($chart:expr, $xr:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(c.x_label.as_str())
                .y_desc(c.y_label.as_str())
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(err)?;
            for (k, (name, pts)) in c.lines.iter().enumerate() {
                let color = COLORS[k % COLORS.len()];
                let pts: Vec<(f64, f64)> = pts.iter().copied().filter(|p| ok(p.1)).collect();
                marked_line(&mut chart, name, &pts, color)?;
            }
            let grey = RGBColor(120, 120, 120);
            for (name, y) in &c.bounds {
                let (a, b) = $xr;
                chart
                    .draw_series(DashedLineSeries::new(
                        [(a, *y), (b, *y)],
                        6,
                        4,
                        grey.stroke_width(1),
                    ))
                    .map_err(err)?
                    .label(name.clone())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 16, y)], grey.stroke_width(1))
                    });
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 12))
                .draw()
                .map_err(err)?;
        }};
    }
    if c.log_y {
        let y = log_range(ys.iter().copied());
        draw_lines!(
            chart
                .build_cartesian_2d(x0..x1, (y.0..y.1).log_scale())
                .map_err(err)?,
            (x0, x1)
        );
    } else {
        let (y0, y1) = lo_hi(&ys);
        draw_lines!(
            chart.build_cartesian_2d(x0..x1, y0..y1).map_err(err)?,
            (x0, x1)
        );
    }
    area.present().map_err(err)
}

/// Writes `stem.svg` and `stem.png` of a [`LineChart`] into `dir`.
pub fn write_line_chart(dir: &Path, stem: &str, chart: &LineChart) -> Result<(), SweepError> {
    register_font()?;
    std::fs::create_dir_all(dir).map_err(|e| SweepError::io(dir, "creating", e))?;
    both(dir, stem, (960, 540), &|a| line_chart(a, chart), &|a| {
        line_chart(a, chart)
    })
}

/// Writes every chart of `results` into `dir`.
pub fn write_charts(results: &Results, dir: &Path) -> Result<ChartFiles, SweepError> {
    register_font()?;
    std::fs::create_dir_all(dir).map_err(|e| SweepError::io(dir, "creating", e))?;
    let mut scenes: Vec<&str> = Vec::new();
    for r in &results.rows {
        if !scenes.contains(&r.scene.as_str()) {
            scenes.push(&r.scene);
        }
    }
    let mut files = ChartFiles::default();
    let mut stems_used: Vec<String> = Vec::new();
    for scene in scenes {
        let rows: Vec<&Row> = results.rows.iter().filter(|r| r.scene == scene).collect();
        let mut name = slug(&scene_name(scene));
        if stems_used.contains(&name) {
            name = format!("{name}_{}", stems_used.len());
        }
        stems_used.push(name.clone());
        let adapter = rows
            .iter()
            .find(|r| !r.is_reference())
            .map_or("CPU", |r| r.adapter.as_str());
        let short = scene_name(scene);
        let stem = format!("pareto-{name}");
        both(
            dir,
            &stem,
            (960, 640),
            &|a| pareto(a, &short, &rows, adapter),
            &|a| pareto(a, &short, &rows, adapter),
        )?;
        files.charts.push((
            scene.to_owned(),
            format!("{short}: time against FLIP, Pareto front"),
            stem,
        ));
        let noise = results
            .truths
            .iter()
            .find(|t| t.scene == scene)
            .map(|t| t.noise_rmse);
        let mut paths: Vec<&str> = Vec::new();
        for r in rows.iter().filter(|r| !r.is_reference()) {
            for (p, _) in &r.parameters {
                if !paths.contains(&p.as_str()) {
                    paths.push(p);
                }
            }
        }
        for path in paths {
            let pts: Vec<(&Row, f64)> = rows
                .iter()
                .filter(|r| !r.is_reference())
                .filter_map(|r| {
                    let v = r.parameters.iter().find(|(p, _)| p == path)?;
                    Some((*r, first_number(&v.1)?))
                })
                .collect();
            let mut distinct: Vec<f64> = pts.iter().map(|(_, x)| *x).collect();
            distinct.sort_by(f64::total_cmp);
            distinct.dedup();
            if distinct.len() < 2 || distinct[0] <= 0.0 {
                continue;
            }
            let c = Convergence { path, rows: pts };
            let stem = format!("convergence-{name}-{}", slug(path));
            both(
                dir,
                &stem,
                (1100, 480),
                &|a| convergence(a, &short, &c, noise),
                &|a| convergence(a, &short, &c, noise),
            )?;
            files.charts.push((
                scene.to_owned(),
                format!("{short}: FLIP and RMSE against {path}"),
                stem,
            ));
        }
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::results::tests::{results, row};

    #[test]
    fn numbers_in_values() {
        assert_eq!(first_number("VoxelSpacing(2.0)"), Some(2.0));
        assert_eq!(first_number("Count(64)"), Some(64.0));
        assert_eq!(first_number("0.25"), Some(0.25));
        assert_eq!(first_number("Rgba16Float"), Some(16.0));
        assert_eq!(first_number("Aces"), None);
    }

    #[test]
    fn writes_svg_and_png_charts() {
        let d = crate::testing::TempDir::new("charts");
        let mut rows = vec![
            row(1, "scenes/a.ron", "VoxelSpacing(1.0)", 0.05),
            row(2, "scenes/a.ron", "VoxelSpacing(2.0)", 0.08),
            row(3, "scenes/a.ron", "VoxelSpacing(4.0)", 0.12),
        ];
        let mut r0 = row(0, "scenes/a.ron", "16", 0.2);
        r0.pipeline = crate::plan::REFERENCE.into();
        r0.parameters = vec![("spp".into(), "16".into())];
        rows.push(r0);
        let files = write_charts(&results(rows), d.path()).unwrap();
        assert_eq!(files.charts.len(), 2, "{:?}", files.charts);
        let svg = std::fs::read_to_string(d.path().join("pareto-a.svg")).unwrap();
        assert!(
            svg.contains("Pareto front") && svg.contains("16 spp"),
            "labels"
        );
        let png = image_size(&d.path().join("convergence-a-nodes_plan_spacing.png"));
        assert_eq!(png, (1100, 480));
    }

    #[test]
    fn line_chart_writes_svg_and_png_with_lines_and_bounds() {
        let d = crate::testing::TempDir::new("line-chart");
        let mut chart = LineChart {
            title: "neighbour FLIP".into(),
            x_label: "degrees".into(),
            y_label: "FLIP".into(),
            lines: vec![
                ("off".into(), vec![(-1.0, 0.02), (0.0, 0.04), (1.0, 0.02)]),
                (
                    "blend".into(),
                    vec![(-1.0, 0.02), (0.0, 0.021), (1.0, 0.02)],
                ),
            ],
            bounds: vec![("bound".into(), 0.03)],
            ..LineChart::default()
        };
        write_line_chart(d.path(), "flip", &chart).unwrap();
        let svg = std::fs::read_to_string(d.path().join("flip.svg")).unwrap();
        assert!(svg.contains("neighbour FLIP") && svg.contains("blend") && svg.contains("bound"));
        assert_eq!(image_size(&d.path().join("flip.png")), (960, 540));
        // A log axis leaves out values it cannot show instead of failing; so does an empty chart.
        chart.log_y = true;
        chart.lines[0].1.push((2.0, 0.0));
        chart.lines[1].1.push((2.0, f64::NAN));
        write_line_chart(d.path(), "log", &chart).unwrap();
        write_line_chart(d.path(), "empty", &LineChart::default()).unwrap();
    }

    fn image_size(p: &Path) -> (u32, u32) {
        let b = std::fs::read(p).unwrap();
        assert_eq!(&b[1..4], b"PNG");
        (
            u32::from_be_bytes(b[16..20].try_into().unwrap()),
            u32::from_be_bytes(b[20..24].try_into().unwrap()),
        )
    }
}
