#![no_main]
// NRRD headers and attached payloads (raw, gzip, ascii), read as lightprop reads a .nrrd.
use libfuzzer_sys::fuzz_target;

mod common;

fuzz_target!(|data: &[u8]| {
    let path = common::scratch().join("fuzz.nrrd");
    if std::fs::write(&path, data).is_ok() {
        let _ = lightprop_scene::read_volume_file(&path, None);
    }
});
