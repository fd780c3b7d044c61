//! A small wgpu application with nothing of Komorebi in it: pillars under a roof with
//! square holes, its own shaders, its own depth buffer (standard Z unless asked for
//! reversed) and its own orthographic sun shadow map. `main.rs` adds Komorebi's shafts
//! to it; the library tests drive the same code headless.

#![allow(dead_code)]

use glam::{Mat4, Vec3};
use wgpu::util::DeviceExt;

pub const HDR: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
pub const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
pub const SHADOW_SIZE: u32 = 1024;
pub const NEAR: f32 = 0.1;
pub const FAR: f32 = 200.0;

/// An axis-aligned box, for drawing and for CPU shadow rays.
#[derive(Clone, Copy, Debug)]
pub struct Block {
    pub min: Vec3,
    pub max: Vec3,
}

impl Block {
    /// Whether the ray from `p` along `d` enters the box (slab test, t > 0).
    pub fn hit(&self, p: Vec3, d: Vec3) -> bool {
        let inv = d.recip();
        let (t0, t1) = ((self.min - p) * inv, (self.max - p) * inv);
        let (near, far) = (t0.min(t1).max_element(), t0.max(t1).min_element());
        far > near.max(1e-4)
    }
}

/// The roof's height, its size, and the holes: 1 m cells, every third one open.
pub const ROOF_Y: f32 = 6.0;
pub fn is_hole(i: i32, j: i32) -> bool {
    i % 3 == 1 && j % 3 == 1
}

/// Ground, four pillars, and the roof as one block per solid 1 m cell.
pub fn blocks() -> Vec<Block> {
    let b = |min: [f32; 3], max: [f32; 3]| Block { min: min.into(), max: max.into() };
    let mut out = vec![b([-40.0, -0.2, -40.0], [40.0, 0.0, 40.0])];
    for (x, z) in [(-4.5, -4.5), (4.5, -4.5), (-4.5, 4.5), (4.5, 4.5)] {
        out.push(b([x - 0.4, 0.0, z - 0.4], [x + 0.4, ROOF_Y, z + 0.4]));
    }
    for i in 0..12 {
        for j in 0..12 {
            if !is_hole(i, j) {
                let (x, z) = (-6.0 + i as f32, -6.0 + j as f32);
                out.push(b([x, ROOF_Y, z], [x + 1.0, ROOF_Y + 0.2, z + 1.0]));
            }
        }
    }
    out
}

/// Toward the sun: 50° up, ahead of the camera and to its left, so shafts slant
/// through the holes toward the viewer.
pub fn sun_direction() -> Vec3 {
    let (el, az) = (50f32.to_radians(), 340f32.to_radians());
    Vec3::new(az.sin() * el.cos(), el.sin(), -az.cos() * el.cos())
}

pub struct Camera {
    pub view: Mat4,
    pub projection: Mat4,
    pub reversed_z: bool,
}

impl Camera {
    pub fn new(width: u32, height: u32, reversed_z: bool) -> Self {
        let view = glam::camera::rh::view::look_at_mat4(Vec3::new(0.5, 1.7, 5.5), Vec3::new(-0.5, 2.4, -6.0), Vec3::Y);
        let aspect = width as f32 / height as f32;
        let (n, f) = if reversed_z { (FAR, NEAR) } else { (NEAR, FAR) };
        let projection = glam::camera::rh::proj::directx::perspective(70f32.to_radians(), aspect, n, f);
        Camera { view, projection, reversed_z }
    }
}

/// The sun's orthographic view-projection over the roof and the ground below it.
pub fn light_view_proj() -> Mat4 {
    let d = sun_direction();
    let view = glam::camera::rh::view::look_at_mat4(d * 40.0, Vec3::ZERO, Vec3::Y);
    glam::camera::rh::proj::directx::orthographic(-14.0, 14.0, -14.0, 14.0, 1.0, 80.0) * view
}

const SHADER: &str = r#"
struct Globals { view_proj: mat4x4<f32>, light: mat4x4<f32>, sun: vec4<f32> };
@group(0) @binding(0) var<uniform> g: Globals;
@group(0) @binding(1) var shadow_map: texture_depth_2d;
@group(0) @binding(2) var shadow_cmp: sampler_comparison;

struct V { @builtin(position) clip: vec4<f32>, @location(0) world: vec3<f32>, @location(1) normal: vec3<f32> };

@vertex fn vs_shadow(@location(0) p: vec3<f32>, @location(1) n: vec3<f32>) -> @builtin(position) vec4<f32> {
    return g.light * vec4<f32>(p, 1.0);
}

@vertex fn vs_main(@location(0) p: vec3<f32>, @location(1) n: vec3<f32>) -> V {
    return V(g.view_proj * vec4<f32>(p, 1.0), p, n);
}

@fragment fn fs_main(v: V) -> @location(0) vec4<f32> {
    let l = g.light * vec4<f32>(v.world + v.normal * 0.03, 1.0);
    let uv = vec2<f32>(l.x * 0.5 + 0.5, 0.5 - l.y * 0.5);
    let lit = textureSampleCompareLevel(shadow_map, shadow_cmp, uv, l.z - 0.002);
    let albedo = select(vec3<f32>(0.55, 0.5, 0.45), vec3<f32>(0.35, 0.33, 0.3), v.world.y < 0.01);
    let sun = max(dot(v.normal, g.sun.xyz), 0.0) * lit * g.sun.w;
    return vec4<f32>(albedo * (sun / 3.14159 + 0.15), 1.0);
}
"#;

const TONEMAP: &str = r#"
@group(0) @binding(0) var hdr: texture_2d<f32>;
@vertex fn vs(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let x = f32((i << 1u) & 2u);
    let y = f32(i & 2u);
    return vec4<f32>(x * 2.0 - 1.0, 1.0 - y * 2.0, 0.0, 1.0);
}
@fragment fn fs(@builtin(position) p: vec4<f32>) -> @location(0) vec4<f32> {
    let c = textureLoad(hdr, vec2<i32>(p.xy), 0).rgb * 0.08;
    return vec4<f32>(c / (1.0 + c), 1.0);
}
"#;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Globals {
    view_proj: [[f32; 4]; 4],
    light: [[f32; 4]; 4],
    sun: [f32; 4],
}

/// The application's frame: its textures, its pipelines, its camera.
pub struct OwnScene {
    pub camera: Camera,
    pub color: wgpu::Texture,
    pub color_view: wgpu::TextureView,
    pub depth: wgpu::Texture,
    pub depth_view: wgpu::TextureView,
    pub shadow: wgpu::Texture,
    pub shadow_view: wgpu::TextureView,
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
    globals: wgpu::Buffer,
    group: wgpu::BindGroup,
    shadow_group: wgpu::BindGroup,
    shadow_pipeline: wgpu::RenderPipeline,
    main_pipeline: wgpu::RenderPipeline,
    tonemap: wgpu::RenderPipeline,
    tonemap_layout: wgpu::BindGroupLayout,
}

/// Sunlight on the scene, in this app's radiance units × π.
pub const SUN_ILLUMINANCE: f32 = 100.0;

fn texture(device: &wgpu::Device, label: &str, (w, h): (u32, u32), format: wgpu::TextureFormat) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    })
}

fn mesh(blocks: &[Block]) -> (Vec<[f32; 6]>, Vec<u32>) {
    let (mut v, mut idx) = (Vec::new(), Vec::new());
    for b in blocks {
        for axis in 0..3 {
            for side in [0.0f32, 1.0] {
                let mut n = [0.0f32; 3];
                n[axis] = side * 2.0 - 1.0;
                let (u, w) = ((axis + 1) % 3, (axis + 2) % 3);
                let base = v.len() as u32;
                for (a, c) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
                    let mut p = [0.0f32; 3];
                    p[axis] = if side > 0.0 { b.max[axis] } else { b.min[axis] };
                    p[u] = b.min[u] + (b.max[u] - b.min[u]) * a;
                    p[w] = b.min[w] + (b.max[w] - b.min[w]) * c;
                    v.push([p[0], p[1], p[2], n[0], n[1], n[2]]);
                }
                let quad = if side > 0.0 { [0, 1, 2, 0, 2, 3] } else { [0, 2, 1, 0, 3, 2] };
                idx.extend(quad.iter().map(|k| base + k));
            }
        }
    }
    (v, idx)
}

impl OwnScene {
    /// `display`: the 8-bit sRGB format this app tonemaps into (a PNG's or the window's).
    pub fn new(device: &wgpu::Device, width: u32, height: u32, reversed_z: bool, display: wgpu::TextureFormat) -> Self {
        let camera = Camera::new(width, height, reversed_z);
        let (verts, idx) = mesh(&blocks());
        let vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("vertices"),
            contents: bytemuck::cast_slice(&verts),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let indices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("indices"),
            contents: bytemuck::cast_slice(&idx),
            usage: wgpu::BufferUsages::INDEX,
        });
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("globals"),
            size: std::mem::size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let color = texture(device, "app color", (width, height), HDR);
        let depth = texture(device, "app depth", (width, height), DEPTH);
        let shadow = texture(device, "app shadow", (SHADOW_SIZE, SHADOW_SIZE), DEPTH);
        let entry = |binding, ty| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
            ty,
            count: None,
        };
        let uniform = wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        };
        let shadow_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("shadow"),
            entries: &[entry(0, uniform)],
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("main"),
            entries: &[
                entry(0, uniform),
                entry(
                    1,
                    wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Depth,
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                ),
                entry(2, wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison)),
            ],
        });
        let shadow_view = shadow.create_view(&Default::default());
        let cmp = device.create_sampler(&wgpu::SamplerDescriptor {
            compare: Some(wgpu::CompareFunction::LessEqual),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("main"),
            layout: &layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: globals.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&shadow_view) },
                wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::Sampler(&cmp) },
            ],
        });
        let shadow_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shadow"),
            layout: &shadow_layout,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: globals.as_entire_binding() }],
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("own scene"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let vertex_layout = wgpu::VertexBufferLayout {
            array_stride: 24,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3],
        };
        let hdr_target = [Some(wgpu::ColorTargetState::from(HDR))];
        let pipeline = |layouts: &[Option<&wgpu::BindGroupLayout>], vs, fs: Option<&str>, compare| {
            let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: None,
                bind_group_layouts: layouts,
                immediate_size: 0,
            });
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(vs),
                layout: Some(&pl),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some(vs),
                    buffers: &[Some(vertex_layout.clone())],
                    compilation_options: Default::default(),
                },
                primitive: wgpu::PrimitiveState { cull_mode: Some(wgpu::Face::Back), ..Default::default() },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(compare),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: Default::default(),
                fragment: fs.map(|f| wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(f),
                    targets: &hdr_target,
                    compilation_options: Default::default(),
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let compare = if reversed_z { wgpu::CompareFunction::Greater } else { wgpu::CompareFunction::Less };
        let shadow_pipeline = pipeline(&[Some(&shadow_layout)], "vs_shadow", None, wgpu::CompareFunction::Less);
        let main_pipeline = pipeline(&[Some(&layout)], "vs_main", Some("fs_main"), compare);
        let (tonemap, tonemap_layout) = tonemap_pipeline(device, display);
        OwnScene {
            camera,
            color_view: color.create_view(&Default::default()),
            depth_view: depth.create_view(&Default::default()),
            color,
            depth,
            shadow,
            shadow_view,
            vertices,
            indices,
            index_count: idx.len() as u32,
            globals,
            group,
            shadow_group,
            shadow_pipeline,
            main_pipeline,
            tonemap,
            tonemap_layout,
        }
    }

    /// The shadow map, then the shaded HDR frame and its depth.
    pub fn draw(&self, queue: &wgpu::Queue, encoder: &mut wgpu::CommandEncoder) {
        let sun = sun_direction().extend(SUN_ILLUMINANCE).to_array();
        let globals = Globals {
            view_proj: (self.camera.projection * self.camera.view).to_cols_array_2d(),
            light: light_view_proj().to_cols_array_2d(),
            sun,
        };
        queue.write_buffer(&self.globals, 0, bytemuck::bytes_of(&globals));
        let depth_attachment = |view, clear| wgpu::RenderPassDepthStencilAttachment {
            view,
            depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(clear), store: wgpu::StoreOp::Store }),
            stencil_ops: None,
        };
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("app shadow"),
                color_attachments: &[],
                depth_stencil_attachment: Some(depth_attachment(&self.shadow_view, 1.0)),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&self.shadow_pipeline);
            pass.set_bind_group(0, &self.shadow_group, &[]);
            pass.set_vertex_buffer(0, self.vertices.slice(..));
            pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..self.index_count, 0, 0..1);
        }
        let far = if self.camera.reversed_z { 0.0 } else { 1.0 };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("app main"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &self.color_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color { r: 9.0, g: 12.0, b: 16.0, a: 1.0 }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(depth_attachment(&self.depth_view, far)),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.main_pipeline);
        pass.set_bind_group(0, &self.group, &[]);
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..self.index_count, 0, 0..1);
    }

    /// This app's Reinhard tonemap of an HDR image into an 8-bit sRGB target.
    pub fn tonemap(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        hdr: &wgpu::TextureView,
        target: &wgpu::TextureView,
    ) {
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("tonemap"),
            layout: &self.tonemap_layout,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(hdr) }],
        });
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("app tonemap"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations { load: wgpu::LoadOp::Clear(wgpu::Color::BLACK), store: wgpu::StoreOp::Store },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.tonemap);
        pass.set_bind_group(0, &group, &[]);
        pass.draw(0..3, 0..1);
    }
}

/// A texture for Komorebi's output (HDR, renderable, readable).
pub fn hdr_target(device: &wgpu::Device, width: u32, height: u32) -> wgpu::Texture {
    texture(device, "shafted", (width, height), HDR)
}

pub const LDR: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

fn tonemap_pipeline(
    device: &wgpu::Device,
    display: wgpu::TextureFormat,
) -> (wgpu::RenderPipeline, wgpu::BindGroupLayout) {
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("tonemap"),
        entries: &[wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable: false },
                view_dimension: wgpu::TextureViewDimension::D2,
                multisampled: false,
            },
            count: None,
        }],
    });
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("tonemap"),
        source: wgpu::ShaderSource::Wgsl(TONEMAP.into()),
    });
    let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: None,
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("tonemap"),
        layout: Some(&pl),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs"),
            buffers: &[],
            compilation_options: Default::default(),
        },
        primitive: Default::default(),
        depth_stencil: None,
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs"),
            targets: &[Some(display.into())],
            compilation_options: Default::default(),
        }),
        multiview_mask: None,
        cache: None,
    });
    (pipeline, layout)
}
