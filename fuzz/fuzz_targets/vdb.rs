#![no_main]
// OpenVDB files (.vdb): the archive header, grid descriptors, metadata, transforms and trees,
// blosc and zip blocks, read as lightprop reads a .vdb (through the patched vdb-rs in
// crates/vdb-rs, which checks every size field before it allocates).
use libfuzzer_sys::fuzz_target;

mod common;

fuzz_target!(|data: &[u8]| {
    let path = common::scratch().join("fuzz.vdb");
    if std::fs::write(&path, data).is_ok() {
        let _ = lightprop_scene::read_volume_file(&path, None);
    }
});
