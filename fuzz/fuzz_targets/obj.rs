#![no_main]
// OBJ text: the line checker, then tobj and the normals.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = lightprop_scene::parse_obj(std::path::Path::new("fuzz.obj"), text);
    }
});
