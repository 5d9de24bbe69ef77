//! Developer tasks for lightprop, run as `cargo xtask <task>`:
//! - `check`: cargo fmt --check, clippy with warnings denied, and the README's test command;
//! - `bless`: re-render the committed golden images (tests/data/golden) on this machine's
//!   adapter; look at the diff before committing.
use anyhow::{Context, Result, bail};
use std::process::Command;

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
        "bless" => cargo(
            &["test", "--release", "--test", "integration", "images::"],
            &[("LIGHTPROP_BLESS", "1")],
        ),
        other => bail!("unknown task `{other}`; tasks: check, bless"),
    }
}
