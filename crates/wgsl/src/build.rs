//! Build-time shader validation: a pass crate's `build.rs` calls [`validate_crate_shaders`]
//! so that a WGSL file naga rejects fails `cargo build`, naming `file:line:col`.
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::{Composed, ShaderError, compose, has_entry_point, validate_wgsl};

/// The file every shader of the workspace is written against: files without an entry point
/// (included by others) are validated after it.
pub const PRELUDE: &str = "kit/frame.wgsl";

/// Every `shaders/<crate>/<file>.wgsl` under `root`, by name (`crate/file.wgsl`).
pub fn read_shaders(root: &Path) -> std::io::Result<BTreeMap<String, String>> {
    let mut files = BTreeMap::new();
    for dir in std::fs::read_dir(root)? {
        let dir = dir?.path();
        if !dir.is_dir() {
            continue;
        }
        let krate = dir
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned();
        for f in std::fs::read_dir(&dir)? {
            let f = f?.path();
            if f.extension().is_some_and(|e| e == "wgsl") {
                let name = format!(
                    "{krate}/{}",
                    f.file_name().unwrap_or_default().to_string_lossy()
                );
                files.insert(name, std::fs::read_to_string(&f)?);
            }
        }
    }
    Ok(files)
}

/// Composes `name` of `files`: as-is if it has an entry point, otherwise after [`PRELUDE`]
/// (as the shaders that include it do).
pub fn compose_file(files: &BTreeMap<String, String>, name: &str) -> Result<Composed, ShaderError> {
    const ROOT: &str = "<library check>";
    let root = if has_entry_point(&files[name]) {
        None
    } else {
        Some(format!("#include \"{PRELUDE}\"\n#include \"{name}\"\n"))
    };
    let lookup = |n: &str| match (&root, n) {
        (Some(r), ROOT) => Some(r.as_str()),
        _ => files.get(n).map(String::as_str),
    };
    compose(if root.is_some() { ROOT } else { name }, &lookup)
}

/// A feature's shader module: `shaders/<owner>/feature_<name>.wgsl` (on) beside
/// `feature_<name>_off.wgsl` (off), which shaders include as `feature/<name>.wgsl` and the
/// frame graph resolves to one of the two per pipeline.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FeatureModule {
    /// The include name, `feature/<name>.wgsl`.
    pub include: String,
    /// The crate directory that owns it.
    pub owner: String,
    /// The on and off files' names in `files`.
    pub on: String,
    pub off: String,
}

/// The feature modules among `files`.
pub fn feature_modules(files: &BTreeMap<String, String>) -> Vec<FeatureModule> {
    files
        .keys()
        .filter_map(|name| {
            let (owner, file) = name.split_once('/')?;
            let feature = file.strip_prefix("feature_")?.strip_suffix(".wgsl")?;
            if feature.ends_with("_off") {
                return None;
            }
            let off = format!("{owner}/feature_{feature}_off.wgsl");
            files.contains_key(&off).then(|| FeatureModule {
                include: format!("feature/{feature}.wgsl"),
                owner: owner.to_owned(),
                on: name.clone(),
                off,
            })
        })
        .collect()
}

/// `files` with every feature module's include name resolved: on for the features `on` says
/// (by owner crate), off for the rest.
pub fn with_features(
    files: &BTreeMap<String, String>,
    modules: &[FeatureModule],
    on: impl Fn(&FeatureModule) -> bool,
) -> BTreeMap<String, String> {
    let mut resolved = files.clone();
    for m in modules {
        let text = if on(m) { &files[&m.on] } else { &files[&m.off] };
        resolved.insert(m.include.clone(), text.clone());
    }
    resolved
}

/// The workspace's `shaders/` directory, seen from a crate's manifest directory.
fn shader_root(manifest: &Path) -> PathBuf {
    manifest
        .ancestors()
        .map(|d| d.join("shaders"))
        .find(|d| d.is_dir())
        .unwrap_or_else(|| panic!("no shaders/ directory above {}", manifest.display()))
}

/// For a `build.rs`: composes and validates every WGSL file of `shaders/<krate>/` (with
/// includes from any crate's directory), asks Cargo to rerun when any file it read changes,
/// and on errors prints each as a `cargo:warning=shaders/<file>:<line>:<col>: <message>` line
/// and exits with status 1, failing the build.
///
/// Feature modules ([`FeatureModule`]) are checked inside the shaders that include them, in
/// the two ways a pipeline can compose them: every feature on, and only the crate's own
/// features on (a crate's own passes run only where its feature node is).
pub fn validate_crate_shaders(krate: &str) {
    let manifest =
        PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("run from build.rs"));
    let root = shader_root(&manifest);
    let dir = root.join(krate);
    println!("cargo:rerun-if-changed={}", dir.display());
    let files = read_shaders(&root).unwrap_or_else(|e| panic!("reading {}: {e}", root.display()));
    let prefix = format!("{krate}/");
    let own: Vec<&String> = files.keys().filter(|n| n.starts_with(&prefix)).collect();
    assert!(!own.is_empty(), "no WGSL files in {}", dir.display());
    let modules = feature_modules(&files);
    let variants = [
        with_features(&files, &modules, |_| true),
        with_features(&files, &modules, |m| m.owner == krate),
    ];
    let mut read = std::collections::BTreeSet::new();
    for m in &modules {
        read.insert(m.on.clone());
        read.insert(m.off.clone());
    }
    let mut errors = Vec::new();
    let checks = own
        .iter()
        .filter(|n| !n[prefix.len()..].starts_with("feature_"))
        .flat_map(|n| variants.iter().map(move |v| (*n, v)));
    for (name, files) in checks {
        read.insert(name.clone());
        let checked = compose_file(files, name).and_then(|c| {
            read.extend(c.origin.iter().map(|(f, _)| f.clone()));
            validate_wgsl(&c)
        });
        match checked {
            Ok(_) => {}
            Err(e) => {
                if matches!(e, ShaderError::MissingInclude { .. }) {
                    // The include may appear later under any crate's directory.
                    read.extend(files.keys().cloned());
                }
                let e = e.to_string();
                errors.push(if files.keys().any(|f| e.starts_with(f.as_str())) {
                    format!("shaders/{e}")
                } else {
                    e
                });
            }
        }
    }
    for f in &read {
        if files.contains_key(f) {
            println!("cargo:rerun-if-changed={}", root.join(f).display());
        }
    }
    errors.sort();
    errors.dedup();
    if !errors.is_empty() {
        for e in &errors {
            for line in e.lines() {
                println!("cargo:warning={line}");
            }
        }
        eprintln!(
            "error: {} WGSL file(s) of shaders/{krate}/ failed naga validation:\n{}",
            errors.len(),
            errors.join("\n")
        );
        std::process::exit(1);
    }
}
