#![no_main]
// Pipeline RON: the frame graph's parser and its located errors.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = lightprop_frame_graph::parse_pipeline("fuzz.ron", text);
    }
});
