//! The shape of a compute pass: one pipeline, its inputs' layout (group 1, after the
//! frame uniforms at group 0), and bind groups the caller keeps.

use super::pipeline_layout;

/// A compute pipeline and its inputs' layout.
pub struct ComputePass {
    /// The pipeline.
    pub pipeline: wgpu::ComputePipeline,
    /// The inputs' layout (group 1).
    pub layout: wgpu::BindGroupLayout,
    /// Further specialisations of the same shader and layout, in the order
    /// [`ComputePass::with_variant`] added them.
    variants: Vec<wgpu::ComputePipeline>,
    /// Which pipeline dispatches: 0 `pipeline`, i the i-th variant (out of range: `pipeline`).
    pub variant: usize,
    pipeline_layout: wgpu::PipelineLayout,
    module: wgpu::ShaderModule,
    entry_point: String,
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
        let pipeline = Self::pipeline(device, &pl, &module, entry_point, &[]);
        ComputePass {
            pipeline,
            layout,
            variants: Vec::new(),
            variant: 0,
            pipeline_layout: pl,
            module,
            entry_point: entry_point.to_string(),
        }
    }

    /// Adds a pipeline of the same shader and layout with other `override` constants,
    /// variant 1, 2, … in the order added (`variant` picks one); the bind groups serve all.
    pub fn with_variant(mut self, device: &wgpu::Device, constants: &[(&str, f64)]) -> Self {
        let pipeline = Self::pipeline(device, &self.pipeline_layout, &self.module, &self.entry_point, constants);
        self.variants.push(pipeline);
        self
    }

    fn pipeline(
        device: &wgpu::Device,
        layout: &wgpu::PipelineLayout,
        module: &wgpu::ShaderModule,
        entry_point: &str,
        constants: &[(&str, f64)],
    ) -> wgpu::ComputePipeline {
        device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(entry_point),
            layout: Some(layout),
            module,
            entry_point: Some(entry_point),
            compilation_options: wgpu::PipelineCompilationOptions { constants, ..Default::default() },
            cache: None,
        })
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
        let variant = self.variant.checked_sub(1).and_then(|i| self.variants.get(i));
        pass.set_pipeline(variant.unwrap_or(&self.pipeline));
        pass.set_bind_group(0, frame, &[]);
        pass.set_bind_group(1, inputs, &[]);
    }
}
