//! Copies textures back to the CPU as f32 RGBA (or single-channel depth).

/// A CPU copy of one texture: `channels` floats per texel, rows packed.
#[derive(Clone, Debug)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub channels: u32,
    pub data: Vec<f32>,
}

impl Image {
    pub fn at(&self, x: u32, y: u32) -> &[f32] {
        let i = ((y * self.width + x) * self.channels) as usize;
        &self.data[i..i + self.channels as usize]
    }

    pub fn texels(&self) -> impl Iterator<Item = &[f32]> {
        self.data.chunks(self.channels as usize)
    }
}

fn texel_layout(format: wgpu::TextureFormat) -> (u32, u32) {
    use wgpu::TextureFormat as F;
    match format {
        F::Rgba16Float => (8, 4),
        F::Rgba32Float => (16, 4),
        F::Rgba8Unorm | F::Rgba8UnormSrgb | F::Bgra8Unorm | F::Bgra8UnormSrgb => (4, 4),
        F::Depth32Float | F::R32Float => (4, 1),
        F::R16Float => (2, 1),
        other => panic!("readback of {other:?} is not supported"),
    }
}

/// Reads mip 0 of a 2D texture. Blocks until the GPU is done.
pub fn read_texture(device: &wgpu::Device, queue: &wgpu::Queue, texture: &wgpu::Texture) -> Image {
    let (w, h, format) = (texture.width(), texture.height(), texture.format());
    let (bytes_per_texel, channels) = texel_layout(format);
    let unpadded = w * bytes_per_texel;
    let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let padded = unpadded.div_ceil(align) * align;
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: (padded * h) as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let aspect =
        if format.is_depth_stencil_format() { wgpu::TextureAspect::DepthOnly } else { wgpu::TextureAspect::All };
    let mut enc = device.create_command_encoder(&Default::default());
    enc.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo { texture, mip_level: 0, origin: wgpu::Origin3d::ZERO, aspect },
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(padded), rows_per_image: Some(h) },
        },
        wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
    );
    queue.submit([enc.finish()]);
    let slice = buffer.slice(..);
    slice.map_async(wgpu::MapMode::Read, |r| r.expect("readback map failed"));
    device.poll(wgpu::PollType::wait_indefinitely()).expect("device lost during readback");
    let mapped = slice.get_mapped_range().expect("mapped range");
    let mut data = Vec::with_capacity((w * h * channels) as usize);
    for row in 0..h {
        let bytes = &mapped[(row * padded) as usize..(row * padded + unpadded) as usize];
        decode_row(format, bytes, &mut data);
    }
    drop(mapped);
    buffer.unmap();
    Image { width: w, height: h, channels, data }
}

fn decode_row(format: wgpu::TextureFormat, bytes: &[u8], out: &mut Vec<f32>) {
    use wgpu::TextureFormat as F;
    match format {
        F::Rgba16Float | F::R16Float => {
            out.extend(bytes.chunks_exact(2).map(|b| half::f16::from_le_bytes([b[0], b[1]]).to_f32()))
        }
        F::Rgba32Float | F::Depth32Float | F::R32Float => {
            out.extend(bytes.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])))
        }
        F::Bgra8Unorm | F::Bgra8UnormSrgb => {
            for px in bytes.chunks_exact(4) {
                out.extend([px[2], px[1], px[0], px[3]].map(|c| c as f32 / 255.0));
            }
        }
        _ => out.extend(bytes.iter().map(|&c| c as f32 / 255.0)),
    }
}
