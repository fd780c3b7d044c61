//! Copies textures back to the CPU as f32 RGBA (or single-channel depth).

use super::GpuError;

/// A CPU copy of one texture: `channels` floats per texel, rows packed.
#[derive(Clone, Debug)]
pub struct Image {
    /// Width, texels.
    pub width: u32,
    /// Height, texels.
    pub height: u32,
    /// Floats per texel: 4 (RGBA) for colour, 1 for depth and single-channel formats.
    pub channels: u32,
    /// `width × height × channels` values, rows top to bottom; 8-bit formats are normalised
    /// to 0..1 and BGRA is reordered to RGBA.
    pub data: Vec<f32>,
}

impl Image {
    /// The `channels` values of texel (`x`, `y`), y counted down from the top row.
    pub fn at(&self, x: u32, y: u32) -> &[f32] {
        let i = ((y * self.width + x) * self.channels) as usize;
        &self.data[i..i + self.channels as usize]
    }

    /// Every texel's `channels` values, row by row from the top.
    pub fn texels(&self) -> impl Iterator<Item = &[f32]> {
        self.data.chunks(self.channels as usize)
    }
}

fn texel_layout(format: wgpu::TextureFormat) -> (u32, u32) {
    use wgpu::TextureFormat as F;
    match format {
        F::Rgba16Float => (8, 4),
        F::Rgba32Float | F::Rgba32Uint => (16, 4),
        F::Rg32Uint => (8, 2),
        F::Rgba8Unorm | F::Rgba8UnormSrgb | F::Bgra8Unorm | F::Bgra8UnormSrgb => (4, 4),
        F::Depth32Float | F::R32Float | F::R32Uint => (4, 1),
        F::R16Float => (2, 1),
        F::Rg16Uint => (4, 2),
        other => panic!("readback of {other:?} is not supported"),
    }
}

/// Reads mip 0 of a 2D texture as f32 values. Blocks until the GPU is done. For tests
/// and tools: it panics if the device is lost; [`try_read_texture`] returns the error.
pub fn read_texture(device: &wgpu::Device, queue: &wgpu::Queue, texture: &wgpu::Texture) -> Image {
    try_read_texture(device, queue, texture).unwrap_or_else(|e| panic!("readback: {e}"))
}

/// Reads mip 0 of a 2D texture as f32 values, in bands that fit the device's largest buffer.
pub fn try_read_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
) -> Result<Image, GpuError> {
    read_texture_in_bands(device, queue, texture, device.limits().max_buffer_size)
}

/// [`try_read_texture`] with an explicit largest staging buffer, in bytes.
pub fn read_texture_in_bands(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
    max_buffer_bytes: u64,
) -> Result<Image, GpuError> {
    let (w, h, format) = (texture.width(), texture.height(), texture.format());
    let (_, channels) = texel_layout(format);
    let mut data = Vec::with_capacity((w as usize) * (h as usize) * channels as usize);
    read_rows(device, queue, texture, 0, max_buffer_bytes, |row| decode_row(format, row, &mut data))?;
    Ok(Image { width: w, height: h, channels, data })
}

/// Reads one depth slice (`layer`) of mip 0 of a 3D texture, or one layer of an array.
pub fn try_read_layer(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
    layer: u32,
) -> Result<Image, GpuError> {
    let (w, h, format) = (texture.width(), texture.height(), texture.format());
    let (_, channels) = texel_layout(format);
    let mut data = Vec::with_capacity((w as usize) * (h as usize) * channels as usize);
    let max = device.limits().max_buffer_size;
    read_rows(device, queue, texture, layer, max, |row| decode_row(format, row, &mut data))?;
    Ok(Image { width: w, height: h, channels, data })
}

/// Reads an 8-bit RGBA (or BGRA) texture as RGBA bytes, rows top to bottom, without a
/// float copy: a 16384² poster needs 1 GiB here instead of 4.
pub fn read_rgba8(device: &wgpu::Device, queue: &wgpu::Queue, texture: &wgpu::Texture) -> Result<Vec<u8>, GpuError> {
    use wgpu::TextureFormat as F;
    let format = texture.format();
    let bgra = matches!(format, F::Bgra8Unorm | F::Bgra8UnormSrgb);
    assert!(bgra || matches!(format, F::Rgba8Unorm | F::Rgba8UnormSrgb), "read_rgba8 of {format:?}");
    let mut out = Vec::with_capacity(texture.width() as usize * texture.height() as usize * 4);
    read_rows(device, queue, texture, 0, device.limits().max_buffer_size, |row| {
        if bgra {
            out.extend(row.chunks_exact(4).flat_map(|p| [p[2], p[1], p[0], p[3]]));
        } else {
            out.extend_from_slice(row);
        }
    })?;
    Ok(out)
}

/// The u32 words of a small buffer (`COPY_SRC`): counters a pass accumulates on the GPU.
pub fn read_words(device: &wgpu::Device, queue: &wgpu::Queue, source: &wgpu::Buffer) -> Result<Vec<u32>, GpuError> {
    let lost = |message: String| GpuError::Device { what: "a readback".into(), message };
    let size = source.size();
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback words"),
        size,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut enc = device.create_command_encoder(&Default::default());
    enc.copy_buffer_to_buffer(source, 0, &buffer, 0, size);
    queue.submit([enc.finish()]);
    let slice = buffer.slice(..);
    slice.map_async(wgpu::MapMode::Read, |_| {});
    device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| lost(e.to_string()))?;
    let words = bytemuck::cast_slice(&slice.get_mapped_range().map_err(|e| lost(e.to_string()))?).to_vec();
    Ok(words)
}

/// Copies the texture to the CPU in bands of whole rows, each band at most
/// `max_buffer_bytes` (wgpu refuses larger buffers: 256 MiB by default, less than a
/// 12000×6000 frame), and hands each unpadded row to `row`, top to bottom.
fn read_rows(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
    layer: u32,
    max_buffer_bytes: u64,
    mut row: impl FnMut(&[u8]),
) -> Result<(), GpuError> {
    let (w, h, format) = (texture.width(), texture.height(), texture.format());
    let (bytes_per_texel, _) = texel_layout(format);
    let unpadded = w * bytes_per_texel;
    let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let padded = unpadded.div_ceil(align) * align;
    let band_rows = (max_buffer_bytes / padded as u64).min(h as u64) as u32;
    let lost = |message: String| GpuError::Device { what: "a readback".into(), message };
    if band_rows == 0 {
        return Err(lost(format!(
            "one row of {w} texels ({padded} bytes) exceeds the largest buffer ({max_buffer_bytes} bytes)"
        )));
    }
    // WebGPU copies depth textures only whole.
    if format.is_depth_stencil_format() && band_rows < h {
        return Err(lost(format!(
            "a {w}×{h} depth texture ({} bytes) exceeds the largest buffer ({max_buffer_bytes} bytes) and cannot be copied in parts",
            padded as u64 * h as u64
        )));
    }
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: (padded * band_rows) as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let aspect =
        if format.is_depth_stencil_format() { wgpu::TextureAspect::DepthOnly } else { wgpu::TextureAspect::All };
    let mut y0 = 0;
    while y0 < h {
        let rows = band_rows.min(h - y0);
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let mut enc = device.create_command_encoder(&Default::default());
        enc.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture,
                mip_level: 0,
                origin: wgpu::Origin3d { x: 0, y: y0, z: layer },
                aspect,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded),
                    rows_per_image: Some(rows),
                },
            },
            wgpu::Extent3d { width: w, height: rows, depth_or_array_layers: 1 },
        );
        queue.submit([enc.finish()]);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(lost(e.to_string()));
        }
        let slice = buffer.slice(..(padded * rows) as u64);
        slice.map_async(wgpu::MapMode::Read, |_| {});
        device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| lost(e.to_string()))?;
        {
            let mapped = slice.get_mapped_range().map_err(|e| lost(e.to_string()))?;
            for r in 0..rows {
                row(&mapped[(r * padded) as usize..(r * padded + unpadded) as usize]);
            }
        }
        buffer.unmap();
        y0 += rows;
    }
    Ok(())
}

fn decode_row(format: wgpu::TextureFormat, bytes: &[u8], out: &mut Vec<f32>) {
    use wgpu::TextureFormat as F;
    match format {
        F::Rgba16Float | F::R16Float => {
            out.extend(bytes.chunks_exact(2).map(|b| half::f16::from_le_bytes([b[0], b[1]]).to_f32()))
        }
        // Komorebi's 32-bit integer targets hold f32 bits (linear depth on GL, the
        // epipolar coordinates and trees).
        F::Rgba32Float | F::Depth32Float | F::R32Float | F::R32Uint | F::Rgba32Uint | F::Rg32Uint => {
            out.extend(bytes.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])))
        }
        // 16-bit integer targets hold indices: read by value.
        F::Rg16Uint => out.extend(bytes.chunks_exact(2).map(|b| u16::from_le_bytes([b[0], b[1]]) as f32)),
        F::Bgra8Unorm | F::Bgra8UnormSrgb => {
            for px in bytes.chunks_exact(4) {
                out.extend([px[2], px[1], px[0], px[3]].map(|c| c as f32 / 255.0));
            }
        }
        _ => out.extend(bytes.iter().map(|&c| c as f32 / 255.0)),
    }
}
