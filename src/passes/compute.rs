//! The shape of a compute pass: one pipeline, its inputs' layout (group 1, after the
//! frame uniforms at group 0), and bind groups the caller keeps.

use super::pipeline_layout;

/// A compute pipeline and its inputs' layout.
pub struct ComputePass {
    /// The pipeline.
    pub pipeline: wgpu::ComputePipeline,
    /// The inputs' layout (group 1).
    pub layout: wgpu::BindGroupLayout,
}

impl ComputePass {
    /// A pipeline of `module`'s `entry_point` reading the frame uniforms and `entries`.
    pub fn new(
        device: &wgpu::Device,
        label: &str,
        module: &str,
        entry_point: &str,
        frame: &wgpu::BindGroupLayout,
        entries: &[wgpu::BindGroupLayoutEntry],
    ) -> Self {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some(label), entries });
        let pl = pipeline_layout(device, label, &[frame, &layout]);
        let module = crate::shaders::create(device, module);
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(label),
            layout: Some(&pl),
            module: &module,
            entry_point: Some(entry_point),
            compilation_options: Default::default(),
            cache: None,
        });
        ComputePass { pipeline, layout }
    }

    /// A bind group of this pass's inputs: binding `i` is `resources[i]`.
    pub fn make_group(&self, device: &wgpu::Device, resources: &[wgpu::BindingResource]) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry> = resources
            .iter()
            .enumerate()
            .map(|(i, r)| wgpu::BindGroupEntry { binding: i as u32, resource: r.clone() })
            .collect();
        device.create_bind_group(&wgpu::BindGroupDescriptor { label: None, layout: &self.layout, entries: &entries })
    }

    /// Sets the pipeline and both groups on an already begun pass.
    pub fn bind<'a>(
        &'a self,
        pass: &mut wgpu::ComputePass<'a>,
        frame: &'a wgpu::BindGroup,
        inputs: &'a wgpu::BindGroup,
    ) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, frame, &[]);
        pass.set_bind_group(1, inputs, &[]);
    }
}
