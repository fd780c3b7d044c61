//! The GL backend (llvmpipe through EGL), the fallback where Vulkan is missing: every
//! technique renders there, finite and within a small FLIP of the Vulkan image, and a
//! pipeline a backend cannot build is an error that names it, never a panic.

mod common;

use komorebi::bench::metrics::flip_mean;
use komorebi::gpu::GpuContext;
use komorebi::headless::Headless;

fn render_on(backends: wgpu::Backends, technique: &str, soft: bool) -> komorebi::gpu::readback::Image {
    let ctx = common::strict(GpuContext::headless_on(backends).unwrap_or_else(|e| panic!("{backends:?}: {e}")));
    let soft = format!("volumetric.soft_shadows={soft}");
    let settings = common::settings(&[&format!("technique={technique}"), "scene.leaves_per_tree=400", &soft]);
    let mut h = Headless::with_context(ctx, &settings, 64, 36).unwrap_or_else(|e| panic!("{backends:?}: {e}"));
    h.render().unwrap();
    h.read_ldr()
}

#[test]
fn every_technique_renders_on_gl_like_on_vulkan() {
    // The marches with hard and with sun-disk shadows: each reads the shadow map its own way.
    let marches = ["volumetric", "epipolar"];
    let cases = common::techniques().into_iter().map(|t| (t, false)).chain(marches.map(|t| (t, true)));
    for (technique, soft) in cases {
        let gl = render_on(wgpu::Backends::GL, technique, soft);
        let vk = render_on(wgpu::Backends::VULKAN, technique, soft);
        assert!(common::all_finite(&gl), "{}: non-finite GL image", technique);
        let mean = gl.data.iter().sum::<f32>() / gl.data.len() as f32;
        assert!(mean > 0.05, "{}: GL image is black ({mean})", technique);
        let flip = flip_mean(&vk, &gl);
        println!("{technique} (soft shadows {soft}): FLIP(Vulkan, GL) = {flip:.4}");
        assert!(flip < 0.02, "{}: GL differs from Vulkan, FLIP {flip}", technique);
    }
}

#[test]
fn a_pipeline_the_backend_cannot_build_is_an_error_naming_it() {
    let ctx = common::strict(GpuContext::headless_on(wgpu::Backends::GL).unwrap_or_else(|e| panic!("GL: {e}")));
    // GLSL cannot load from a depth texture: what the occlusion pass once did.
    let src = "@group(0) @binding(0) var d: texture_depth_2d;
        @fragment fn fs() -> @location(0) vec4<f32> { return vec4<f32>(textureLoad(d, vec2<i32>(0), 0)); }
        @vertex fn vs() -> @builtin(position) vec4<f32> { return vec4<f32>(0.0); }";
    let err = ctx
        .creating("test occlusion pass", || {
            let module = ctx.device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("depth load"),
                source: wgpu::ShaderSource::Wgsl(src.into()),
            });
            ctx.device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("depth load"),
                layout: None,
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
                    targets: &[Some(wgpu::TextureFormat::Rgba8Unorm.into())],
                    compilation_options: Default::default(),
                }),
                multiview_mask: None,
                cache: None,
            })
        })
        .map(|_| ())
        .expect_err("GL cannot build this pipeline");
    let text = err.to_string();
    assert!(text.contains("test occlusion pass") && text.contains("Gl"), "{text}");
    assert!(text.contains("textureLoad"), "the cause is named: {text}");
}

/// The epipolar march runs on a list that a compute pass builds: every frame of the same
/// view must march the same samples. (wgpu's GL backend once dispatched it by a stale
/// indirect count, and frames differed.)
#[test]
fn epipolar_frames_of_one_view_are_identical_on_gl() {
    let first = render_on(wgpu::Backends::GL, "epipolar", false);
    for _ in 0..3 {
        let again = render_on(wgpu::Backends::GL, "epipolar", false);
        assert!(first.data == again.data, "two GL renders of one view differ");
    }
}

/// `--dump-buffers` on GL, which cannot copy depth textures to buffers: the shadow map
/// goes through a colour copy, with the same values as on Vulkan.
#[test]
fn buffers_dump_on_gl_with_the_shadow_map_as_on_vulkan() {
    let dir = std::env::temp_dir().join(format!("komorebi-gl-dump-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let settings = common::settings(&["technique=epipolar", "scene.leaves_per_tree=200", "shadow.resolution=256"]);
    let shadow = |backends| {
        let ctx = common::strict(GpuContext::headless_on(backends).unwrap_or_else(|e| panic!("{backends:?}: {e}")));
        let mut h = Headless::with_context(ctx, &settings, 64, 36).unwrap();
        h.render().unwrap();
        if backends == wgpu::Backends::GL {
            h.dump_buffers(&dir).unwrap_or_else(|e| panic!("GL dump: {e}"));
        }
        h.try_read_shadow_map().unwrap()
    };
    let (gl, vk) = (shadow(wgpu::Backends::GL), shadow(wgpu::Backends::VULKAN));
    for f in ["shadow_map.exr", "epipolar_inscatter.exr", "min_max.exr", "frame.json"] {
        assert!(dir.join(f).is_file(), "GL dump lacks {f}");
    }
    let worst = gl.data.iter().zip(&vk.data).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
    assert!(worst < 1e-5, "shadow maps differ by {worst}");
    let _ = std::fs::remove_dir_all(&dir);
}
