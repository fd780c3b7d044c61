//! Light-shaft techniques. Each reads the shaded frame's buffers and adds to the frame
//! before the tonemap. Every algorithm also exists once in plain f64 CPU code
//! ([`reference`], [`crate::atmosphere`]) that the GPU output is tested against.

pub mod noise;
pub mod radial;
pub mod reference;
pub mod volumetric;

/// The shaded frame's buffers that techniques read.
pub struct FrameInputs<'a> {
    pub size: (u32, u32),
    pub hdr: &'a wgpu::TextureView,
    /// Linear view depth (R32Float, metres, sky at the far plane).
    pub linear_depth: &'a wgpu::TextureView,
    pub shadow_map: &'a wgpu::TextureView,
    /// Increments whenever the shadow map texture is replaced.
    pub shadow_generation: u64,
    /// Increments whenever `hdr` and `depth` are replaced.
    pub target_generation: u64,
}
