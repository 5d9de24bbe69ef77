#![no_main]
// NIfTI-1 files (.nii): the binary header in either byte order, the affine (rotated ones are
// resampled) and the payload, read as lightprop reads a .nii.
use libfuzzer_sys::fuzz_target;

mod common;

fuzz_target!(|data: &[u8]| {
    let path = common::scratch().join("fuzz.nii");
    if std::fs::write(&path, data).is_ok() {
        let _ = lightprop_scene::read_volume_file(&path, None);
    }
});
