//! GPU plumbing: device creation and capability checks, readback, timestamp profiling.

pub mod context;
pub mod memory;
pub mod profiler;
pub mod readback;

pub use context::{GpuContext, GpuError};
pub use profiler::GpuProfiler;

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
