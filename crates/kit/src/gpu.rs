//! GPU form of the frame: uniforms and bind groups every pass shares. Keep in sync with
//! `shaders/kit/frame.wgsl`.
use crate::bricks::{self, BrickError, BrickLayout, Bricking};
use bytemuck::{Pod, Zeroable};
use glam::Vec3;
use lightprop_gpu::{VolumeTexel, upload_2d_rgba8, upload_3d};
use lightprop_scene::{GridData, Light, MAX_VOLUMES, Medium, TransferFunction};

/// Entries per volume of the transfer-function table ([`tf_table`]).
pub const TF_TABLE_WIDTH: u32 = 4096;

/// Camera, light, slicing and light-buffer constants for one frame.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct FrameUniforms {
    /// xyz camera position; w = 1 for orthographic.
    pub cam_pos: [f32; 4],
    /// Camera right axis scaled by the image plane's half width; w = medium samples per slab
    /// (`SlicePlanner(slab_samples)`; 0 reads as 1).
    pub cam_right: [f32; 4],
    /// Camera up axis scaled by the image plane's half height.
    pub cam_up: [f32; 4],
    /// Camera forward axis; w = 1 with jittered slab offsets (`SlicePlanner(jitter: true)`).
    pub cam_fwd: [f32; 4],
    /// Slice axis s; w = slab spacing D.
    pub axis: [f32; 4],
    /// z of slice 0, slice count, order (+1 front to back, -1 back to front), light-plane z_ref.
    pub slices: [f32; 4],
    /// Light position; w = kind (0 directional, 1 point, 2 spot, 3 area as its centre).
    pub light_pos: [f32; 4],
    /// Propagation direction (directional), spot axis or emitter normal; w = 1 for 1/r^2.
    pub light_dir: [f32; 4],
    /// Irradiance, intensity, or radiance times area; w = an area light's area.
    pub light_color: [f32; 4],
    /// cos(outer), cos(inner), tan(outer), 1 when a projected texture is bound.
    pub spot: [f32; 4],
    pub spot_right: [f32; 4],
    pub spot_up: [f32; 4],
    pub light_e1: [f32; 4],
    pub light_e2: [f32; 4],
    /// Light-plane rectangle: uv_min.xy, 1 / (uv_max - uv_min).xy.
    pub light_rect: [f32; 4],
    /// Light-buffer texels: w, h, 1/w, 1/h.
    pub light_size: [f32; 4],
    /// Image pixels: w, h, 1/w, 1/h.
    pub image: [f32; 4],
    pub background: [f32; 4],
    /// Ambient radiance; w = Henyey-Greenstein g.
    pub ambient: [f32; 4],
}

/// One volume's box and transfer function.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct VolumeUniform {
    /// Box minimum; w = density scale.
    pub box_min: [f32; 4],
    pub box_max: [f32; 4],
    /// The volume's row of the transfer-function table ([`tf_table`]): the density at its
    /// first entry, entries per unit density over the table's span (0: one value), the
    /// extinction its 1 stands for (density scale applied), 0.
    pub table: [f32; 4],
    /// Gradient shading: diffuse, specular, shininess, gain (all zero: off).
    pub shading: [f32; 4],
    /// Voxels per axis; w = 1 for a bricked grid (0: one dense texture).
    pub grid: [u32; 4],
    /// Voxels a brick has per axis; w = the volume's first entry in the brick table.
    pub brick: [u32; 4],
    /// Bricks per axis.
    pub bricks: [u32; 4],
    /// Slots of the brick atlas per axis.
    pub atlas: [u32; 4],
}

/// All volumes of the medium. In the buffer the bricked volumes' tables follow it
/// (`brick_table` in frame.wgsl, [`MediumUniforms::brick_table`]).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct MediumUniforms {
    /// x = number of volumes, y = how many of them have gradient shading.
    pub count: [u32; 4],
    pub volumes: [VolumeUniform; MAX_VOLUMES],
}

/// Per-slice constants, one 256-byte-aligned record per slice in one buffer.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct SliceUniforms {
    /// Plane offset s.x of this slice.
    pub z: f32,
    /// The slice's index in the plan (invocations may skip empty slices).
    pub index: u32,
    /// Polygon fragments with lo < s.x <= hi composite at this slice: the slab, widened back
    /// over any skipped slices before it.
    pub lo: f32,
    pub hi: f32,
    /// Plane offset s.x of the next running slice (this one's plus the spacing for the last):
    /// where the light leaving this slice is next read.
    pub next: f32,
    /// Corners of `polygon` in use (0 to 6).
    pub corners: u32,
    pub _pad: [f32; 2],
    /// The slice plane's polygon inside the medium's non-empty bounds (padded by 1%), corners
    /// in order around it (xyz; w unused): where the eye and light passes can meet medium,
    /// which they draw as a triangle fan (`slab_fan_corner` in shaders/kit/fullscreen.wgsl).
    pub polygon: [[f32; 4]; 6],
}

impl SliceUniforms {
    /// Sets `polygon` and `corners` from a convex polygon's corners in any order.
    pub fn with_polygon(mut self, corners: &[Vec3], axis: Vec3) -> Self {
        let ordered = order_around(corners, axis);
        self.corners = ordered.len().min(6) as u32;
        for (d, p) in self.polygon.iter_mut().zip(&ordered) {
            *d = v4(*p, 1.0);
        }
        self
    }
}

/// The corners of a convex polygon in a plane of normal `axis`, in order around its centre
/// (duplicates closer than 1e-6 of its size dropped).
pub fn order_around(corners: &[Vec3], axis: Vec3) -> Vec<Vec3> {
    if corners.len() < 3 {
        return Vec::new();
    }
    let centre = corners.iter().copied().sum::<Vec3>() / corners.len() as f32;
    let (u, v) = axis.normalize_or(Vec3::Z).any_orthonormal_pair();
    let mut sorted: Vec<(f32, Vec3)> = corners
        .iter()
        .map(|&p| {
            let d = p - centre;
            (d.dot(v).atan2(d.dot(u)), p)
        })
        .collect();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let size = corners
        .iter()
        .map(|p| (*p - centre).length())
        .fold(0.0f32, f32::max);
    let mut out: Vec<Vec3> = Vec::with_capacity(sorted.len());
    for (_, p) in sorted {
        if out.last().is_none_or(|q| (*q - p).length() > 1e-6 * size) {
            out.push(p);
        }
    }
    if out.len() > 1 && (out[0] - out[out.len() - 1]).length() <= 1e-6 * size {
        out.pop();
    }
    if out.len() < 3 { Vec::new() } else { out }
}

/// `v` and `w` as a WGSL `vec4f`.
pub fn v4(v: Vec3, w: f32) -> [f32; 4] {
    [v.x, v.y, v.z, w]
}

impl MediumUniforms {
    /// Pack every volume's box and transfer function.
    pub fn new(medium: &Medium) -> Self {
        let mut m = MediumUniforms::zeroed();
        m.count[0] = medium.volumes.len().min(MAX_VOLUMES) as u32;
        for (slot, v) in m.volumes.iter_mut().zip(&medium.volumes) {
            let tf = &v.transfer;
            slot.box_min = v4(v.bounds.min, tf.density_scale);
            slot.box_max = v4(v.bounds.max, 0.0);
            let (lo, hi) = tf_domain(tf);
            let inv = if hi > lo { 1.0 / (hi - lo) } else { 0.0 };
            slot.table = [lo, inv, tf.max_sigma_t(lo, hi), 0.0];
            if let Some(s) = &v.shading {
                slot.shading = s.params();
                m.count[1] += 1;
            }
            let d = v.grid.dims;
            slot.grid = [d.x, d.y, d.z, 0];
        }
        m
    }

    /// Marks the volumes `layouts` bricks (by slot) as bricked, their tables placed one after
    /// another as [`MediumUniforms::brick_table`] lays them out.
    pub fn with_bricks(mut self, layouts: &[Option<BrickLayout>]) -> Self {
        let mut first = 0u32;
        for (slot, layout) in self.volumes.iter_mut().zip(layouts) {
            if let Some(l) = layout {
                slot.grid[3] = 1;
                slot.brick = [l.brick[0], l.brick[1], l.brick[2], first];
                slot.bricks = [l.bricks[0], l.bricks[1], l.bricks[2], 0];
                slot.atlas = [l.slots[0], l.slots[1], l.slots[2], 0];
                first += l.count() as u32;
            }
        }
        self
    }

    /// The bricked volumes' tables, in slot order, as the buffer holds them after the
    /// uniforms; one zeroed entry when no volume is bricked (a storage array is never empty).
    pub fn brick_table(layouts: &[Option<BrickLayout>]) -> Vec<[u32; 2]> {
        let mut table: Vec<[u32; 2]> = layouts
            .iter()
            .flatten()
            .flat_map(|l| l.table.iter().copied())
            .collect();
        if table.is_empty() {
            table.push([0, 0]);
        }
        table
    }
}

/// The light kind the shaders see in `frame.light_pos.w` (and the `LIGHT_KIND` pipeline
/// constant): 0 directional, 1 point, 2 spot, 3 area.
pub fn light_kind(light: &Light) -> u32 {
    match light {
        Light::Directional { .. } => 0,
        Light::Point { .. } => 1,
        Light::Spot { .. } => 2,
        Light::RectArea { .. } | Light::DiskArea { .. } => 3,
    }
}

/// The densities a transfer function's table spans: from the first control point of either
/// curve to the last (both curves are clamped beyond their end points).
fn tf_domain(tf: &TransferFunction) -> (f32, f32) {
    let firsts = [
        tf.extinction.first().map(|p| p.0),
        tf.albedo.first().map(|p| p.0),
    ];
    let lasts = [
        tf.extinction.last().map(|p| p.0),
        tf.albedo.last().map(|p| p.0),
    ];
    let lo = firsts.into_iter().flatten().fold(f32::INFINITY, f32::min);
    let hi = lasts
        .into_iter()
        .flatten()
        .fold(f32::NEG_INFINITY, f32::max);
    if lo.is_finite() && hi.is_finite() && hi >= lo {
        (lo, hi)
    } else {
        (0.0, 0.0)
    }
}

/// The medium's transfer functions tabulated for the shaders (`tf_table` in
/// shaders/kit/frame.wgsl): one row of [`TF_TABLE_WIDTH`] RGBA entries per volume, entry
/// i at density `lo + i / (W - 1) (hi - lo)` over [`tf_domain`], holding the extinction over
/// the row's largest (r; so the f16 table keeps its relative precision at any scale) and
/// the albedo (gba). Read with linear filtering, a row reproduces the piecewise-linear
/// curves exactly but within the one entry that holds a control point, where it rounds the
/// corner over 1/4095 of the span. One lookup replaces the per-fragment walks over control
/// points.
pub fn tf_table(medium: &Medium) -> Vec<f32> {
    let w = TF_TABLE_WIDTH as usize;
    let mut out = vec![0.0; w * MAX_VOLUMES * 4];
    for (row, v) in out.chunks_mut(w * 4).zip(&medium.volumes) {
        tf_row(&v.transfer, row);
    }
    out
}

/// One volume's row of [`tf_table`] into `row` (4 values per entry).
fn tf_row(tf: &TransferFunction, row: &mut [f32]) {
    let w = row.len() / 4;
    let (lo, hi) = tf_domain(tf);
    let max = tf.max_sigma_t(lo, hi);
    for (i, e) in row.chunks_mut(4).enumerate() {
        let rho = lo + (hi - lo) * i as f32 / (w - 1) as f32;
        let sigma = if max > 0.0 {
            tf.sigma_t(rho) / max
        } else {
            0.0
        };
        let a = tf.albedo(rho);
        e.copy_from_slice(&[sigma, a.x, a.y, a.z]);
    }
}

/// One triangle corner of the scene's meshes, as the `scene` group's storage buffer holds
/// them: three consecutive vertices make a triangle (no index buffer).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct MeshVertex {
    /// World position; w = material index.
    pub position: [f32; 4],
    /// Unit shading normal; w unused.
    pub normal: [f32; 4],
}

/// The scene's triangles (opaque first, then semi-transparent; see the region classifier)
/// and their materials (albedo rgb, opacity).
#[derive(Clone, Copy, Debug, Default)]
pub struct MeshData<'a> {
    pub vertices: &'a [MeshVertex],
    pub materials: &'a [[f32; 4]],
}

/// How a volume grid was stored on the GPU, for the render summary.
#[derive(Clone, Debug, PartialEq)]
pub struct VolumeUpload {
    pub format: wgpu::TextureFormat,
    /// The texture's bytes (the atlas's, for a bricked grid).
    pub bytes: u64,
    /// Set when the grid's native type could not be kept (e.g. f32 without FLOAT32_FILTERABLE).
    pub converted: Option<String>,
    /// Set when the grid is stored in bricks ([`crate::bricks`]).
    pub bricked: Option<BrickedUpload>,
}

/// How a bricked grid was stored.
#[derive(Clone, Debug, PartialEq)]
pub struct BrickedUpload {
    /// Voxels a brick has per side.
    pub brick: u32,
    /// Bricks stored in the atlas, and bricks in all.
    pub stored: u32,
    pub total: usize,
    /// Bytes the grid would take as one dense texture.
    pub dense_bytes: u64,
    /// Why it is bricked: past the adapter's 3D texture limit, or asked for.
    pub past_limit: bool,
}

/// A scene the device could not store.
#[derive(Debug, thiserror::Error)]
pub enum SceneStorageError {
    #[error("volume {index} ({}x{}x{} voxels) cannot be stored in bricks: {source}", dims[0], dims[1], dims[2])]
    Bricks {
        index: usize,
        dims: [u32; 3],
        source: BrickError,
    },
    #[error(
        "volume {index} ({}x{}x{} voxels, {:.1} MiB as {format:?}): the device could not store \
         it ({message}); downsample the grid, or, where much of it is empty, store it in bricks \
         (`render --volume-bricks 16`)", dims[0], dims[1], dims[2], *bytes as f64 / (1u64 << 20) as f64
    )]
    Volume {
        index: usize,
        dims: [u32; 3],
        bytes: u64,
        format: wgpu::TextureFormat,
        message: String,
    },
    #[error(
        "the scene's meshes, constants and light texture: the device could not store them \
         ({message}); use smaller meshes or a smaller spot texture"
    )]
    Scene { message: String },
}

/// A brick atlas's texels, in the grid's texture format.
enum Atlas {
    U8(Vec<u8>),
    U16(Vec<u16>),
    F16(Vec<half::f16>),
    F32(Vec<f32>),
}

impl Atlas {
    /// Bricks `texel` (a grid of `dims` voxels) with bricks of `side` voxels within `limit`.
    fn new(
        texel: &VolumeTexel<'_>,
        dims: [u32; 3],
        side: u32,
        limit: u32,
    ) -> Result<(BrickLayout, Atlas), BrickError> {
        Ok(match texel {
            VolumeTexel::R8(v) => {
                let (l, a) = bricks::brick(v, dims, side, limit, |x| f32::from(x) / 255.0)?;
                (l, Atlas::U8(a))
            }
            VolumeTexel::R16Unorm(v) => {
                let (l, a) = bricks::brick(v, dims, side, limit, |x| f32::from(x) / 65535.0)?;
                (l, Atlas::U16(a))
            }
            VolumeTexel::R16Float(v) => {
                let (l, a) = bricks::brick(v, dims, side, limit, half::f16::to_f32)?;
                (l, Atlas::F16(a))
            }
            VolumeTexel::R32Float(v) => {
                let (l, a) = bricks::brick(v, dims, side, limit, |x| x)?;
                (l, Atlas::F32(a))
            }
        })
    }

    fn texel(&self) -> VolumeTexel<'_> {
        match self {
            Atlas::U8(v) => VolumeTexel::R8(v),
            Atlas::U16(v) => VolumeTexel::R16Unorm(v),
            Atlas::F16(v) => VolumeTexel::R16Float(v.into()),
            Atlas::F32(v) => VolumeTexel::R32Float(v),
        }
    }
}

/// GPU resources of a scene: uniforms, volume textures, sampler, projected-light texture,
/// and the bind group passes use as the external `scene` (group 0). The per-slice buffer is
/// the external `slice` (group 1, dynamic offset).
pub struct SceneGpu {
    pub frame_buffer: wgpu::Buffer,
    pub medium_buffer: wgpu::Buffer,
    pub slice_buffer: wgpu::Buffer,
    pub slice_stride: u32,
    pub scene_layout: wgpu::BindGroupLayout,
    pub slice_layout: wgpu::BindGroupLayout,
    pub scene_group: wgpu::BindGroup,
    pub slice_group: wgpu::BindGroup,
    pub uploads: Vec<VolumeUpload>,
    /// Each volume's bricks, where it is bricked.
    bricks: Vec<Option<BrickLayout>>,
    /// The [`tf_table`] texture, rewritten in place by [`SceneGpu::write_transfer`].
    tf_table: wgpu::Texture,
    _textures: Vec<wgpu::Texture>,
    _buffers: Vec<wgpu::Buffer>,
}

impl std::fmt::Debug for SceneGpu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SceneGpu")
            .field("uploads", &self.uploads)
            .finish()
    }
}

/// Binding of the mesh vertex storage buffer in the `scene` group.
pub const MESH_VERTEX_BINDING: u32 = 4 + MAX_VOLUMES as u32;
/// Binding of the material storage buffer in the `scene` group.
pub const MESH_MATERIAL_BINDING: u32 = 5 + MAX_VOLUMES as u32;
/// Binding of the transfer-function table ([`tf_table`]) in the `scene` group.
pub const TF_TABLE_BINDING: u32 = 6 + MAX_VOLUMES as u32;

/// How the frame, medium and slice constants (and every pass's own parameters) are bound:
/// read-only storage buffers. Mesa 22.3's lavapipe specialises a shader on the values of
/// uniform-buffer loads that decide branches, compiling a new variant at every draw that
/// rebinds them and never freeing it (1-2 MB per eye-composite draw); it leaves storage
/// buffers alone. Shaders declare them `var<storage, read>`.
pub const CONSTANTS: wgpu::BufferBindingType = wgpu::BufferBindingType::Storage { read_only: true };

/// Entries of the `scene` bind group's layout (group 0 of every pass): frame and medium
/// constants, the linear sampler, the volume textures, the projected-light texture and the
/// mesh buffers. [`scene_layout`] creates the layout from them; pipelines check their shaders'
/// bindings against them (`kit::render_pipeline`).
pub fn scene_layout_entries() -> Vec<wgpu::BindGroupLayoutEntry> {
    let vis =
        wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT | wgpu::ShaderStages::COMPUTE;
    let uniform = |binding| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: vis,
        ty: wgpu::BindingType::Buffer {
            ty: CONSTANTS,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    };
    let tex = |binding, dim| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: vis,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: true },
            view_dimension: dim,
            multisampled: false,
        },
        count: None,
    };
    let mut entries = vec![
        uniform(0),
        uniform(1),
        wgpu::BindGroupLayoutEntry {
            binding: 2,
            visibility: vis,
            ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
            count: None,
        },
    ];
    for i in 0..MAX_VOLUMES as u32 {
        entries.push(tex(3 + i, wgpu::TextureViewDimension::D3));
    }
    entries.push(tex(3 + MAX_VOLUMES as u32, wgpu::TextureViewDimension::D2));
    for binding in [MESH_VERTEX_BINDING, MESH_MATERIAL_BINDING] {
        entries.push(wgpu::BindGroupLayoutEntry {
            binding,
            visibility: vis,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only: true },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        });
    }
    entries.push(tex(TF_TABLE_BINDING, wgpu::TextureViewDimension::D2));
    entries
}

/// Layout of the `scene` bind group ([`scene_layout_entries`]).
pub fn scene_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("scene"),
        entries: &scene_layout_entries(),
    })
}

/// Entries of the `slice` bind group's layout (group 1 of per-slice passes): the slice
/// record, at a dynamic offset.
pub fn slice_layout_entries() -> Vec<wgpu::BindGroupLayoutEntry> {
    vec![wgpu::BindGroupLayoutEntry {
        binding: 0,
        visibility: wgpu::ShaderStages::VERTEX
            | wgpu::ShaderStages::FRAGMENT
            | wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: CONSTANTS,
            has_dynamic_offset: true,
            min_binding_size: wgpu::BufferSize::new(std::mem::size_of::<SliceUniforms>() as u64),
        },
        count: None,
    }]
}

/// Layout of the `slice` bind group ([`slice_layout_entries`]).
pub fn slice_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("slice"),
        entries: &slice_layout_entries(),
    })
}

fn volume_texel<'a>(
    data: &'a GridData,
    features: wgpu::Features,
    tmp: &'a mut Vec<f32>,
) -> (VolumeTexel<'a>, Option<String>) {
    match data {
        GridData::U8(v) => (VolumeTexel::R8(v), None),
        GridData::U16(v) if features.contains(wgpu::Features::TEXTURE_FORMAT_16BIT_NORM) => {
            (VolumeTexel::R16Unorm(v), None)
        }
        GridData::U16(v) => {
            tmp.extend(v.iter().map(|&x| x as f32 / 65535.0));
            (
                VolumeTexel::R16Float(tmp.iter().map(|&x| half::f16::from_f32(x)).collect()),
                Some("u16 stored as R16Float (adapter lacks TEXTURE_FORMAT_16BIT_NORM)".into()),
            )
        }
        GridData::F32(v) if features.contains(wgpu::Features::FLOAT32_FILTERABLE) => {
            (VolumeTexel::R32Float(v), None)
        }
        GridData::F32(v) => (
            VolumeTexel::R16Float(v.iter().map(|&x| half::f16::from_f32(x)).collect()),
            Some("f32 stored as R16Float (adapter lacks FLOAT32_FILTERABLE)".into()),
        ),
    }
}

/// The [`tf_table`] as a texture: Rgba32Float where the device filters it
/// (`FLOAT32_FILTERABLE`), else Rgba16Float (relative precision 5e-4).
fn upload_tf_table(device: &wgpu::Device, queue: &wgpu::Queue, medium: &Medium) -> wgpu::Texture {
    let full = device
        .features()
        .contains(wgpu::Features::FLOAT32_FILTERABLE);
    let tex = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("transfer-function table"),
        size: tf_table_extent(),
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: if full {
            wgpu::TextureFormat::Rgba32Float
        } else {
            wgpu::TextureFormat::Rgba16Float
        },
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    write_tf_table(queue, &tex, medium);
    tex
}

fn tf_table_extent() -> wgpu::Extent3d {
    wgpu::Extent3d {
        width: TF_TABLE_WIDTH,
        height: MAX_VOLUMES as u32,
        depth_or_array_layers: 1,
    }
}

/// Writes `medium`'s [`tf_table`] into `tex` in the texture's format (f32 or f16).
fn write_tf_table(queue: &wgpu::Queue, tex: &wgpu::Texture, medium: &Medium) {
    let full = tex.format() == wgpu::TextureFormat::Rgba32Float;
    let table = tf_table(medium);
    let half: Vec<half::f16>;
    let bytes: &[u8] = if full {
        bytemuck::cast_slice(&table)
    } else {
        half = table.iter().map(|&x| half::f16::from_f32(x)).collect();
        bytemuck::cast_slice(&half)
    };
    queue.write_texture(
        tex.as_image_copy(),
        bytes,
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(TF_TABLE_WIDTH * if full { 16 } else { 8 }),
            rows_per_image: Some(MAX_VOLUMES as u32),
        },
        tf_table_extent(),
    );
}

impl SceneGpu {
    /// Upload a scene's medium, projected-light texture and meshes, with room for the records
    /// of `MAX_SLICES` slices. A grid past the device's 3D texture limit, or every grid if
    /// `bricking` asks, is stored in bricks ([`crate::bricks`]).
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        medium: &Medium,
        spot_texture: Option<(u32, u32, &[u8])>,
        meshes: MeshData<'_>,
        bricking: Bricking,
    ) -> Result<SceneGpu, SceneStorageError> {
        let features = device.features();
        let limit = device.limits().max_texture_dimension_3d;
        let mut textures = Vec::new();
        let mut uploads = Vec::new();
        let mut layouts = Vec::new();
        for (i, v) in medium.volumes.iter().enumerate() {
            let mut tmp = Vec::new();
            let (texel, converted) = volume_texel(&v.grid.data, features, &mut tmp);
            let d = v.grid.dims;
            let dims = [d.x, d.y, d.z];
            let past_limit = d.max_element() > limit;
            let bytes_per = lightprop_gpu::bytes_per_texel(texel.format()).unwrap_or(4) as u64;
            let dense_bytes = dims.iter().map(|&n| n as u64).product::<u64>() * bytes_per;
            let side = match bricking {
                Bricking::Always(side) => Some(side),
                Bricking::Auto if past_limit => Some(bricks::DEFAULT_BRICK),
                Bricking::Auto => None,
            };
            // Each texture is made and written in error scopes: an allocation the device
            // refuses is this volume's error, not a panic in wgpu's default handler.
            let stored = |dims: [u32; 3], texel: &VolumeTexel<'_>, label: &str| {
                let (tex, error) =
                    lightprop_gpu::scoped(device, || upload_3d(device, queue, label, dims, texel));
                match error {
                    None => Ok(tex),
                    Some(e) => Err(SceneStorageError::Volume {
                        index: i,
                        dims,
                        bytes: dims.iter().map(|&n| n as u64).product::<u64>() * bytes_per,
                        format: texel.format(),
                        message: e.to_string(),
                    }),
                }
            };
            let (tex, layout) = match side {
                None => (stored(dims, &texel, &format!("volume{i}"))?, None),
                Some(side) => {
                    let (layout, atlas) =
                        Atlas::new(&texel, dims, side, limit).map_err(|source| {
                            SceneStorageError::Bricks {
                                index: i,
                                dims,
                                source,
                            }
                        })?;
                    drop(texel);
                    let tex = stored(
                        layout.atlas_dims(),
                        &atlas.texel(),
                        &format!("volume{i} bricks"),
                    )?;
                    (tex, Some(layout))
                }
            };
            let bytes = tex.width() as u64
                * tex.height() as u64
                * tex.depth_or_array_layers() as u64
                * bytes_per;
            uploads.push(VolumeUpload {
                format: tex.format(),
                bytes,
                converted,
                bricked: layout.as_ref().zip(side).map(|(l, brick)| BrickedUpload {
                    brick,
                    stored: l.stored,
                    total: l.count(),
                    dense_bytes,
                    past_limit,
                }),
            });
            layouts.push(layout);
            textures.push(tex);
        }
        // The rest of the scene's storage, in one pair of error scopes.
        let scopes = lightprop_gpu::DeviceScopes::push(device);
        let dummy3 = upload_3d(
            device,
            queue,
            "empty volume",
            [1, 1, 1],
            &VolumeTexel::R8(&[0]),
        );
        let (sw, sh, spix) = spot_texture.unwrap_or((1, 1, &[255, 255, 255, 255]));
        let spot = upload_2d_rgba8(device, queue, "spot texture", sw, sh, spix);
        let buffer = |label, size, usage| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage,
                mapped_at_creation: false,
            })
        };
        let uni = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST;
        let frame_buffer = buffer("frame", std::mem::size_of::<FrameUniforms>() as u64, uni);
        let brick_table = MediumUniforms::brick_table(&layouts);
        let head = std::mem::size_of::<MediumUniforms>() as u64;
        let medium_buffer = buffer(
            "medium",
            // The struct's size rounds to its 16-byte alignment, its runtime array included.
            (head + std::mem::size_of_val(brick_table.as_slice()) as u64).next_multiple_of(16),
            uni,
        );
        queue.write_buffer(
            &medium_buffer,
            0,
            bytemuck::bytes_of(&MediumUniforms::new(medium).with_bricks(&layouts)),
        );
        queue.write_buffer(&medium_buffer, head, bytemuck::cast_slice(&brick_table));
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("linear clamp"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            address_mode_w: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let scene_layout = scene_layout(device);
        let slice_layout = slice_layout(device);
        let views: Vec<wgpu::TextureView> = (0..MAX_VOLUMES)
            .map(|i| {
                textures
                    .get(i)
                    .unwrap_or(&dummy3)
                    .create_view(&Default::default())
            })
            .collect();
        let spot_view = spot.create_view(&Default::default());
        let mut entries = vec![
            wgpu::BindGroupEntry {
                binding: 0,
                resource: frame_buffer.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: medium_buffer.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: wgpu::BindingResource::Sampler(&sampler),
            },
        ];
        for (i, v) in views.iter().enumerate() {
            entries.push(wgpu::BindGroupEntry {
                binding: 3 + i as u32,
                resource: wgpu::BindingResource::TextureView(v),
            });
        }
        entries.push(wgpu::BindGroupEntry {
            binding: 3 + MAX_VOLUMES as u32,
            resource: wgpu::BindingResource::TextureView(&spot_view),
        });
        let storage = |label, bytes: &[u8]| {
            // Storage bindings may not be empty: keep at least one zeroed element.
            let size = (bytes.len() as u64).max(32).next_multiple_of(16);
            let b = buffer(
                label,
                size,
                wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            );
            if !bytes.is_empty() {
                queue.write_buffer(&b, 0, bytes);
            }
            b
        };
        let vertex_buffer = storage("mesh vertices", bytemuck::cast_slice(meshes.vertices));
        let material_buffer = storage("mesh materials", bytemuck::cast_slice(meshes.materials));
        entries.push(wgpu::BindGroupEntry {
            binding: MESH_VERTEX_BINDING,
            resource: vertex_buffer.as_entire_binding(),
        });
        entries.push(wgpu::BindGroupEntry {
            binding: MESH_MATERIAL_BINDING,
            resource: material_buffer.as_entire_binding(),
        });
        let table = upload_tf_table(device, queue, medium);
        let table_view = table.create_view(&Default::default());
        entries.push(wgpu::BindGroupEntry {
            binding: TF_TABLE_BINDING,
            resource: wgpu::BindingResource::TextureView(&table_view),
        });
        let scene_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("scene"),
            layout: &scene_layout,
            entries: &entries,
        });
        textures.push(dummy3);
        textures.push(spot);
        let limits = device.limits();
        let align = limits
            .min_uniform_buffer_offset_alignment
            .max(limits.min_storage_buffer_offset_alignment)
            .max(std::mem::size_of::<SliceUniforms>() as u32);
        // Room for the most slices a plan may have, so the bind group never changes.
        let (slice_buffer, slice_group) =
            Self::slice_resources(device, &slice_layout, align, crate::MAX_SLICES);
        if let Some(e) = scopes.pop() {
            return Err(SceneStorageError::Scene {
                message: e.to_string(),
            });
        }
        Ok(SceneGpu {
            frame_buffer,
            medium_buffer,
            slice_buffer,
            slice_stride: align,
            scene_layout,
            slice_layout,
            scene_group,
            slice_group,
            uploads,
            bricks: layouts,
            tf_table: table,
            _textures: textures,
            _buffers: vec![vertex_buffer, material_buffer],
        })
    }

    /// Whether any volume is stored in bricks (the shaders' `BRICKED` constant).
    pub fn bricked(&self) -> bool {
        self.bricks.iter().any(Option::is_some)
    }

    fn slice_resources(
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        stride: u32,
        n: u32,
    ) -> (wgpu::Buffer, wgpu::BindGroup) {
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("slices"),
            size: stride as u64 * n as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("slices"),
            layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &buffer,
                    offset: 0,
                    size: wgpu::BufferSize::new(std::mem::size_of::<SliceUniforms>() as u64),
                }),
            }],
        });
        (buffer, group)
    }

    /// Rewrites the medium's boxes and transfer functions (the `medium` uniforms and the
    /// transfer-function table) for `medium`, which must hold the same grids as the medium
    /// this scene was uploaded with: a transfer-function edit without a reload.
    pub fn write_transfer(&self, queue: &wgpu::Queue, medium: &Medium) {
        queue.write_buffer(
            &self.medium_buffer,
            0,
            bytemuck::bytes_of(&MediumUniforms::new(medium).with_bricks(&self.bricks)),
        );
        write_tf_table(queue, &self.tf_table, medium);
    }

    /// The buffers nodes write each frame, as frame data.
    pub fn frame_buffers(&self) -> GpuFrame {
        GpuFrame {
            frame_buffer: self.frame_buffer.clone(),
            slice_buffer: self.slice_buffer.clone(),
            slice_stride: self.slice_stride,
        }
    }
}

/// The uniform buffers of the frame (frame constants) and of the slices (one record per
/// running slice at `slice_stride`); the caller supplies them, the nodes that own each part
/// write it (SlicePlanner the frame constants, RegionClassifier the slice records). The
/// features' uniforms are not here: each feature's node writes its own block
/// (`kit::FeatureBlock`).
#[derive(Clone, Debug)]
pub struct GpuFrame {
    pub frame_buffer: wgpu::Buffer,
    pub slice_buffer: wgpu::Buffer,
    pub slice_stride: u32,
}

impl lightprop_frame_graph::Datum for GpuFrame {
    const PRODUCER: &'static str = "the renderer (SceneGpu::frame_buffers)";
}

impl GpuFrame {
    /// Writes the records of the slices that run, in order: invocation `i` of the slice loop
    /// reads `records[i]`. At most `MAX_SLICES` records fit.
    pub fn write_slices(&self, queue: &wgpu::Queue, records: &[SliceUniforms]) {
        if records.is_empty() {
            return;
        }
        let stride = self.slice_stride as usize;
        let n = records.len().min(crate::MAX_SLICES as usize);
        let mut bytes = vec![0u8; stride * n];
        for (i, rec) in records.iter().take(n).enumerate() {
            bytes[i * stride..i * stride + std::mem::size_of::<SliceUniforms>()]
                .copy_from_slice(bytemuck::bytes_of(rec));
        }
        queue.write_buffer(&self.slice_buffer, 0, &bytes);
    }

    /// Dynamic offset of slice invocation `k`'s record.
    pub fn slice_offset(&self, k: u32) -> u32 {
        k * self.slice_stride
    }
}

/// What the per-slice passes draw each frame, from the region classifier: per slice
/// invocation the image rectangle it can touch and its semi-transparent triangles.
#[derive(Clone, Debug, Default)]
pub struct SliceDraws {
    /// Per slice invocation, the image rectangle (x, y, w, h) it can touch.
    pub eye_rects: Vec<[u32; 4]>,
    /// Vertices of opaque mesh triangles (the first ones of the `scene` group's vertex buffer).
    pub opaque_vertices: u32,
    /// Per slice invocation, the vertex ranges (first, count) of semi-transparent triangles
    /// that reach its interval (empty without such meshes).
    pub transparent: Vec<Vec<(u32, u32)>>,
    /// The s.x range the slices composite (surfaces at or before `.0` are region 1, after
    /// `.1` region 3); `None` when no slice runs.
    pub surface_range: Option<(f32, f32)>,
    /// The medium's occupied bricks (widened by a voxel, as `lightprop_regions::occupied_boxes`)
    /// as (min.xyz, 0, max.xyz, 0): every point of non-zero extinction lies in one. Shared,
    /// so a pass can tell by pointer when they change.
    pub occupied: std::sync::Arc<Vec<[f32; 8]>>,
    /// What `EyeComposite(skip_empty)` needs of the occupied boxes this frame: every one lies
    /// wholly in front of the camera's plane (so an eye ray meets the medium first where it
    /// enters one of them) and within the slice loop's planes widened by one slab (so their
    /// depths in the loop's order, `skip_depth` in shaders/kit/fullscreen.wgsl, fall
    /// inside (0, 1) unclamped), and fewer than nine in ten bricks are occupied (a
    /// heuristic: with more, the skipping drops too little to pay for itself).
    pub skippable: bool,
}

impl lightprop_frame_graph::Datum for SliceDraws {
    const PRODUCER: &'static str = "a RegionClassifier node";
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shader's `classify`: a linearly filtered lookup of the row at density `rho`.
    fn lookup(tf: &TransferFunction, row: &[f32], rho: f32) -> (f32, Vec3) {
        let (lo, hi) = tf_domain(tf);
        let inv = if hi > lo { 1.0 / (hi - lo) } else { 0.0 };
        let w = row.len() / 4;
        let t = ((rho - lo) * inv).clamp(0.0, 1.0) * (w - 1) as f32;
        let i = (t.floor() as usize).min(w - 2);
        let f = t - i as f32;
        // As the Rgba16Float table holds it (the Rgba32Float one is exact).
        let at = |k: usize, c: usize| half::f16::from_f32(row[4 * k + c]).to_f32();
        let mix = |c: usize| at(i, c) * (1.0 - f) + at(i + 1, c) * f;
        let sigma = mix(0) * tf.max_sigma_t(lo, hi);
        (sigma, Vec3::new(mix(1), mix(2), mix(3)))
    }

    #[test]
    fn the_table_reproduces_a_transfer_function_between_its_control_points() {
        let tf = TransferFunction {
            extinction: vec![(0.1, 0.0), (0.3, 4.0), (0.3, 9.0), (0.8, 1.0)],
            albedo: vec![(0.0, Vec3::new(0.2, 0.5, 0.9)), (0.6, Vec3::splat(0.99))],
            density_scale: 250.0,
        };
        let mut row = vec![0.0; TF_TABLE_WIDTH as usize * 4];
        tf_row(&tf, &mut row);
        let cell = 0.8 / (TF_TABLE_WIDTH - 1) as f32;
        let keys = [0.0, 0.1, 0.3, 0.6, 0.8];
        let mut checked = 0;
        for k in 0..=2000 {
            let rho = -0.2 + 1.2 * k as f32 / 2000.0;
            if keys.iter().any(|c| (rho - c).abs() < 1.5 * cell) {
                continue;
            }
            let (sigma, albedo) = lookup(&tf, &row, rho);
            let want = tf.sigma_t(rho);
            assert!(
                (sigma - want).abs() <= 1e-3 * want.max(1.0),
                "extinction at {rho}: table {sigma}, curve {want}"
            );
            let a = tf.albedo(rho);
            assert!(
                (albedo - a).abs().max_element() <= 1e-3,
                "albedo at {rho}: table {albedo}, curve {a}"
            );
            checked += 1;
        }
        assert!(checked > 1900, "{checked} densities checked");
    }

    #[test]
    fn a_single_point_or_constant_function_is_one_value() {
        let tf = TransferFunction {
            extinction: vec![(0.5, 3.0)],
            albedo: vec![(0.5, Vec3::splat(0.7))],
            density_scale: 2.0,
        };
        let mut row = vec![0.0; 64 * 4];
        tf_row(&tf, &mut row);
        for rho in [-1.0, 0.0, 0.5, 2.0] {
            let (sigma, albedo) = lookup(&tf, &row, rho);
            assert!((sigma - 6.0).abs() < 1e-5, "{sigma}");
            assert!((albedo - Vec3::splat(0.7)).abs().max_element() < 1e-3);
        }
    }

    #[test]
    fn polygon_corners_are_ordered_around_the_centre() {
        // A hexagon's corners shuffled, one duplicated, in a tilted plane.
        let axis = Vec3::new(1.0, 2.0, 2.0).normalize();
        let (u, v) = axis.any_orthonormal_pair();
        let ring: Vec<Vec3> = (0..6)
            .map(|i| {
                let a = i as f32 * std::f32::consts::TAU / 6.0;
                Vec3::splat(3.0) + u * a.cos() + v * a.sin()
            })
            .collect();
        let shuffled = [
            ring[3], ring[0], ring[5], ring[1], ring[1], ring[4], ring[2],
        ];
        let out = order_around(&shuffled, axis);
        assert_eq!(out.len(), 6);
        let centre = out.iter().copied().sum::<Vec3>() / 6.0;
        for i in 0..6 {
            let (a, b) = (out[i] - centre, out[(i + 1) % 6] - centre);
            assert!(
                a.cross(b).dot(axis) > 0.0,
                "corners {i} and {} are out of order",
                (i + 1) % 6
            );
        }
        assert!(order_around(&[ring[0], ring[1]], axis).is_empty());
        let rec = SliceUniforms::zeroed().with_polygon(&shuffled, axis);
        assert_eq!(rec.corners, 6);
    }
}
