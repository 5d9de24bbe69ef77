//! Ablation sweeps of lightprop: scenes x pipelines x a grid of pipeline parameters, each
//! configuration timed (median of shuffled, interleaved repeats) and scored against the path
//! tracer's truth (RMSE, relMSE, SSIM, FLIP), with the path tracer's spp ladder as one more
//! method; results as CSV and JSON, resumable, sharded (`--shard i/N`, Slurm arrays,
//! Kubernetes Indexed Jobs) and merged; Pareto and convergence charts and a Markdown report.
//!
//! The GPU renderer comes in through [`Backend`] (the `lightprop` binary implements it), so
//! this crate depends on no pass crate.

mod charts;
mod error;
mod params;
mod pareto;
mod plan;
mod report;
mod results;
mod runner;
mod spec;
#[cfg(test)]
mod testing;

pub use charts::{ChartFiles, LineChart, register_chart_font, write_charts, write_line_chart};
pub use error::SweepError;
pub use params::{BUFFER_FIELDS, ParamPath};
pub use pareto::pareto_front;
pub use plan::{
    CheckFailure, Plan, PlannedRow, REFERENCE, RowKey, Shard, Work, format_parameters, grid_points,
};
pub use report::{REPORT_MARKER, write_report};
pub use results::{
    RESULTS_CSV, RESULTS_FORMAT, RESULTS_JSON, Results, Row, Settings, TruthInfo, diff, merge,
    missing_shards, result_dirs, write_atomic,
};
pub use runner::{
    Backend, Frame, Prepared, RunOptions, RunSummary, Shuffle, median, noisy_truths, run,
};
pub use spec::{FileEntry, PipelineEntry, ReferenceSpec, Sweep, Unsupported, compact};
