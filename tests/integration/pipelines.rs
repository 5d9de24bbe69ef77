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
    for path in files("scenes") {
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
