//! The prepass's pipelines (group 0, the scene, and group 3, its own uniform block) against
//! their layouts, as data.
use lightprop_kit::check_bindings;
use lightprop_kit::gpu::scene_layout_entries;

#[test]
fn prepass_pipelines_fit_the_scene_layout() {
    // With every feature on (its own always is where it runs), and with the modules' off
    // versions, which read no block.
    for modules in lightprop_kit::feature_shader_variants() {
        check(&lightprop_kit::shader_library(lightprop_prepass::SHADERS).with(&modules));
    }
}

fn check(lib: &lightprop_gpu::ShaderLibrary) {
    let scene = scene_layout_entries();
    // Group 3: the prepass's own block, which its shaders read (with the feature on).
    let blocks =
        lightprop_kit::feature_layout_entries(&[lightprop_slicing::features::POLYGONS_BLOCK]);
    let layouts = [Some(scene.as_slice()), None, None, Some(blocks.as_slice())];
    let mut shaders = 0;
    for (name, text) in lightprop_prepass::SHADERS {
        if !lightprop_gpu::has_entry_point(text) {
            continue;
        }
        shaders += 1;
        check_bindings(lib, name, ("vs", "fs"), &layouts).unwrap_or_else(|e| panic!("{e}"));
    }
    assert_eq!(shaders, 2, "gbuffer.wgsl and light_depth.wgsl");
    // The exit map's pipeline (`exits: true`) and the albedo map's (`albedo: true`).
    for entries in [("vs_faces", "fs_exit"), ("vs_albedo", "fs_albedo")] {
        check_bindings(lib, "prepass/light_depth.wgsl", entries, &layouts)
            .unwrap_or_else(|e| panic!("{e}"));
    }
}

#[test]
fn polygon_uniforms_match_the_feature_module_on_and_off() {
    use lightprop_prepass::PolygonUniforms;
    for modules in lightprop_kit::feature_shader_variants() {
        let lib = lightprop_kit::shader_library(lightprop_prepass::SHADERS).with(&modules);
        lightprop_gpu::assert_mirrors!(
            lib,
            "prepass/gbuffer.wgsl",
            "PolygonUniforms",
            PolygonUniforms {
                depth_rect,
                depth_size,
                depth_params,
                surface_range,
                depth_range
            }
        );
    }
    assert!(std::mem::size_of::<PolygonUniforms>() as u64 <= lightprop_kit::FEATURE_BLOCK_BYTES);
}

#[test]
fn the_off_module_holds_the_uniforms_of_a_scene_without_meshes() {
    // feature_polygons_off.wgsl's constant, as the shaders see it without a prepass, is
    // PolygonUniforms::NONE.
    let off = lightprop_prepass::FEATURE_SHADER.off;
    let start = off
        .find("const polygons = PolygonUniforms(")
        .expect("the constant");
    let body = &off[start..off[start..].find(");").unwrap() + start];
    let numbers: Vec<f32> = body
        .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == '-'))
        .filter(|t| t.parse::<f32>().is_ok() && t.contains('.'))
        .map(|t| t.parse().unwrap())
        .collect();
    let none = lightprop_prepass::PolygonUniforms::NONE;
    let expected: Vec<f32> = [
        none.depth_rect,
        none.depth_size,
        none.depth_params,
        none.surface_range,
        none.depth_range,
    ]
    .concat();
    assert_eq!(numbers, expected);
}
