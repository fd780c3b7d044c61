//! GPU plumbing: device creation and capability checks, readback, timestamp profiling.

pub mod context;
pub mod environment;
pub mod memory;
pub mod profiler;
pub mod readback;

pub use context::{GpuContext, GpuError};
pub use profiler::GpuProfiler;

/// The layers to allocate for a 2D texture bound as a `D2Array` that holds `layers`:
/// at least `layers`, and never a count that wgpu's GL backend takes for another kind of
/// texture.
///
/// GL fixes a texture's target when it is created, before any view exists, so wgpu-hal
/// guesses it from the size: one layer makes a `TEXTURE_2D`, a square with a multiple of
/// six layers a cube map. Bound as an array, either logs an error at every bind group
/// ("wgpu-hal heuristics assumed that the view dimension will be equal to `D2`…") and
/// would sample the wrong target. Such textures get one spare layer, never read.
pub fn array_layers(width: u32, height: u32, layers: u32) -> u32 {
    let n = layers.max(2);
    if width == height && n % 6 == 0 {
        n + 1
    } else {
        n
    }
}

/// A 1×1 single-layer 2D texture: a placeholder binding, or a target that only has to exist.
pub fn one_texel_texture(
    device: &wgpu::Device,
    label: &str,
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d { width: 1, height: 1, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

/// A 1×1 placeholder bound where a shader reads a `texture_2d_array`: two layers, as
/// [`array_layers`] explains, viewed as an array.
pub fn one_texel_array(
    device: &wgpu::Device,
    label: &str,
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::TextureView {
    device
        .create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d { width: 1, height: 1, depth_or_array_layers: array_layers(1, 1, 1) },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage,
            view_formats: &[],
        })
        .create_view(&wgpu::TextureViewDescriptor {
            dimension: Some(wgpu::TextureViewDimension::D2Array),
            ..Default::default()
        })
}

#[cfg(test)]
mod tests {
    #[test]
    fn array_layers_are_never_one_nor_a_square_multiple_of_six() {
        for (w, h, layers, want) in
            [(1, 1, 1, 2), (4, 4, 2, 2), (64, 64, 6, 7), (96, 96, 96, 97), (160, 90, 6, 6), (8, 8, 8, 8)]
        {
            assert_eq!(super::array_layers(w, h, layers), want, "{w}x{h}x{layers}");
        }
    }
}
