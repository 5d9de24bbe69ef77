#![no_main]
// Scene RON: parse and validate (files the scene names resolve in a folder that does not
// exist), then build the meshes it describes.
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    lightprop_io::set_memory_budget(256 << 20);
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(scene) = lightprop_scene::Scene::parse(text, "fuzz.ron", Path::new("/nonexistent"))
    {
        let _ = scene.meshes_world();
    }
});
