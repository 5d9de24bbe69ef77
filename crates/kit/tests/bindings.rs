//! The frame constants of shaders/kit/frame.wgsl against their Rust `#[repr(C)]` mirrors
//! (naga's layouter: size, member order, offsets, sizes), the shared bindings against the
//! `scene`/`slice` layout entries, and a deliberate mismatch reported with file:line.
use lightprop_gpu::reflect::{BindingKind, compare_struct};
use lightprop_gpu::repr_c_fields;
use lightprop_kit::gpu::{
    FrameUniforms, MediumUniforms, MeshVertex, SliceUniforms, VolumeUniform, scene_layout_entries,
    slice_layout_entries,
};
use lightprop_kit::{self as kit, texture_layout_entries};
use std::mem::size_of;

/// The 1-based line of the first line of `text` containing `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).expect(needle) + 1
}

fn frame_text() -> &'static str {
    lightprop_kit::SHADERS
        .iter()
        .find(|(n, _)| *n == "kit/frame.wgsl")
        .unwrap()
        .1
}

#[test]
fn frame_structs_match_their_rust_types() {
    let [_, off] = kit::feature_shader_variants();
    let lib = lightprop_kit::shader_library(&[]).with(&off);
    let v = lib.validated("kit/frame.wgsl").unwrap();
    let r = v.reflect();
    let layout = |name| {
        r.struct_layout(name)
            .unwrap_or_else(|| panic!("no struct {name}"))
    };
    let checks = [
        compare_struct(
            &layout("Frame"),
            "FrameUniforms",
            size_of::<FrameUniforms>(),
            &repr_c_fields!(FrameUniforms {
                cam_pos,
                cam_right,
                cam_up,
                cam_fwd,
                axis,
                slices,
                light_pos,
                light_dir,
                light_color,
                spot,
                spot_right,
                spot_up,
                light_e1,
                light_e2,
                light_rect,
                light_size,
                image,
                background,
                ambient,
            }),
        ),
        compare_struct(
            &layout("VolumeParams"),
            "VolumeUniform",
            size_of::<VolumeUniform>(),
            &repr_c_fields!(VolumeUniform {
                box_min,
                box_max,
                table,
                shading,
                grid,
                brick,
                bricks,
                atlas
            }),
        ),
        // The bricked volumes' tables follow the uniforms in the buffer: the runtime array
        // `brick_table` of [u32; 2] entries (`MediumUniforms::brick_table`), whose struct size
        // naga gives with one entry, rounded to 16 bytes.
        compare_struct(
            &layout("MediumParams"),
            "MediumUniforms",
            (size_of::<MediumUniforms>() + size_of::<[u32; 2]>()).next_multiple_of(16),
            &{
                let mut fields = repr_c_fields!(MediumUniforms { count, volumes }).to_vec();
                fields.push(lightprop_gpu::reflect::RustField {
                    name: "brick_table",
                    offset: size_of::<MediumUniforms>(),
                    size: size_of::<[u32; 2]>(),
                });
                fields
            },
        ),
        compare_struct(
            &layout("Slice"),
            "SliceUniforms",
            size_of::<SliceUniforms>(),
            &repr_c_fields!(SliceUniforms {
                z,
                index,
                lo,
                hi,
                next,
                corners,
                polygon
            }),
        ),
        compare_struct(
            &layout("MeshVertex"),
            "MeshVertex",
            size_of::<MeshVertex>(),
            &repr_c_fields!(MeshVertex { position, normal }),
        ),
    ];
    let errors: Vec<String> = checks.into_iter().filter_map(Result::err).collect();
    assert!(errors.is_empty(), "{}", errors.join("\n"));
}

#[test]
fn a_struct_that_drifts_is_reported_with_file_and_line() {
    let [_, off] = kit::feature_shader_variants();
    let lib = lightprop_kit::shader_library(&[]).with(&off);
    let v = lib.validated("kit/frame.wgsl").unwrap();
    let slice = v.reflect().struct_layout("Slice").unwrap();
    // Rust side with `index` and `lo` swapped: same size, other names at those offsets.
    let mut fields = repr_c_fields!(SliceUniforms {
        z,
        index,
        lo,
        hi,
        next
    });
    fields.swap(1, 2);
    let err =
        compare_struct(&slice, "SliceUniforms", size_of::<SliceUniforms>(), &fields).unwrap_err();
    let at = format!(
        "kit/frame.wgsl:{}:",
        line_of(frame_text(), "struct Slice {")
    );
    assert!(err.starts_with(&at), "{err}");
    assert!(err.contains("WGSL `index`, Rust `lo`"), "{err}");
}

/// A shader using every shared binding of groups 0 and 1 and a pass's own group 2.
const PROBE: &str = "#include \"kit/frame.wgsl\"
@group(2) @binding(0) var light_in: texture_2d<f32>;
@group(2) @binding(1) var<storage, read> params: vec4f;

@vertex
fn vs(@builtin(vertex_index) vi: u32) -> FullscreenOut {
    let v = mesh_vertices[vi].position.w + mesh_materials[0].x + slice.z;
    return FullscreenOut(fullscreen_position(vi) * v);
}

@fragment
fn fs(@builtin(position) pos: vec4f) -> @location(0) vec4f {
    let x = eye_ray(pos.xy).origin;
    let s = sample_medium(x);
    let g = gradient_term(x, s.x, light_at(x).dir, -x);
    return vec4f(g, s.x) + light_buffer_lookup4(light_in, light_uv(x)) * params;
}
";

#[test]
fn shared_bindings_fit_the_scene_and_slice_layouts() {
    let [_, off] = kit::feature_shader_variants();
    let lib = lightprop_kit::shader_library(&[("test/probe.wgsl", PROBE)]).with(&off);
    let (scene, slice) = (scene_layout_entries(), slice_layout_entries());
    let own = texture_layout_entries(1, true);
    kit::check_bindings(
        &lib,
        "test/probe.wgsl",
        ("vs", "fs"),
        &[Some(&scene), Some(&slice), Some(&own)],
    )
    .unwrap();
    // What the probe really uses: every scene binding, the slice, both group-2 bindings.
    let v = lib.validated("test/probe.wgsl").unwrap();
    let used = v.reflect().bindings(&["vs", "fs"]).unwrap();
    let pairs = used.sampled;
    let used: Vec<(u32, u32)> = used.bindings.iter().map(|b| (b.group, b.binding)).collect();
    let mut expected: Vec<(u32, u32)> = scene.iter().map(|e| (0, e.binding)).collect();
    expected.extend([(1, 0), (2, 0), (2, 1)]);
    assert_eq!(used, expected);
    assert!(
        !pairs.is_empty(),
        "the volumes are sampled with linear_clamp"
    );
}

#[test]
fn a_wrong_binding_kind_is_an_error_naming_file_and_line() {
    let [_, off] = kit::feature_shader_variants();
    let lib = lightprop_kit::shader_library(&[("test/probe.wgsl", PROBE)]).with(&off);
    let (scene, slice) = (scene_layout_entries(), slice_layout_entries());
    // Group 2 with a texture where the shader reads a storage buffer.
    let own = texture_layout_entries(2, false);
    let err = kit::check_bindings(
        &lib,
        "test/probe.wgsl",
        ("vs", "fs"),
        &[Some(&scene), Some(&slice), Some(&own)],
    )
    .unwrap_err()
    .to_string();
    let at = format!(
        "test/probe.wgsl:{}:",
        line_of(PROBE, "var<storage, read> params")
    );
    assert!(err.contains(&at), "{err}");
    assert!(
        err.contains("@group(2) @binding(1) `params` is var<storage, read>")
            && err.contains("the layout entry is texture_2d<f32>"),
        "{err}"
    );

    // Group 0 given the slice layout: `frame` (binding 0) is a buffer in both, but every
    // other scene binding is missing; the errors name frame.wgsl's lines.
    let v = lib.validated("test/probe.wgsl").unwrap();
    let err = v
        .reflect()
        .check_bindings(&["vs", "fs"], &[Some(&slice), Some(&slice), Some(&own)])
        .unwrap_err();
    let volume0 = err
        .mismatches()
        .iter()
        .find(|m| m.name == "volume0")
        .expect("volume0 reported");
    assert_eq!(
        (volume0.at.file.as_str(), volume0.at.line),
        (
            "kit/frame.wgsl",
            line_of(frame_text(), "var volume0: texture_3d<f32>")
        )
    );
    assert!(matches!(volume0.shader_kind, BindingKind::Texture { .. }));
    assert!(volume0.layout_kind.is_none());
}
