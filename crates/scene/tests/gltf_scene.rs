//! A glTF file's cameras and KHR_lights_punctual lights as the scene's
//! (tests/data/gltf/camera_lights.gltf, written by hand: a camera under a translated parent
//! node, a second camera turned to look along -X, a sun and a spot turned to shine down, a
//! point light).
use glam::Vec3;
use lightprop_scene::{Camera, Light, Scene};
use std::path::{Path, PathBuf};

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/gltf")
}

fn parse(fields: &str) -> Result<Scene, String> {
    Scene::parse(&format!("Scene({fields})"), "s.ron", &dir()).map_err(|e| e.to_string())
}

fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).abs().max_element() < 1e-5
}

#[test]
fn the_files_camera_and_lights_become_the_scenes() {
    let s = parse("gltf: (path: \"camera_lights.gltf\")").unwrap();
    let Camera::Perspective {
        eye,
        target,
        up,
        fov_y_deg,
    } = s.camera
    else {
        panic!("{:?}", s.camera)
    };
    // cameras[0] sits at (0, 0, 5) under a node at (0, 1, 0), looking along -Z.
    assert!(close(eye, Vec3::new(0.0, 1.0, 5.0)), "{eye}");
    assert!(close(target, Vec3::new(0.0, 1.0, 4.0)), "{target}");
    assert!(close(up, Vec3::Y));
    assert!((fov_y_deg - 0.9f32.to_degrees()).abs() < 1e-4);
    assert_eq!(s.lights.len(), 3);
    match &s.lights[0] {
        Light::Directional {
            direction,
            irradiance,
        } => {
            assert!(close(*direction, Vec3::NEG_Y), "{direction}");
            assert!(close(*irradiance, Vec3::new(3.0, 2.7, 2.4)), "{irradiance}");
        }
        other => panic!("{other:?}"),
    }
    match &s.lights[1] {
        Light::Point {
            position,
            intensity,
            falloff,
        } => {
            assert!(close(*position, Vec3::new(1.0, 2.0, 0.0)));
            assert!(close(*intensity, Vec3::splat(20.0)));
            assert!(falloff);
        }
        other => panic!("{other:?}"),
    }
    match &s.lights[2] {
        Light::Spot {
            position,
            direction,
            intensity,
            outer_deg,
            inner_deg,
            ..
        } => {
            assert!(close(*position, Vec3::new(0.0, 3.0, 0.0)));
            assert!(close(*direction, Vec3::NEG_Y), "{direction}");
            assert!(close(*intensity, Vec3::new(20.0, 20.0, 40.0)));
            assert!((outer_deg - 0.5f32.to_degrees()).abs() < 1e-4);
            assert!((inner_deg - 0.2f32.to_degrees()).abs() < 1e-4);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_scene_picks_the_camera_scales_the_lights_and_its_own_camera_wins() {
    let s =
        parse("gltf: (path: \"camera_lights.gltf\", camera: Some(1), light_scale: 0.5)").unwrap();
    let Camera::Perspective { eye, target, .. } = s.camera else {
        panic!()
    };
    assert!(close(eye, Vec3::new(5.0, 0.5, 0.0)), "{eye}");
    assert!(close(target, Vec3::new(4.0, 0.5, 0.0)), "{target}");
    let Light::Point { intensity, .. } = &s.lights[1] else {
        panic!()
    };
    assert!(close(*intensity, Vec3::splat(10.0)));
    let own = "camera: Perspective(eye: (0, 0, 9), target: (0, 0, 0), fov_y_deg: 30), \
               lights: [Directional(direction: (0, -1, 0), irradiance: (1, 1, 1))], \
               gltf: (path: \"camera_lights.gltf\", lights: false)";
    let s = parse(own).unwrap();
    assert!(close(s.camera.eye(), Vec3::new(0.0, 0.0, 9.0)));
    assert_eq!(s.lights.len(), 1);
    // The resolved scene written back renders alone: it names no glTF file.
    let text = ron::to_string(&s).unwrap();
    assert!(!text.contains("gltf"), "{text}");
}

#[test]
fn what_cannot_be_taken_says_why() {
    let e = parse("gltf: (path: \"camera_lights.gltf\", camera: Some(7))").unwrap_err();
    assert!(
        e.contains("no `cameras[7]`") && e.contains("2 camera"),
        "{e}"
    );
    let e = parse("gltf: (path: \"camera_lights.gltf\", light_scale: -1.0)").unwrap_err();
    assert!(e.contains("gltf.light_scale"), "{e}");
    let e =
        parse("lights: [Directional(direction: (0, -1, 0), irradiance: (1, 1, 1))]").unwrap_err();
    assert!(e.contains("camera") && e.contains("missing"), "{e}");
    let e = parse("gltf: (path: \"nowhere.glb\")").unwrap_err();
    assert!(e.contains("nowhere.glb"), "{e}");
}
