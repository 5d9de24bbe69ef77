//! The renderer's setters for interactive use (`set_camera`, `set_lights`, `set_transfer`,
//! `set_pipeline`, `set_size`) change what the next frame shows without reloading the scene:
//! each frame must be exactly the frame of a new renderer built for the changed state.

use crate::harness::{gpu, gpu_lock, pipeline, render, scene};
use lightprop::scene::{Scene, TransferFunction};
use lightprop::{PipelineFile, RenderOutput};

fn fresh(s: &Scene, p: &PipelineFile, size: (u32, u32)) -> RenderOutput {
    render(gpu().unwrap(), s.clone(), p, size).1
}

fn same(a: &RenderOutput, b: &RenderOutput, what: &str) {
    assert_eq!(a.hdr.width, b.hdr.width, "{what}");
    assert_eq!(a.hdr.height, b.hdr.height, "{what}");
    assert!(
        a.hdr.data == b.hdr.data,
        "{what}: the set frame is not the fresh renderer's"
    );
    assert_eq!(a.display, b.display, "{what}");
}

#[test]
fn each_setter_gives_the_frame_a_new_renderer_of_that_state_gives() {
    let Some(g) = gpu() else { return };
    let _lock = gpu_lock();
    let mut s = scene(lightprop::scene::DEFAULT_SCENE_RON);
    let hard = pipeline("mixed_hard.ron", "Count(40)");
    let soft = pipeline("mixed_soft_multiple.ron", "Count(40)");
    let (mut r, first) = render(g, s.clone(), &hard, (48, 40));
    same(&first, &fresh(&s, &hard, (48, 40)), "construction");

    // An oblique camera and a tilted light.
    let lightprop::scene::Camera::Perspective { eye, .. } = &mut s.camera else {
        panic!("the default scene's camera is perspective")
    };
    *eye = glam::Vec3::new(2.5, 1.7, -3.1);
    r.set_camera(s.camera.clone()).unwrap();
    same(
        &r.render(g).unwrap(),
        &fresh(&s, &hard, (48, 40)),
        "set_camera",
    );

    let tf = TransferFunction {
        extinction: vec![(0.0, 0.0), (0.3, 0.1), (1.0, 2.0)],
        albedo: vec![(0.0, glam::Vec3::new(0.9, 0.6, 0.4))],
        density_scale: 9.0,
    };
    r.set_transfer(g, 0, tf.clone()).unwrap();
    s.volumes[0].transfer = tf;
    let after_tf = r.render(g).unwrap();
    same(&after_tf, &fresh(&s, &hard, (48, 40)), "set_transfer");
    assert!(after_tf.hdr.data != first.hdr.data);

    r.set_pipeline(g, &soft).unwrap();
    same(
        &r.render(g).unwrap(),
        &fresh(&s, &soft, (48, 40)),
        "set_pipeline",
    );
    assert!(r.render(g).unwrap().scattering.is_some());

    r.set_size(g, (33, 57)).unwrap();
    same(
        &r.render(g).unwrap(),
        &fresh(&s, &soft, (33, 57)),
        "set_size",
    );

    // Back to the first pipeline: its prepared graph is reused, and nothing of the
    // scattering pipeline's frame data is left.
    r.set_size(g, (48, 40)).unwrap();
    r.set_pipeline(g, &hard).unwrap();
    let back = r.render(g).unwrap();
    same(&back, &fresh(&s, &hard, (48, 40)), "switching back");
    assert!(back.scattering.is_none());
}

#[test]
fn a_setter_that_fails_leaves_the_renderer_as_it_was() {
    let Some(g) = gpu() else { return };
    let _lock = gpu_lock();
    let s = scene(lightprop::scene::DEFAULT_SCENE_RON);
    let hard = pipeline("mixed_hard.ron", "Count(32)");
    let (mut r, first) = render(g, s.clone(), &hard, (40, 32));
    // A volume-only pipeline cannot show the scene's meshes.
    let e = r
        .set_pipeline(g, &pipeline("volume_hard.ron", "Count(32)"))
        .unwrap_err();
    assert!(e.to_string().contains("PolygonPrepass"), "{e}");
    let bad = TransferFunction {
        extinction: vec![],
        ..TransferFunction::default()
    };
    let e = r.set_transfer(g, 0, bad).unwrap_err();
    assert!(e.to_string().contains("volumes[0].transfer"), "{e}");
    let e = r
        .set_transfer(g, 9, TransferFunction::default())
        .unwrap_err();
    assert!(e.to_string().contains("volumes[9]"), "{e}");
    same(&r.render(g).unwrap(), &first, "after refused changes");
}

/// A transfer-function edit that fills bricks the old one left empty renders what a new
/// renderer of the new state renders: the classifier makes its occupied boxes again, so
/// neither slice skipping nor the eye pass's empty-space skipping drops the medium that is
/// now there.
#[test]
fn a_transfer_edit_that_fills_empty_bricks_is_rendered() {
    let Some(g) = gpu() else { return };
    let _lock = gpu_lock();
    let text = "Scene(
        camera: Perspective(eye: (1.3, 1.4, 3.4), target: (0.0, 0.35, 0.0), fov_y_deg: 42.0),
        lights: [Directional(direction: (-0.35, -0.8, -0.5), irradiance: (4.0, 4.0, 4.0))],
        volumes: [Volume(bounds: (min: (-1.0, -0.2, -0.8), max: (1.0, 0.9, 0.8)),
            data: Procedural((kind: Clouds(seed: 11, ellipsoids: 7, octaves: 3, disturbance: 0.5), resolution: (40, 24, 32))),
            transfer: (extinction: [(0.0, 0.0), (0.6, 0.0), (1.0, 1.0)], albedo: [(0.0, (0.9, 0.9, 0.9))], density_scale: 30.0))],
        background: (0.0, 0.0, 0.0))";
    let mut s = scene(text);
    let hard = pipeline("volume_hard.ron", "Count(40)");
    let (mut r, first) = render(g, s.clone(), &hard, (48, 40));
    let tf = TransferFunction {
        extinction: vec![(0.0, 0.0), (1.0, 1.0)],
        albedo: vec![(0.0, glam::Vec3::new(0.9, 0.9, 0.9))],
        density_scale: 30.0,
    };
    r.set_transfer(g, 0, tf.clone()).unwrap();
    s.volumes[0].transfer = tf;
    let after = r.render(g).unwrap();
    assert!(
        after.hdr.data != first.hdr.data,
        "the edit must change the image"
    );
    same(
        &after,
        &fresh(&s, &hard, (48, 40)),
        "set_transfer filling bricks",
    );
}
