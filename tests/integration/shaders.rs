//! Every WGSL file under shaders/ composes and validates with naga; errors name file:line.
use crate::harness::root;
use lightprop::gpu::{compose, validate_wgsl};

#[test]
fn every_shader_validates() {
    let files = lightprop_wgsl::build::read_shaders(&root().join("shaders")).unwrap();
    assert!(files.len() >= 4, "found {} shaders", files.len());
    let mut included = std::collections::HashSet::new();
    let mut entries = 0;
    for (name, text) in &files {
        if !(text.contains("@fragment") || text.contains("@compute") || text.contains("@vertex")) {
            continue;
        }
        entries += 1;
        let c =
            compose(name, &|n| files.get(n).map(String::as_str)).unwrap_or_else(|e| panic!("{e}"));
        included.extend(c.origin.iter().map(|(f, _)| f.clone()));
        if let Err(e) = validate_wgsl(&c) {
            panic!("{e}");
        }
    }
    assert!(entries >= 3);
    for name in files.keys() {
        assert!(
            included.contains(name),
            "{name} is neither an entry shader nor included by one"
        );
    }
}
