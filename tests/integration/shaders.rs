//! Every WGSL file under shaders/ composes and validates with naga; errors name file:line.
use crate::harness::root;
use lightprop::gpu::{compose, validate_wgsl};
use std::collections::BTreeMap;

#[test]
fn every_shader_validates() {
    let dir = root().join("shaders");
    let mut files = BTreeMap::new();
    for krate in std::fs::read_dir(&dir).unwrap() {
        let krate = krate.unwrap().path();
        for f in std::fs::read_dir(&krate).unwrap() {
            let f = f.unwrap().path();
            if f.extension().is_some_and(|e| e == "wgsl") {
                let name = format!(
                    "{}/{}",
                    krate.file_name().unwrap().to_string_lossy(),
                    f.file_name().unwrap().to_string_lossy()
                );
                files.insert(name, std::fs::read_to_string(&f).unwrap());
            }
        }
    }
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
