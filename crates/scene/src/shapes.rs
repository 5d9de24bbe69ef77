//! Procedural primitives in their local frame (y up). Two generators make most of them:
//! [`revolve`] sweeps a 2D profile around the y axis (sphere, cylinder, cone, torus, the
//! mushroom, the dart's body, the airplane's fuselage) and [`prism`] extrudes a convex
//! outline (fins, wings). Every solid is closed and wound counter-clockwise seen from
//! outside, with unit vertex normals.
use crate::mesh::TriMesh;
use glam::{Vec2, Vec3};
use std::f32::consts::TAU;

/// Profile corners sharper than this get split normals (a crease); gentler ones are
/// smoothed.
const CREASE_DEG: f32 = 60.0;

/// Sweep a profile of `(r, y)` points (`r >= 0`, distance from the y axis) once around the
/// y axis in `segments` steps (at least 3).
///
/// The profile should run counter-clockwise around the cross-section drawn with r to the
/// right and y up (the solid on the left of travel, e.g. bottom to top along the outside);
/// a clockwise profile is reversed. An end with `r > 0` is closed by a flat cap; an end on
/// the axis closes by itself. A profile whose last point equals its first is a closed loop
/// (a torus) and gets no caps. Corners sharper than 60 degrees keep separate normals on
/// each side, so a cylinder's rim is crisp and a sampled sphere is smooth.
pub fn revolve(profile: &[(f32, f32)], segments: u32) -> TriMesh {
    let segments = segments.max(3);
    let mut points: Vec<Vec2> = profile.iter().map(|&(r, y)| Vec2::new(r, y)).collect();
    let closed = points.len() > 3 && points.first() == points.last();
    if closed {
        points.pop();
    }
    if profile_area(&points, closed) < 0.0 {
        points.reverse();
    }
    points.dedup();
    let n = points.len();
    let edge_count = if closed { n } else { n.saturating_sub(1) };
    // Outward normal of each profile edge: to the right of travel for a counter-clockwise
    // profile. Zero for an edge along the axis (it sweeps no surface).
    let edge_normal: Vec<Vec2> = (0..edge_count)
        .map(|e| {
            let (p, q) = (points[e], points[(e + 1) % n]);
            if p.x <= 0.0 && q.x <= 0.0 {
                return Vec2::ZERO;
            }
            let d = q - p;
            Vec2::new(d.y, -d.x).normalize_or_zero()
        })
        .collect();
    let cos_crease = CREASE_DEG.to_radians().cos();
    let smooth = |a: Vec2, b: Vec2| {
        if a.dot(b) >= cos_crease {
            (a + b).normalize()
        } else {
            a
        }
    };
    // The normal edge `e` uses at its start (`end = false`) or end point.
    let normal_at = |e: usize, end: bool| -> Vec2 {
        let own = edge_normal[e];
        let point = points[(e + usize::from(end)) % n];
        let neighbour = match (end, closed) {
            (false, true) => Some(edge_normal[(e + n - 1) % n]),
            (true, true) => Some(edge_normal[(e + 1) % n]),
            (false, false) => e.checked_sub(1).map(|p| edge_normal[p]),
            (true, false) => edge_normal.get(e + 1).copied(),
        };
        match neighbour {
            Some(other) if other != Vec2::ZERO => smooth(own, other),
            // On the axis the surface continues in the mirrored edge (half a turn round).
            _ if point.x <= 0.0 => smooth(own, Vec2::new(-own.x, own.y)),
            _ => own,
        }
    };

    let mut mesh = TriMesh::default();
    let angle = |s: u32| ring_angle(s, segments);
    let step = TAU / segments as f32;
    for e in 0..edge_count {
        if edge_normal[e] == Vec2::ZERO {
            continue;
        }
        let (p0, p1) = (points[e], points[(e + 1) % n]);
        let (n0, n1) = (normal_at(e, false), normal_at(e, true));
        for s in 0..segments {
            let (a0, a1) = (angle(s), angle(s + 1));
            let mid = step * (s as f32 + 0.5);
            // A point on the axis is one vertex per wedge, its normal at the wedge's middle.
            let at = |p: Vec2, nrm: Vec2, angle: f32| {
                let angle = if p.x <= 0.0 { mid } else { angle };
                (swept(p, angle), swept(nrm, angle).normalize())
            };
            let a = at(p0, n0, a0);
            let b = at(p0, n0, a1);
            let c = at(p1, n1, a1);
            let d = at(p1, n1, a0);
            // An end on the axis collapses its side of the quad: keep the other triangle.
            if p0.x > 0.0 {
                mesh.push_triangle([a, c, b]);
            }
            if p1.x > 0.0 {
                mesh.push_triangle([a, d, c]);
            }
        }
    }
    if !closed && n > 0 {
        if points[0].x > 0.0 {
            cap(&mut mesh, points[0], segments, -1.0);
        }
        if points[n - 1].x > 0.0 {
            cap(&mut mesh, points[n - 1], segments, 1.0);
        }
    }
    mesh
}

/// Twice the signed area of the cross-section: the profile closed along the axis (open
/// profiles) or by itself (loops); positive when counter-clockwise.
fn profile_area(points: &[Vec2], closed: bool) -> f32 {
    let mut ring = points.to_vec();
    if !closed && let (Some(first), Some(last)) = (points.first(), points.last()) {
        ring.push(Vec2::new(0.0, last.y));
        ring.push(Vec2::new(0.0, first.y));
    }
    (0..ring.len())
        .map(|i| ring[i].perp_dot(ring[(i + 1) % ring.len()]))
        .sum()
}

/// The angle of step `s` of `segments` around the y axis; step `segments` is step 0 again,
/// so the seam's vertices match exactly.
fn ring_angle(s: u32, segments: u32) -> f32 {
    TAU * (s % segments) as f32 / segments as f32
}

/// A profile point (or normal) `(r, y)` turned by `angle` around the y axis.
fn swept(p: Vec2, angle: f32) -> Vec3 {
    Vec3::new(p.x * angle.cos(), p.y, p.x * angle.sin())
}

/// A flat disk closing the ring of radius `p.x` at height `p.y`, facing `side` * y.
fn cap(mesh: &mut TriMesh, p: Vec2, segments: u32, side: f32) {
    let normal = Vec3::Y * side;
    let centre = Vec3::new(0.0, p.y, 0.0);
    for s in 0..segments {
        let q0 = swept(p, ring_angle(s, segments));
        let q1 = swept(p, ring_angle(s + 1, segments));
        let (q0, q1) = if side < 0.0 { (q0, q1) } else { (q1, q0) };
        mesh.push_triangle([(centre, normal), (q0, normal), (q1, normal)]);
    }
}

/// A convex `outline` in the plane spanned by `u` and `v`, extruded `thickness` along
/// `u × v`, centred on that plane. The outline may run either way round.
pub fn prism(outline: &[Vec2], u: Vec3, v: Vec3, thickness: f32) -> TriMesh {
    let mut outline = outline.to_vec();
    let area: f32 = (0..outline.len())
        .map(|i| outline[i].perp_dot(outline[(i + 1) % outline.len()]))
        .sum();
    if area < 0.0 {
        outline.reverse();
    }
    let w = u.cross(v).normalize();
    let half = w * (thickness * 0.5);
    let at = |p: Vec2| u * p.x + v * p.y;
    let mut mesh = TriMesh::default();
    let n = outline.len();
    for i in 1..n.saturating_sub(1) {
        let [a, b, c] = [outline[0], outline[i], outline[i + 1]].map(at);
        mesh.push_triangle([(a + half, w), (b + half, w), (c + half, w)]);
        mesh.push_triangle([(a - half, -w), (c - half, -w), (b - half, -w)]);
    }
    for i in 0..n {
        let (p, q) = (at(outline[i]), at(outline[(i + 1) % n]));
        let side = (q - p).cross(w).normalize();
        mesh.push_quad([p - half, q - half, q + half, p + half], side);
    }
    mesh
}

/// An axis-aligned box of edge lengths `size` centred at `centre`.
pub fn cuboid(centre: Vec3, size: Vec3) -> TriMesh {
    let h = size * 0.5;
    let mut m = TriMesh::default();
    for axis in 0..3 {
        for sign in [-1.0f32, 1.0] {
            let mut n = Vec3::ZERO;
            n[axis] = sign;
            let a = (axis + 1) % 3;
            let b = (axis + 2) % 3;
            let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(su, sv)| {
                let mut p = centre;
                p[axis] += sign * h[axis];
                p[a] += su * h[a];
                p[b] += sv * h[b] * sign;
                p
            });
            m.push_quad(corners, n);
        }
    }
    m
}

/// A `size.0` by `size.1` rectangle in the xz plane centred at the origin, facing +y.
pub fn plane(size: (f32, f32)) -> TriMesh {
    let (hx, hz) = (size.0 * 0.5, size.1 * 0.5);
    let mut m = TriMesh::default();
    m.push_quad(
        [
            Vec3::new(-hx, 0.0, -hz),
            Vec3::new(-hx, 0.0, hz),
            Vec3::new(hx, 0.0, hz),
            Vec3::new(hx, 0.0, -hz),
        ],
        Vec3::Y,
    );
    m
}

/// A disk in the xz plane centred at the origin, facing +y.
pub fn disk(radius: f32, segments: u32) -> TriMesh {
    let mut m = TriMesh::default();
    cap(&mut m, Vec2::new(radius, 0.0), segments, 1.0);
    m
}

/// A sphere centred at the origin: `segments` around, `segments / 2` from pole to pole.
pub fn sphere(radius: f32, segments: u32) -> TriMesh {
    let rings = (segments / 2).max(2);
    let profile: Vec<(f32, f32)> = (0..=rings)
        .map(|i| {
            let theta = std::f32::consts::PI * i as f32 / rings as f32;
            // The poles exactly on the axis (sin(pi) is not quite 0 in f32).
            let r = if i == 0 || i == rings {
                0.0
            } else {
                radius * theta.sin()
            };
            (r, -radius * theta.cos())
        })
        .collect();
    revolve(&profile, segments)
}

/// A capped cylinder around the y axis, centred at the origin.
pub fn cylinder(radius: f32, height: f32, segments: u32) -> TriMesh {
    let h = height * 0.5;
    revolve(&[(radius, -h), (radius, h)], segments)
}

/// A cone around the y axis, base at `-height / 2`, apex at `+height / 2`.
pub fn cone(radius: f32, height: f32, segments: u32) -> TriMesh {
    let h = height * 0.5;
    revolve(&[(radius, -h), (0.0, h)], segments)
}

/// A torus around the y axis, centred at the origin: `segments` steps around the y axis,
/// `rings` around the tube.
pub fn torus(major: f32, minor: f32, segments: u32, rings: u32) -> TriMesh {
    let profile: Vec<(f32, f32)> = (0..=rings)
        .map(|i| {
            let t = TAU * (i % rings) as f32 / rings as f32;
            (major + minor * t.cos(), minor * t.sin())
        })
        .collect();
    revolve(&profile, segments)
}
