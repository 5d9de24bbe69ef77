//! Developer tasks for lightprop, run as `cargo xtask <task>`:
//! - `check`: cargo fmt --check, clippy with warnings denied, and the README's test command;
//! - `bless "REASON"`: re-render the committed golden images (tests/data/golden) on this
//!   machine's adapter and record each in manifest.ron (adapter, commit, reason, FLIP against
//!   the old image and the reference); look at the diff before committing;
//! - `benchmarks`: run every pass's criterion bench (each pass crate's `benches/`) and write
//!   the medians, with the adapter and machine, to docs/benchmarks.md;
//! - `fuzz TARGET MINUTES`: run one cargo-fuzz target of `fuzz/` (scene_ron, pipeline_ron,
//!   nrrd, metaimage, raw, obj) for that long on the nightly toolchain (needs
//!   `cargo install cargo-fuzz`); crashes land in fuzz/artifacts/TARGET;
//! - `stability [-o DIR] [--force] [--quick] [--adapter A]`: the stability suite
//!   (`lightprop stability`, docs/stability.md), built in release; DIR defaults to
//!   target/stability.
//! - `accuracy [--full] [-o DIR] [--force] [--seed S] [--count N] [--size WxH] [--spp N]
//!   [--frames N] [--noise] [--adapter A]`: the generalization suite (`lightprop accuracy`,
//!   docs/accuracy.md), built in release. Without --full: the small draw of the test suite
//!   (8 scenes at 64x64) into target/accuracy. With --full: the committed report, 48 scenes at
//!   128x128, 64 spp, with the truths' noise, regenerated into docs/accuracy/ (replacing it).
//! - `mutants [--list] [--only NAME]`: deliberate errors in the shaders, the CPU models and
//!   the reference, one at a time, each against the tests that should catch it; prints which
//!   survive and writes target/mutants/report.md (xtask/src/mutants.rs).
mod mutants;

use anyhow::{Context, Result, bail};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn cargo(args: &[&str], envs: &[(&str, &str)]) -> Result<()> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .context("workspace root")?;
    let status = Command::new(&cargo)
        .args(args)
        .envs(envs.iter().copied())
        .current_dir(root)
        .status()?;
    if !status.success() {
        bail!("`cargo {}` failed ({status})", args.join(" "));
    }
    Ok(())
}

fn root() -> Result<PathBuf> {
    Ok(Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .context("workspace root")?
        .to_path_buf())
}

/// Every criterion bench of a pass crate: (package, bench name), from `crates/*/benches/*.rs`.
fn pass_benches(root: &Path) -> Result<Vec<(String, String)>> {
    let mut benches = Vec::new();
    for krate in std::fs::read_dir(root.join("crates"))? {
        let dir = krate?.path();
        let Ok(entries) = std::fs::read_dir(dir.join("benches")) else {
            continue;
        };
        let name = dir.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        let package = format!("lightprop-{}", name.replace('_', "-"));
        for e in entries {
            let path = e?.path();
            if path.extension().is_some_and(|x| x == "rs")
                && let Some(stem) = path.file_stem().and_then(|s| s.to_str())
            {
                benches.push((package.clone(), stem.to_owned()));
            }
        }
    }
    benches.sort();
    Ok(benches)
}

/// The median (ms) of every bench point criterion wrote for `group`:
/// `target/criterion/<group>/<size>/<slices>/new/estimates.json`.
fn medians(target: &Path, group: &str) -> Result<Vec<(String, String, f64)>> {
    let mut points = Vec::new();
    let dir = target.join("criterion").join(group);
    for size in std::fs::read_dir(&dir).with_context(|| format!("{}", dir.display()))? {
        let size = size?.path();
        if !size.is_dir() || size.file_name().is_some_and(|n| n == "report") {
            continue;
        }
        for slices in std::fs::read_dir(&size)? {
            let slices = slices?.path();
            let file = slices.join("new/estimates.json");
            let Ok(text) = std::fs::read_to_string(&file) else {
                continue;
            };
            let ns = median_ns(&text)
                .with_context(|| format!("{}: no median point estimate", file.display()))?;
            let name = |p: &Path| {
                p.file_name()
                    .unwrap_or_default()
                    .to_string_lossy()
                    .into_owned()
            };
            points.push((name(&size), name(&slices), ns / 1e6));
        }
    }
    points.sort_by(|a, b| {
        let key = |p: &(String, String, f64)| {
            let n = |s: &str| s.split('x').next().and_then(|v| v.parse::<u32>().ok());
            (n(&p.0), p.1.parse::<u32>().ok())
        };
        key(a).cmp(&key(b))
    });
    Ok(points)
}

/// `"median":{"confidence_interval":{...},"point_estimate":X` in criterion's estimates.json.
fn median_ns(json: &str) -> Option<f64> {
    let at = json.find("\"median\"")?;
    let rest = &json[at..];
    let p = rest.find("\"point_estimate\"")?;
    let rest = rest[p + "\"point_estimate\"".len()..].trim_start_matches([':', ' ']);
    let end = rest
        .find(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | 'e' | 'E' | '-' | '+')))
        .unwrap_or(rest.len());
    rest[..end].parse().ok()
}

/// Milliseconds: one decimal from 10 ms, three below (CPU nodes take microseconds).
fn format_ms(ms: f64) -> String {
    if ms >= 10.0 {
        format!("{ms:.1}")
    } else {
        format!("{ms:.3}")
    }
}

fn benchmarks() -> Result<()> {
    let root = root()?;
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("target"));
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut adapter = String::from("unknown adapter");
    let mut rows = String::new();
    for (package, bench) in pass_benches(&root)? {
        eprintln!("xtask benchmarks: cargo bench -p {package} --bench {bench}");
        let out = Command::new(&cargo)
            .args(["bench", "-p", &package, "--bench", &bench])
            .current_dir(&root)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .output()?;
        let stdout = String::from_utf8_lossy(&out.stdout);
        let stderr = String::from_utf8_lossy(&out.stderr);
        if !out.status.success() {
            bail!("`cargo bench -p {package} --bench {bench}` failed:\n{stderr}");
        }
        if let Some(line) = stderr
            .lines()
            .find_map(|l| l.strip_prefix("bench adapter: "))
        {
            adapter = line.to_owned();
        }
        // Every group the bench printed (`<group>/<size>/<slices>` lines).
        let mut groups: Vec<&str> = stdout
            .lines()
            .filter_map(|l| l.split_whitespace().next())
            .filter(|w| w.matches('/').count() == 2)
            .filter_map(|w| w.split('/').next())
            .collect();
        groups.sort_unstable();
        groups.dedup();
        for group in groups {
            for (size, slices, ms) in medians(&target, group)? {
                let ms = format_ms(ms);
                writeln!(rows, "| {group} | {package} | {size} | {slices} | {ms} |")?;
            }
        }
    }
    let machine = format!(
        "{} logical CPUs ({})",
        std::thread::available_parallelism().map_or(0, |n| n.get()),
        std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|c| c.lines().find_map(|l| l
                .strip_prefix("model name")
                .map(|m| m.trim_start_matches([' ', '\t', ':']).to_owned())))
            .unwrap_or_else(|| "CPU model unknown".into())
    );
    let text = format!(
        "# Pass benchmarks\n\n\
         Median GPU time of one node per frame (summed over its invocations: one per slice for \
         per-slice passes), from each pass crate's criterion bench (`crates/*/benches/`), on \
         the scenes and pipelines each bench names. Planning nodes (slice_planner, \
         region_classifier) are CPU update times.\n\n\
         - Adapter: {adapter}\n- Machine: {machine}\n\
         - Regenerate: `cargo xtask benchmarks` (rewrites this file)\n\n\
         Software adapters are only good for ratios between rows of one run.\n\n\
         | bench | crate | image | slices | median ms |\n|---|---|---|---|---|\n{rows}"
    );
    let path = root.join("docs/benchmarks.md");
    std::fs::write(&path, text)?;
    eprintln!("xtask benchmarks: wrote {}", path.display());
    Ok(())
}

/// `cargo xtask stability ...`: runs `lightprop stability` in release with the arguments
/// given, `-o` resolved against the folder xtask was started in (cargo runs it from the
/// workspace root) and defaulting to target/stability.
fn stability(args: &[String]) -> Result<()> {
    let root = root()?;
    let cwd = std::env::current_dir()?;
    let mut pass: Vec<String> = Vec::new();
    let mut out: Option<PathBuf> = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "-o" | "--output" => {
                let dir = it
                    .next()
                    .context("-o needs a folder: cargo xtask stability -o DIR")?;
                out = Some(cwd.join(dir));
            }
            "--force" | "--quick" => pass.push(a.clone()),
            "--adapter" => {
                pass.push(a.clone());
                pass.push(
                    it.next()
                        .context("--adapter needs a value (auto, gpu, cpu or part of a name)")?
                        .clone(),
                );
            }
            other => bail!(
                "cargo xtask stability: unknown argument `{other}`; use -o DIR, --force, --quick, --adapter A"
            ),
        }
    }
    let out = out.unwrap_or_else(|| root.join("target/stability"));
    run_lightprop("stability", &out, &[], &pass)
}

/// `cargo run --release -p lightprop -- COMMAND -o OUT EXTRA... PASS...`.
fn run_lightprop(command: &str, out: &Path, extra: &[&str], pass: &[String]) -> Result<()> {
    let out = out
        .to_str()
        .context("the output folder is not valid UTF-8")?;
    let mut cargo_args = vec![
        "run",
        "--release",
        "-p",
        "lightprop",
        "--",
        command,
        "-o",
        out,
    ];
    cargo_args.extend(extra);
    cargo_args.extend(pass.iter().map(String::as_str));
    cargo(&cargo_args, &[])
}

/// The full draw's settings (`cargo xtask accuracy --full`): what docs/accuracy/ holds.
const ACCURACY_FULL: &[(&str, Option<&str>)] = &[
    ("--count", Some("48")),
    ("--size", Some("128x128")),
    ("--spp", Some("64")),
    ("--noise", None),
    ("--force", None),
];

/// `cargo xtask accuracy ...`: runs `lightprop accuracy` in release with the arguments given,
/// `-o` resolved against the folder xtask was started in; `--full` adds [`ACCURACY_FULL`]
/// where the arguments do not name the same option, and writes docs/accuracy/.
fn accuracy(args: &[String]) -> Result<()> {
    let root = root()?;
    let cwd = std::env::current_dir()?;
    let mut pass: Vec<String> = Vec::new();
    let mut out: Option<PathBuf> = None;
    let mut full = false;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--full" => full = true,
            "-o" | "--output" => {
                let dir = it
                    .next()
                    .context("-o needs a folder: cargo xtask accuracy -o DIR")?;
                out = Some(cwd.join(dir));
            }
            "--force" | "--noise" => pass.push(a.clone()),
            "--seed" | "--count" | "--size" | "--spp" | "--frames" | "--adapter" => {
                pass.push(a.clone());
                pass.push(
                    it.next()
                        .with_context(|| format!("{a} needs a value"))?
                        .clone(),
                );
            }
            other => bail!(
                "cargo xtask accuracy: unknown argument `{other}`; use --full, -o DIR, --force, \
                 --seed S, --count N, --size WxH, --spp N, --frames N, --noise, --adapter A"
            ),
        }
    }
    let out = out.unwrap_or_else(|| {
        root.join(if full {
            "docs/accuracy"
        } else {
            "target/accuracy"
        })
    });
    // lightprop runs in the root: a folder under it is named relative to it, so the report's
    // command line is the same on every machine.
    let out = out.strip_prefix(&root).unwrap_or(&out);
    let mut extra = Vec::new();
    if full {
        for (flag, value) in ACCURACY_FULL {
            if !pass.iter().any(|p| p == flag) {
                extra.push(*flag);
                extra.extend(value);
            }
        }
    }
    run_lightprop("accuracy", out, &extra, &pass)
}

/// The cargo-fuzz targets of `fuzz/Cargo.toml`.
const FUZZ_TARGETS: &[&str] = &[
    "scene_ron",
    "pipeline_ron",
    "nrrd",
    "metaimage",
    "raw",
    "obj",
    "nifti",
    "vdb",
];

/// `cargo xtask fuzz TARGET MINUTES`: `cargo +nightly fuzz run TARGET` in `fuzz/` for that
/// many minutes, with libFuzzer's RSS limit at 2 GiB and a 20 s limit per input (a hang).
fn fuzz(args: &[String]) -> Result<()> {
    let usage = || {
        format!(
            "usage: cargo xtask fuzz TARGET MINUTES (targets: {})",
            FUZZ_TARGETS.join(", ")
        )
    };
    let [target, minutes] = args else {
        bail!("{}", usage());
    };
    if !FUZZ_TARGETS.contains(&target.as_str()) {
        bail!("unknown fuzz target `{target}`; {}", usage());
    }
    let minutes: f64 = minutes
        .parse()
        .ok()
        .filter(|m: &f64| m.is_finite() && *m > 0.0)
        .with_context(|| format!("`{minutes}` minutes: give a positive number; {}", usage()))?;
    let seconds = ((minutes * 60.0).round() as u64).max(1);
    let dir = root()?.join("fuzz");
    // `cargo` from PATH (the rustup proxy) so that `+nightly` picks the toolchain.
    // Sanitizer builds stay in fuzz/target, whatever CARGO_TARGET_DIR the main build uses.
    let status = Command::new("cargo")
        .env_remove("CARGO_TARGET_DIR")
        .args(["+nightly", "fuzz", "run", "-O", target, "--"])
        .arg(format!("-max_total_time={seconds}"))
        .args(["-rss_limit_mb=2048", "-timeout=20", "-print_final_stats=1"])
        .current_dir(&dir)
        .status()
        .context("running cargo +nightly fuzz (install it with `cargo install cargo-fuzz`)")?;
    if !status.success() {
        bail!(
            "fuzz target {target} stopped with {status}; the input is in {}",
            dir.join("artifacts").join(target).display()
        );
    }
    Ok(())
}

fn main() -> Result<()> {
    let task = std::env::args().nth(1).unwrap_or_default();
    match task.as_str() {
        "check" => {
            cargo(&["fmt", "--all", "--", "--check"], &[])?;
            cargo(
                &[
                    "clippy",
                    "--workspace",
                    "--all-targets",
                    "--",
                    "-D",
                    "warnings",
                ],
                &[],
            )?;
            cargo(&["test", "--release", "--workspace"], &[])
        }
        "bless" => {
            let reason = std::env::args().skip(2).collect::<Vec<_>>().join(" ");
            if reason.trim().is_empty() {
                bail!(
                    "`cargo xtask bless \"REASON\"`: say what changed and why; it goes into tests/data/golden/manifest.ron"
                );
            }
            cargo(
                &["test", "--release", "--test", "integration", "images::"],
                &[
                    ("LIGHTPROP_BLESS", "1"),
                    ("LIGHTPROP_BLESS_REASON", &reason),
                ],
            )
        }
        "benchmarks" => benchmarks(),
        "stability" => {
            let args: Vec<String> = std::env::args().skip(2).collect();
            stability(&args)
        }
        "accuracy" => {
            let args: Vec<String> = std::env::args().skip(2).collect();
            accuracy(&args)
        }
        "fuzz" => {
            let args: Vec<String> = std::env::args().skip(2).collect();
            fuzz(&args)
        }
        "mutants" => {
            let args: Vec<String> = std::env::args().skip(2).collect();
            mutants::mutants(&root()?, &args)
        }
        other => {
            bail!(
                "unknown task `{other}`; tasks: check, bless, benchmarks, stability, accuracy, \
                 fuzz, mutants"
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::median_ns;

    #[test]
    fn reads_the_median_not_the_mean() {
        let json = r#"{"mean":{"confidence_interval":{"confidence_level":0.95,"lower_bound":1.0,"upper_bound":2.0},"point_estimate":1.5,"standard_error":0.1},"median":{"confidence_interval":{"confidence_level":0.95,"lower_bound":2.0,"upper_bound":3.0},"point_estimate":2.5e6,"standard_error":0.2},"median_abs_dev":{"point_estimate":9.0}}"#;
        assert_eq!(median_ns(json), Some(2.5e6));
        assert_eq!(median_ns(r#"{"mean":{"point_estimate":1.0}}"#), None);
    }
}
