//! The shape every screen-space pass shares: one full-screen triangle, one bind group
//! of inputs, one or more colour outputs.

use super::pipeline_layout;

/// A full-screen-triangle pipeline and its inputs' bind group.
pub struct FullscreenPass {
    /// The pipeline.
    pub pipeline: wgpu::RenderPipeline,
    /// The inputs' layout (group 0, or group 1 after the frame uniforms).
    pub layout: wgpu::BindGroupLayout,
    /// The inputs bound by [`FullscreenPass::bind`].
    pub group: Option<wgpu::BindGroup>,
    /// Whether the frame uniforms are bound at group 0 (inputs then at group 1).
    uses_frame: bool,
    /// Further specialisations of the same shader and layout, in the order
    /// [`FullscreenPass::with_variant`] added them.
    variants: Vec<wgpu::RenderPipeline>,
    /// Which pipeline draws: 0 `pipeline`, i the i-th variant (out of range: `pipeline`).
    pub variant: usize,
}

/// What a full-screen pass is made of.
pub struct FullscreenDesc<'a> {
    /// Debug label of its objects.
    pub label: &'a str,
    /// Its shader module's name in [`crate::shaders::MODULES`].
    pub module: &'a str,
    /// Its inputs' layout entries, bindings 0, 1, …
    pub entries: &'a [wgpu::BindGroupLayoutEntry],
    /// Its colour targets.
    pub targets: &'a [Option<wgpu::ColorTargetState>],
    /// Fragment entry point; `fs_main` unless a module has several.
    pub fragment: &'a str,
    /// The frame uniforms' layout, for passes whose shader includes common.wgsl.
    pub frame: Option<&'a wgpu::BindGroupLayout>,
}

impl FullscreenPass {
    /// Builds the layout and the pipeline.
    pub fn new(device: &wgpu::Device, d: &FullscreenDesc) -> Self {
        let layout = device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some(d.label), entries: d.entries });
        Self::specialized(device, d, layout, &[])
    }

    /// A pipeline for an existing inputs layout (`d.entries` is ignored), with values for
    /// the shader's `override` constants: pipelines that share one layout share bind
    /// groups. Specialising by constants, not by branching on parameters, matters on
    /// lavapipe: a uniform `switch` costs a 1280×720 pass 13 ms there.
    pub fn specialized(
        device: &wgpu::Device,
        d: &FullscreenDesc,
        layout: wgpu::BindGroupLayout,
        constants: &[(&str, f64)],
    ) -> Self {
        let pipeline = Self::pipeline(device, d, &layout, constants);
        FullscreenPass {
            pipeline,
            layout,
            group: None,
            uses_frame: d.frame.is_some(),
            variants: Vec::new(),
            variant: 0,
        }
    }

    /// Adds a pipeline of the same shader and layout with other `override` constants,
    /// variant 1, 2, … in the order added (`variant` picks one); the bind groups serve all.
    pub fn with_variant(mut self, device: &wgpu::Device, d: &FullscreenDesc, constants: &[(&str, f64)]) -> Self {
        self.add_variant(device, d, constants);
        self
    }

    /// [`FullscreenPass::with_variant`] on an existing pass; returns the variant's index.
    pub fn add_variant(&mut self, device: &wgpu::Device, d: &FullscreenDesc, constants: &[(&str, f64)]) -> usize {
        self.variants.push(Self::pipeline(device, d, &self.layout, constants));
        self.variants.len()
    }

    /// The pipeline `variant` selects.
    pub fn active(&self) -> &wgpu::RenderPipeline {
        self.variant.checked_sub(1).and_then(|i| self.variants.get(i)).unwrap_or(&self.pipeline)
    }

    fn pipeline(
        device: &wgpu::Device,
        d: &FullscreenDesc,
        layout: &wgpu::BindGroupLayout,
        constants: &[(&str, f64)],
    ) -> wgpu::RenderPipeline {
        let options = wgpu::PipelineCompilationOptions { constants, ..Default::default() };
        let groups: Vec<&wgpu::BindGroupLayout> = d.frame.into_iter().chain([layout]).collect();
        let pl = pipeline_layout(device, d.label, &groups);
        let module = crate::shaders::create(device, d.module);
        device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(d.label),
            layout: Some(&pl),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                buffers: &[],
                compilation_options: options.clone(),
            },
            primitive: Default::default(),
            depth_stencil: None,
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some(d.fragment),
                targets: d.targets,
                compilation_options: options.clone(),
            }),
            multiview_mask: None,
            cache: None,
        })
    }

    /// Binds the inputs: binding `i` is `resources[i]`.
    pub fn bind(&mut self, device: &wgpu::Device, resources: &[wgpu::BindingResource]) {
        self.group = Some(self.make_group(device, resources));
    }

    /// A bind group of this pass's inputs, kept by the caller: binding `i` is `resources[i]`.
    pub fn make_group(&self, device: &wgpu::Device, resources: &[wgpu::BindingResource]) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry> = resources
            .iter()
            .enumerate()
            .map(|(i, r)| wgpu::BindGroupEntry { binding: i as u32, resource: r.clone() })
            .collect();
        device.create_bind_group(&wgpu::BindGroupDescriptor { label: None, layout: &self.layout, entries: &entries })
    }

    /// Draws with a caller's bind groups (the frame's at 0, the inputs at 1).
    pub fn draw_with(&self, pass: &mut wgpu::RenderPass, frame: &wgpu::BindGroup, inputs: &wgpu::BindGroup) {
        pass.set_pipeline(self.active());
        pass.set_bind_group(0, frame, &[]);
        pass.set_bind_group(1, inputs, &[]);
        pass.draw(0..3, 0..1);
    }

    /// Draws into an already begun pass.
    pub fn draw(&self, pass: &mut wgpu::RenderPass, frame: Option<&wgpu::BindGroup>) {
        pass.set_pipeline(self.active());
        let mut index = 0;
        if self.uses_frame {
            pass.set_bind_group(0, frame.expect("this pass reads the frame uniforms"), &[]);
            index = 1;
        }
        pass.set_bind_group(index, self.group.as_ref().expect("bind the pass's inputs first"), &[]);
        pass.draw(0..3, 0..1);
    }
}
