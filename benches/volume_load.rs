//! Criterion bench `volume_load`: reading a 256^3 u16 big-endian NRRD (a Gaussian blob with
//! a little noise), raw and gzip-encoded, from the page cache into a density grid. Run:
//! `cargo bench --bench volume_load`.
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use flate2::Compression;
use flate2::write::GzEncoder;
use lightprop::scene::read_volume_file;
use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

const N: usize = 256;

fn voxels() -> Vec<u8> {
    (0..N * N * N)
        .flat_map(|i| {
            let (x, y, z) = (i % N, (i / N) % N, i / (N * N));
            let r2: f32 = [x, y, z].iter().map(|&c| (c as f32 - 128.0).powi(2)).sum();
            let v = (60000.0 * (-r2 / 4000.0).exp()) as u16 + (i % 7) as u16;
            v.to_be_bytes()
        })
        .collect()
}

/// Writes the file under target/ (never over anything the user made).
fn nrrd(encoding: &str, data: &[u8]) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/bench-data");
    std::fs::create_dir_all(&dir).expect("bench data folder");
    let path = dir.join(format!("volume_256_u16_{encoding}.nrrd"));
    let header = format!(
        "NRRD0004\ntype: uint16\ndimension: 3\nsizes: {N} {N} {N}\nendian: big\nencoding: {encoding}\n\n"
    );
    let mut file = std::fs::File::create(&path).expect("bench data file");
    file.write_all(header.as_bytes()).expect("header");
    file.write_all(data).expect("data");
    path
}

fn volume_load(c: &mut Criterion) {
    // criterion's HTML report plots need a font plotters knows (the charts' embedded one).
    lightprop::ablation::register_chart_font().expect("bench plots: font");
    let data = voxels();
    let mut gz = GzEncoder::new(Vec::new(), Compression::default());
    gz.write_all(&data).expect("gzip");
    let files = [
        ("raw", nrrd("raw", &data)),
        ("gzip", nrrd("gzip", &gz.finish().expect("gzip"))),
    ];
    let mut group = c.benchmark_group("volume_load");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(3))
        .throughput(Throughput::Elements((N * N * N) as u64));
    for (name, path) in &files {
        group.bench_function(format!("256^3 u16 {name}"), |b| {
            b.iter(|| read_volume_file(path, None).expect("load"))
        });
    }
    group.finish();
}

criterion_group!(benches, volume_load);
criterion_main!(benches);
