use super::*;
use glam::Vec3;
use lightprop_scene::{Aabb, Camera, Light, Material, TriMesh};
use lightprop_slicing::{PlanInputs, SlicePlan, SliceSpacing};

/// Orthographic eye and directional light both looking down -z: the slice axis is -z, so
/// s.x = -z, and the unit box z in [-1, 1] gives slabs of 0.2 starting at s.x = -1.
fn setup() -> (Camera, SlicePlan) {
    let camera = Camera::Orthographic {
        eye: Vec3::new(0.0, 0.0, 10.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        height: 4.0,
    };
    let light = Light::Directional {
        direction: Vec3::new(0.0, 0.0, -1.0),
        irradiance: Vec3::ONE,
    };
    let plan = SlicePlan::new(&PlanInputs {
        camera: &camera,
        aspect: 1.0,
        light: &light,
        extent: unit_box(),
        voxel: Vec3::splat(0.1),
        spacing: SliceSpacing::Count(10),
    })
    .unwrap();
    assert!((plan.axis - Vec3::new(0.0, 0.0, -1.0)).length() < 1e-6);
    (camera, plan)
}

fn unit_box() -> Aabb {
    Aabb {
        min: Vec3::splat(-1.0),
        max: Vec3::splat(1.0),
    }
}

/// A triangle at depth s.x = `s` (z = -s), small and centred.
fn tri_at(s: f32) -> TriMesh {
    let z = -s;
    TriMesh {
        positions: vec![
            Vec3::new(-0.1, -0.1, z),
            Vec3::new(0.1, -0.1, z),
            Vec3::new(0.0, 0.1, z),
        ],
        normals: vec![Vec3::Z; 3],
        indices: vec![[0, 1, 2]],
    }
}

fn material(opacity: f32) -> Material {
    Material {
        albedo: Vec3::splat(0.5),
        opacity,
    }
}

fn frame(meshes: &ClusteredMeshes, occupied: &[Aabb], skip: bool) -> RegionPlan {
    let (camera, plan) = setup();
    classify_frame(&RegionInputs {
        plan: &plan,
        camera: &camera,
        image: (64, 64),
        occupied,
        volume_extent: occupied.iter().copied().reduce(|a, b| a.union(&b)),
        meshes,
        skip_empty: skip,
    })
}

#[test]
fn boundaries_are_half_open() {
    let slices = Some((0.0, 1.0));
    assert_eq!(
        classify((-2.0, 0.0), slices),
        Region::Before,
        "touching lo is region 1"
    );
    assert_eq!(classify((-2.0, 1e-6), slices), Region::Inside);
    assert_eq!(
        classify((1.0, 2.0), slices),
        Region::Inside,
        "touching hi is region 2"
    );
    assert_eq!(classify((1.0 + 1e-6, 2.0), slices), Region::After);
    assert_eq!(
        classify((5.0, 6.0), None),
        Region::Before,
        "no slices: all region 1"
    );
}

#[test]
fn a_cluster_straddling_the_volume_is_region_2() {
    // Medium only in s.x in [0.2, 0.6]: slices 6 and 7 run ([0.2, 0.6]).
    let occupied = [Aabb {
        min: Vec3::new(-1.0, -1.0, -0.6),
        max: Vec3::new(1.0, 1.0, -0.2),
    }];
    let mut long = tri_at(0.0);
    long.positions[2].z = -0.9; // spans s.x from 0.0 to 0.9
    let meshes = ClusteredMeshes::new(
        &[
            (long, material(1.0)),
            (tri_at(-0.5), material(1.0)),
            (tri_at(0.8), material(1.0)),
        ],
        64,
    );
    let r = frame(&meshes, &occupied, true);
    assert_eq!(r.slices.iter().map(|s| s.k).collect::<Vec<_>>(), vec![6, 7]);
    let by_mesh = |m: u32| {
        let i = meshes.clusters.iter().position(|c| c.mesh == m).unwrap();
        r.regions[i]
    };
    assert_eq!(by_mesh(0), Region::Inside);
    assert_eq!(by_mesh(1), Region::Before);
    assert_eq!(by_mesh(2), Region::After);
    assert_eq!(r.counts.triangles, [1, 1, 1]);
    assert_eq!(r.skipped, 8);
    let (lo, hi) = r.surface_range().unwrap();
    assert!(
        (lo - 0.2).abs() < 1e-5 && (hi - 0.6).abs() < 1e-5,
        "{lo} {hi}"
    );
}

#[test]
fn a_polygon_coplanar_with_a_slice_or_a_slab_boundary_belongs_to_one_slice() {
    let (_, plan) = setup();
    let occupied = [unit_box()];
    // On slice 3's plane, and exactly on the boundary between slabs 4 and 5.
    for (s, k) in [(plan.z(3), 3u32), (plan.z(4) + 0.5 * plan.spacing, 4)] {
        let meshes = ClusteredMeshes::new(&[(tri_at(s), material(0.5))], 64);
        let r = frame(&meshes, &occupied, true);
        let owners: Vec<u32> = r
            .slices
            .iter()
            .filter(|sl| sl.lo < s && s <= sl.hi)
            .map(|sl| sl.k)
            .collect();
        assert_eq!(owners, vec![k], "s.x = {s}");
        let drawn: Vec<u32> = r
            .slices
            .iter()
            .filter(|sl| !sl.transparent.is_empty())
            .map(|sl| sl.k)
            .collect();
        assert!(drawn.contains(&k), "slice {k} draws the polygon: {drawn:?}");
        // A plane exactly on the boundary touches both slabs' closed ranges; the fragment
        // test in the shader keeps it in one.
        assert!(drawn.len() <= 2, "{drawn:?}");
    }
}

#[test]
fn degenerate_triangles_are_dropped_and_do_not_widen_bounds() {
    let mut m = tri_at(0.0);
    m.positions.extend([
        Vec3::new(5.0, 5.0, 5.0),
        Vec3::new(5.0, 5.0, 5.0),
        Vec3::new(6.0, 6.0, 6.0),
    ]);
    m.positions
        .extend([Vec3::new(0.0, 0.0, f32::NAN), Vec3::X, Vec3::Y]);
    m.normals.resize(m.positions.len(), Vec3::Z);
    m.indices.push([3, 4, 5]); // two equal corners: no area
    m.indices.push([6, 7, 8]); // NaN corner
    let meshes = ClusteredMeshes::new(&[(m, material(1.0))], 64);
    assert_eq!(meshes.degenerate, 2);
    assert_eq!(meshes.triangles(), 1);
    assert!(meshes.bounds().unwrap().max.x < 1.0);
    assert!(
        is_degenerate(Vec3::ZERO, Vec3::X, Vec3::X * 2.0),
        "collinear"
    );
    assert!(!is_degenerate(Vec3::ZERO, Vec3::X, Vec3::Y));
}

#[test]
fn a_mesh_behind_the_camera_casts_shadows_but_touches_no_pixel() {
    // Behind the orthographic eye at z = 10, yet inside the slices' s range? No: s.x = -z,
    // so z = 11 is s.x = -11, region 1. It must not widen any slice's eye rectangle.
    let behind = tri_at(-11.0);
    let meshes = ClusteredMeshes::new(&[(behind, material(1.0))], 64);
    let occupied = [Aabb {
        min: Vec3::new(-0.1, -0.1, -0.1),
        max: Vec3::new(0.1, 0.1, 0.1),
    }];
    let r = frame(&meshes, &occupied, true);
    assert_eq!(r.behind_camera, 1);
    assert_eq!(r.regions, vec![Region::Before]);
    for s in &r.slices {
        let [_, _, w, h] = s.eye_rect;
        assert!(
            w < 20 && h < 20,
            "rect {:?} is the small volume's",
            s.eye_rect
        );
    }
}

#[test]
fn empty_air_between_volumes_is_skipped_and_intervals_stay_contiguous() {
    let occupied = [
        Aabb {
            min: Vec3::new(-1.0, -1.0, 0.7),
            max: Vec3::new(1.0, 1.0, 0.95),
        },
        Aabb {
            min: Vec3::new(-1.0, -1.0, -0.95),
            max: Vec3::new(1.0, 1.0, -0.7),
        },
    ];
    let meshes = ClusteredMeshes::default();
    let r = frame(&meshes, &occupied, true);
    let ks: Vec<u32> = r.slices.iter().map(|s| s.k).collect();
    assert_eq!(ks, vec![0, 1, 8, 9]);
    for w in r.slices.windows(2) {
        assert_eq!(
            w[0].hi, w[1].lo,
            "no gap: surfaces in skipped air go to the next slice"
        );
    }
    let all = frame(&meshes, &occupied, false);
    assert_eq!(all.slices.len(), 10);
    assert_eq!(all.skipped, 0);
}

#[test]
fn opaque_polygons_alone_need_no_slices() {
    let meshes = ClusteredMeshes::new(&[(tri_at(0.0), material(1.0))], 64);
    let r = frame(&meshes, &[], true);
    assert!(r.slices.is_empty());
    assert_eq!(r.surface_range(), None);
    assert_eq!(
        r.regions,
        vec![Region::Before],
        "pure polygons are region 1"
    );
}

#[test]
fn clusters_are_spatially_coherent_and_cover_every_triangle() {
    // A 16x16 grid of triangles in 8 clusters of 64: each cluster's box is a fraction of
    // the grid's.
    let mut m = TriMesh::default();
    for j in 0..16 {
        for i in 0..16 {
            let b = m.positions.len() as u32;
            let o = Vec3::new(i as f32, j as f32, 0.0);
            m.positions
                .extend([o, o + Vec3::X * 0.9, o + Vec3::Y * 0.9]);
            m.normals.extend([Vec3::Z; 3]);
            m.indices.push([b, b + 1, b + 2]);
        }
    }
    let meshes = ClusteredMeshes::new(&[(m, material(1.0))], 32);
    assert_eq!(meshes.clusters.len(), 8);
    assert_eq!(meshes.triangles(), 256);
    let total: u32 = meshes.clusters.iter().map(|c| c.vertex_count).sum();
    assert_eq!(total, 768);
    for c in &meshes.clusters {
        let s = c.bounds.size();
        assert!(
            s.x * s.y <= 16.0 * 16.0 / 4.0,
            "cluster box {s} is not compact"
        );
    }
}

#[test]
fn light_depth_frame_covers_every_mesh() {
    let (_, plan) = setup();
    let bounds = Aabb {
        min: Vec3::new(-3.0, -2.0, -1.0),
        max: Vec3::new(3.0, 2.0, 1.0),
    };
    let f = light_depth_frame(&plan, &bounds);
    let e = f.rect_max - f.rect_min;
    assert!(
        e.x >= 4.0 - 1e-3 && e.y >= 4.0 - 1e-3 && e.max_element() >= 6.0 - 1e-3,
        "{e}"
    );
    assert!(f.z_lo < -1.0 && f.z_hi > 1.0);
}

/// Re-cutting the one-cluster-per-mesh upload gives what clustering the meshes directly at
/// that size gives: the same vertex buffer and the same clusters.
#[test]
fn rechunked_clusters_equal_direct_clustering() {
    let mut big = tri_at(0.0);
    for i in 1..40 {
        let t = tri_at(i as f32 * 0.1);
        let base = big.positions.len() as u32;
        big.positions.extend(t.positions);
        big.normals.extend(t.normals);
        big.indices
            .extend(t.indices.iter().map(|tri| tri.map(|v| v + base)));
    }
    let meshes = [(big, material(1.0)), (tri_at(2.0), material(0.5))];
    let uploaded = ClusteredMeshes::new(&meshes, u32::MAX);
    assert_eq!(uploaded.clusters.len(), 2);
    for per in [1, 7, 16, 64] {
        let direct = ClusteredMeshes::new(&meshes, per);
        let recut = uploaded.rechunk(per);
        assert_eq!(recut.vertices, direct.vertices, "{per} triangles a cluster");
        assert_eq!(recut.clusters, direct.clusters, "{per} triangles a cluster");
        assert_eq!(recut.opaque_vertices, direct.opaque_vertices);
    }
}
