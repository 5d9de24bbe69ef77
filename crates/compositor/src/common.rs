//! Pieces every compositor pass uses: the fullscreen pipeline builder and texture bind groups.
use lightprop_frame_graph::{PassError, PrepareContext, RecordContext};

/// Layouts of groups 0 (external `scene`) and 1 (external `slice`, left empty for frame-level
/// passes); the pass's own inputs are group 2.
pub(crate) fn scene_layouts<'a>(
    ctx: &PrepareContext<'a>,
    with_slice: bool,
) -> Result<Vec<Option<&'a wgpu::BindGroupLayout>>, PassError> {
    let scene = ctx
        .external_layout("scene")
        .ok_or_else(|| PassError::new("the caller supplied no layout for external `scene`"))?;
    let slice =
        if with_slice {
            Some(ctx.external_layout("slice").ok_or_else(|| {
                PassError::new("the caller supplied no layout for external `slice`")
            })?)
        } else {
            None
        };
    Ok(vec![Some(scene), slice])
}

/// Group-2 layout of `n` unfilterable-float 2D textures, then optionally one constants buffer
/// (read-only storage, like the scene's constants: see `lightprop_slicing::gpu::CONSTANTS`).
pub(crate) fn texture_layout(
    device: &wgpu::Device,
    label: &str,
    n: u32,
    uniform: bool,
) -> wgpu::BindGroupLayout {
    let mut entries: Vec<wgpu::BindGroupLayoutEntry> = (0..n)
        .map(|binding| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable: false },
                view_dimension: wgpu::TextureViewDimension::D2,
                multisampled: false,
            },
            count: None,
        })
        .collect();
    if uniform {
        entries.push(wgpu::BindGroupLayoutEntry {
            binding: n,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: lightprop_slicing::gpu::CONSTANTS,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        });
    }
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(label),
        entries: &entries,
    })
}

/// A fullscreen-triangle pipeline from `shader` (entry points `vs` and `fs`).
pub(crate) fn fullscreen_pipeline(
    ctx: &PrepareContext<'_>,
    shader: &str,
    layouts: &[Option<&wgpu::BindGroupLayout>],
    targets: &[Option<wgpu::ColorTargetState>],
) -> Result<wgpu::RenderPipeline, PassError> {
    render_pipeline(ctx, shader, ("vs", "fs"), layouts, targets)
}

/// A render pipeline from `shader`'s (vertex, fragment) entry points, without vertex buffers
/// (fullscreen triangles, or mesh triangles pulled from the `scene` group's storage buffer),
/// culling nothing.
pub(crate) fn render_pipeline(
    ctx: &PrepareContext<'_>,
    shader: &str,
    (vs, fs): (&str, &str),
    layouts: &[Option<&wgpu::BindGroupLayout>],
    targets: &[Option<wgpu::ColorTargetState>],
) -> Result<wgpu::RenderPipeline, PassError> {
    let device = ctx.device();
    let module = crate::shader_library()
        .module(device, shader)
        .map_err(|e| PassError::new(format!("shader {shader}: {e}")))?;
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(ctx.node()),
        bind_group_layouts: layouts,
        immediate_size: 0,
    });
    Ok(
        device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(ctx.node()),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some(vs),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some(fs),
                compilation_options: Default::default(),
                targets,
            }),
            multiview_mask: None,
            cache: None,
        }),
    )
}

/// Whether `format` can be blended into on this device.
pub(crate) fn blendable(device: &wgpu::Device, format: wgpu::TextureFormat) -> bool {
    format
        .guaranteed_format_features(device.features())
        .flags
        .contains(wgpu::TextureFormatFeatureFlags::BLENDABLE)
}

/// Slots of the polygon prepass outputs a mixed-scene pass reads, in binding order after
/// its first input.
pub(crate) const SURFACE_INPUTS: [&str; 4] = [
    "gbuffer_position",
    "gbuffer_normal",
    "gbuffer_albedo",
    "light_depth",
];

/// Read slots of the prepass outputs ([`SURFACE_INPUTS`]), in the formats the prepass writes.
pub(crate) fn surface_slots() -> Vec<lightprop_frame_graph::Slot> {
    use lightprop_frame_graph::{ResourceDesc, SizeRule, Slot};
    let image = |format| ResourceDesc::Texture2d {
        format,
        size: SizeRule::Image { scale: 1.0 },
    };
    vec![
        Slot::read("gbuffer_position", image(wgpu::TextureFormat::Rgba32Float)),
        Slot::read("gbuffer_normal", image(wgpu::TextureFormat::Rgba16Float)),
        Slot::read("gbuffer_albedo", image(wgpu::TextureFormat::Rgba8Unorm)),
        depth_slot(),
    ]
}

/// The read slot of the prepass's light-depth map (its size is the prepass's parameter).
pub(crate) fn depth_slot() -> lightprop_frame_graph::Slot {
    use lightprop_frame_graph::{ResourceDesc, SizeRule, Slot};
    Slot::read(
        "light_depth",
        ResourceDesc::Texture2d {
            format: wgpu::TextureFormat::R32Float,
            size: SizeRule::AsWritten,
        },
    )
}

/// A group-2 bind group of the views of `slots` (and an optional uniform buffer after them).
pub(crate) fn texture_group(
    ctx: &RecordContext<'_>,
    layout: &wgpu::BindGroupLayout,
    slots: &[&str],
    uniform: Option<&wgpu::Buffer>,
) -> wgpu::BindGroup {
    let mut entries: Vec<wgpu::BindGroupEntry> = slots
        .iter()
        .enumerate()
        .map(|(i, s)| wgpu::BindGroupEntry {
            binding: i as u32,
            resource: wgpu::BindingResource::TextureView(ctx.view(s)),
        })
        .collect();
    if let Some(b) = uniform {
        entries.push(wgpu::BindGroupEntry {
            binding: slots.len() as u32,
            resource: b.as_entire_binding(),
        });
    }
    ctx.device().create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(ctx.node()),
        layout,
        entries: &entries,
    })
}

/// The `scene` and `slice` bind groups of this invocation, and the slice's dynamic offset.
pub(crate) fn scene_groups<'a>(
    ctx: &RecordContext<'a>,
) -> (&'a wgpu::BindGroup, Option<(&'a wgpu::BindGroup, u32)>) {
    let scene = ctx
        .external("scene")
        .bind_group
        .as_ref()
        .unwrap_or_else(|| panic!("external `scene` has no bind group"));
    let slice = ctx.slice().map(|s| {
        let data: &lightprop_slicing::gpu::FrameData = ctx.frame_data();
        let group = ctx
            .external("slice")
            .bind_group
            .as_ref()
            .unwrap_or_else(|| panic!("external `slice` has no bind group"));
        (group, data.slice_offset(s.index))
    });
    (scene, slice)
}

/// Begin a pass's single render pass over `targets` (view and load op each), carrying the
/// executor's timestamp writes so the node gets its GPU time.
pub(crate) fn begin_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    targets: &[(&wgpu::TextureView, wgpu::LoadOp<wgpu::Color>)],
    timestamps: Option<wgpu::RenderPassTimestampWrites<'_>>,
) -> wgpu::RenderPass<'e> {
    let attachments: Vec<Option<wgpu::RenderPassColorAttachment>> = targets
        .iter()
        .map(|(view, load)| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: *load,
                    store: wgpu::StoreOp::Store,
                },
            })
        })
        .collect();
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &attachments,
        depth_stencil_attachment: None,
        timestamp_writes: timestamps,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

/// The vertex ranges of semi-transparent triangles this slice invocation draws (none outside
/// the slice loop or where the slice's interval holds none).
pub(crate) fn slice_polygons<'a>(ctx: &RecordContext<'a>) -> Option<&'a [(u32, u32)]> {
    let data: &lightprop_slicing::gpu::FrameData = ctx.frame_data();
    ctx.slice()
        .and_then(|s| data.transparent.get(s.index as usize))
        .map(Vec::as_slice)
        .filter(|r| !r.is_empty())
}

/// Binds groups 0–2 and draws one slice: the fullscreen triangle with `slab`, then the
/// slice's semi-transparent triangles with `polygons` (when both exist).
pub(crate) fn draw_slice(
    pass: &mut wgpu::RenderPass<'_>,
    groups: (
        &wgpu::BindGroup,
        Option<(&wgpu::BindGroup, u32)>,
        &wgpu::BindGroup,
    ),
    slab: &wgpu::RenderPipeline,
    polygons: Option<(&wgpu::RenderPipeline, &[(u32, u32)])>,
) {
    let (scene, slice, inputs) = groups;
    pass.set_pipeline(slab);
    pass.set_bind_group(0, scene, &[]);
    if let Some((group, offset)) = slice {
        pass.set_bind_group(1, group, &[offset]);
    }
    pass.set_bind_group(2, inputs, &[]);
    pass.draw(0..3, 0..1);
    if let Some((pipeline, ranges)) = polygons {
        pass.set_pipeline(pipeline);
        for &(first, count) in ranges {
            pass.draw(first..first + count, 0..1);
        }
    }
}
