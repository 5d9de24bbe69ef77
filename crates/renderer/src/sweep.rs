//! The GPU side of `lightprop sweep`: [`GpuBackend`] renders the sweep's configurations with
//! [`Renderer`] on one adapter for `lightprop_ablation::run`.

use crate::passes::PipelineFile;
use crate::renderer::{RenderOptions, Renderer, RendererError, check_supported, compile_pipeline};
use lightprop_ablation::{Backend, CheckFailure, Frame, Prepared};
use lightprop_gpu::GpuContext;
use lightprop_scene::Scene;

/// Renders sweep configurations on `gpu`.
pub struct GpuBackend<'g> {
    gpu: &'g GpuContext,
}

impl<'g> GpuBackend<'g> {
    /// A backend on this device.
    pub fn new(gpu: &'g GpuContext) -> Self {
        GpuBackend { gpu }
    }
}

struct PreparedRenderer<'g> {
    gpu: &'g GpuContext,
    renderer: Renderer,
    method: String,
}

impl Prepared for PreparedRenderer<'_> {
    fn method(&self) -> String {
        self.method.clone()
    }

    fn frame(&mut self) -> Result<Frame, String> {
        let out = self.renderer.render(self.gpu).map_err(|e| e.to_string())?;
        Ok(Frame {
            hdr: out.hdr,
            frame_ms: out.report.frame_ms,
            nodes: out
                .report
                .timings
                .iter()
                .map(|t| (t.node.clone(), t.gpu_ms))
                .collect(),
            memory_bytes: out.report.memory_bytes,
            slices: out.regions.slices.len() as u32,
            slice_spacing: f64::from(out.plan.spacing),
            light_size: self.renderer.light_size(),
        })
    }
}

impl Backend for GpuBackend<'_> {
    fn adapter(&self) -> String {
        self.gpu.describe()
    }

    fn check(&self, scene: &Scene, name: &str, text: &str) -> Result<(), CheckFailure> {
        let pipeline =
            PipelineFile::parse(name, text).map_err(|e| CheckFailure::Invalid(e.to_string()))?;
        let compiled = compile_pipeline(&pipeline, (64, 64), &[])
            .map_err(|e| CheckFailure::Invalid(e.to_string()))?;
        check_supported(scene, &pipeline.spec.name, &compiled).map_err(|e| match e {
            RendererError::Unsupported { what, .. } => CheckFailure::Unsupported(what),
            other => CheckFailure::Invalid(other.to_string()),
        })
    }

    fn prepare<'a>(
        &'a self,
        scene: &Scene,
        name: &str,
        text: &str,
        size: (u32, u32),
    ) -> Result<Box<dyn Prepared + 'a>, String> {
        let pipeline = PipelineFile::parse(name, text).map_err(|e| e.to_string())?;
        let renderer = Renderer::new(
            self.gpu,
            scene.clone(),
            &pipeline,
            RenderOptions {
                size,
                strict: false,
                keep_alive: Vec::new(),
                volume_bricks: Default::default(),
            },
        )
        .map_err(|e| e.to_string())?;
        Ok(Box::new(PreparedRenderer {
            gpu: self.gpu,
            renderer,
            method: pipeline.spec.name.clone(),
        }))
    }
}
