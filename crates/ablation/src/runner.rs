//! Running a sweep: the truth per scene, the reference ladder, and the slicer's
//! configurations in batches whose timed frames run interleaved in a shuffled order; results
//! written after every batch, so an interrupted sweep resumes where it stopped.

use crate::error::SweepError;
use crate::plan::{CheckFailure, Plan, PlannedRow, RowKey, Shard, Work};
use crate::results::{RESULTS_FORMAT, Results, Row, Settings, TruthInfo};
use crate::spec::Sweep;
use indicatif::{ProgressBar, ProgressStyle};
use lightprop_metrics::HdrImage;
use lightprop_reference::{ReferenceCache, RenderSettings};
use lightprop_scene::Scene;
use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::PathBuf;

/// One rendered frame as a sweep needs it.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Linear radiance.
    pub hdr: HdrImage,
    /// Wall time of the frame (the graph's execute).
    pub frame_ms: f64,
    /// GPU time per node, in execution order.
    pub nodes: Vec<(String, f64)>,
    /// GPU memory of the graph's resources.
    pub memory_bytes: u64,
    /// Slices that ran.
    pub slices: u32,
    /// Slab spacing in world units.
    pub slice_spacing: f64,
    /// Light-buffer size in texels.
    pub light_size: (u32, u32),
}

/// A configuration loaded and compiled, ready to render frames.
pub trait Prepared {
    /// The pipeline's own name.
    fn method(&self) -> String;
    /// Renders one frame.
    fn frame(&mut self) -> Result<Frame, String>;
}

/// What renders: the lightprop binary's GPU renderer, or a stand-in in tests.
pub trait Backend {
    /// The adapter, as rows name it.
    fn adapter(&self) -> String;
    /// Compiles pipeline `text` (file `name`) for `scene` without rendering.
    fn check(&self, scene: &Scene, name: &str, text: &str) -> Result<(), CheckFailure>;
    /// Loads `scene` and prepares pipeline `text` at `size`.
    fn prepare<'a>(
        &'a self,
        scene: &Scene,
        name: &str,
        text: &str,
        size: (u32, u32),
    ) -> Result<Box<dyn Prepared + 'a>, String>;
}

/// How to run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Results folder (a shard writes into `shard-<i>-of-<N>` under it).
    pub out: PathBuf,
    /// Run one shard only.
    pub shard: Option<Shard>,
    /// Override the sweep's repeats.
    pub repeats: Option<u32>,
    /// Start over: discard earlier results in the folder.
    pub force: bool,
    /// Configurations prepared at once; their timed frames interleave.
    pub batch: usize,
    /// Show a progress bar.
    pub progress: bool,
}

/// What a run did.
#[derive(Clone, Debug)]
pub struct RunSummary {
    /// Where the results are.
    pub dir: PathBuf,
    /// Rows of this shard.
    pub rows_in_shard: usize,
    /// Rows found done and skipped.
    pub resumed: usize,
    /// Rows run now.
    pub ran: usize,
    /// Notes: pairs left out, rows kept from elsewhere, noisy truths.
    pub notes: Vec<String>,
    /// The adapter.
    pub adapter: String,
}

/// A small deterministic generator (SplitMix64) for the shuffled order.
#[derive(Clone, Debug)]
pub struct Shuffle(u64);

impl Shuffle {
    /// Seeded.
    pub fn new(seed: u64) -> Shuffle {
        Shuffle(seed ^ 0x5851_f42d_4c95_7f2d)
    }

    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Fisher-Yates.
    pub fn shuffle<T>(&mut self, items: &mut [T]) {
        for i in (1..items.len()).rev() {
            let j = (self.next() % (i as u64 + 1)) as usize;
            items.swap(i, j);
        }
    }
}

/// The median (mean of the middle two for an even count); 0 for none.
pub fn median(values: &[f64]) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn settings_of(sweep: &Sweep) -> Settings {
    Settings {
        size: sweep.size,
        tonemap: format!("{:?}", sweep.tonemap),
        exposure: sweep.exposure,
        mode: sweep.reference.mode.to_string(),
        truth_spp: sweep.reference.truth_spp,
        truth_seed: sweep.reference.seed,
        max_depth: sweep.reference.max_depth,
    }
}

struct Truth {
    image: HdrImage,
    info: TruthInfo,
}

/// Runs (or resumes) a sweep, or one shard of it.
pub fn run(
    sweep: &Sweep,
    backend: &dyn Backend,
    opts: &RunOptions,
) -> Result<RunSummary, SweepError> {
    let plan = Plan::new(sweep, &|scene, name, text| backend.check(scene, name, text))?;
    let dir = match opts.shard {
        Some(s) => opts.out.join(s.dir_name()),
        None => opts.out.clone(),
    };
    let settings = settings_of(sweep);
    let mut notes: Vec<String> = plan
        .skipped
        .iter()
        .map(|s| format!("left out: {s}"))
        .collect();
    let existing = match Results::read(&dir)? {
        Some(_) if opts.force => None,
        Some(r) if r.settings != settings => {
            return Err(SweepError::new(format!(
                "{}: its results were made with other settings ({:?}; this sweep: {:?}); write to another folder with -o, or pass --force to discard them",
                dir.display(),
                r.settings,
                settings
            )));
        }
        Some(r) => Some(r),
        None => {
            let busy = std::fs::read_dir(&dir).is_ok_and(|mut d| d.next().is_some());
            if busy && !opts.force {
                return Err(SweepError::new(format!(
                    "{} exists and holds files that are not sweep results; give another folder with -o, or pass --force to write into it",
                    dir.display()
                )));
            }
            None
        }
    };
    let mut results = existing.unwrap_or_else(|| Results {
        format: RESULTS_FORMAT,
        sweep: sweep.file.display().to_string(),
        settings: settings.clone(),
        truths: Vec::new(),
        skipped: Vec::new(),
        rows: Vec::new(),
    });
    results.skipped = plan.skipped.clone();
    let index_of: HashMap<RowKey, usize> =
        plan.rows.iter().map(|r| (r.key.clone(), r.index)).collect();
    let mut foreign = 0;
    for r in &mut results.rows {
        match index_of.get(&r.key()) {
            Some(&i) => r.index = i,
            None => foreign += 1,
        }
    }
    if foreign > 0 {
        notes.push(format!(
            "{foreign} row(s) in {} are not rows of this sweep; kept as they are",
            dir.display()
        ));
    }
    let done: HashSet<RowKey> = results.rows.iter().map(Row::key).collect();
    let shard_rows: Vec<&PlannedRow> = plan
        .rows
        .iter()
        .filter(|r| opts.shard.is_none_or(|s| s.contains(r.index)))
        .collect();
    let pending: Vec<&PlannedRow> = shard_rows
        .iter()
        .copied()
        .filter(|r| !done.contains(&r.key))
        .collect();
    let resumed = shard_rows.len() - pending.len();
    let repeats = opts.repeats.unwrap_or(sweep.repeats).max(1);
    let adapter = backend.adapter();

    let scenes_needed: Vec<usize> = {
        let mut v: Vec<usize> = pending.iter().map(|r| r.scene).collect();
        v.sort();
        v.dedup();
        v
    };
    let (refs, slicer): (Vec<&PlannedRow>, Vec<&PlannedRow>) = pending
        .iter()
        .partition(|r| matches!(r.work, Work::Reference { .. }));
    let steps = 2 * scenes_needed.len() + refs.len() + slicer.len() * (1 + repeats as usize);
    let bar = if opts.progress {
        ProgressBar::new(steps as u64)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{bar:30}] {pos}/{len} {wide_msg} [{elapsed_precise}, eta {eta_precise}]",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    std::fs::create_dir_all(&dir).map_err(|e| SweepError::io(&dir, "creating", e))?;
    results.write(&dir)?;

    let cache = ReferenceCache::new(sweep.cache_dir());
    let mut truths: BTreeMap<usize, Truth> = BTreeMap::new();
    for &si in &scenes_needed {
        let name = &sweep.scenes[si].given;
        let truth = render_truth(sweep, &plan.scenes[si], name, &cache, &bar)?;
        results.truths.retain(|t| &t.scene != name);
        results.truths.push(truth.info.clone());
        truths.insert(si, truth);
    }

    let mut ran = 0;
    for r in &refs {
        let Work::Reference { spp } = r.work else {
            continue;
        };
        bar.set_message(format!("{} path tracer {spp} spp (CPU)", r.key.scene));
        let truth = &truths[&r.scene];
        let rs = reference_settings(sweep, spp, sweep.reference.seed + 2);
        let out = cache
            .get_or_render(&plan.scenes[r.scene], &rs, None)
            .map_err(|e| SweepError::new(format!("{}: reference {spp} spp: {e}", r.key.scene)))?;
        let m = compare(sweep, &out.image, &truth.image, &r.key)?;
        let ms = out.entry.elapsed_s * 1000.0;
        results.rows.push(Row {
            index: r.index,
            scene: r.key.scene.clone(),
            pipeline: r.key.pipeline.clone(),
            parameters: r.key.parameters.clone(),
            method: format!("path tracer ({})", sweep.reference.mode),
            adapter: "CPU path tracer".into(),
            width: sweep.size.0,
            height: sweep.size.1,
            repeats: 1,
            frame_ms: ms,
            frame_ms_min: ms,
            frame_ms_max: ms,
            gpu_ms: None,
            node_gpu_ms: Vec::new(),
            memory_bytes: 0,
            slices: None,
            slice_spacing: None,
            light_size: None,
            rmse: m.rmse,
            rel_mse: m.rel_mse,
            ssim: m.ssim,
            flip: m.flip_mean,
            truth_noise_rmse: truth.info.noise_rmse,
        });
        ran += 1;
        bar.inc(1);
        results.sort();
        results.write(&dir)?;
    }

    let mut order = slicer.clone();
    Shuffle::new(sweep.seed).shuffle(&mut order);
    let mut shuffle = Shuffle::new(sweep.seed.wrapping_add(1));
    for batch in order.chunks(opts.batch.max(1)) {
        let mut live = Vec::new();
        for r in batch {
            let Work::Slicer { pipeline, text } = &r.work else {
                continue;
            };
            bar.set_message(format!("preparing {}", r.key));
            let name = &sweep.pipelines[*pipeline].file.given;
            let mut p = backend
                .prepare(&plan.scenes[r.scene], name, text, sweep.size)
                .map_err(|e| SweepError::new(format!("{}: {e}", r.key)))?;
            // The first frame builds what the adapter compiles lazily; its image is the one
            // scored (the slicer is deterministic), its time is not counted.
            let first = p
                .frame()
                .map_err(|e| SweepError::new(format!("{}: {e}", r.key)))?;
            let m = compare(sweep, &first.hdr, &truths[&r.scene].image, &r.key)?;
            bar.inc(1);
            live.push((r, p, first, m, Vec::<Frame>::new()));
        }
        let mut tasks: Vec<usize> = (0..live.len())
            .flat_map(|i| std::iter::repeat_n(i, repeats as usize))
            .collect();
        shuffle.shuffle(&mut tasks);
        for i in tasks {
            let (r, p, _, _, frames) = &mut live[i];
            bar.set_message(format!("{}", r.key));
            let mut f = p
                .frame()
                .map_err(|e| SweepError::new(format!("{}: {e}", r.key)))?;
            f.hdr = HdrImage::new(0, 0);
            frames.push(f);
            bar.inc(1);
        }
        for (r, p, first, m, frames) in live {
            let times: Vec<f64> = frames.iter().map(|f| f.frame_ms).collect();
            let sums: Vec<f64> = frames
                .iter()
                .map(|f| f.nodes.iter().map(|(_, ms)| ms).sum())
                .collect();
            let node_gpu_ms = first
                .nodes
                .iter()
                .enumerate()
                .map(|(k, (n, _))| {
                    let per: Vec<f64> = frames
                        .iter()
                        .filter_map(|f| f.nodes.get(k).map(|(_, ms)| *ms))
                        .collect();
                    (n.clone(), median(&per))
                })
                .collect();
            results.rows.push(Row {
                index: r.index,
                scene: r.key.scene.clone(),
                pipeline: r.key.pipeline.clone(),
                parameters: r.key.parameters.clone(),
                method: p.method(),
                adapter: adapter.clone(),
                width: sweep.size.0,
                height: sweep.size.1,
                repeats,
                frame_ms: median(&times),
                frame_ms_min: times.iter().copied().fold(f64::INFINITY, f64::min),
                frame_ms_max: times.iter().copied().fold(0.0, f64::max),
                gpu_ms: Some(median(&sums)),
                node_gpu_ms,
                memory_bytes: first.memory_bytes,
                slices: Some(first.slices),
                slice_spacing: Some(first.slice_spacing),
                light_size: Some(first.light_size),
                rmse: m.rmse,
                rel_mse: m.rel_mse,
                ssim: m.ssim,
                flip: m.flip_mean,
                truth_noise_rmse: truths[&r.scene].info.noise_rmse,
            });
            ran += 1;
        }
        results.sort();
        results.write(&dir)?;
    }
    bar.finish_and_clear();

    let noisy = noisy_truths(&results, sweep.reference.max_noise_ratio);
    notes.extend(noisy.iter().cloned());
    if sweep.reference.require_converged && !noisy.is_empty() {
        return Err(SweepError::new(format!(
            "{} (results are written to {}); raise reference.truth_spp, or set require_converged: false",
            noisy.join("; "),
            dir.display()
        )));
    }
    Ok(RunSummary {
        dir,
        rows_in_shard: shard_rows.len(),
        resumed,
        ran,
        notes,
        adapter,
    })
}

/// Per scene: a warning when the truth's noise RMSE is not below `ratio` times the smallest
/// RMSE measured against it.
pub fn noisy_truths(results: &Results, ratio: f64) -> Vec<String> {
    let mut out = Vec::new();
    for t in &results.truths {
        let least = results.least_rmse(&t.scene);
        if least.is_finite() && t.noise_rmse > ratio * least {
            out.push(format!(
                "warning: the truth of `{}` ({} spp x 2) has noise RMSE {:.5}, not below {ratio} x the smallest RMSE measured against it ({least:.5}): its errors are partly the truth's own noise",
                t.scene, t.spp, t.noise_rmse
            ));
        }
    }
    out
}

fn reference_settings(sweep: &Sweep, spp: u32, seed: u64) -> RenderSettings {
    RenderSettings {
        width: sweep.size.0,
        height: sweep.size.1,
        mode: sweep.reference.mode,
        spp,
        seed,
        max_depth: sweep.reference.max_depth,
        ..RenderSettings::default()
    }
}

fn compare(
    sweep: &Sweep,
    test: &HdrImage,
    truth: &HdrImage,
    key: &RowKey,
) -> Result<lightprop_metrics::MetricReport, SweepError> {
    lightprop_metrics::compare(test, truth, sweep.tonemap, sweep.exposure)
        .map_err(|e| SweepError::new(format!("{key}: comparing with the truth: {e}")))
}

/// The truth of one scene: two renders at `truth_spp` with seeds s and s + 1; their mean is
/// the truth and half their RMSE its noise.
fn render_truth(
    sweep: &Sweep,
    scene: &Scene,
    name: &str,
    cache: &ReferenceCache,
    bar: &ProgressBar,
) -> Result<Truth, SweepError> {
    let r = &sweep.reference;
    let mut images = Vec::new();
    let mut keys = Vec::new();
    let mut seconds = 0.0;
    let mut rel = 0.0;
    for seed in [r.seed, r.seed + 1] {
        bar.set_message(format!(
            "{name}: truth {} spp, seed {seed} (CPU; cached in {})",
            r.truth_spp,
            cache.dir().display()
        ));
        let settings = reference_settings(sweep, r.truth_spp, seed);
        let out = cache
            .get_or_render(scene, &settings, None)
            .map_err(|e| SweepError::new(format!("{name}: truth: {e}")))?;
        seconds += out.entry.elapsed_s;
        rel = f64::from(out.entry.mean_rel_std_error);
        keys.push(out.entry.key.clone());
        images.push(out.image);
        bar.inc(1);
    }
    let (a, b) = (&images[0], &images[1]);
    let noise = lightprop_metrics::rmse(a, b)
        .map_err(|e| SweepError::new(format!("{name}: truth: {e}")))?
        / 2.0;
    let mut mean = a.clone();
    for (m, q) in mean.data.iter_mut().zip(&b.data) {
        for c in 0..3 {
            m[c] = 0.5 * (m[c] + q[c]);
        }
    }
    Ok(Truth {
        image: mean,
        info: TruthInfo {
            scene: name.to_owned(),
            spp: r.truth_spp,
            noise_rmse: noise,
            mean_rel_std_error: rel,
            keys: (keys[0].clone(), keys[1].clone()),
            seconds,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn medians() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert_eq!(median(&[]), 0.0);
    }

    #[test]
    fn shuffles_deterministically_and_keeps_every_item() {
        let mut a: Vec<u32> = (0..20).collect();
        let mut b = a.clone();
        Shuffle::new(7).shuffle(&mut a);
        Shuffle::new(7).shuffle(&mut b);
        assert_eq!(a, b);
        assert_ne!(a, (0..20).collect::<Vec<_>>());
        a.sort();
        assert_eq!(a, (0..20).collect::<Vec<_>>());
    }
}

#[cfg(test)]
mod run_tests {
    use super::*;
    use crate::results::merge;
    use crate::testing::TempDir;
    use std::cell::Cell;

    /// Renders a flat image whose level comes from the pipeline text (so parameters change
    /// the errors); "Torus" scenes cannot render with a pipeline named `flat`.
    struct Mock {
        frames: Cell<usize>,
    }

    struct MockRun<'a> {
        level: f32,
        mock: &'a Mock,
        size: (u32, u32),
    }

    impl Prepared for MockRun<'_> {
        fn method(&self) -> String {
            "mock".into()
        }
        fn frame(&mut self) -> Result<Frame, String> {
            self.mock.frames.set(self.mock.frames.get() + 1);
            Ok(Frame {
                hdr: HdrImage::filled(self.size.0, self.size.1, [self.level; 3]),
                frame_ms: 1.0 + self.level as f64,
                nodes: vec![("eye".into(), 0.5), ("light".into(), 0.25)],
                memory_bytes: 4096,
                slices: 12,
                slice_spacing: 0.1,
                light_size: self.size,
            })
        }
    }

    impl Backend for Mock {
        fn adapter(&self) -> String {
            "mock adapter".into()
        }
        fn check(&self, scene: &Scene, name: &str, _: &str) -> Result<(), CheckFailure> {
            if name.contains("flat") && scene.volumes.len() > 1 {
                return Err(CheckFailure::Unsupported("too many volumes".into()));
            }
            Ok(())
        }
        fn prepare<'a>(
            &'a self,
            _: &Scene,
            _: &str,
            text: &str,
            size: (u32, u32),
        ) -> Result<Box<dyn Prepared + 'a>, String> {
            let level = if text.contains("VoxelSpacing(2.0)") {
                0.3
            } else {
                0.2
            } + if text.contains("scale: 0.5") {
                0.05
            } else {
                0.0
            };
            Ok(Box::new(MockRun {
                level,
                mock: self,
                size,
            }))
        }
    }

    const ONE: &str = "Scene(\n  camera: Perspective(eye: (0.0, 0.0, 3.0), target: (0.0, 0.0, 0.0), up: (0.0, 1.0, 0.0), fov_y_deg: 40.0),\n  lights: [Directional(direction: (0.0, -1.0, -0.2), irradiance: (3.0, 3.0, 3.0))],\n  volumes: [Volume(bounds: (min: (-1.0, -1.0, -1.0), max: (1.0, 1.0, 1.0)), data: Procedural((kind: Homogeneous, resolution: (4, 4, 4))), transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], density_scale: 1.0))],\n  background: (0.1, 0.1, 0.1),\n)\n";

    fn setup() -> (TempDir, Sweep) {
        let d = TempDir::new("run");
        d.write("scenes/one.ron", ONE);
        let two = ONE.replace(
            "volumes: [Volume(",
            "volumes: [Volume(bounds: (min: (-0.5, -0.5, -0.5), max: (0.5, 0.5, 0.5)), data: Procedural((kind: Homogeneous, resolution: (4, 4, 4))), transfer: (extinction: [(0.0, 0.0), (1.0, 1.0)], density_scale: 1.0)), Volume(",
        );
        d.write("scenes/two.ron", &two);
        d.write("p/hard.ron", crate::spec::tests::PIPE);
        d.write("p/flat.ron", crate::spec::tests::PIPE);
        d.write(
            "s.ron",
            "Sweep(\n  scenes: [\"scenes/one.ron\", \"scenes/two.ron\"],\n  pipelines: [\"p/hard.ron\", \"p/flat.ron\"],\n  unsupported: Skip,\n  grid: {\"nodes.plan.spacing\": [VoxelSpacing(1.0), VoxelSpacing(2.0)], \"buffers.light.scale\": [1.0, 0.5]},\n  size: (6, 4),\n  repeats: 3,\n  reference: (truth_spp: 8, ladder: [1, 2], cache: \"cache\"),\n)\n",
        );
        let s = Sweep::load(&d.path().join("s.ron")).unwrap();
        (d, s)
    }

    fn opts(d: &TempDir, out: &str) -> RunOptions {
        RunOptions {
            out: d.path().join(out),
            shard: None,
            repeats: None,
            force: false,
            batch: 3,
            progress: false,
        }
    }

    #[test]
    fn runs_resumes_and_shards_agree_with_one_process() {
        let (d, sweep) = setup();
        let mock = Mock {
            frames: Cell::new(0),
        };
        let all = run(&sweep, &mock, &opts(&d, "all")).unwrap();
        // 2 scenes x 2 rungs + (one: 2 pipelines, two: 1) x 4 points.
        assert_eq!((all.ran, all.rows_in_shard), (16, 16));
        assert!(
            all.notes.iter().any(|n| n.contains("left out")),
            "{:?}",
            all.notes
        );
        assert_eq!(
            mock.frames.get(),
            12 * 4,
            "one untimed + three timed frames each"
        );
        let full = Results::read(&all.dir).unwrap().unwrap();
        let idx: Vec<usize> = full.rows.iter().map(|r| r.index).collect();
        assert_eq!(idx, (0..16).collect::<Vec<_>>());
        let r = &full.rows[2];
        assert_eq!(r.repeats, 3);
        assert!((r.frame_ms - 1.2).abs() < 1e-6, "{}", r.frame_ms);
        assert_eq!(
            r.node_gpu_ms,
            [("eye".to_string(), 0.5), ("light".to_string(), 0.25)]
        );
        assert!(full.rows[0].is_reference() && full.rows[0].rmse > full.rows[1].rmse);
        assert!(r.flip > 0.0 && r.ssim < 1.0);

        // Resume: nothing left to do, no frame rendered.
        let again = run(&sweep, &mock, &opts(&d, "all")).unwrap();
        assert_eq!((again.ran, again.resumed), (0, 16));
        assert_eq!(mock.frames.get(), 48);
        // A lost row is run again, alone.
        let mut partial = full.clone();
        partial.rows.remove(5);
        partial.write(&all.dir).unwrap();
        let again = run(&sweep, &mock, &opts(&d, "all")).unwrap();
        assert_eq!((again.ran, again.resumed), (1, 15));
        assert_eq!(Results::read(&all.dir).unwrap().unwrap().rows, full.rows);

        // Three shards, merged, equal the one-process run row for row (timings aside).
        let mut parts = Vec::new();
        for i in 0..3 {
            let mut o = opts(&d, "sharded");
            o.shard = Some(Shard { index: i, count: 3 });
            let s = run(&sweep, &mock, &o).unwrap();
            assert!(s.dir.ends_with(format!("shard-{i}-of-3")));
            parts.push((s.dir.clone(), Results::read(&s.dir).unwrap().unwrap()));
        }
        let sizes: Vec<usize> = parts.iter().map(|(_, r)| r.rows.len()).collect();
        assert_eq!(sizes, [6, 5, 5]);
        let merged = merge(&parts).unwrap();
        let strip = |r: &Results| -> Vec<Row> { r.rows.iter().map(Row::without_timings).collect() };
        assert_eq!(strip(&merged), strip(&full));
        assert_eq!(merged.truths, full.truths);
    }

    #[test]
    fn refuses_foreign_folders_and_other_settings() {
        let (d, sweep) = setup();
        let mock = Mock {
            frames: Cell::new(0),
        };
        d.write("mine/notes.txt", "keep me");
        let e = run(&sweep, &mock, &opts(&d, "mine"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("--force"), "{e}");
        let mut small = opts(&d, "out");
        small.repeats = Some(1);
        run(&sweep, &mock, &small).unwrap();
        let mut other = sweep.clone();
        other.size = (8, 8);
        let e = run(&other, &mock, &opts(&d, "out"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("other settings"), "{e}");
        let mut forced = opts(&d, "out");
        forced.force = true;
        assert_eq!(run(&other, &mock, &forced).unwrap().ran, 16);
    }
}
