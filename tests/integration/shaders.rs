//! Every WGSL file under shaders/ composes and validates with naga; errors name file:line.
use crate::harness::root;
use lightprop::gpu::{compose, validate_wgsl};

#[test]
fn every_shader_validates() {
    use lightprop_wgsl::build::{feature_modules, with_features};
    let files = lightprop_wgsl::build::read_shaders(&root().join("shaders")).unwrap();
    assert!(files.len() >= 4, "found {} shaders", files.len());
    // Feature modules (`feature/<name>.wgsl`) as a pipeline composes them: every feature on,
    // and only the shader's own crate's features on (its passes run only with its feature).
    let modules = feature_modules(&files);
    assert!(!modules.is_empty(), "the soft-shadow feature has a module");
    let mut included = std::collections::HashSet::new();
    let mut entries = 0;
    for (name, text) in &files {
        if !(text.contains("@fragment") || text.contains("@compute") || text.contains("@vertex")) {
            continue;
        }
        entries += 1;
        let owner = name.split('/').next().unwrap();
        for on_all in [true, false] {
            let resolved = with_features(&files, &modules, |m| on_all || m.owner == owner);
            let c = compose(name, &|n| resolved.get(n).map(String::as_str))
                .unwrap_or_else(|e| panic!("{e}"));
            for (f, _) in &c.origin {
                match modules.iter().find(|m| &m.include == f) {
                    Some(m) if on_all || m.owner == owner => included.insert(m.on.clone()),
                    Some(m) => included.insert(m.off.clone()),
                    None => included.insert(f.clone()),
                };
            }
            if let Err(e) = validate_wgsl(&c) {
                panic!("{e}");
            }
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
