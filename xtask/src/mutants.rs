//! `cargo xtask mutants`: small deliberate errors put into the shaders, the CPU models and the
//! reference one at a time, with the tests that should notice each run against it. A mutant
//! the tests pass is a defect the suite would let through (docs/testing.md). One that only
//! golden images notice counts as surviving too: the goldens are the renderer's own output,
//! and a re-bless would hide the error.
//!
//! Each mutant replaces one exact text in one file (it must occur once, so a mutant that no
//! longer applies says so instead of testing nothing) and marks the line with `MUTANT`; the
//! original is written back after its tests, and a run refuses to start while a mark is left
//! from an interrupted one.

use anyhow::{Context, Result, bail};
use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;
use std::time::Instant;

/// One deliberate error and the tests that should fail with it.
pub struct Mutant {
    pub name: &'static str,
    /// What the error is, in physical terms.
    pub what: &'static str,
    pub file: &'static str,
    pub find: &'static str,
    pub replace: &'static str,
    /// `cargo test --release --locked` argument lists run against it.
    pub tests: &'static [&'static [&'static str]],
}

const INTEGRATION: &[&str] = &["-p", "lightprop", "--test", "integration"];

/// The mutants: the errors docs/testing.md lists as ones the suite must catch.
pub const MUTANTS: &[Mutant] = &[
    Mutant {
        name: "phase-4pct-bright",
        what: "the Henyey-Greenstein phase function 4% too bright (every slicer pass)",
        file: "shaders/kit/frame.wgsl",
        find: "    return (1.0 - g2) / (4.0 * PI * denom * sqrt(denom));",
        replace: "    return 1.04 * (1.0 - g2) / (4.0 * PI * denom * sqrt(denom)); // MUTANT",
        tests: &[INTEGRATION],
    },
    Mutant {
        name: "light-extinction-3pct-low",
        what: "3% too little extinction in the light pass",
        file: "shaders/compositor/light_attenuate.wgsl",
        find: "    return t * exp(-m.x * frame.axis.w / cos_l);",
        replace: "    return t * exp(-0.97 * m.x * frame.axis.w / cos_l); // MUTANT",
        tests: &[INTEGRATION],
    },
    Mutant {
        name: "forward-share-10pct",
        what: "the forward share of multiple scattering 10% too large (an energy gain)",
        file: "crates/scatter/src/propagate.rs",
        find: "fractions: [c.forward, c.back, tan * tan, c.max_free_path],",
        replace: "fractions: [1.1 * c.forward, c.back, tan * tan, c.max_free_path], // MUTANT",
        tests: &[&["-p", "lightprop-scatter"], INTEGRATION],
    },
    Mutant {
        name: "back-share-10pct",
        what: "the back share of multiple scattering 10% too large",
        file: "crates/scatter/src/propagate.rs",
        find: "fractions: [c.forward, c.back, tan * tan, c.max_free_path],",
        replace: "fractions: [c.forward, 1.1 * c.back, tan * tan, c.max_free_path], // MUTANT",
        tests: &[&["-p", "lightprop-scatter"], INTEGRATION],
    },
    Mutant {
        name: "penumbra-variance-20pct",
        what: "a rectangular light's penumbra variance 20% too wide",
        file: "crates/soft_shadow/src/light.rs",
        find: "            Shape::Rectangle => sq / 3.0,",
        replace: "            Shape::Rectangle => sq / 3.0 * 1.2, // MUTANT",
        tests: &[&["-p", "lightprop-soft-shadow"], INTEGRATION],
    },
    Mutant {
        name: "slice-skipped",
        what: "the middle slice of every frame skipped",
        file: "crates/regions/src/plan.rs",
        find: "    for k in (0..n).filter(|&k| active[k as usize]) {",
        replace: "    for k in (0..n).filter(|&k| active[k as usize] && k != n / 2) { // MUTANT",
        tests: &[&["-p", "lightprop-regions"], INTEGRATION],
    },
    Mutant {
        name: "shadow-bias-doubled",
        what: "the shadow-map depth bias doubled",
        file: "shaders/kit/surface.wgsl",
        find: "    let zs = dot(frame.axis.xyz, xo) - texel * polygons.depth_params.y;",
        replace: "    let zs = dot(frame.axis.xyz, xo) - 2.0 * texel * polygons.depth_params.y; // MUTANT",
        tests: &[INTEGRATION],
    },
    Mutant {
        name: "bounce-reflection-25pct",
        what: "light bounced off surfaces 25% too bright (the surface bounce's reflection)",
        file: "shaders/scatter/scatter_propagate.wgsl",
        find: "        returned += up * (2.0 * mu_b) * (direct + reflectance * sj);",
        replace: "        returned += 1.25 * up * (2.0 * mu_b) * (direct + reflectance * sj); // MUTANT",
        tests: &[INTEGRATION],
    },
    Mutant {
        name: "reference-nee-from-second-event",
        what: "the reference's direct light counted from the second scattering event on (its \
               event count off by one)",
        file: "crates/reference/src/integrator.rs",
        find: "                    l += beta * self.medium_nee(p, d, rng);\n                    bounces += 1;",
        replace: "                    if bounces > 0 { l += beta * self.medium_nee(p, d, rng); } // MUTANT\n                    bounces += 1;",
        tests: &[&["-p", "lightprop-reference"]],
    },
];

/// How a mutant fared.
enum Outcome {
    /// A test that checks physics failed (an analytic answer, the reference, energy): the
    /// suite catches it. The failing tests, by name.
    Killed(Vec<String>),
    /// Only golden images failed: a re-bless would hide it, so it counts as survived.
    GoldensOnly(Vec<String>),
    /// Every test passed.
    Survived,
    /// It did not compile (the mutant is wrong, not the suite).
    BuildError,
}

/// Restores a mutated file when dropped (also when a test run fails or panics).
struct Restore<'a> {
    path: &'a Path,
    original: String,
}

impl Drop for Restore<'_> {
    fn drop(&mut self) {
        if let Err(e) = std::fs::write(self.path, &self.original) {
            eprintln!(
                "could not restore {}: {e}; run `git checkout -- {}`",
                self.path.display(),
                self.path.display()
            );
        }
    }
}

fn run_tests(root: &Path, m: &Mutant, log: &Path) -> Result<Outcome> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut text = String::new();
    let mut failed = false;
    for args in m.tests {
        let out = Command::new(&cargo)
            .args(["test", "--release", "--locked"])
            .args(*args)
            .args(["--", "--test-threads", "2"])
            .current_dir(root)
            .output()
            .with_context(|| format!("running cargo test {}", args.join(" ")))?;
        text.push_str(&String::from_utf8_lossy(&out.stdout));
        text.push_str(&String::from_utf8_lossy(&out.stderr));
        failed |= !out.status.success();
    }
    std::fs::write(log, &text).with_context(|| format!("writing {}", log.display()))?;
    if text.contains("could not compile") {
        return Ok(Outcome::BuildError);
    }
    if !failed {
        return Ok(Outcome::Survived);
    }
    let tests: Vec<String> = text
        .lines()
        .filter_map(|l| {
            l.strip_prefix("test ")
                .and_then(|t| t.strip_suffix(" ... FAILED"))
        })
        .map(str::to_owned)
        .collect();
    if !tests.is_empty() && tests.iter().all(|t| is_golden(t)) {
        return Ok(Outcome::GoldensOnly(tests));
    }
    Ok(Outcome::Killed(
        tests.into_iter().filter(|t| !is_golden(t)).collect(),
    ))
}

/// A golden-image comparison (`tests/integration/images.rs`): the renderer against its own
/// earlier output, which a re-bless replaces.
fn is_golden(test: &str) -> bool {
    test.starts_with("images::")
}

/// `cargo xtask mutants [--list] [--only NAME]`.
pub fn mutants(root: &Path, args: &[String]) -> Result<()> {
    let mut only: Option<&str> = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--list" => {
                for m in MUTANTS {
                    println!("{:<34} {} ({})", m.name, m.what, m.file);
                }
                return Ok(());
            }
            "--only" => only = Some(it.next().context("--only needs a mutant name")?),
            other => bail!("unknown argument `{other}`; use --list or --only NAME"),
        }
    }
    let chosen: Vec<&Mutant> = MUTANTS
        .iter()
        .filter(|m| only.is_none_or(|o| o == m.name))
        .collect();
    if chosen.is_empty() {
        bail!(
            "no mutant named `{}`; `cargo xtask mutants --list` lists them",
            only.unwrap_or("")
        );
    }
    // Every mutant must apply, and no mark may be left from an interrupted run.
    for m in MUTANTS {
        let text = std::fs::read_to_string(root.join(m.file))
            .with_context(|| format!("reading {}", m.file))?;
        if text.contains("// MUTANT") {
            bail!(
                "{} still holds a mutant from an interrupted run: `git checkout -- {}`",
                m.file,
                m.file
            );
        }
        let n = text.matches(m.find).count();
        if n != 1 {
            bail!(
                "mutant `{}` no longer applies: its text occurs {n} times in {} (it must occur \
                 once); update it in xtask/src/mutants.rs",
                m.name,
                m.file
            );
        }
    }
    let dir = root.join("target").join("mutants");
    std::fs::create_dir_all(&dir)?;
    let mut report = String::from(
        "| mutant | what | outcome | tests that failed (golden images only where no other did) | minutes |\n\
         |---|---|---|---|---|\n",
    );
    let mut survivors = 0;
    for m in chosen {
        let path = root.join(m.file);
        let original = std::fs::read_to_string(&path)?;
        let started = Instant::now();
        eprintln!("mutant {}: {}", m.name, m.what);
        let outcome = {
            let _restore = Restore {
                path: &path,
                original: original.clone(),
            };
            std::fs::write(&path, original.replacen(m.find, m.replace, 1))?;
            run_tests(root, m, &dir.join(format!("{}.log", m.name)))?
        };
        let minutes = started.elapsed().as_secs_f64() / 60.0;
        let (label, tests) = match &outcome {
            Outcome::Killed(t) => ("killed", t.join(", ")),
            Outcome::GoldensOnly(t) => {
                survivors += 1;
                ("**survived** (golden images only)", t.join(", "))
            }
            Outcome::Survived => {
                survivors += 1;
                ("**survived**", String::new())
            }
            Outcome::BuildError => ("did not build", "(see the log)".into()),
        };
        eprintln!("  {label} in {minutes:.1} min {tests}");
        writeln!(
            report,
            "| {} | {} | {label} | {tests} | {minutes:.1} |",
            m.name, m.what
        )?;
    }
    std::fs::write(dir.join("report.md"), &report)?;
    println!("{report}");
    println!("logs and report.md in {}", dir.display());
    if survivors > 0 {
        bail!("{survivors} mutant(s) survived: the tests above let those errors through");
    }
    Ok(())
}
