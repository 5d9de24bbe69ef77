//! The hash of the sources that make the reference's images: every file of the reference
//! crate's `src/` and of the scene crate's `src/` (media, lights, phase functions, transfer
//! functions, procedural densities), in path order, each as its path relative to the reference
//! crate and its bytes, by 64-bit FNV-1a. `build.rs` computes it into
//! `cache::SOURCE_HASH`; a unit test recomputes it from the tree.
use std::path::{Path, PathBuf};

/// The folders hashed, relative to the reference crate.
pub const HASHED: [&str; 2] = ["src", "../scene/src"];

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            files(&path, out);
        } else {
            out.push(path);
        }
    }
}

/// The hash of the hashed folders below `crate_dir`, as 16 hex digits.
pub fn source_hash(crate_dir: &Path) -> String {
    let mut all = Vec::new();
    for dir in HASHED {
        files(&crate_dir.join(dir), &mut all);
    }
    all.sort();
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            hash ^= u64::from(b);
            hash = hash.wrapping_mul(0x0100_0000_01b3);
        }
    };
    for file in &all {
        let rel = file.strip_prefix(crate_dir).unwrap_or(file);
        eat(rel.to_string_lossy().as_bytes());
        eat(&std::fs::read(file).unwrap_or_default());
    }
    format!("{hash:016x}")
}
