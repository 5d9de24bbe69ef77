//! Every pipeline of the compositor's passes: the bindings its entry points use against the
//! layouts the pass builds (groups 0 and 1 shared, group 2 its own textures and parameters),
//! as data, without a GPU.
use lightprop_kit::gpu::{scene_layout_entries, slice_layout_entries};
use lightprop_kit::{
    check_bindings, feature_layout_entries, feature_shader_variants, texture_layout_entries,
};
use std::collections::BTreeSet;

/// One pipeline configuration of a pass, as its `prepare` builds it.
struct Pipelines {
    pass: &'static str,
    shader: &'static str,
    entries: &'static [(&'static str, &'static str)],
    /// Group 1 (`slice`) bound: a per-slice pass.
    per_slice: bool,
    /// Group 2: textures, then a parameter buffer.
    textures: u32,
    buffer: bool,
    /// Its textures are group 0 and it binds nothing else (EyeComposite's marking pass).
    alone: bool,
    /// Group 2 is the occupied boxes (`skip_layout_entries`), not textures.
    boxes: bool,
}

const PIPELINES: &[Pipelines] = &[
    Pipelines {
        pass: "EyeComposite",
        shader: "compositor/eye_composite.wgsl",
        entries: &[("vs_eye_slab", "fs"), ("vs_eye_slab_skip", "fs")],
        per_slice: true,
        textures: 3,
        buffer: false,
        alone: false,
        boxes: false,
    },
    Pipelines {
        pass: "EyeComposite { surfaces }",
        shader: "compositor/eye_mixed.wgsl",
        entries: &[
            ("vs_eye_slab", "fs_medium"),
            ("vs_window", "fs_surface"),
            ("vs", "fs_window_depth"),
            ("vs_polygon", "fs_polygon"),
        ],
        per_slice: true,
        textures: 9,
        buffer: false,
        alone: false,
        boxes: false,
    },
    Pipelines {
        pass: "LightSeed { occluders }",
        shader: "compositor/light_seed.wgsl",
        entries: &[("vs", "fs")],
        per_slice: false,
        textures: 1,
        buffer: false,
        alone: false,
        boxes: false,
    },
    Pipelines {
        pass: "LightAttenuate",
        shader: "compositor/light_attenuate.wgsl",
        entries: &[("vs", "fs_copy"), ("vs_light_slab", "fs")],
        per_slice: true,
        textures: 1,
        buffer: false,
        alone: false,
        boxes: false,
    },
    Pipelines {
        pass: "LightAttenuate { occluders }",
        shader: "compositor/light_attenuate.wgsl",
        entries: &[
            ("vs", "fs_copy"),
            ("vs", "fs_occluder_window_depth"),
            ("vs_window", "fs_occluder_window"),
            ("vs_light_slab", "fs"),
            ("vs_polygon", "fs_polygon"),
        ],
        per_slice: true,
        textures: 2,
        buffer: false,
        alone: false,
        boxes: false,
    },
    Pipelines {
        pass: "LightAttenuate { occluders, soft }",
        shader: "compositor/light_attenuate.wgsl",
        entries: &[("vs", "fs_soft"), ("vs_polygon", "fs_polygon")],
        per_slice: true,
        textures: 3,
        buffer: false,
        alone: false,
        boxes: false,
    },
    Pipelines {
        pass: "SurfaceShade",
        shader: "compositor/surface_shade.wgsl",
        entries: &[("vs", "fs")],
        per_slice: false,
        textures: 9,
        buffer: false,
        alone: false,
        boxes: false,
    },
    Pipelines {
        pass: "Resolve",
        shader: "compositor/resolve.wgsl",
        entries: &[("vs", "fs")],
        per_slice: false,
        textures: 1,
        buffer: true,
        alone: false,
        boxes: false,
    },
    Pipelines {
        pass: "LightSum",
        shader: "compositor/light_sum.wgsl",
        entries: &[("vs", "fs")],
        per_slice: false,
        textures: 1,
        buffer: false,
        alone: false,
        boxes: false,
    },
    Pipelines {
        pass: "EyeComposite { stop }",
        shader: "compositor/eye_stop.wgsl",
        entries: &[("vs_stop", "fs_stop")],
        per_slice: true,
        textures: 1,
        buffer: false,
        alone: true,
        boxes: false,
    },
    Pipelines {
        pass: "EyeComposite { skip_empty }",
        shader: "compositor/eye_skip.wgsl",
        entries: &[("vs_box", "fs_box")],
        per_slice: true,
        textures: 0,
        buffer: false,
        alone: false,
        boxes: true,
    },
];

fn library() -> lightprop_gpu::ShaderLibrary {
    lightprop_kit::shader_library(lightprop_compositor::SHADERS)
}

#[test]
fn compositor_pipelines_fit_their_layouts() {
    let (scene, slice) = (scene_layout_entries(), slice_layout_entries());
    // Group 3: the feature blocks the passes bind where the pipeline has the feature.
    let blocks = feature_layout_entries(lightprop_slicing::features::BLOCKS);
    let mut errors = Vec::new();
    for (variant, modules) in ["features on", "features off"]
        .into_iter()
        .zip(feature_shader_variants())
    {
        let lib = library().with(&modules);
        for p in PIPELINES {
            let own = if p.boxes {
                lightprop_compositor::skip_layout_entries()
            } else {
                texture_layout_entries(p.textures, p.buffer)
            };
            let layouts = if p.alone {
                vec![Some(own.as_slice())]
            } else {
                vec![
                    Some(scene.as_slice()),
                    p.per_slice.then_some(slice.as_slice()),
                    Some(own.as_slice()),
                    Some(blocks.as_slice()),
                ]
            };
            for &entries in p.entries {
                if let Err(e) = check_bindings(&lib, p.shader, entries, &layouts) {
                    errors.push(format!("{} ({variant}): {e}", p.pass));
                }
            }
        }
    }
    assert!(errors.is_empty(), "{}", errors.join("\n"));
    // Every shader of the crate with entry points is one of the pipelines above.
    let checked: BTreeSet<&str> = PIPELINES.iter().map(|p| p.shader).collect();
    let shaders: BTreeSet<&str> = lightprop_compositor::SHADERS
        .iter()
        .filter(|(_, text)| lightprop_gpu::has_entry_point(text))
        .map(|(n, _)| *n)
        .collect();
    assert_eq!(checked, shaders);
}

#[test]
fn resolve_with_a_texture_for_its_params_names_file_and_line() {
    let [_, off] = feature_shader_variants();
    let lib = library().with(&off);
    let (scene, own) = (scene_layout_entries(), texture_layout_entries(2, false));
    let err = check_bindings(
        &lib,
        "compositor/resolve.wgsl",
        ("vs", "fs"),
        &[Some(&scene), None, Some(&own)],
    )
    .unwrap_err()
    .to_string();
    let text = lightprop_compositor::SHADERS
        .iter()
        .find(|(n, _)| *n == "compositor/resolve.wgsl")
        .unwrap()
        .1;
    let line = text
        .lines()
        .position(|l| l.contains("var<storage, read> params"))
        .unwrap()
        + 1;
    assert!(
        err.contains(&format!("compositor/resolve.wgsl:{line}:"))
            && err.contains("@group(2) @binding(1) `params` is var<storage, read>")
            && err.contains("texture_2d<f32>"),
        "{err}"
    );
}
