//! Progressive rendering: spp or time budget, per-pixel running statistics, rayon over
//! bands of rows.
use crate::error::ReferenceError;
use crate::integrator::{Depth, Mode, TraceScene};
use crate::sampler::Rng;
use indicatif::ProgressBar;
use lightprop_metrics::HdrImage;
use lightprop_scene::{Medium, Scene};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};

/// How to render a reference image.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RenderSettings {
    pub width: u32,
    pub height: u32,
    pub mode: Mode,
    /// Samples (paths) per pixel to take at most.
    pub spp: u32,
    /// Stop after this much wall time, at the end of the pass running then.
    pub time_budget: Option<Duration>,
    /// Stop once the mean relative standard error ([`RenderOutput::mean_rel_std_error`])
    /// is below this (checked from 16 spp on).
    pub target_rel_error: Option<f32>,
    /// Seed of every path's random numbers.
    pub seed: u64,
    /// Most scattering events per path in multiple mode.
    pub max_depth: u32,
    /// Multiple mode only: the most surface bounces per path, `None` for no limit (full
    /// transport). A surface vertex counts as a bounce unless it is the camera ray's first
    /// vertex and the path ends there; so `Some(0)` is full medium multiple scattering with
    /// surfaces lit by direct light only and no light reflected off a surface going on
    /// (`reference --surface-bounces 0`). With the same seed, `Some(n)` never exceeds
    /// `Some(n + 1)` or `None` in any pixel: the paths are the same until one is cut.
    #[serde(default)]
    pub surface_bounces: Option<u32>,
}

impl Default for RenderSettings {
    /// 256x256, multiple scattering, 256 spp, no time budget or error target, seed 0,
    /// max depth 256, no limit on surface bounces.
    fn default() -> Self {
        RenderSettings {
            width: 256,
            height: 256,
            mode: Mode::Multiple,
            spp: 256,
            time_budget: None,
            target_rel_error: None,
            seed: 0,
            max_depth: 256,
            surface_bounces: None,
        }
    }
}

impl RenderSettings {
    /// Reject settings that cannot render.
    pub fn validate(&self) -> Result<(), ReferenceError> {
        let bad = |field, message: &str| {
            Err(ReferenceError::InvalidSettings {
                field,
                message: message.to_string(),
            })
        };
        if self.width == 0 || self.height == 0 || self.width > 16384 || self.height > 16384 {
            return bad("width/height", "must lie in 1..=16384");
        }
        if self.spp == 0 {
            return bad("spp", "must be at least 1");
        }
        if self.max_depth == 0 {
            return bad("max_depth", "must be at least 1");
        }
        if self.surface_bounces.is_some() && self.mode != Mode::Multiple {
            return bad(
                "surface_bounces",
                "applies to multiple mode only (`--mode multiple --surface-bounces N`); \
                 single scattering has no bounces",
            );
        }
        if let Some(e) = self.target_rel_error
            && !(e > 0.0 && e.is_finite())
        {
            return bad(
                "target_rel_error",
                "must be a positive fraction, e.g. 0.01 for 1%",
            );
        }
        Ok(())
    }
}

/// Why a render stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum StopReason {
    /// All requested samples were taken.
    Samples,
    /// The time budget ran out.
    TimeBudget,
    /// The mean relative standard error reached the target.
    TargetError,
}

/// A finished render.
#[derive(Clone, Debug)]
pub struct RenderOutput {
    /// Per-pixel mean radiance.
    pub image: HdrImage,
    /// Per-pixel, per-channel standard error of that mean.
    pub std_error: HdrImage,
    /// Samples per pixel taken.
    pub spp_done: u32,
    /// Mean over pixels with mean luminance > 1e-4 of stderr(luminance) / mean(luminance).
    pub mean_rel_std_error: f32,
    pub elapsed: Duration,
    /// Camera paths per second of wall time.
    pub paths_per_sec: f64,
    pub stopped_by: StopReason,
    /// Samples that came out NaN or infinite and were counted as black (should be 0).
    pub nonfinite_samples: u64,
}

/// Running mean and variance of one pixel (Welford), per channel and of luminance.
#[derive(Clone, Copy, Debug, Default)]
struct PixelStats {
    n: u32,
    mean: [f64; 3],
    m2: [f64; 3],
    mean_lum: f64,
    m2_lum: f64,
}

/// Rec.709 luminance of linear RGB.
fn luminance(c: [f64; 3]) -> f64 {
    0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
}

impl PixelStats {
    fn add(&mut self, v: [f64; 3]) {
        self.n += 1;
        let n = self.n as f64;
        for ((x, mean), m2) in v.iter().zip(&mut self.mean).zip(&mut self.m2) {
            let delta = x - *mean;
            *mean += delta / n;
            *m2 += delta * (x - *mean);
        }
        let y = luminance(v);
        let delta = y - self.mean_lum;
        self.mean_lum += delta / n;
        self.m2_lum += delta * (y - self.mean_lum);
    }

    fn std_error(m2: f64, n: u32) -> f64 {
        if n < 2 {
            f64::INFINITY
        } else {
            (m2 / (n as f64 - 1.0) / n as f64).sqrt()
        }
    }
}

/// Rows per parallel work item.
const BAND_ROWS: usize = 4;
/// Most samples per pixel in one pass between budget checks.
const MAX_PASS_SPP: u32 = 32;
/// Passes must reach this many spp before the error target is trusted.
const MIN_SPP_FOR_TARGET: u32 = 16;

fn mean_rel_std_error(stats: &[PixelStats]) -> f32 {
    let (mut sum, mut count) = (0.0f64, 0usize);
    for s in stats {
        if s.mean_lum > 1e-4 {
            sum += PixelStats::std_error(s.m2_lum, s.n) / s.mean_lum;
            count += 1;
        }
    }
    if count == 0 {
        0.0
    } else {
        (sum / count as f64) as f32
    }
}

/// Render `scene` (whose volumes are `medium`) with the reference path tracer.
pub fn render(
    scene: &Scene,
    medium: &Medium,
    settings: &RenderSettings,
    progress: Option<&ProgressBar>,
) -> Result<RenderOutput, ReferenceError> {
    settings.validate()?;
    let trace = TraceScene::new(scene, medium)?;
    Ok(render_prepared(scene, &trace, settings, progress))
}

/// Render with an already prepared [`TraceScene`] (settings must be valid).
pub fn render_prepared(
    scene: &Scene,
    trace: &TraceScene,
    settings: &RenderSettings,
    progress: Option<&ProgressBar>,
) -> RenderOutput {
    let start = Instant::now();
    let (w, h) = (settings.width, settings.height);
    let mut stats = vec![PixelStats::default(); w as usize * h as usize];
    if let Some(pb) = progress {
        pb.set_length(settings.spp as u64 * w as u64 * h as u64);
    }
    let camera = &scene.camera;
    let mut done = 0u32;
    let mut pass_spp = 1u32;
    let mut nonfinite = 0u64;
    let stopped_by = loop {
        let n = pass_spp.min(settings.spp - done);
        let pass_start = Instant::now();
        let first = done;
        nonfinite += stats
            .par_chunks_mut(w as usize * BAND_ROWS)
            .enumerate()
            .map(|(band, chunk)| {
                let mut bad = 0u64;
                for (i, px) in chunk.iter_mut().enumerate() {
                    let index = band * BAND_ROWS * w as usize + i;
                    let (x, y) = ((index % w as usize) as f32, (index / w as usize) as f32);
                    for s in first..first + n {
                        let mut rng = Rng::for_sample(settings.seed, index as u64, s as u64);
                        let (jx, jy) = (rng.next_f32(), rng.next_f32());
                        let ray = camera.ray_pixel(x + jx, y + jy, w, h);
                        let l = trace.radiance(
                            ray.origin,
                            ray.dir,
                            settings.mode,
                            Depth {
                                max: settings.max_depth,
                                surface_bounces: settings.surface_bounces,
                            },
                            &mut rng,
                        );
                        let v = if l.is_finite() {
                            [l.x as f64, l.y as f64, l.z as f64]
                        } else {
                            bad += 1;
                            [0.0; 3]
                        };
                        px.add(v);
                    }
                }
                if let Some(pb) = progress {
                    pb.inc(chunk.len() as u64 * n as u64);
                }
                bad
            })
            .sum::<u64>();
        done += n;
        let err = mean_rel_std_error(&stats);
        if let Some(pb) = progress {
            pb.set_message(format!("{done} spp, rel. std. error {:.2}%", err * 100.0));
        }
        if done >= settings.spp {
            break StopReason::Samples;
        }
        if let Some(target) = settings.target_rel_error
            && done >= MIN_SPP_FOR_TARGET
            && err <= target
        {
            break StopReason::TargetError;
        }
        let per_spp = pass_start.elapsed().as_secs_f64() / n as f64;
        if let Some(budget) = settings.time_budget {
            let left = budget.as_secs_f64() - start.elapsed().as_secs_f64();
            if left <= 0.0 {
                break StopReason::TimeBudget;
            }
            // Next pass: double, but no longer than the time left (at least 1 spp).
            pass_spp = (pass_spp * 2)
                .min(MAX_PASS_SPP)
                .min((left / per_spp.max(1e-9)).max(1.0) as u32);
        } else {
            pass_spp = (pass_spp * 2).min(MAX_PASS_SPP);
        }
    };
    let elapsed = start.elapsed();
    let image = HdrImage {
        width: w,
        height: h,
        data: stats.iter().map(|s| s.mean.map(|v| v as f32)).collect(),
    };
    let std_error = HdrImage {
        width: w,
        height: h,
        data: stats
            .iter()
            .map(|s| s.m2.map(|m2| PixelStats::std_error(m2, s.n) as f32))
            .collect(),
    };
    let paths = done as f64 * w as f64 * h as f64;
    RenderOutput {
        image,
        std_error,
        spp_done: done,
        mean_rel_std_error: mean_rel_std_error(&stats),
        elapsed,
        paths_per_sec: paths / elapsed.as_secs_f64().max(1e-9),
        stopped_by,
        nonfinite_samples: nonfinite,
    }
}
