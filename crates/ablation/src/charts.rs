//! Charts of a sweep's results (plotters, SVG and PNG): per scene, time against FLIP with the
//! Pareto front marked and labelled and the path tracer's spp ladder on the same axes; and per
//! scene and numeric grid path, FLIP and RMSE against the parameter.
//!
//! Labels use DejaVu Sans, embedded in the binary (`fonts/`, with its licence), so charts need
//! no system font; `$LIGHTPROP_FONT=/path/to/font.ttf` picks another. PNGs are drawn into a
//! buffer and encoded with the workspace's `image`.

use crate::error::SweepError;
use crate::pareto::pareto_front;
use crate::results::{Results, Row};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The charts written for a results folder, by scene.
#[derive(Clone, Debug, Default)]
pub struct ChartFiles {
    /// (scene, chart title, file stem): each stem has a `.svg` and a `.png`.
    pub charts: Vec<(String, String, String)>,
}

/// DejaVu Sans 2.37 (licence: `fonts/LICENSE-DejaVu.txt`).
static EMBEDDED_FONT: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

/// Registers a font as plotters' `sans-serif`, once per process: `$LIGHTPROP_FONT` when set,
/// else the embedded DejaVu Sans. Every chart writer calls it; so does anything else that draws
/// text with plotters in this process (criterion's HTML report plots, through the bench
/// harness), because plotters built with `ab_glyph` knows no font it was not given.
pub fn register_chart_font() -> Result<(), SweepError> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        let (bytes, what): (&'static [u8], String) = match std::env::var_os("LIGHTPROP_FONT") {
            Some(p) => {
                let path = PathBuf::from(p);
                let bytes = std::fs::read(&path).map_err(|e| {
                    format!(
                        "LIGHTPROP_FONT={}: cannot read it: {e}; point it at a TrueType font or unset it to use the embedded DejaVu Sans",
                        path.display()
                    )
                })?;
                (
                    Box::leak(bytes.into_boxed_slice()),
                    format!("LIGHTPROP_FONT={}", path.display()),
                )
            }
            None => (EMBEDDED_FONT, "the embedded DejaVu Sans".into()),
        };
        plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).map_err(|_| {
            format!("{what} is not a TrueType font plotters can read; point LIGHTPROP_FONT at a .ttf or unset it")
        })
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

/// Tick values for a log axis over `[lo, hi]`: decades when at least three fall inside, else
/// 1-2-5 steps, else every 1..9 step, else (a range narrower than one step) four linear steps,
/// so every axis gets labels however narrow its range.
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && hi > lo) {
        return Vec::new();
    }
    let (k0, k1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let inside = |mantissas: &[f64]| -> Vec<f64> {
        (k0..=k1)
            .flat_map(|k| mantissas.iter().map(move |m| m * 10f64.powi(k)))
            .filter(|v| *v >= lo * (1.0 - 1e-9) && *v <= hi * (1.0 + 1e-9))
            .collect()
    };
    let decades = inside(&[1.0]);
    if decades.len() >= 3 {
        // At most about eight labels: every n-th decade.
        let step = decades.len().div_ceil(8);
        return decades.into_iter().step_by(step).collect();
    }
    for mantissas in [
        &[1.0, 2.0, 5.0][..],
        &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0],
    ] {
        let v = inside(mantissas);
        if v.len() >= 3 {
            return v;
        }
    }
    // Narrower than one 1..9 step: linear ticks at a round step.
    let raw = (hi - lo) / 4.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(raw);
    let first = (lo / step).ceil() * step;
    (0..)
        .map(|i| first + step * f64::from(i))
        .take_while(|v| *v <= hi * (1.0 + 1e-9))
        .collect()
}

/// A tick label: plain decimals without trailing zeros (`0.005`, `20`, `1.5`), powers of ten
/// outside [1e-4, 1e5).
fn tick_label(v: &f64) -> String {
    let v = *v;
    if v == 0.0 {
        return "0".into();
    }
    if !(1e-4..1e5).contains(&v.abs()) {
        let s = format!("{v:.1e}");
        return s.replace(".0e", "e");
    }
    let digits = (3 - v.abs().log10().floor() as i32).clamp(0, 8) as usize;
    let s = format!("{v:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        s
    }
}

/// Where a point's label goes, beside its marker: the pixel offset from the point and the
/// anchor. Labels go to the right of the marker, or to its left (right-aligned) when the point
/// sits in the right quarter of the log x range `x`, so they are not cut at the chart's edge.
fn label_place(point: (f64, f64), x: (f64, f64)) -> ((i32, i32), Pos) {
    let frac = ((point.0.ln() - x.0.ln()) / (x.1.ln() - x.0.ln())).clamp(0.0, 1.0);
    if frac > 0.75 {
        ((-12, 0), Pos::new(HPos::Right, VPos::Center))
    } else {
        ((12, 0), Pos::new(HPos::Left, VPos::Center))
    }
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
        .build_cartesian_2d(
            (x.0..x.1).log_scale().with_key_points(log_ticks(x.0, x.1)),
            (y.0..y.1).log_scale().with_key_points(log_ticks(y.0, y.1)),
        )
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("frame time, ms (median; reference: render wall time)")
        .y_desc("FLIP mean against the truth")
        .x_label_formatter(&tick_label)
        .y_label_formatter(&tick_label)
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
                let p = (r.frame_ms, r.flip);
                let (offset, pos) = label_place(p, x);
                EmptyElement::at(p)
                    + Text::new(
                        short_label(r),
                        offset,
                        ("sans-serif", 12).into_font().color(&grey).pos(pos),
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
                    let (offset, pos) = label_place(points[i], x);
                    EmptyElement::at(points[i])
                        + Text::new(
                            short_label(rows[i]),
                            offset,
                            TextStyle::from(("sans-serif", 12).into_font()).pos(pos),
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
            .build_cartesian_2d(
                (xs.0..xs.1)
                    .log_scale()
                    .with_key_points(log_ticks(xs.0, xs.1)),
                (y.0..y.1).log_scale().with_key_points(log_ticks(y.0, y.1)),
            )
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(c.path)
            .y_desc(metric)
            .x_label_formatter(&tick_label)
            .y_label_formatter(&tick_label)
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
            marked_line(&mut chart, name, &pts, color, (k, names.len()))?;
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

/// `pts` as a line with a marker at each point, in `color`, named `name` in the legend;
/// `(k, n)` is the line's place among the chart's `n` lines. Lines that coincide stay
/// visible: earlier lines are drawn wider (a thin line runs inside a wide one), each line has
/// its own hollow marker shape, and earlier markers are larger, so identical series show as
/// nested markers. The legend shows the same line and marker.
fn marked_line<'a, DB, X, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    name: &str,
    pts: &[(f64, f64)],
    color: RGBColor,
    (k, n): (usize, usize),
) -> Result<(), SweepError>
where
    DB: DrawingBackend + 'a,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    // 0 for the last line, 1 for the first: the first is drawn widest, underneath.
    let rank = if n > 1 {
        n.saturating_sub(k + 1) as f64 / (n - 1) as f64
    } else {
        0.0
    };
    let width = 1 + (4.0 * rank).round() as u32;
    let size = 3 + (4.0 * rank).round() as i32;
    let shape = k % 4;
    chart
        .draw_series(LineSeries::new(
            pts.iter().copied(),
            color.stroke_width(width),
        ))
        .map_err(err)?
        .label(name)
        .legend(move |(x, y)| {
            EmptyElement::at((x, y))
                + PathElement::new(vec![(0, 0), (18, 0)], color.stroke_width(width))
                + PathElement::new(marker(shape, (9, 0), size), color.stroke_width(2))
        });
    chart
        .draw_series(pts.iter().map(|&p| {
            EmptyElement::at(p)
                + PathElement::new(marker(shape, (0, 0), size), color.stroke_width(2))
        }))
        .map_err(err)?;
    Ok(())
}

/// The outline of marker `shape` (0 circle, 1 square, 2 triangle, 3 diamond) of radius
/// `size` around pixel offset `at`, closed.
fn marker(shape: usize, at: (i32, i32), size: i32) -> Vec<(i32, i32)> {
    let (x, y) = at;
    let s = size;
    match shape {
        0 => (0..=16)
            .map(|i| {
                let a = f64::from(i) * std::f64::consts::TAU / 16.0;
                (
                    x + (f64::from(s) * a.cos()).round() as i32,
                    y + (f64::from(s) * a.sin()).round() as i32,
                )
            })
            .collect(),
        1 => vec![
            (x - s, y - s),
            (x + s, y - s),
            (x + s, y + s),
            (x - s, y + s),
            (x - s, y - s),
        ],
        2 => vec![(x, y - s), (x + s, y + s), (x - s, y + s), (x, y - s)],
        _ => vec![(x, y - s), (x + s, y), (x, y + s), (x - s, y), (x, y - s)],
    }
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
                .y_label_formatter(&tick_label)
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(err)?;
            for (k, (name, pts)) in c.lines.iter().enumerate() {
                let color = COLORS[k % COLORS.len()];
                let pts: Vec<(f64, f64)> = pts.iter().copied().filter(|p| ok(p.1)).collect();
                marked_line(&mut chart, name, &pts, color, (k, c.lines.len()))?;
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
                .build_cartesian_2d(
                    x0..x1,
                    (y.0..y.1).log_scale().with_key_points(log_ticks(y.0, y.1))
                )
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
    register_chart_font()?;
    std::fs::create_dir_all(dir).map_err(|e| SweepError::io(dir, "creating", e))?;
    both(dir, stem, (960, 540), &|a| line_chart(a, chart), &|a| {
        line_chart(a, chart)
    })
}

/// Writes every chart of `results` into `dir`.
pub fn write_charts(results: &Results, dir: &Path) -> Result<ChartFiles, SweepError> {
    register_chart_font()?;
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
    fn every_log_range_gets_labelled_ticks() {
        // Narrower than a decade (the planner's 20..90 ms and FLIP 0.011..0.019), several
        // decades, and narrower than a 1..9 step.
        for (lo, hi, want) in [
            (
                20.0,
                90.0,
                vec![20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0],
            ),
            (0.011, 0.019, vec![0.011, 0.013, 0.015, 0.017, 0.019]),
            (30.0, 600.0, vec![50.0, 100.0, 200.0, 500.0]),
            (0.001, 10.0, vec![0.001, 0.01, 0.1, 1.0, 10.0]),
        ] {
            let got = log_ticks(lo, hi);
            assert!(got.len() >= 3, "{lo}..{hi}: {got:?}");
            assert!(
                got.iter().all(|t| *t >= lo * 0.999 && *t <= hi * 1.001),
                "{got:?}"
            );
            if lo == 0.011 {
                // A linear step of 0.002 inside the range.
                assert!((got[1] - got[0] - 0.002).abs() < 1e-9, "{got:?}");
            } else {
                assert_eq!(got.len(), want.len(), "{lo}..{hi}: {got:?}");
                for (g, w) in got.iter().zip(&want) {
                    assert!((g / w - 1.0).abs() < 1e-9, "{lo}..{hi}: {got:?}");
                }
            }
        }
        assert!(log_ticks(0.0, 1.0).is_empty());
        assert_eq!(tick_label(&20.0), "20");
        assert_eq!(tick_label(&0.005), "0.005");
        assert_eq!(tick_label(&1.5), "1.5");
        assert_eq!(tick_label(&0.0123), "0.0123");
        assert_eq!(tick_label(&1e6), "1e6");
        assert_eq!(tick_label(&2e-5), "2e-5");
    }

    #[test]
    fn point_labels_sit_beside_their_markers_and_turn_left_at_the_right_edge() {
        let x = (10.0, 1000.0);
        let ((dx, dy), _) = label_place((20.0, 1.0), x);
        assert!(dx > 7 && dy == 0, "right of a 7 px front marker");
        let ((dx, _), pos) = label_place((900.0, 1.0), x);
        assert!(dx < -7, "left of the marker near the right edge");
        assert!(matches!(pos.h_pos, HPos::Right), "right-aligned");
    }

    #[test]
    fn narrow_ranges_get_tick_labels_in_the_charts() {
        // Every point between 20 and 90 ms and FLIP 0.011..0.019: no decade on either axis,
        // which used to leave both without labels.
        let d = crate::testing::TempDir::new("charts-narrow");
        let rows = vec![
            row(1, "scenes/a.ron", "VoxelSpacing(1.0)", 0.011),
            row(2, "scenes/a.ron", "VoxelSpacing(2.0)", 0.015),
            row(3, "scenes/a.ron", "VoxelSpacing(4.0)", 0.019),
        ];
        let mut rows = rows;
        for (r, ms) in rows.iter_mut().zip([85.0, 40.0, 22.0]) {
            r.frame_ms = ms;
        }
        write_charts(&results(rows), d.path()).unwrap();
        let svg = std::fs::read_to_string(d.path().join("pareto-a.svg")).unwrap();
        // The axes (with their margins) run about 16..119 ms and 0.008..0.027: 1-2-5 and
        // 1..9 steps label them, where the decades alone gave one label each (100, 0.01).
        let texts: Vec<&str> = svg
            .split("</text>")
            .filter_map(|t| Some(t.rsplit_once('>')?.1.trim()))
            .collect();
        for label in ["20", "50", "100", "0.009", "0.01", "0.02"] {
            assert!(texts.contains(&label), "no tick label {label} in {texts:?}");
        }
    }

    #[test]
    fn coinciding_lines_stay_apart_in_width_and_marker() {
        // Two identical series: the first drawn wider with a larger marker of another shape,
        // and the legend names both.
        let d = crate::testing::TempDir::new("charts-coincide");
        let pts = vec![(1.0, 0.02), (2.0, 0.03), (3.0, 0.04)];
        let chart = LineChart {
            title: "same".into(),
            lines: vec![("first".into(), pts.clone()), ("second".into(), pts)],
            ..LineChart::default()
        };
        write_line_chart(d.path(), "same", &chart).unwrap();
        let svg = std::fs::read_to_string(d.path().join("same.svg")).unwrap();
        assert!(svg.contains("first") && svg.contains("second"));
        assert!(svg.contains("stroke-width=\"5\"") && svg.contains("stroke-width=\"1\""));
        assert_ne!(marker(0, (0, 0), 7), marker(1, (0, 0), 3));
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
