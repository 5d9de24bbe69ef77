//! Prepare: create the physical textures and buffers and call `Pass::prepare` once per node,
//! with wgpu errors captured in error scopes and reported per node.

use crate::compiled::{CompiledGraph, CompiledNode, PhysicalResource};
use crate::context::{ExternalLayouts, PrepareContext, SlotInfo};
use crate::error::{GraphError, Location};
use crate::execute::PreparedGraph;
use crate::resource::{Access, PhysicalDesc};
use crate::timing::GpuTimer;

/// A physical resource on the device.
#[derive(Debug)]
pub(crate) enum GpuResource {
    Texture {
        texture: wgpu::Texture,
        view: wgpu::TextureView,
    },
    Buffer(wgpu::Buffer),
}

/// Validation and out-of-memory error scopes around a piece of device work
/// (`lightprop_gpu::DeviceScopes`), reported per node.
pub(crate) struct ErrorScopes(lightprop_gpu::DeviceScopes);

impl ErrorScopes {
    pub fn push(device: &wgpu::Device) -> Self {
        ErrorScopes(lightprop_gpu::DeviceScopes::push(device))
    }

    /// Pops both scopes; an error names `context` at `location`.
    pub fn pop(self, location: &Location, context: &str) -> Result<(), GraphError> {
        match self.0.pop() {
            None => Ok(()),
            Some(error) => Err(GraphError::Device {
                location: location.clone(),
                context: context.into(),
                message: error.to_string().into(),
            }),
        }
    }
}

impl CompiledGraph {
    /// Creates the physical textures and buffers and calls `Pass::prepare` once per node,
    /// keeping the prepared passes.
    /// `externals` holds the bind group layouts of External resources, by resource name.
    pub fn prepare(
        self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        externals: &ExternalLayouts,
    ) -> Result<PreparedGraph, GraphError> {
        let gpu = self
            .physical
            .iter()
            .map(|p| create_physical(device, &self, p))
            .collect::<Result<Vec<GpuResource>, GraphError>>()?;
        self.check_accumulators(&gpu)?;
        let mut passes = Vec::with_capacity(self.nodes.len());
        for i in 0..self.nodes.len() {
            let slots: Vec<SlotInfo> = self.nodes[i]
                .bindings
                .iter()
                .map(|b| SlotInfo {
                    slot: b.slot,
                    modify: b.modify,
                    desc: self.resources[b.resource].desc,
                    resource: self.resources[b.resource].name.clone(),
                    resolved: self.resources[b.resource].resolved,
                })
                .collect();
            let CompiledNode {
                name,
                kind,
                location,
                pass,
                ..
            } = &self.nodes[i];
            let ctx = PrepareContext {
                device,
                queue,
                node: name,
                slots: &slots,
                layouts: externals,
                shaders: &self.shaders,
            };
            let scopes = ErrorScopes::push(device);
            let prepared = pass.prepare(&ctx);
            let captured = scopes.pop(location, &format!("preparing node `{name}` ({kind})"));
            passes.push(prepared.map_err(|error| GraphError::Prepare {
                location: location.clone(),
                node: name.as_str().into(),
                kind: kind.clone(),
                failure: error.kind,
                message: error.message.into(),
            })?);
            captured?;
        }
        Ok(PreparedGraph {
            graph: self,
            passes,
            gpu,
            timer: GpuTimer::default(),
            last_slice_count: 0,
            most_sweep_slices: 0,
        })
    }

    /// Accumulate targets are cleared with a render pass, so they must be colour-renderable.
    fn check_accumulators(&self, gpu: &[GpuResource]) -> Result<(), GraphError> {
        for node in &self.nodes {
            for binding in node
                .bindings
                .iter()
                .filter(|b| matches!(b.access, Access::Accumulate { .. }))
            {
                let Some(p) = self.resources[binding.resource].physical else {
                    continue;
                };
                let GpuResource::Texture { texture, .. } = &gpu[p] else {
                    continue;
                };
                let renderable = texture
                    .usage()
                    .contains(wgpu::TextureUsages::RENDER_ATTACHMENT)
                    && texture.format().has_color_aspect();
                if !renderable {
                    return Err(GraphError::Prepare {
                        location: node.location.clone(),
                        node: node.name.as_str().into(),
                        kind: node.kind.clone(),
                        failure: crate::pass::PassErrorKind::Input,
                        message: format!(
                            "slot `{}` accumulates into `{}` of format {:?}, which cannot be a \
                             colour render attachment on this device; the executor clears \
                             Accumulate textures with a render pass: declare a renderable format",
                            binding.slot,
                            self.resources[binding.resource].name,
                            texture.format()
                        )
                        .into(),
                    });
                }
            }
        }
        Ok(())
    }
}

/// Creates one physical texture or buffer, labelled with the logical resources it holds.
/// Textures get every copy/sample/render usage, plus storage where the device accepts it: the
/// guaranteed format features can promise more than a downlevel backend (GL) delivers, so a
/// texture the device rejects with storage is created again without it.
fn create_physical(
    device: &wgpu::Device,
    graph: &CompiledGraph,
    physical: &PhysicalResource,
) -> Result<GpuResource, GraphError> {
    let names: Vec<&str> = physical
        .residents
        .iter()
        .map(|&r| graph.resources[r].name.as_str())
        .collect();
    let label = format!("lightprop-frame-graph: {}", names.join(" + "));
    let context = format!("creating {} for `{}`", physical.desc, names.join("`, `"));
    let location = Location::in_file(&graph.file);
    let (format, dimension, size) = match physical.desc {
        PhysicalDesc::Texture {
            format,
            dimension,
            size,
        } => (format, dimension, size),
        PhysicalDesc::Buffer { size, usage } => {
            let scopes = ErrorScopes::push(device);
            let buffer = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(&label),
                size,
                usage,
                mapped_at_creation: false,
            });
            scopes.pop(&location, &context)?;
            return Ok(GpuResource::Buffer(buffer));
        }
    };
    let base = wgpu::TextureUsages::RENDER_ATTACHMENT
        | wgpu::TextureUsages::TEXTURE_BINDING
        | wgpu::TextureUsages::COPY_SRC
        | wgpu::TextureUsages::COPY_DST;
    let allowed = format
        .guaranteed_format_features(device.features())
        .allowed_usages;
    let storage = allowed & wgpu::TextureUsages::STORAGE_BINDING;
    let create = |usage| {
        let scopes = ErrorScopes::push(device);
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some(&label),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension,
            format,
            usage,
            view_formats: &[],
        });
        scopes.pop(&location, &context).map(|()| texture)
    };
    let texture = match create(base | storage) {
        Ok(texture) => texture,
        Err(_) if !storage.is_empty() => create(base).map_err(|e| not_renderable(e, format))?,
        Err(error) => return Err(not_renderable(error, format)),
    };
    let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
    Ok(GpuResource::Texture { texture, view })
}

/// Adds the fix to a texture-creation error where the adapter cannot render to `format`
/// (downlevel backends such as GL cannot render to 32-bit float formats).
fn not_renderable(error: GraphError, format: wgpu::TextureFormat) -> GraphError {
    match error {
        GraphError::Device {
            location,
            context,
            message,
        } if message.contains("RENDER_ATTACHMENT") => GraphError::Device {
            location,
            context,
            message: format!(
                "{message}\nthis adapter cannot render to {format:?}: give the buffer class \
                 that uses it another format in the pipeline file (`buffers: {{\"light\": \
                 (format: Rgba16Float)}}`), or use an adapter that can (Vulkan lavapipe: \
                 apt-get install mesa-vulkan-drivers)"
            )
            .into(),
        },
        other => other,
    }
}
