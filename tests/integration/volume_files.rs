//! File volumes on the GPU: the MRI head renders without NaN, gradient shading changes it only
//! when asked for, and native types upload in their own formats. A grid over the adapter's 3D
//! texture limit is rendered in bricks (bricks.rs).
use crate::harness::{gpu, gpu_lock, pipeline, render, root};
use lightprop::scene::Scene;
use lightprop::{RenderOptions, Renderer};
use std::path::{Path, PathBuf};

fn mri_scene(shading: Option<&str>) -> Scene {
    let path = root().join("scenes/mri_head.ron");
    let text = std::fs::read_to_string(&path).expect("scenes/mri_head.ron");
    let text = match shading {
        Some(s) => {
            let t = text.replacen("    )],", &format!("        shading: {s},\n    )],"), 1);
            assert_ne!(t, text, "the scene's volume list ends with `    )],`");
            t
        }
        None => text,
    };
    Scene::parse(&text, "scenes/mri_head.ron", &root().join("scenes"))
        .unwrap_or_else(|e| panic!("{e}"))
}

pub(crate) fn temp_dir(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("lightprop-it-volume-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// A scene with one raw volume of `dims` and `type` read from `file` in `dir`.
pub(crate) fn raw_scene(dir: &Path, file: &str, dims: (u32, u32, u32), ty: &str) -> Scene {
    Scene::parse(
        &format!(
            "Scene(camera: Perspective(eye: (0.5, 0.5, 4.0), target: (0.5, 0.5, 0.5), fov_y_deg: 30),
                   lights: [Directional(direction: (0, -1, 0), irradiance: (1, 1, 1))],
                   volumes: [Volume(bounds: (min: (0, 0, 0), max: (1, 1, 1)),
                                    data: Raw(path: \"{file}\", dims: {dims:?}, type: {ty}, normalize: TypeRange))])"
        ),
        "raw.ron",
        dir,
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn mri_head_renders_without_nan() {
    let Some(gpu) = gpu() else { return };
    let _g = gpu_lock();
    let (r, out) = render(
        gpu,
        mri_scene(None),
        &pipeline("volume_hard.ron", "VoxelSpacing(1.0)"),
        (128, 128),
    );
    let px = &out.hdr.data;
    assert!(
        px.iter().flatten().all(|v| v.is_finite()),
        "the head renders without NaN or Inf"
    );
    let lit = px.iter().filter(|p| p[0] > 0.1).count();
    assert!(
        lit > 128 * 128 / 10,
        "the head covers the image: {lit} bright pixels"
    );
    let u = &r.uploads()[0];
    let voxels = 128 * 128 * 16;
    match u.format {
        wgpu::TextureFormat::R16Unorm => assert!(u.converted.is_none()),
        wgpu::TextureFormat::R16Float => assert!(u.converted.is_some(), "a fallback is reported"),
        f => panic!("u16 uploaded as {f:?}"),
    }
    assert_eq!(u.bytes, 2 * voxels);
    println!(
        "MRI head on {}: {:?}, {} bytes",
        gpu.describe(),
        u.format,
        u.bytes
    );
}

#[test]
fn gradient_shading_changes_the_head_only_when_asked_for() {
    let Some(gpu) = gpu() else { return };
    let _g = gpu_lock();
    let p = pipeline("volume_hard.ron", "VoxelSpacing(1.0)");
    let size = (96, 96);
    let (_, off) = render(gpu, mri_scene(None), &p, size);
    let (_, on) = render(
        gpu,
        mri_scene(Some(
            "Gradient(diffuse: 0.6, specular: 0.3, shininess: 32.0, gain: 2.0)",
        )),
        &p,
        size,
    );
    let (_, zero) = render(gpu, mri_scene(Some("Gradient(gain: 0.0)")), &p, size);
    assert!(on.hdr.data.iter().flatten().all(|v| v.is_finite()));
    let changed = off
        .hdr
        .data
        .iter()
        .flatten()
        .zip(on.hdr.data.iter().flatten())
        .filter(|(a, b)| (*a - *b).abs() > 1e-3)
        .count();
    assert!(
        changed > 500,
        "gradient shading changes the image: {changed} channels differ"
    );
    let sum = |d: &[[f32; 3]]| d.iter().flatten().sum::<f32>();
    let brighter = sum(&on.hdr.data) - sum(&off.hdr.data);
    assert!(brighter > 0.0, "the term adds light: {brighter}");
    // Zero gain weighs every gradient by 0: exactly the unshaded image.
    assert_eq!(zero.hdr.data, off.hdr.data);
}

/// A raw type, its bytes, the formats it may upload as, and the note loading must give.
type UploadCase = (
    &'static str,
    Vec<u8>,
    &'static [wgpu::TextureFormat],
    Option<&'static str>,
);

#[test]
fn native_types_upload_in_their_own_formats() {
    let Some(gpu) = gpu() else { return };
    let _g = gpu_lock();
    let dir = temp_dir("formats");
    let dims = (4, 3, 2);
    let n = 24usize;
    let cases: [UploadCase; 4] = [
        (
            "U8",
            (0..n as u8).collect(),
            &[wgpu::TextureFormat::R8Unorm],
            None,
        ),
        (
            "I16",
            (0..n as i16)
                .flat_map(|v| (v * 1000 - 12000).to_le_bytes())
                .collect(),
            &[wgpu::TextureFormat::R16Unorm, wgpu::TextureFormat::R16Float],
            Some("int16 stored as u16"),
        ),
        (
            "F32",
            (0..n)
                .flat_map(|v| (v as f32 / n as f32).to_le_bytes())
                .collect(),
            &[wgpu::TextureFormat::R32Float, wgpu::TextureFormat::R16Float],
            None,
        ),
        (
            "F64",
            (0..n)
                .flat_map(|v| (v as f64 / n as f64).to_le_bytes())
                .collect(),
            &[wgpu::TextureFormat::R32Float, wgpu::TextureFormat::R16Float],
            Some("float64 stored as f32"),
        ),
    ];
    let p = pipeline("volume_hard.ron", "VoxelSpacing(1.0)");
    for (ty, bytes, formats, note) in cases {
        let file = format!("{ty}.raw");
        std::fs::write(dir.join(&file), bytes).unwrap();
        let r = Renderer::new(
            gpu,
            raw_scene(&dir, &file, dims, ty),
            &p,
            RenderOptions {
                size: (16, 16),
                ..Default::default()
            },
        )
        .unwrap_or_else(|e| panic!("{ty}: {e}"));
        let u = &r.uploads()[0];
        println!("{ty}: {:?}, {} bytes for {n} voxels", u.format, u.bytes);
        assert_eq!(u.bytes as usize % n, 0, "{ty}: whole bytes per voxel");
        assert!(
            formats.contains(&u.format),
            "{ty} uploaded as {:?}",
            u.format
        );
        let loaded = r.medium().volumes[0].source_note.as_deref();
        match note {
            Some(n) => assert!(
                loaded.is_some_and(|l| l.contains(n)),
                "{ty}: note {loaded:?}"
            ),
            None => assert!(loaded.is_none(), "{ty}: note {loaded:?}"),
        }
    }
}

/// An OpenVDB cloud shadows a floor mesh, and renders exactly as the same grid read from
/// NRRD (tests/data/vdb: cloud.vdb, and OpenVDB's own dense copy of it behind cloud.nhdr),
/// and to half precision as the grid saved as half floats (half.vdb).
#[test]
fn an_openvdb_cloud_shadows_a_mesh_as_its_nrrd_copy_does() {
    let Some(g) = gpu() else { return };
    let _lock = gpu_lock();
    let dir = root().join("tests/data/vdb");
    let scene = |volume: &str| {
        Scene::parse(
            &format!(
                "Scene(camera: Perspective(eye: (2.9, 1.6, 4.2), target: (1.1, -0.5, 1.7), fov_y_deg: 45),
                       lights: [Directional(direction: (0.3, -1, 0.2), irradiance: (2, 2, 2))],
                       volumes: [{volume}],
                       meshes: [Mesh(source: Plane(size: (3.0, 3.0)), transform: (translate: (1.1, -0.8, 1.7)),
                                     material: (albedo: (0.8, 0.8, 0.8)))])"
            ),
            "<vdb test>",
            &dir,
        )
        .unwrap_or_else(|e| panic!("{e}"))
    };
    let vdb = scene(
        "Volume(data: File(path: \"cloud.vdb\", grid: \"density\", normalize: TypeRange), transfer: (density_scale: 40.0))",
    );
    let nrrd = scene(
        "Volume(data: File(path: \"cloud.nhdr\", normalize: TypeRange), transfer: (density_scale: 40.0))",
    );
    // The floor alone: the same scene with the cloud made empty.
    let floor = scene(
        "Volume(data: File(path: \"cloud.vdb\", normalize: TypeRange), transfer: (density_scale: 0.0))",
    );
    let p = pipeline("mixed_hard.ron", "VoxelSpacing(1.0)");
    let (_, a) = render(g, vdb, &p, (64, 48));
    let (_, b) = render(g, nrrd, &p, (64, 48));
    let (_, f) = render(g, floor, &p, (64, 48));
    // The largest difference of any channel of any pixel.
    let max_diff = |p: &lightprop::metrics::HdrImage, q: &lightprop::metrics::HdrImage| {
        p.data
            .iter()
            .zip(&q.data)
            .map(|(x, y)| (0..3).map(|c| (x[c] - y[c]).abs()).fold(0.0f32, f32::max))
            .fold(0.0f32, f32::max)
    };
    let diff = max_diff(&a.hdr, &b.hdr);
    assert!(diff < 1e-5, "the VDB and its NRRD copy differ by {diff}");
    // The same grid saved as half floats: densities within 2^-11 relative, so each pixel
    // within 0.1% of the brightest (optical depths off by at most 5e-4 of themselves).
    let half = scene(
        "Volume(data: File(path: \"half.vdb\", normalize: TypeRange), transfer: (density_scale: 40.0))",
    );
    let (_, h) = render(g, half, &p, (64, 48));
    let peak = b.hdr.data.iter().map(|x| x[1]).fold(0.0f32, f32::max);
    let half_diff = max_diff(&h.hdr, &b.hdr);
    println!("half floats: max difference {half_diff:.2e} (peak {peak:.3})");
    assert!(
        half_diff < 1e-3 * peak,
        "the half-float VDB differs from its float copy by {half_diff} (peak {peak})"
    );
    // The cloud darkens the floor it shadows: pixels darker with shadows than without.
    let darker = a
        .hdr
        .data
        .iter()
        .zip(&f.hdr.data)
        .filter(|(x, y)| y[1] > 0.05 && x[1] < 0.7 * y[1])
        .count();
    assert!(darker > 60, "{darker} floor pixels in shadow");
}
