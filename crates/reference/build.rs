//! Puts the hash of the sources that make the reference's images into the build
//! (`cache::SOURCE_HASH`), so a cached truth is never served to a build whose path tracer or
//! optical model differs from the one that rendered it.
#[path = "src/source_hash.rs"]
mod source_hash;

fn main() {
    let here =
        std::path::PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets it"));
    for dir in source_hash::HASHED {
        println!("cargo:rerun-if-changed={}", here.join(dir).display());
    }
    println!(
        "cargo:rustc-env=LIGHTPROP_REFERENCE_SOURCE_HASH={}",
        source_hash::source_hash(&here)
    );
}
