//! `none`: the plain shaded frame, no shafts. A technique like the others so that every
//! front end lists it from the registry.

use super::registry::TechniqueEntry;
use super::{FrameInputs, NamedBuffer, ShaftOutput, ShaftTechnique, TechniqueGpu};
use crate::frame::FrameInfo;
use crate::gpu::GpuProfiler;
use crate::settings::Settings;

/// The registry's entry.
pub const ENTRY: TechniqueEntry = TechniqueEntry {
    name: "none",
    summary: "the shadow-mapped, Blinn-Phong-shaded HDR frame, no shafts",
    create,
    ladder: |_| vec![vec![]],
    library: false,
    brute_force: None,
};

fn create(_: &TechniqueGpu) -> Box<dyn ShaftTechnique> {
    Box::new(NoShafts)
}

/// Adds nothing.
pub struct NoShafts;

impl ShaftTechnique for NoShafts {
    fn configure(&mut self, _: &wgpu::Device, _: &Settings, _: &FrameInputs) {}
    fn prepare(&mut self, _: &wgpu::Queue, _: &Settings, _: &FrameInfo) {}
    fn record(&mut self, _: &mut wgpu::CommandEncoder, _: &wgpu::BindGroup, _: &Settings, _: &mut GpuProfiler) {}
    fn output(&self) -> Option<ShaftOutput<'_>> {
        None
    }
    fn work(&self, _: &wgpu::Device, _: &wgpu::Queue, _: &Settings) -> Vec<crate::passes::work::PassWork> {
        Vec::new()
    }
    fn buffers(&self) -> Vec<NamedBuffer<'_>> {
        Vec::new()
    }
    fn report(&self, _: &wgpu::Device, _: &wgpu::Queue, _: &Settings) -> serde_json::Map<String, serde_json::Value> {
        Default::default()
    }
}
