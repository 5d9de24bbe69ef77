#![no_main]
// MetaImage headers and local payloads (raw, zlib), read as lightprop reads a .mha.
use libfuzzer_sys::fuzz_target;

mod common;

fuzz_target!(|data: &[u8]| {
    let path = common::scratch().join("fuzz.mha");
    if std::fs::write(&path, data).is_ok() {
        let _ = lightprop_scene::read_volume_file(&path, None);
    }
});
