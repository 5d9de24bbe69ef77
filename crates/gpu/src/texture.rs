/// Bytes per texel of the formats lightprop reads back or uploads.
pub fn bytes_per_texel(format: wgpu::TextureFormat) -> Option<u32> {
    use wgpu::TextureFormat as F;
    Some(match format {
        F::R8Unorm => 1,
        F::R16Float | F::R16Unorm => 2,
        F::R32Float | F::Rgba8Unorm | F::Rgba8UnormSrgb | F::Rg16Float => 4,
        F::Rgba16Float | F::Rg32Float => 8,
        F::Rgba32Float => 16,
        _ => return None,
    })
}

/// Voxel data ready for a 3D texture in a given format.
#[derive(Debug, Clone)]
pub enum VolumeTexel<'a> {
    R8(&'a [u8]),
    R16Unorm(&'a [u16]),
    /// Converted on the way (owned), or an atlas already in half floats (borrowed).
    R16Float(std::borrow::Cow<'a, [half::f16]>),
    R32Float(&'a [f32]),
}

impl VolumeTexel<'_> {
    /// The texture format these texels upload as.
    pub fn format(&self) -> wgpu::TextureFormat {
        match self {
            VolumeTexel::R8(_) => wgpu::TextureFormat::R8Unorm,
            VolumeTexel::R16Unorm(_) => wgpu::TextureFormat::R16Unorm,
            VolumeTexel::R16Float(_) => wgpu::TextureFormat::R16Float,
            VolumeTexel::R32Float(_) => wgpu::TextureFormat::R32Float,
        }
    }

    fn bytes(&self) -> &[u8] {
        match self {
            VolumeTexel::R8(v) => v,
            VolumeTexel::R16Unorm(v) => bytemuck::cast_slice(v),
            VolumeTexel::R16Float(v) => bytemuck::cast_slice(v),
            VolumeTexel::R32Float(v) => bytemuck::cast_slice(v),
        }
    }
}

/// Upload a 3D grid (x fastest) as a sampled texture.
pub fn upload_3d(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    label: &str,
    dims: [u32; 3],
    data: &VolumeTexel<'_>,
) -> wgpu::Texture {
    let format = data.format();
    let size = wgpu::Extent3d {
        width: dims[0],
        height: dims[1],
        depth_or_array_layers: dims[2],
    };
    let tex = device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D3,
        format,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    let bpp = bytes_per_texel(format).unwrap_or(4);
    queue.write_texture(
        tex.as_image_copy(),
        data.bytes(),
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(dims[0] * bpp),
            rows_per_image: Some(dims[1]),
        },
        size,
    );
    tex
}

/// Upload an RGBA8 image as a sampled 2D texture.
pub fn upload_2d_rgba8(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    label: &str,
    w: u32,
    h: u32,
    rgba: &[u8],
) -> wgpu::Texture {
    let size = wgpu::Extent3d {
        width: w,
        height: h,
        depth_or_array_layers: 1,
    };
    let tex = device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8Unorm,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    queue.write_texture(
        tex.as_image_copy(),
        rgba,
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(w * 4),
            rows_per_image: Some(h),
        },
        size,
    );
    tex
}
