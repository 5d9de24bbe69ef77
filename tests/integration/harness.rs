//! Shared test plumbing: one GPU context per test binary, scene/pipeline builders, readback.
use lightprop::gpu::{AdapterChoice, GpuContext};
use lightprop::scene::Scene;
use lightprop::{PipelineFile, RenderOptions, RenderOutput, Renderer};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

/// The shared device, or `None` when the run asked to skip GPU tests. A skipped test says so:
/// it prints `SKIPPED <test>` and leaves its name in `target/skipped-gpu-tests/`, which
/// `.ci/run` refuses (libtest itself can only report it as passed).
pub fn gpu() -> Option<&'static GpuContext> {
    static GPU: OnceLock<Option<GpuContext>> = OnceLock::new();
    let gpu = GPU
        .get_or_init(|| {
            if std::env::var("LIGHTPROP_SKIP_GPU_TESTS").is_ok_and(|v| v == "1") {
                return None;
            }
            match GpuContext::new(&AdapterChoice::Auto) {
                Ok(g) => Some(g),
                Err(e) => panic!("GPU tests need an adapter: {e}"),
            }
        })
        .as_ref();
    if gpu.is_none() {
        record_skip("LIGHTPROP_SKIP_GPU_TESTS=1 skips the GPU tests");
    }
    gpu
}

/// Says that the running test is skipped and why, and leaves its name in
/// `target/skipped-gpu-tests/`, which `.ci/run` refuses.
pub fn record_skip(why: &str) {
    // libtest names each test's thread after the test.
    let test = std::thread::current()
        .name()
        .unwrap_or("unnamed test")
        .to_owned();
    eprintln!("SKIPPED {test}: {why}");
    let dir = root().join("target/skipped-gpu-tests");
    if std::fs::create_dir_all(&dir).is_ok() {
        let file: String = test
            .chars()
            .map(|c| if c.is_alphanumeric() { c } else { '_' })
            .collect();
        let _ = std::fs::write(dir.join(file), format!("{test}\n"));
    }
}

/// Serializes GPU work between tests: lavapipe already uses every core.
pub fn gpu_lock() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: Mutex<()> = Mutex::new(());
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

/// The workspace root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Parse a scene written in a test.
pub fn scene(text: &str) -> Scene {
    Scene::parse(text, "<test scene>", Path::new(".")).unwrap_or_else(|e| panic!("test scene: {e}"))
}

/// The hard-shadow pipeline with its slice spacing replaced (e.g. `Count(128)`).
pub fn pipeline(file: &str, spacing: &str) -> PipelineFile {
    let text = std::fs::read_to_string(root().join("pipelines").join(file)).expect("pipeline file");
    let text = text.replace("VoxelSpacing(1.0)", spacing);
    PipelineFile::parse(file, &text).unwrap_or_else(|e| panic!("{e}"))
}

/// Render a scene; returns the renderer (for resource readback) and the frame.
pub fn render(
    gpu: &GpuContext,
    scene: Scene,
    pipeline: &PipelineFile,
    size: (u32, u32),
) -> (Renderer, RenderOutput) {
    render_options(
        gpu,
        scene,
        pipeline,
        RenderOptions {
            size,
            keep_alive: vec!["light_next".into()],
            ..Default::default()
        },
    )
}

/// [`render`] with the renderer's options given.
pub fn render_options(
    gpu: &GpuContext,
    scene: Scene,
    pipeline: &PipelineFile,
    options: RenderOptions,
) -> (Renderer, RenderOutput) {
    let mut r = Renderer::new(gpu, scene, pipeline, options).unwrap_or_else(|e| panic!("{e}"));
    let out = r.render(gpu).unwrap_or_else(|e| panic!("{e}"));
    (r, out)
}

/// A 2D RGBA f32 texture read back, with its size.
pub struct Texels {
    pub width: u32,
    pub height: u32,
    pub data: Vec<f32>,
}

impl Texels {
    pub fn read(r: &Renderer, gpu: &GpuContext, name: &str, size: (u32, u32)) -> Texels {
        Texels {
            width: size.0,
            height: size.1,
            data: r.read(name, gpu).unwrap_or_else(|e| panic!("{e}")),
        }
    }

    /// Red channel at texel (x, y).
    pub fn red(&self, x: u32, y: u32) -> f32 {
        self.data[4 * (y * self.width + x) as usize]
    }

    /// Mean red over a (2r+1)^2 block centred on uv in [0,1]^2.
    pub fn mean_red_around(&self, uv: glam::Vec2, r: i32) -> f32 {
        let cx = (uv.x * self.width as f32) as i32;
        let cy = (uv.y * self.height as f32) as i32;
        let mut sum = 0.0;
        let mut n = 0;
        for y in cy - r..=cy + r {
            for x in cx - r..=cx + r {
                if x >= 0 && y >= 0 && (x as u32) < self.width && (y as u32) < self.height {
                    sum += self.red(x as u32, y as u32);
                    n += 1;
                }
            }
        }
        sum / n as f32
    }
}
