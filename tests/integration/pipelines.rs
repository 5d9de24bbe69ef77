//! Every pipeline and scene file in the repository parses, compiles and validates.
use crate::harness::root;
use lightprop::PipelineFile;
use lightprop::scene::Scene;

fn files(dir: &str) -> Vec<std::path::PathBuf> {
    let mut v: Vec<_> = std::fs::read_dir(root().join(dir))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    v.sort();
    assert!(!v.is_empty(), "no .ron files in {dir}/");
    v
}

#[test]
fn every_pipeline_compiles() {
    for path in files("pipelines") {
        let p = PipelineFile::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let g = lightprop::compile_pipeline(&p, (256, 256), &[]).unwrap_or_else(|e| panic!("{e}"));
        assert!(!g.frame_order().is_empty(), "{}", path.display());
        assert!(!g.to_dot().is_empty());
    }
}

#[test]
fn every_scene_parses() {
    // The scenes, and the GPU script's own (benches/device/run.sh).
    for path in files("scenes").into_iter().chain(files("benches/device")) {
        Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
    }
}

#[test]
fn shadows_are_a_pipeline_choice() {
    let hard = PipelineFile::load(&root().join("pipelines/volume_hard.ron")).unwrap();
    let none = PipelineFile::load(&root().join("pipelines/volume_unshadowed.ron")).unwrap();
    let hard = lightprop::compile_pipeline(&hard, (64, 64), &[]).unwrap();
    let none = lightprop::compile_pipeline(&none, (64, 64), &[]).unwrap();
    let mut order = hard.per_slice_order();
    order.sort();
    assert_eq!(order, vec!["eye", "light"]);
    assert_eq!(none.per_slice_order(), vec!["eye"]);
}

#[test]
fn scattering_models_are_a_pipeline_choice() {
    let compile = |name: &str| {
        let p = PipelineFile::load(&root().join("pipelines").join(name)).unwrap();
        lightprop::compile_pipeline(&p, (64, 64), &[]).unwrap_or_else(|e| panic!("{e}"))
    };
    let multiple = compile("volume_multiple.ron");
    let mut forward = multiple.per_slice_order();
    forward.sort();
    assert_eq!(forward, vec!["eye", "light", "scatter"]);
    // Octaves change only the shading: no per-slice work is added.
    let octave_graph = compile("volume_octaves.ron");
    let mut octaves = octave_graph.per_slice_order();
    octaves.sort();
    assert_eq!(octaves, vec!["eye", "light"]);
    // The scattered channel is half the light buffer's size (`of: "light"`).
    let g = compile("volume_forward.ron");
    assert_eq!(g.buffer_size("scatter"), (32, 32));
    assert_eq!(g.buffer_size("light"), (64, 64));
}

#[test]
fn a_feature_is_its_nodes_and_cannot_be_half_on() {
    // The eye learns of multiple scattering from the graph: with the Scattering node it reads
    // the scattered and back channels, without it neither.
    let compile = |name: &str| {
        let p = PipelineFile::load(&root().join("pipelines").join(name)).unwrap();
        lightprop::compile_pipeline(&p, (64, 64), &[]).unwrap_or_else(|e| panic!("{e}"))
    };
    let reads = |g: &lightprop::frame_graph::CompiledGraph, node: &str| -> Vec<String> {
        let n = g.node(node).unwrap_or_else(|| panic!("no node {node}"));
        n.bindings
            .iter()
            .map(|b| g.resources()[b.resource].name.clone())
            .collect()
    };
    let forward = compile("volume_forward.ron");
    assert_eq!(
        forward.features().provider("scattering"),
        Some("scattering")
    );
    let eye = reads(&forward, "eye");
    assert!(
        eye.iter().any(|r| r == "scatter_buffer") && eye.iter().any(|r| r == "back_buffer"),
        "{eye:?}"
    );
    let hard = compile("volume_hard.ron");
    assert!(!hard.features().has("scattering"));
    assert!(!reads(&hard, "eye").iter().any(|r| r.contains("scatter")));
    // Half the feature (its per-slice node without its model) is refused, naming the node
    // that is missing.
    let without = |file: &str, kind: &str| -> String {
        let text = std::fs::read_to_string(root().join("pipelines").join(file)).unwrap();
        let line = text
            .lines()
            .find(|l| l.contains(&format!("pass: {kind}(")))
            .unwrap_or_else(|| panic!("{file} has no {kind} node"));
        let p = PipelineFile::parse(file, &text.replace(&format!("{line}\n"), "")).unwrap();
        lightprop::compile_pipeline(&p, (64, 64), &[])
            .unwrap_err()
            .to_string()
    };
    let e = without("volume_forward.ron", "Scattering");
    assert!(
        e.contains("`scatter` (ScatterPropagate)") && e.contains("Scattering node"),
        "{e}"
    );
    let e = without("volume_soft.ron", "SoftShadows");
    assert!(
        e.contains("`blur` (SoftShadow)") && e.contains("SoftShadows node"),
        "{e}"
    );
    let shipped = std::fs::read_to_string(root().join("pipelines/volume_forward.ron")).unwrap();
    // The flags the consuming passes had are gone: a file that sets one is told which field.
    let old = shipped.replace("EyeComposite()", "EyeComposite(scattering: true)");
    assert_ne!(old, shipped, "the edit must find the eye node");
    let e = PipelineFile::parse("old.ron", &old)
        .map_err(|e| e.to_string())
        .and_then(|p| {
            lightprop::compile_pipeline(&p, (64, 64), &[])
                .map(|_| ())
                .map_err(|e| e.to_string())
        })
        .unwrap_err();
    assert!(e.contains("scattering") && e.contains("old.ron"), "{e}");
}

#[test]
fn octaves_that_would_add_light_are_refused_at_their_field() {
    let text = std::fs::read_to_string(root().join("pipelines/volume_octaves.ron"))
        .unwrap()
        .replace("b: 0.5, c: 0.5", "b: 0.8, c: 0.5");
    let p = PipelineFile::parse("octaves.ron", &text).unwrap();
    let e = lightprop::compile_pipeline(&p, (64, 64), &[])
        .unwrap_err()
        .to_string();
    for part in ["octaves.ron:", "`scattering`", "`b`", "(0, a]"] {
        assert!(e.contains(part), "{e}");
    }
}

#[test]
fn the_default_pipeline_follows_the_scene() {
    let load = |name: &str| Scene::load(&root().join("scenes").join(name)).unwrap();
    let default = |s: &Scene| PipelineFile::default_for(s).source.file;
    // An area light gets soft shadows, with meshes and without; other lights hard ones.
    let mushrooms = load("fig19_mushrooms_soft.ron");
    assert!(matches!(
        mushrooms.lights[0],
        lightprop::scene::Light::RectArea { .. }
    ));
    assert!(
        default(&mushrooms).contains("mixed_soft.ron"),
        "{}",
        default(&mushrooms)
    );
    let mixed = load("mixed_default.ron");
    assert!(
        default(&mixed).contains("mixed_hard.ron"),
        "{}",
        default(&mixed)
    );
    let mut volume = load("clouds_backlit.ron");
    assert!(volume.meshes.is_empty());
    assert!(
        default(&volume).contains("volume_hard.ron"),
        "{}",
        default(&volume)
    );
    volume.lights = mushrooms.lights.clone();
    assert!(
        default(&volume).contains("volume_soft.ron"),
        "{}",
        default(&volume)
    );
}
