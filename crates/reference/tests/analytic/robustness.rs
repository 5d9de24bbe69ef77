//! Dense media, determinism, budgets, the cache and the command-line helper.
use crate::common::{homogeneous, plane, run, scene};
use glam::Vec3;
use lightprop_reference::{
    Mode, ReferenceCache, ReferenceError, RenderCommand, RenderSettings, StopReason, render,
    render_command,
};
use lightprop_scene::{Aabb, Camera, Light, Medium, Scene};
use std::path::PathBuf;
use std::time::Duration;

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lightprop-reference-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A small mixed scene: cloud-free box medium over a plane, lit by a point and a rect light.
fn mixed_scene(sigma_t: f32) -> Scene {
    let mut s = scene(
        Camera::Perspective {
            eye: Vec3::new(0.0, 1.5, 4.0),
            target: Vec3::new(0.0, 0.3, 0.0),
            up: Vec3::Y,
            fov_y_deg: 40.0,
        },
        vec![
            Light::Point {
                position: Vec3::new(1.0, 3.0, 1.0),
                intensity: Vec3::splat(8.0),
                falloff: true,
            },
            Light::RectArea {
                center: Vec3::new(-1.0, 2.5, 0.0),
                direction: Vec3::NEG_Y,
                up: Vec3::Z,
                size: (0.5, 0.5),
                radiance: Vec3::splat(10.0),
            },
        ],
        vec![homogeneous(
            Aabb {
                min: Vec3::new(-0.5, 0.1, -0.5),
                max: Vec3::new(0.5, 1.1, 0.5),
            },
            sigma_t,
            Vec3::splat(0.9),
        )],
        vec![
            plane((4.0, 4.0), Vec3::ZERO, 0.7, 1.0),
            plane((0.6, 0.6), Vec3::new(0.8, 0.6, 0.3), 0.5, 0.5),
        ],
    );
    s.ambient = Vec3::splat(0.1);
    s.background = Vec3::splat(0.2);
    s.phase_g = 0.3;
    s
}

#[test]
fn optical_depth_1e4_renders_finite_in_both_modes() {
    // Optical depth 1e4 across the box: no NaN (run() asserts no non-finite samples), no
    // hang. The box must look like a dark-ish opaque blob, not like the background.
    let s = mixed_scene(1e4);
    for mode in [Mode::Single, Mode::Multiple] {
        let start = std::time::Instant::now();
        let out = run(
            &s,
            &RenderSettings {
                width: 24,
                height: 24,
                mode,
                spp: 4,
                ..RenderSettings::default()
            },
        );
        assert!(
            out.image
                .data
                .iter()
                .flatten()
                .all(|v| v.is_finite() && *v >= 0.0)
        );
        assert!(
            start.elapsed() < Duration::from_secs(15),
            "{mode}: {:?}",
            start.elapsed()
        );
    }
}

#[test]
fn same_seed_gives_the_same_image_on_any_thread_count() {
    let s = mixed_scene(2.0);
    let medium = Medium::from_scene(&s).unwrap();
    let settings = RenderSettings {
        width: 20,
        height: 14,
        mode: Mode::Multiple,
        spp: 4,
        seed: 9,
        ..RenderSettings::default()
    };
    let in_pool = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| render(&s, &medium, &settings, None).unwrap().image)
    };
    let one = in_pool(1);
    assert_eq!(one, in_pool(2));
    assert_eq!(one, in_pool(3));
    let other = render(
        &s,
        &medium,
        &RenderSettings {
            seed: 10,
            ..settings.clone()
        },
        None,
    )
    .unwrap()
    .image;
    assert_ne!(one, other);
}

#[test]
fn spp_time_and_error_budgets_stop_the_render() {
    let s = mixed_scene(2.0);
    let medium = Medium::from_scene(&s).unwrap();
    let base = RenderSettings {
        width: 16,
        height: 16,
        mode: Mode::Single,
        spp: 8,
        ..RenderSettings::default()
    };
    let out = render(&s, &medium, &base, None).unwrap();
    assert_eq!((out.spp_done, out.stopped_by), (8, StopReason::Samples));
    assert!(out.mean_rel_std_error > 0.0 && out.mean_rel_std_error.is_finite());
    assert!(out.paths_per_sec > 0.0);
    let timed = RenderSettings {
        spp: 1 << 30,
        time_budget: Some(Duration::from_millis(300)),
        ..base.clone()
    };
    let out = render(&s, &medium, &timed, None).unwrap();
    assert_eq!(out.stopped_by, StopReason::TimeBudget);
    assert!(out.elapsed < Duration::from_secs(3), "{:?}", out.elapsed);
    let target = RenderSettings {
        spp: 1 << 20,
        target_rel_error: Some(0.05),
        ..base
    };
    let out = render(&s, &medium, &target, None).unwrap();
    assert_eq!(out.stopped_by, StopReason::TargetError);
    assert!(out.mean_rel_std_error <= 0.05);
}

#[test]
fn bad_settings_are_errors_not_panics() {
    let s = mixed_scene(1.0);
    let medium = Medium::from_scene(&s).unwrap();
    for bad in [
        RenderSettings {
            width: 0,
            ..RenderSettings::default()
        },
        RenderSettings {
            spp: 0,
            ..RenderSettings::default()
        },
        RenderSettings {
            max_depth: 0,
            ..RenderSettings::default()
        },
        RenderSettings {
            target_rel_error: Some(-1.0),
            ..RenderSettings::default()
        },
    ] {
        let err = render(&s, &medium, &bad, None).unwrap_err();
        assert!(
            matches!(err, ReferenceError::InvalidSettings { .. }),
            "{err}"
        );
    }
}

#[test]
fn cache_hits_on_the_same_input_and_misses_on_a_different_one() {
    let dir = temp_dir("cache");
    let cache = ReferenceCache::new(&dir);
    let s = mixed_scene(2.0);
    let settings = RenderSettings {
        width: 12,
        height: 10,
        mode: Mode::Single,
        spp: 2,
        ..RenderSettings::default()
    };
    let key = ReferenceCache::key(&s, &settings).unwrap();
    assert_eq!(
        key,
        ReferenceCache::key(&s.clone(), &settings).unwrap(),
        "the key is stable"
    );
    assert_eq!(key.len(), 16);
    let first = cache.get_or_render(&s, &settings, None).unwrap();
    assert!(!first.from_cache);
    assert!(dir.join(format!("{key}.exr")).exists() && dir.join(format!("{key}.ron")).exists());
    let second = cache.get_or_render(&s, &settings, None).unwrap();
    assert!(second.from_cache);
    assert_eq!(second.image, first.image);
    assert_eq!(second.entry, first.entry);
    // Anything that changes the image changes the key.
    let mut brighter = s.clone();
    brighter.ambient = Vec3::splat(0.11);
    for other in [
        ReferenceCache::key(
            &s,
            &RenderSettings {
                seed: 1,
                ..settings.clone()
            },
        )
        .unwrap(),
        ReferenceCache::key(
            &s,
            &RenderSettings {
                mode: Mode::Multiple,
                ..settings.clone()
            },
        )
        .unwrap(),
        ReferenceCache::key(
            &s,
            &RenderSettings {
                spp: 3,
                ..settings.clone()
            },
        )
        .unwrap(),
        ReferenceCache::key(&brighter, &settings).unwrap(),
    ] {
        assert_ne!(other, key);
    }
    // A corrupt entry is a miss, re-rendered and rewritten.
    std::fs::write(dir.join(format!("{key}.ron")), "not ron").unwrap();
    let third = cache.get_or_render(&s, &settings, None).unwrap();
    assert!(!third.from_cache);
    assert_eq!(third.image, first.image);
    assert!(cache.get_or_render(&s, &settings, None).unwrap().from_cache);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn obj_bytes_are_part_of_the_cache_key() {
    let dir = temp_dir("obj");
    let obj = dir.join("tri.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 0 1\nf 1 2 3\n").unwrap();
    let text = "Scene(camera: Perspective(eye: (0, 2, 3), target: (0, 0, 0), fov_y_deg: 40),
        lights: [Point(position: (0, 2, 0), intensity: (1, 1, 1))],
        meshes: [Mesh(source: Obj(\"tri.obj\"), material: (albedo: (0.5, 0.5, 0.5)))])";
    let s = Scene::parse(text, "obj.ron", &dir).unwrap();
    let settings = RenderSettings {
        width: 8,
        height: 8,
        spp: 1,
        ..RenderSettings::default()
    };
    let k1 = ReferenceCache::key(&s, &settings).unwrap();
    std::fs::write(&obj, "v 0 0 0\nv 2 0 0\nv 0 0 1\nf 1 2 3\n").unwrap();
    let k2 = ReferenceCache::key(&s, &settings).unwrap();
    assert_ne!(k1, k2);
    std::fs::remove_file(&obj).unwrap();
    let err = ReferenceCache::key(&s, &settings).unwrap_err();
    assert!(err.to_string().contains("tri.obj"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// PLY bytes, and a glTF file's own and its external buffer's bytes, key the cache as OBJ
/// bytes do.
#[test]
fn ply_and_gltf_buffer_bytes_are_part_of_the_cache_key() {
    let dir = temp_dir("ply-gltf");
    let ply = dir.join("tri.ply");
    let tri_ply = |x: f32| {
        format!(
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
             property float z\nelement face 1\nproperty list uchar int vertex_indices\n\
             end_header\n0 0 0\n{x} 0 0\n0 0 1\n3 0 1 2\n"
        )
    };
    std::fs::write(&ply, tri_ply(1.0)).unwrap();
    let bin = dir.join("tri.bin");
    let tri_bin = |x: f32| -> Vec<u8> {
        [0.0f32, 0.0, 0.0, x, 0.0, 0.0, 0.0, 0.0, 1.0]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect()
    };
    std::fs::write(&bin, tri_bin(1.0)).unwrap();
    std::fs::write(
        dir.join("tri.gltf"),
        r#"{"asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
            "buffers": [{"uri": "tri.bin", "byteLength": 36}],
            "bufferViews": [{"buffer": 0, "byteLength": 36}],
            "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                           "min": [0, 0, 0], "max": [2, 0, 1]}]}"#,
    )
    .unwrap();
    let settings = RenderSettings {
        width: 8,
        height: 8,
        spp: 1,
        ..RenderSettings::default()
    };
    for (source, file) in [
        ("Ply(\"tri.ply\")", "tri.ply"),
        ("Gltf(\"tri.gltf\")", "tri.bin"),
    ] {
        let text = format!(
            "Scene(camera: Perspective(eye: (0, 2, 3), target: (0, 0, 0), fov_y_deg: 40),
                lights: [Point(position: (0, 2, 0), intensity: (1, 1, 1))],
                meshes: [Mesh(source: {source}, material: (albedo: (0.5, 0.5, 0.5)))])"
        );
        let s = Scene::parse(&text, "mesh.ron", &dir).unwrap();
        assert_eq!(s.meshes_world().unwrap()[0].0.indices.len(), 1, "{source}");
        let k1 = ReferenceCache::key(&s, &settings).unwrap();
        if file == "tri.ply" {
            std::fs::write(&ply, tri_ply(2.0)).unwrap();
        } else {
            std::fs::write(&bin, tri_bin(2.0)).unwrap();
        }
        let k2 = ReferenceCache::key(&s, &settings).unwrap();
        assert_ne!(k1, k2, "{source}: changing {file} changes the key");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn render_command_writes_exr_and_png_and_refuses_to_overwrite() {
    let dir = temp_dir("cli");
    let scene_path = dir.join("scene.ron");
    std::fs::write(
        &scene_path,
        "Scene(camera: Perspective(eye: (0, 2, 3), target: (0, 0, 0), fov_y_deg: 40),
            lights: [Point(position: (0, 2, 0), intensity: (3, 3, 3))],
            meshes: [Mesh(source: Plane(size: (2, 2)), material: (albedo: (0.5, 0.5, 0.5)))])",
    )
    .unwrap();
    let exr = dir.join("out/ref.exr");
    let cmd = RenderCommand {
        spp: 2,
        width: 16,
        height: 12,
        mode: Mode::Single,
        ..RenderCommand::new(&scene_path, &exr)
    };
    let summary = render_command(&cmd).unwrap();
    assert_eq!(summary.spp_done, 2);
    let img = lightprop_metrics::HdrImage::read_exr(&exr).unwrap();
    assert_eq!((img.width, img.height), (16, 12));
    assert!(img.mean()[0] > 0.0);
    let err = render_command(&cmd).unwrap_err();
    assert!(
        matches!(err, ReferenceError::OutputExists { .. }) && err.to_string().contains("ref.exr"),
        "{err}"
    );
    render_command(&RenderCommand {
        force: true,
        ..cmd.clone()
    })
    .unwrap();
    let png = dir.join("ref.png");
    render_command(&RenderCommand {
        output: png.clone(),
        ..cmd.clone()
    })
    .unwrap();
    assert_eq!(
        image::open(&png).unwrap().into_rgb8().dimensions(),
        (16, 12)
    );
    let err = render_command(&RenderCommand {
        output: dir.join("ref.jpg"),
        ..cmd.clone()
    })
    .unwrap_err();
    assert!(
        matches!(err, ReferenceError::UnsupportedOutput { .. }),
        "{err}"
    );
    let err = render_command(&RenderCommand {
        scene: dir.join("missing.ron"),
        force: true,
        ..cmd
    })
    .unwrap_err();
    assert!(err.to_string().contains("missing.ron"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
