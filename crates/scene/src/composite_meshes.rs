//! Composite meshes for the paper's figure scenes: a mushroom, a dart, an airplane and a
//! desk. Each is one or more closed parts (parts may interpenetrate: a fin through a shaft),
//! wound counter-clockwise seen from outside, y up. Proportions are fixed fractions of the
//! given sizes.
use crate::mesh::TriMesh;
use crate::shapes::{cuboid, prism, revolve};
use glam::{Mat4, Vec2, Vec3};
use std::f32::consts::{FRAC_PI_2, PI, TAU};

/// Turns a mesh revolved around y so that its axis runs along z (+y goes to +z).
fn y_to_z() -> Mat4 {
    Mat4::from_rotation_x(FRAC_PI_2)
}

/// A mushroom resting on y = 0 around the y axis, `height` tall: a stem flaring slightly at
/// its foot, a domed cap of radius `cap_radius` with a rounded rim and an underside rising
/// to the stem. One revolved profile, so one closed surface.
pub fn mushroom(cap_radius: f32, stem_radius: f32, height: f32, segments: u32) -> TriMesh {
    let (r, s, h) = (cap_radius, stem_radius, height);
    let mut profile = vec![
        (1.25 * s, 0.0),
        (1.12 * s, 0.08 * h),
        (1.0 * s, 0.25 * h),
        (0.94 * s, 0.42 * h),
        (0.9 * s, 0.6 * h),
        (0.55 * r, 0.55 * h),
        (0.85 * r, 0.5 * h),
        (0.96 * r, 0.47 * h),
    ];
    // The dome: a quarter ellipse from the rim up to the apex on the axis.
    let steps = (segments / 3).max(4);
    profile.extend((0..=steps).map(|i| {
        let t = FRAC_PI_2 * i as f32 / steps as f32;
        (r * t.cos(), 0.5 * h + 0.5 * h * t.sin())
    }));
    revolve(&profile, segments)
}

/// A dart `length` long pointing along +z, centred at the origin: a revolved body (thin
/// shaft, knurled-looking barrel, collar and needle point) and `fins` flat flights at the
/// tail.
pub fn dart(length: f32, fins: u32, segments: u32) -> TriMesh {
    let l = length;
    let body = [
        (0.018, -0.5),
        (0.018, -0.14),
        (0.04, -0.1),
        (0.05, -0.06),
        (0.05, 0.1),
        (0.04, 0.14),
        (0.014, 0.17),
        (0.009, 0.2),
        (0.004, 0.46),
        (0.0, 0.5),
    ]
    .map(|(r, y)| (r * l, y * l));
    let mut mesh = revolve(&body, segments).transformed(y_to_z());
    // A flight: a kite in the plane of the axis, its root inside the shaft.
    let flight = [(0.0, -0.5), (0.1, -0.46), (0.1, -0.34), (0.0, -0.2)]
        .map(|(a, z)| Vec2::new(a * l, z * l));
    for k in 0..fins {
        let angle = TAU * k as f32 / fins as f32 + PI / 4.0;
        let radial = Vec3::new(angle.cos(), angle.sin(), 0.0);
        mesh.append(prism(&flight, radial, Vec3::Z, 0.006 * l));
    }
    mesh
}

/// A simple airliner, nose toward +z, `length` from tail to nose and `span` from wing tip to
/// wing tip, centred at the origin: a revolved fuselage, swept low wings, a tail plane and a
/// fin, and two engine pods under the wings.
pub fn airplane(span: f32, length: f32, segments: u32) -> TriMesh {
    let l = length;
    let fr = 0.055 * l;
    let fuselage = [
        (0.012 * l, -0.5 * l),
        (0.03 * l, -0.38 * l),
        (0.05 * l, -0.2 * l),
        (fr, -0.08 * l),
        (fr, 0.3 * l),
        (0.92 * fr, 0.38 * l),
        (0.7 * fr, 0.44 * l),
        (0.35 * fr, 0.485 * l),
        (0.0, 0.5 * l),
    ];
    let mut mesh = revolve(&fuselage, segments).transformed(y_to_z());
    // Planforms as (x, z), mirrored across x = 0: leading edge swept back from the root.
    let planform = |half_span: f32, root_le: f32, root_te: f32, sweep: f32, tip_chord: f32| {
        let tip_le = root_le - sweep;
        [
            Vec2::new(-half_span, tip_le),
            Vec2::new(0.0, root_le),
            Vec2::new(half_span, tip_le),
            Vec2::new(half_span, tip_le - tip_chord),
            Vec2::new(0.0, root_te),
            Vec2::new(-half_span, tip_le - tip_chord),
        ]
    };
    let wing = planform(0.5 * span, 0.12 * l, -0.16 * l, 0.12 * l, 0.1 * l);
    let wing_y = Vec3::new(0.0, -0.45 * fr, 0.0);
    mesh.append(
        prism(&wing, Vec3::X, Vec3::Z, 0.022 * l).transformed(Mat4::from_translation(wing_y)),
    );
    let tail = planform(0.17 * span, -0.33 * l, -0.48 * l, 0.08 * l, 0.06 * l);
    mesh.append(
        prism(&tail, Vec3::X, Vec3::Z, 0.012 * l).transformed(Mat4::from_translation(Vec3::new(
            0.0,
            0.2 * fr,
            0.0,
        ))),
    );
    // The fin, as (z, y): root inside the fuselage, tip swept back.
    let fin = [(-0.27, 0.0), (-0.47, 0.0), (-0.5, 0.22), (-0.42, 0.22)]
        .map(|(z, y)| Vec2::new(z * l, y * l));
    mesh.append(prism(&fin, Vec3::Z, Vec3::Y, 0.012 * l));
    for side in [-1.0f32, 1.0] {
        let pod = [
            (0.0, -0.09),
            (0.022, -0.08),
            (0.03, -0.03),
            (0.03, 0.06),
            (0.026, 0.08),
        ]
        .map(|(r, y)| (r * l, y * l));
        let at = Vec3::new(side * 0.16 * span, wing_y.y - 0.035 * l, 0.06 * l);
        mesh.append(
            revolve(&pod, segments.div_ceil(2).max(3))
                .transformed(Mat4::from_translation(at) * y_to_z()),
        );
    }
    mesh
}

/// A desk resting on y = 0, centred in x and z, front toward +z: `size` = (width, depth,
/// height). A top, four square legs and, when `drawer`, a drawer box under the right-hand
/// side of the top with a handle on its front.
pub fn desk(size: (f32, f32, f32), drawer: bool) -> TriMesh {
    let (w, d, h) = size;
    let top = 0.05 * h;
    let leg = 0.06 * w.min(d);
    let mut mesh = cuboid(Vec3::new(0.0, h - 0.5 * top, 0.0), Vec3::new(w, top, d));
    let leg_height = h - top;
    for (sx, sz) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
        let centre = Vec3::new(sx * (0.5 * w - leg), 0.5 * leg_height, sz * (0.5 * d - leg));
        mesh.append(cuboid(centre, Vec3::new(leg, leg_height, leg)));
    }
    if drawer {
        let dh = 0.2 * h;
        let box_size = Vec3::new(0.32 * w, dh, d - 3.0 * leg);
        let centre = Vec3::new(
            0.5 * w - 1.5 * leg - 0.5 * box_size.x,
            h - top - 0.5 * dh,
            0.0,
        );
        mesh.append(cuboid(centre, box_size));
        let handle = Vec3::new(0.25 * box_size.x, 0.12 * dh, 0.02 * d);
        let front = centre + Vec3::new(0.0, 0.0, 0.5 * box_size.z + 0.5 * handle.z);
        mesh.append(cuboid(front, handle));
    }
    mesh
}
