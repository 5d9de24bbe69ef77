//! The prepass's pipelines (group 0 only: the scene) against the scene layout, as data.
use lightprop_slicing::gpu::scene_layout_entries;
use lightprop_slicing::kit::check_bindings;

#[test]
fn prepass_pipelines_fit_the_scene_layout() {
    let lib = lightprop_slicing::shader_library(lightprop_prepass::SHADERS);
    let scene = scene_layout_entries();
    let mut shaders = 0;
    for (name, text) in lightprop_prepass::SHADERS {
        if !lightprop_gpu::has_entry_point(text) {
            continue;
        }
        shaders += 1;
        check_bindings(&lib, name, ("vs", "fs"), &[Some(&scene)]).unwrap_or_else(|e| panic!("{e}"));
    }
    assert_eq!(shaders, 2, "gbuffer.wgsl and light_depth.wgsl");
    // The exit map's pipeline (`exits: true`).
    check_bindings(
        &lib,
        "prepass/light_depth.wgsl",
        ("vs_faces", "fs_exit"),
        &[Some(&scene)],
    )
    .unwrap_or_else(|e| panic!("{e}"));
}
