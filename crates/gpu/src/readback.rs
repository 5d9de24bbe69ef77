/// Failures reading a texture back.
#[derive(Debug, thiserror::Error)]
pub enum ReadbackError {
    #[error("cannot read back texture format {0:?}")]
    Format(wgpu::TextureFormat),
    #[error("mapping the readback buffer failed: {0}")]
    Map(String),
}

/// Read a 2D texture (mip 0, layer 0) into RGBA f32, row-major, top row first. Single-channel
/// formats fill red and leave g = b = 0, a = 1.
pub fn read_texture_f32(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
) -> Result<Vec<f32>, ReadbackError> {
    let format = texture.format();
    let bpp = crate::bytes_per_texel(format).ok_or(ReadbackError::Format(format))?;
    let (w, h) = (texture.width(), texture.height());
    let unpadded = w * bpp;
    let padded =
        unpadded.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: (padded * h) as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut enc = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("readback"),
    });
    enc.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: Some(h),
            },
        },
        wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
    );
    queue.submit([enc.finish()]);
    let slice = buffer.slice(..);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| ReadbackError::Map(e.to_string()))?;
    rx.recv()
        .map_err(|e| ReadbackError::Map(e.to_string()))?
        .map_err(|e| ReadbackError::Map(e.to_string()))?;
    let data = slice
        .get_mapped_range()
        .map_err(|e| ReadbackError::Map(e.to_string()))?;
    let mut out = Vec::with_capacity((w * h * 4) as usize);
    for row in 0..h as usize {
        let bytes = &data[row * padded as usize..row * padded as usize + unpadded as usize];
        decode_row(format, bytes, &mut out)?;
    }
    drop(data);
    buffer.unmap();
    Ok(out)
}

fn decode_row(
    format: wgpu::TextureFormat,
    bytes: &[u8],
    out: &mut Vec<f32>,
) -> Result<(), ReadbackError> {
    use wgpu::TextureFormat as F;
    let f16 = |b: &[u8]| half::f16::from_le_bytes([b[0], b[1]]).to_f32();
    let f32_ = |b: &[u8]| f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    match format {
        F::Rgba32Float => out.extend(bytes.chunks_exact(4).map(f32_)),
        F::Rgba16Float => out.extend(bytes.chunks_exact(2).map(f16)),
        F::Rgba8Unorm | F::Rgba8UnormSrgb => out.extend(bytes.iter().map(|&b| b as f32 / 255.0)),
        F::R32Float => bytes
            .chunks_exact(4)
            .for_each(|b| out.extend([f32_(b), 0.0, 0.0, 1.0])),
        F::R16Float => bytes
            .chunks_exact(2)
            .for_each(|b| out.extend([f16(b), 0.0, 0.0, 1.0])),
        F::Rg16Float => bytes
            .chunks_exact(4)
            .for_each(|b| out.extend([f16(&b[0..2]), f16(&b[2..4]), 0.0, 1.0])),
        other => return Err(ReadbackError::Format(other)),
    }
    Ok(())
}
