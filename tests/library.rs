//! The library entry point on an application's own frame: the `own_scene` example's
//! app (pillars under a roof with holes, its own shaders, depth buffer and shadow map),
//! driven headless through the same code path as the example.

#[path = "../examples/own_scene/app.rs"]
mod app;
mod common;

use glam::{Vec2, Vec3};
use komorebi::atmosphere::phase::henyey_greenstein;
use komorebi::gpu::readback::{read_texture, Image};
use komorebi::{
    AppFrame, CameraInput, CascadeInput, Cascades, DepthConvention, GpuContext, LibraryError, LightShafts, ShadowInput,
    ShaftOptions, SunInput,
};

const W: u32 = 96;
const H: u32 = 54;
const BETA_MIE: f32 = 0.04;
const MAX_DISTANCE: f32 = 30.0;

fn ctx() -> GpuContext {
    common::strict(GpuContext::headless().unwrap_or_else(|e| panic!("{e}")))
}

/// A march that converges: full resolution, many samples, no jitter or blur, no shadow
/// emphasis, Mie only.
fn options(beta_mie: f32) -> ShaftOptions {
    let mut o = ShaftOptions::default();
    o.medium.beta_rayleigh = Vec3::ZERO;
    o.medium.beta_mie = Vec3::splat(beta_mie);
    o.volumetric.resolution_scale = 1.0;
    o.volumetric.samples = 256;
    o.volumetric.jitter = komorebi::settings::Jitter::None;
    o.volumetric.blur = komorebi::settings::Blur::None;
    o.volumetric.shadow_contrast = 0.0;
    o.volumetric.max_distance = MAX_DISTANCE;
    o
}

fn frame<'a>(scene: &'a app::OwnScene, color: &'a wgpu::TextureView, output: &'a wgpu::TextureView) -> AppFrame<'a> {
    let c = &scene.camera;
    let depth = if c.reversed_z { DepthConvention::Reversed } else { DepthConvention::Standard };
    AppFrame {
        color,
        depth: &scene.depth_view,
        camera: CameraInput { view: c.view, projection: c.projection, near: app::NEAR, far: app::FAR, depth },
        shadow: ShadowInput {
            map: &scene.shadow_view,
            light_view_proj: app::light_view_proj(),
            depth: DepthConvention::Standard,
            cascades: Cascades::NONE,
        },
        sun: SunInput { direction: app::sun_direction(), illuminance: Vec3::splat(app::SUN_ILLUMINANCE) },
        output,
    }
}

/// Renders the app, then the shafts over `black` (the app's colour replaced by zero, so
/// the output is L_in alone) or over the app's own colour.
fn shafts(
    ctx: &GpuContext,
    reversed_z: bool,
    options: &ShaftOptions,
    over_black: bool,
) -> (Image, Image, app::OwnScene) {
    let (device, queue) = (&ctx.device, &ctx.queue);
    let scene = app::OwnScene::new(device, W, H, reversed_z, app::LDR);
    let black = app::hdr_target(device, W, H);
    let out = app::hdr_target(device, W, H);
    let mut enc = device.create_command_encoder(&Default::default());
    scene.draw(queue, &mut enc);
    clear(&mut enc, &black.create_view(&Default::default()));
    queue.submit([enc.finish()]);
    let mut lib = LightShafts::new(device, queue, options, app::HDR).unwrap();
    let mut enc = device.create_command_encoder(&Default::default());
    let color = if over_black { black.create_view(&Default::default()) } else { scene.color_view.clone() };
    lib.render(device, queue, &mut enc, &frame(&scene, &color, &out.create_view(&Default::default()))).unwrap();
    queue.submit([enc.finish()]);
    let result = read_texture(device, queue, &out);
    let app_color = read_texture(device, queue, &scene.color);
    ctx.check("the library frame").unwrap();
    (result, app_color, scene)
}

fn clear(enc: &mut wgpu::CommandEncoder, view: &wgpu::TextureView) {
    enc.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some("clear"),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations { load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT), store: wgpu::StoreOp::Store },
        })],
        depth_stencil_attachment: None,
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    });
}

/// The same single-scattering integral on the CPU, with sun visibility from a ray test
/// against the app's blocks: (in-scatter, fraction of the ray that is lit). Rayleigh is
/// zero in these options, so the integrand is Mie alone.
fn cpu_inscatter(scene: &app::OwnScene, depth: &Image, x: u32, y: u32) -> (f64, f64) {
    let c = &scene.camera;
    let convention = if c.reversed_z { DepthConvention::Reversed } else { DepthConvention::Standard };
    let cam = komorebi::scene::Camera::from_matrices(c.view, c.projection, app::NEAR, app::FAR, convention);
    let uv = Vec2::new((x as f32 + 0.5) / W as f32, (y as f32 + 0.5) / H as f32);
    let ray = cam.ray_dir(uv);
    let d = depth.at(x, y)[0];
    let sky = if c.reversed_z { d <= 0.0 } else { d >= 1.0 };
    let s = if sky { MAX_DISTANCE } else { (cam.linear_depth(d) * ray.length()).min(MAX_DISTANCE) } as f64;
    let dir = ray.normalize().as_dvec3();
    let to_sun = app::sun_direction().as_dvec3();
    let cos = dir.dot(to_sun);
    let beta = BETA_MIE as f64 * henyey_greenstein(cos, ShaftOptions::default().medium.mie_g as f64);
    let blocks = app::blocks();
    let n = 600;
    let dt = s / n as f64;
    let (mut sum, mut lit) = (0.0, 0);
    for i in 0..n {
        let t = (i as f64 + 0.5) * dt;
        let p = (cam.position.as_dvec3() + dir * t).as_vec3();
        if !blocks.iter().any(|b| b.hit(p, app::sun_direction())) {
            sum += (-(BETA_MIE as f64) * t).exp() * dt;
            lit += 1;
        }
    }
    (beta * app::SUN_ILLUMINANCE as f64 * sum, lit as f64 / n as f64)
}

fn luminance(t: &[f32]) -> f64 {
    (0.2126 * t[0] + 0.7152 * t[1] + 0.0722 * t[2]) as f64
}

#[test]
fn shafts_appear_where_a_cpu_ray_test_says_the_air_is_lit_and_nowhere_else() {
    let ctx = ctx();
    let (l_in, _, scene) = shafts(&ctx, false, &options(BETA_MIE), true);
    let depth = read_texture(&ctx.device, &ctx.queue, &scene.depth);
    let (mut dark, mut lit_gpu, mut lit_cpu, mut lit_n) = (Vec::new(), 0.0, 0.0, 0);
    for y in (0..H).step_by(3) {
        for x in (0..W).step_by(3) {
            let (expect, fraction) = cpu_inscatter(&scene, &depth, x, y);
            let got = luminance(l_in.at(x, y));
            if fraction == 0.0 {
                dark.push(got);
            } else if fraction > 0.05 {
                lit_gpu += got;
                lit_cpu += expect;
                lit_n += 1;
            }
        }
    }
    assert!(dark.len() > 20 && lit_n > 20, "{} shadowed and {lit_n} lit rays", dark.len());
    let lit_mean = lit_cpu / lit_n as f64;
    let worst_dark = dark.iter().cloned().fold(0.0, f64::max);
    println!("lit: GPU {lit_gpu:.3} CPU {lit_cpu:.3} over {lit_n} rays; worst shadowed ray {worst_dark:.2e}");
    assert!(((lit_gpu - lit_cpu) / lit_cpu).abs() < 0.08, "lit air: GPU {lit_gpu} against CPU {lit_cpu}");
    assert!(worst_dark < 0.02 * lit_mean, "light in shadowed air: {worst_dark} (lit rays average {lit_mean})");
}

/// Epipolar sampling on the application's frame and shadow map: the same lit air as the
/// per-pixel march, within the interpolation's error.
#[test]
fn epipolar_sampling_runs_on_the_applications_frame_like_the_march() {
    let ctx = ctx();
    let mut o = options(BETA_MIE);
    let (march, _, _) = shafts(&ctx, false, &o, true);
    o.technique = "epipolar".into();
    let (epipolar, _, _) = shafts(&ctx, false, &o, true);
    let (a, b): (f64, f64) = march
        .texels()
        .zip(epipolar.texels())
        .fold((0.0, 0.0), |(d, s), (x, y)| (d + (luminance(x) - luminance(y)).abs(), s + luminance(x)));
    println!("epipolar against the march: {:.2}% of the in-scatter", 100.0 * a / b);
    assert!(b > 0.0 && a / b < 0.03, "epipolar differs from the march by {:.2}% of the in-scatter", 100.0 * a / b);
}

#[test]
fn with_zero_scattering_the_output_is_the_applications_frame() {
    let ctx = ctx();
    let (out, color, _) = shafts(&ctx, false, &options(0.0), false);
    assert!(out.data.iter().zip(&color.data).all(|(a, b)| a == b), "the frame changed with nothing to scatter");
    assert!(color.data.iter().any(|v| *v > 0.5), "the app drew something");
}

#[test]
fn reversed_and_standard_depth_give_the_same_shafts() {
    let ctx = ctx();
    let (standard, _, _) = shafts(&ctx, false, &options(BETA_MIE), true);
    let (reversed, _, _) = shafts(&ctx, true, &options(BETA_MIE), true);
    let (a, b): (f64, f64) = standard
        .texels()
        .zip(reversed.texels())
        .fold((0.0, 0.0), |(d, s), (x, y)| (d + (luminance(x) - luminance(y)).abs(), s + luminance(x)));
    assert!(b > 0.0 && a / b < 0.01, "the conventions differ by {:.2}% of the in-scatter", 100.0 * a / b);
}

#[test]
fn wrong_inputs_are_errors_that_say_what_to_change_never_panics() {
    let ctx = ctx();
    let (device, queue) = (&ctx.device, &ctx.queue);
    let scene = app::OwnScene::new(device, W, H, false, app::LDR);
    let out = app::hdr_target(device, W, H).create_view(&Default::default());
    let mut lib = LightShafts::new(device, queue, &ShaftOptions::default(), app::HDR).unwrap();
    let mut run = |f: &AppFrame| {
        let mut enc = device.create_command_encoder(&Default::default());
        let r = lib.render(device, queue, &mut enc, f);
        drop(enc);
        r
    };
    let small = app::hdr_target(device, W / 2, H).create_view(&Default::default());
    let unbound = device
        .create_texture(&wgpu::TextureDescriptor {
            label: None,
            size: wgpu::Extent3d { width: W, height: H, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Depth32Float,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        })
        .create_view(&Default::default());
    let base = || frame(&scene, &scene.color_view, &out);
    let check = |r: Result<(), LibraryError>, needle: &str| {
        let e = r.expect_err(needle).to_string();
        assert!(e.contains(needle), "`{needle}` missing from: {e}");
    };
    check(run(&AppFrame { color: &scene.depth_view, ..base() }), "colour texture has format Depth32Float");
    check(run(&AppFrame { depth: &scene.color_view, ..base() }), "Depth16Unorm, Depth24Plus or Depth32Float");
    check(run(&AppFrame { output: &small, ..base() }), "give the colour, depth and output textures one size");
    check(run(&AppFrame { depth: &unbound, ..base() }), "TextureUsages::TEXTURE_BINDING");
    let perspective = glam::camera::rh::proj::directx::perspective(1.0, 1.0, 1.0, 50.0);
    let shadow = ShadowInput { light_view_proj: perspective, ..base().shadow };
    check(run(&AppFrame { shadow, ..base() }), "not an orthographic projection");
    let camera = CameraInput { near: 5.0, far: 1.0, ..base().camera };
    check(run(&AppFrame { camera, ..base() }), "0 < near < far");
    let sun = SunInput { direction: Vec3::NAN, ..base().sun };
    check(run(&AppFrame { sun, ..base() }), "not finite");
    let none = ShaftOptions { technique: "none".into(), ..Default::default() };
    let e = LightShafts::new(device, queue, &none, app::HDR).err().expect("`none` is not offered").to_string();
    assert!(e.contains("volumetric") && e.contains("radial-blur"), "{e}");
    let bad = ShaftOptions {
        volumetric: komorebi::settings::VolumetricSettings { samples: 0, ..Default::default() },
        ..Default::default()
    };
    let e = LightShafts::new(device, queue, &bad, app::HDR).err().expect("0 samples").to_string();
    assert!(e.contains("volumetric.samples"), "{e}");
    ctx.check("the refused frames").expect("no wgpu validation error reached the device");
}

/// #17 in the library: a haze given as its own term, with neither a height profile nor
/// noise, is the same homogeneous medium as that density in `beta_mie`.
#[test]
fn a_homogeneous_haze_term_gives_the_shafts_of_the_same_mie_coefficient() {
    let ctx = ctx();
    let (plain, _, _) = shafts(&ctx, false, &options(BETA_MIE), true);
    let mut o = options(0.0);
    o.medium.haze = Some(komorebi::Haze { density: BETA_MIE, ..Default::default() });
    let (haze, _, _) = shafts(&ctx, false, &o, true);
    assert!(plain.data.iter().any(|v| *v > 0.0), "the shafts are there");
    assert_eq!(plain.data, haze.data, "the same medium, the same shafts");
}

/// #17 in the library: a height profile and a fog volume around the camera reach the
/// application's frame: the volume (five times the haze's density, so that it adds light
/// even as it dims the sun through its 20 m) adds in-scatter, and the
/// profile (thinner above its base) takes most of it away.
#[test]
fn height_fog_and_fog_volumes_reach_the_applications_frame() {
    let ctx = ctx();
    let scene = app::OwnScene::new(&ctx.device, W, H, false, app::LDR);
    let eye = scene.camera.view.inverse().w_axis.truncate();
    let total = |haze: komorebi::Haze| {
        let mut o = options(0.0);
        o.medium.haze = Some(haze);
        let img = shafts(&ctx, false, &o, true).0;
        assert!(img.data.iter().all(|v| v.is_finite()), "NaN or Inf with {o:?}");
        img.texels().map(luminance).sum::<f64>()
    };
    let base = komorebi::Haze { density: BETA_MIE * 0.25, ..Default::default() };
    let volume = komorebi::settings::FogVolume {
        shape: komorebi::settings::VolumeShape::Box,
        center: eye.to_array(),
        size: [40.0, 40.0, 40.0],
        density: BETA_MIE,
        edge_m: 0.5,
    };
    let plain = total(base.clone());
    let pooled = total(komorebi::Haze { volumes: vec![volume], ..base.clone() });
    let falling = total(komorebi::Haze { height_m: 1.0, base_m: eye.y - 3.0, ..base });
    println!(
        "library: a volume around the camera scales the in-scatter by {:.2}, a height profile by {:.3}",
        pooled / plain,
        falling / plain
    );
    assert!(pooled > 1.2 * plain, "the volume added too little: {pooled} against {plain}");
    assert!(falling < 0.5 * plain, "the profile thinned too little: {falling} against {plain}");
}

/// Bad haze options are errors naming the setting, as in a preset.
#[test]
fn bad_haze_options_are_errors_naming_the_setting() {
    let ctx = ctx();
    let with = |haze: komorebi::Haze| {
        let mut o = ShaftOptions::default();
        o.medium.haze = Some(haze);
        LightShafts::new(&ctx.device, &ctx.queue, &o, app::HDR).err().map(|e| e.to_string()).unwrap_or_default()
    };
    let e = with(komorebi::Haze { density: f32::NAN, ..Default::default() });
    assert!(e.contains("atmosphere.haze"), "{e}");
    let e = with(komorebi::Haze { volumes: vec![Default::default(); 9], ..Default::default() });
    assert!(e.contains("at most 8"), "{e}");
    let e = with(komorebi::Haze { drift_m: f32::INFINITY, ..Default::default() });
    assert!(e.contains("drift_m"), "{e}");
}

/// A copy of the depth texture `src` in `format`, reversed (1 − d) if asked: a full-screen
/// pass that writes each texel's depth, as an application that renders either
/// convention into any depth format would have it.
/// How [`depth_copy`] writes the standard depth it reads.
#[derive(Clone, Copy, PartialEq)]
enum CopyDepth {
    /// As it is.
    Same = 0,
    /// 1 − d: the reversed convention of an orthographic map.
    Reversed = 1,
    /// near / z, sky 0: Bevy's infinite reversed Z.
    ReversedInfinite = 2,
}

fn depth_copy(
    ctx: &GpuContext,
    src: &wgpu::TextureView,
    size: (u32, u32),
    format: wgpu::TextureFormat,
    mode: CopyDepth,
) -> wgpu::Texture {
    let device = &ctx.device;
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("depth copy"),
        source: wgpu::ShaderSource::Wgsl(
            "override MODE: u32 = 0u;
            override NEAR: f32 = 0.1;
            override FAR: f32 = 200.0;
            @group(0) @binding(0) var src: texture_depth_2d;
            @vertex fn vs(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
                let p = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
                return vec4<f32>(p * 2.0 - 1.0, 0.0, 1.0);
            }
            @fragment fn fs(@builtin(position) p: vec4<f32>) -> @builtin(frag_depth) f32 {
                let d = textureLoad(src, vec2<i32>(p.xy), 0);
                // Standard d to infinite reversed: z from eq (3), then near / z; sky to 0.
                let z = NEAR * FAR / (FAR - d * (FAR - NEAR));
                let infinite = select(NEAR / z, 0.0, d >= 1.0);
                return select(select(d, 1.0 - d, MODE == 1u), infinite, MODE == 2u);
            }"
            .into(),
        ),
    });
    let constants = [("MODE", mode as u32 as f64), ("NEAR", app::NEAR as f64), ("FAR", app::FAR as f64)];
    let options = wgpu::PipelineCompilationOptions { constants: &constants, ..Default::default() };
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("depth copy"),
        layout: None,
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs"),
            buffers: &[],
            compilation_options: options.clone(),
        },
        primitive: Default::default(),
        depth_stencil: Some(wgpu::DepthStencilState {
            format,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Always),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs"),
            targets: &[],
            compilation_options: options,
        }),
        multiview_mask: None,
        cache: None,
    });
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("depth copy"),
        size: wgpu::Extent3d { width: size.0, height: size.1, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        view_formats: &[],
    });
    let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(src) }],
    });
    let mut enc = device.create_command_encoder(&Default::default());
    {
        let view = texture.create_view(&Default::default());
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("depth copy"),
            color_attachments: &[],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &view,
                depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(0.0), store: wgpu::StoreOp::Store }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &group, &[]);
        pass.draw(0..3, 0..1);
    }
    ctx.queue.submit([enc.finish()]);
    texture
}

/// The light's view-projection for a map written reversed: clip z' = w − z (1 − z for an
/// orthographic projection).
fn reversed(m: glam::Mat4) -> glam::Mat4 {
    glam::Mat4::from_cols(
        glam::Vec4::X,
        glam::Vec4::Y,
        glam::Vec4::new(0.0, 0.0, -1.0, 0.0),
        glam::Vec4::new(0.0, 0.0, 1.0, 1.0),
    ) * m
}

/// The app's own scene at W × H (standard depth), drawn and submitted.
fn drawn_scene(ctx: &GpuContext) -> app::OwnScene {
    let scene = app::OwnScene::new(&ctx.device, W, H, false, app::LDR);
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    scene.draw(&ctx.queue, &mut enc);
    ctx.queue.submit([enc.finish()]);
    scene
}

/// The scene's own shadow map, as drawn: standard depth.
fn standard_shadow(scene: &app::OwnScene) -> ShadowInput<'_> {
    ShadowInput {
        map: &scene.shadow_view,
        light_view_proj: app::light_view_proj(),
        depth: DepthConvention::Standard,
        cascades: Cascades::NONE,
    }
}

/// The shafts over black (L_in alone) of `lib` on the app's frame with the given depth
/// buffer and shadow input.
fn shafts_with(
    ctx: &GpuContext,
    lib: &mut LightShafts,
    scene: &app::OwnScene,
    depth: &wgpu::TextureView,
    shadow: ShadowInput,
) -> Image {
    shafts_seen_by(ctx, lib, scene, depth, shadow, None)
}

/// [`shafts_with`], through another camera input than the app's when one is given.
fn shafts_seen_by(
    ctx: &GpuContext,
    lib: &mut LightShafts,
    scene: &app::OwnScene,
    depth: &wgpu::TextureView,
    shadow: ShadowInput,
    camera: Option<CameraInput>,
) -> Image {
    let (device, queue) = (&ctx.device, &ctx.queue);
    let black = app::hdr_target(device, W, H);
    let out = app::hdr_target(device, W, H);
    let mut enc = device.create_command_encoder(&Default::default());
    clear(&mut enc, &black.create_view(&Default::default()));
    let (color, output) = (black.create_view(&Default::default()), out.create_view(&Default::default()));
    let own = frame(scene, &color, &output);
    let f = AppFrame { depth, shadow, camera: camera.unwrap_or(own.camera), ..own };
    lib.render(device, queue, &mut enc, &f).unwrap();
    queue.submit([enc.finish()]);
    ctx.check("the library frame").unwrap();
    read_texture(device, queue, &out)
}

/// Σ|a − b| over Σ|b|, in luminance.
fn relative(a: &Image, b: &Image) -> f64 {
    let (d, s) = a
        .texels()
        .zip(b.texels())
        .fold((0.0, 0.0), |(d, s), (x, y)| (d + (luminance(x) - luminance(y)).abs(), s + luminance(y)));
    d / s
}

/// The shadow map in either convention and every depth format the library takes
/// (Depth16Unorm, Depth24Plus, Depth32Float), and the camera's depth in each format, give
/// the shafts of the app's own Depth32Float buffers; a reversed map declared standard
/// does not (so the comparison can tell).
#[test]
fn every_depth_format_and_a_reversed_shadow_map_give_the_same_shafts() {
    let ctx = ctx();
    let scene = drawn_scene(&ctx);
    // One instance for every input, without history: a frame's shafts are its inputs' alone.
    let mut o = options(BETA_MIE);
    o.volumetric.temporal = false;
    let mut lib = LightShafts::new(&ctx.device, &ctx.queue, &o, app::HDR).unwrap();
    let own = standard_shadow(&scene);
    let reference = shafts_with(&ctx, &mut lib, &scene, &scene.depth_view, own);
    assert!(reference.texels().map(luminance).sum::<f64>() > 0.0, "the shafts are there");
    use wgpu::TextureFormat::{Depth16Unorm, Depth24Plus, Depth32Float};
    let shadow_size = (app::SHADOW_SIZE, app::SHADOW_SIZE);
    for format in [Depth16Unorm, Depth24Plus, Depth32Float] {
        for convention in [DepthConvention::Standard, DepthConvention::Reversed] {
            let rev = convention == DepthConvention::Reversed;
            let mode = if rev { CopyDepth::Reversed } else { CopyDepth::Same };
            let map = depth_copy(&ctx, &scene.shadow_view, shadow_size, format, mode).create_view(&Default::default());
            let light_view_proj = if rev { reversed(app::light_view_proj()) } else { app::light_view_proj() };
            let got = shafts_with(
                &ctx,
                &mut lib,
                &scene,
                &scene.depth_view,
                ShadowInput { map: &map, light_view_proj, depth: convention, cascades: Cascades::NONE },
            );
            let e = relative(&got, &reference);
            println!("shadow map {format:?} {convention:?}: {:.3}% of the in-scatter", 100.0 * e);
            assert!(e < 0.01, "shadow map {format:?} {convention:?} differs by {:.2}%", 100.0 * e);
            if rev {
                let wrong = ShadowInput {
                    map: &map,
                    light_view_proj,
                    depth: DepthConvention::Standard,
                    cascades: Cascades::NONE,
                };
                let e = relative(&shafts_with(&ctx, &mut lib, &scene, &scene.depth_view, wrong), &reference);
                assert!(e > 0.1, "a reversed map declared standard changes the shafts by only {:.2}%", 100.0 * e);
            }
        }
        let depth =
            depth_copy(&ctx, &scene.depth_view, (W, H), format, CopyDepth::Same).create_view(&Default::default());
        let e = relative(&shafts_with(&ctx, &mut lib, &scene, &depth, own), &reference);
        println!("camera depth {format:?}: {:.3}% of the in-scatter", 100.0 * e);
        assert!(e < 0.01, "camera depth {format:?} differs by {:.2}%", 100.0 * e);
    }
}

/// Epipolar sampling skips lit and shadowed runs with min/max trees of the stored depth:
/// a reversed map (1 nearest the sun, as Bevy's) gives the shafts of the standard map, as
/// with the march (the trees compare in one convention whichever way the map runs).
#[test]
fn epipolar_sampling_reads_a_reversed_shadow_map_like_a_standard_one() {
    let ctx = ctx();
    let scene = drawn_scene(&ctx);
    let mut o = options(BETA_MIE);
    o.technique = "epipolar".into();
    o.volumetric.temporal = false;
    let mut lib = LightShafts::new(&ctx.device, &ctx.queue, &o, app::HDR).unwrap();
    let reference = shafts_with(&ctx, &mut lib, &scene, &scene.depth_view, standard_shadow(&scene));
    let shadow_size = (app::SHADOW_SIZE, app::SHADOW_SIZE);
    let map = depth_copy(&ctx, &scene.shadow_view, shadow_size, wgpu::TextureFormat::Depth32Float, CopyDepth::Reversed)
        .create_view(&Default::default());
    let reversed_map = ShadowInput {
        map: &map,
        light_view_proj: reversed(app::light_view_proj()),
        depth: DepthConvention::Reversed,
        cascades: Cascades::NONE,
    };
    let e = relative(&shafts_with(&ctx, &mut lib, &scene, &scene.depth_view, reversed_map), &reference);
    println!("epipolar, reversed map: {:.3}% of the in-scatter", 100.0 * e);
    assert!(reference.texels().map(luminance).sum::<f64>() > 0.0, "the shafts are there");
    assert!(e < 0.01, "a reversed map changes epipolar's shafts by {:.2}%", 100.0 * e);
}

/// Bevy's projection is infinite reversed Z (d = near / z, no far plane). The app's
/// standard buffer rewritten in that form, with the infinite projection, gives the shafts
/// of the standard buffer; the same buffer read as standard Z does not.
#[test]
fn an_infinite_reversed_depth_buffer_gives_the_same_shafts() {
    let ctx = ctx();
    let scene = drawn_scene(&ctx);
    let mut o = options(BETA_MIE);
    o.volumetric.temporal = false;
    let mut lib = LightShafts::new(&ctx.device, &ctx.queue, &o, app::HDR).unwrap();
    let reference = shafts_with(&ctx, &mut lib, &scene, &scene.depth_view, standard_shadow(&scene));
    let depth =
        depth_copy(&ctx, &scene.depth_view, (W, H), wgpu::TextureFormat::Depth32Float, CopyDepth::ReversedInfinite)
            .create_view(&Default::default());
    let p = scene.camera.projection;
    let w = glam::Vec4::new(0.0, 0.0, app::NEAR, 0.0);
    let infinite = glam::Mat4::from_cols(p.x_axis, p.y_axis, glam::Vec4::new(0.0, 0.0, 0.0, -1.0), w);
    let camera =
        |depth| CameraInput { view: scene.camera.view, projection: infinite, near: app::NEAR, far: app::FAR, depth };
    let seen = |lib: &mut LightShafts, convention| {
        shafts_seen_by(&ctx, lib, &scene, &depth, standard_shadow(&scene), Some(camera(convention)))
    };
    let e = relative(&seen(&mut lib, DepthConvention::ReversedInfinite), &reference);
    println!("infinite reversed Z: {:.3}% of the in-scatter", 100.0 * e);
    assert!(e < 0.01, "infinite reversed Z differs by {:.2}%", 100.0 * e);
    let wrong = relative(&seen(&mut lib, DepthConvention::Standard), &reference);
    assert!(wrong > 0.3, "read as standard Z the shafts change by only {:.2}%", 100.0 * wrong);
}

/// Bevy's post-process targets ping-pong: the colour alternates between two textures
/// every frame. Both get the shafts a single texture gets, and once each has been seen,
/// alternating allocates nothing: wgpu's live-object counters stay flat.
#[test]
fn alternating_colour_textures_rebind_without_allocating() {
    use komorebi::gpu::memory::GpuCounts;
    let ctx = ctx();
    let (device, queue) = (&ctx.device, &ctx.queue);
    let scene = drawn_scene(&ctx);
    let mut o = options(BETA_MIE);
    o.volumetric.temporal = false;
    let mut lib = LightShafts::new(device, queue, &o, app::HDR).unwrap();
    let reference = shafts_with(&ctx, &mut lib, &scene, &scene.depth_view, standard_shadow(&scene));
    let targets = [app::hdr_target(device, W, H), app::hdr_target(device, W, H)];
    let views = targets.each_ref().map(|t| t.create_view(&Default::default()));
    let out = app::hdr_target(device, W, H);
    let output = out.create_view(&Default::default());
    let mut enc = device.create_command_encoder(&Default::default());
    views.iter().for_each(|v| clear(&mut enc, v));
    queue.submit([enc.finish()]);
    let mut settled = None;
    for i in 0..12 {
        let mut enc = device.create_command_encoder(&Default::default());
        lib.render(device, queue, &mut enc, &frame(&scene, &views[i % 2], &output)).unwrap();
        queue.submit([enc.finish()]);
        let _ = device.poll(wgpu::PollType::wait_indefinitely());
        let counts = GpuCounts::of(device);
        match &settled {
            None if i == 3 => settled = Some(counts),
            Some(s) => assert_eq!(&counts, s, "frame {i} allocated or freed"),
            None => {}
        }
        if i >= 10 {
            let e = relative(&read_texture(device, queue, &out), &reference);
            assert!(e < 1e-3, "frame {i}, colour texture {}: {:.3}% off the single texture's shafts", i % 2, 100.0 * e);
        }
    }
    ctx.check("ping-pong frames").unwrap();
}

/// A multisampled depth buffer (Bevy's default 4× MSAA) is refused with an error that says
/// how to turn it off, never read wrongly or panicked on.
#[test]
fn a_multisampled_depth_buffer_is_an_error_naming_msaa_off() {
    let ctx = ctx();
    let (device, queue) = (&ctx.device, &ctx.queue);
    let scene = drawn_scene(&ctx);
    let msaa = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("msaa depth"),
        size: wgpu::Extent3d { width: W, height: H, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 4,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Depth32Float,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        view_formats: &[],
    });
    let depth = msaa.create_view(&Default::default());
    let mut lib = LightShafts::new(device, queue, &options(BETA_MIE), app::HDR).unwrap();
    let (color, out) = (app::hdr_target(device, W, H), app::hdr_target(device, W, H));
    let (color, output) = (color.create_view(&Default::default()), out.create_view(&Default::default()));
    let mut enc = device.create_command_encoder(&Default::default());
    let err =
        lib.render(device, queue, &mut enc, &AppFrame { depth: &depth, ..frame(&scene, &color, &output) }).unwrap_err();
    assert!(matches!(err, LibraryError::Multisampled { samples: 4, .. }), "{err}");
    assert!(err.to_string().contains("Msaa::Off"), "{err}");
    let infinite_map = ShadowInput { depth: DepthConvention::ReversedInfinite, ..standard_shadow(&scene) };
    let err = lib
        .render(device, queue, &mut enc, &AppFrame { shadow: infinite_map, ..frame(&scene, &color, &output) })
        .unwrap_err();
    assert!(matches!(err, LibraryError::InfiniteShadowDepth), "{err}");
    ctx.check("refused frames").unwrap();
}

/// Froxels through the library: the same lit air as the march, within the grid's error.
#[test]
fn froxels_run_on_the_applications_frame_like_the_march() {
    let ctx = ctx();
    let mut o = options(BETA_MIE);
    let (march, _, _) = shafts(&ctx, false, &o, true);
    o.technique = "froxel".into();
    let (froxel, _, _) = shafts(&ctx, false, &o, true);
    assert!(froxel.data.iter().all(|v| v.is_finite()), "NaN or Inf");
    let total = |i: &Image| i.texels().map(luminance).sum::<f64>();
    let (e, ratio) = (relative(&froxel, &march), total(&froxel) / total(&march));
    println!("froxel against the march: {:.2}% per pixel, total {ratio:.3}", 100.0 * e);
    assert!((ratio - 1.0).abs() < 0.1, "froxel's total in-scatter is {ratio} of the march's");
    assert!(e < 0.25, "froxel differs from the march by {:.2}% per pixel", 100.0 * e);
}

/// Radial blur through the library: with the sun ahead on screen it adds light that
/// gathers toward the sun's screen position; with the sun behind the camera it adds
/// nothing (the effect fades out as the sun leaves the screen).
#[test]
fn radial_blur_runs_on_the_applications_frame() {
    let ctx = ctx();
    let (device, queue) = (&ctx.device, &ctx.queue);
    let scene = app::OwnScene::new(device, W, H, false, app::LDR);
    let mut enc = device.create_command_encoder(&Default::default());
    scene.draw(queue, &mut enc);
    queue.submit([enc.finish()]);
    let o = ShaftOptions { technique: "radial-blur".into(), ..options(BETA_MIE) };
    let mut lib = LightShafts::new(device, queue, &o, app::HDR).unwrap();
    let c = &scene.camera;
    let forward = -c.view.row(2).truncate().normalize();
    let ahead = (forward + Vec3::Y * 0.15).normalize();
    let added = |lib: &mut LightShafts, direction: Vec3| {
        let out = app::hdr_target(device, W, H);
        let output = out.create_view(&Default::default());
        let sun = SunInput { direction, illuminance: Vec3::splat(app::SUN_ILLUMINANCE) };
        let mut enc = device.create_command_encoder(&Default::default());
        lib.render(device, queue, &mut enc, &AppFrame { sun, ..frame(&scene, &scene.color_view, &output) }).unwrap();
        queue.submit([enc.finish()]);
        let (result, color) = (read_texture(device, queue, &out), read_texture(device, queue, &scene.color));
        let d: Vec<f64> = result.texels().zip(color.texels()).map(|(r, c)| luminance(r) - luminance(c)).collect();
        d
    };
    let lit = added(&mut lib, ahead);
    assert!(lit.iter().all(|v| v.is_finite()) && lit.iter().sum::<f64>() > 0.0, "radial blur adds light");
    let clip = c.projection * c.view * ahead.extend(0.0);
    let sun_px = Vec2::new((clip.x / clip.w * 0.5 + 0.5) * W as f32, (0.5 - clip.y / clip.w * 0.5) * H as f32);
    let (mut near, mut far) = (0.0, 0.0);
    for (i, v) in lit.iter().enumerate() {
        let p = Vec2::new((i as u32 % W) as f32 + 0.5, (i as u32 / W) as f32 + 0.5);
        if p.distance(sun_px) < H as f32 * 0.25 {
            near += v.max(0.0)
        } else {
            far += v.max(0.0)
        }
    }
    let area = std::f32::consts::PI * (H as f32 * 0.25).powi(2) / (W * H) as f32;
    println!(
        "radial blur in the library: {:.1}% of the added light within a quarter-height of the sun ({:.1}% of the area)",
        100.0 * near / (near + far),
        100.0 * area
    );
    assert!(near / (near + far) > 2.0 * area as f64, "the streaks gather toward the sun at {sun_px}");
    let behind = added(&mut lib, -ahead);
    assert!(behind.iter().all(|v| v.abs() < 1e-6), "the sun behind the camera adds light");
}

/// `set_options` takes effect on the next frame exactly as a new `LightShafts` with those
/// options would; and changing the technique is refused with what to do instead.
#[test]
fn set_options_gives_the_frame_of_a_new_instance_with_those_options() {
    let ctx = ctx();
    let scene = drawn_scene(&ctx);
    let own = standard_shadow(&scene);
    let mut lib = LightShafts::new(&ctx.device, &ctx.queue, &options(BETA_MIE), app::HDR).unwrap();
    let before = shafts_with(&ctx, &mut lib, &scene, &scene.depth_view, own);
    let thicker = options(2.0 * BETA_MIE);
    lib.set_options(&thicker).unwrap();
    let changed = shafts_with(&ctx, &mut lib, &scene, &scene.depth_view, own);
    let mut fresh = LightShafts::new(&ctx.device, &ctx.queue, &thicker, app::HDR).unwrap();
    let expected = shafts_with(&ctx, &mut fresh, &scene, &scene.depth_view, own);
    assert_eq!(changed.data, expected.data, "set_options differs from a new instance with the options");
    assert!(relative(&changed, &before) > 0.1, "twice the Mie coefficient changed the shafts too little");
    let e = lib.set_options(&ShaftOptions { technique: "epipolar".into(), ..thicker }).unwrap_err().to_string();
    assert!(e.contains("make a new LightShafts"), "{e}");
}

/// The library's temporal march accumulates over frames, and `cut_history` drops what it
/// has: the frame after a cut is bit for bit a new instance's first frame.
#[test]
fn cut_history_makes_the_next_frame_a_first_frame() {
    let ctx = ctx();
    let scene = drawn_scene(&ctx);
    let own = standard_shadow(&scene);
    let mut o = options(BETA_MIE);
    (o.volumetric.samples, o.volumetric.jitter, o.volumetric.temporal) = (4, komorebi::settings::Jitter::Blue, true);
    let mut lib = LightShafts::new(&ctx.device, &ctx.queue, &o, app::HDR).unwrap();
    let first = shafts_with(&ctx, &mut lib, &scene, &scene.depth_view, own);
    let mut accumulated = first.clone();
    for _ in 0..4 {
        accumulated = shafts_with(&ctx, &mut lib, &scene, &scene.depth_view, own);
    }
    assert!(relative(&accumulated, &first) > 1e-3, "the history changed nothing over four frames");
    lib.cut_history();
    let after_cut = shafts_with(&ctx, &mut lib, &scene, &scene.depth_view, own);
    let mut fresh = LightShafts::new(&ctx.device, &ctx.queue, &o, app::HDR).unwrap();
    let fresh_first = shafts_with(&ctx, &mut fresh, &scene, &scene.depth_view, own);
    assert_eq!(fresh_first.data, first.data, "two instances' first frames agree");
    assert_eq!(after_cut.data, fresh_first.data, "the frame after cut_history is not a first frame");
}

/// A shadow map array of `layers` layers of the app's map size: layer 0 the app's own
/// map, each later layer the app's map too (`copy_rest`) or cleared to the far plane,
/// where nothing casts.
fn cascade_array(ctx: &GpuContext, scene: &app::OwnScene, layers: u32, copy_rest: bool) -> wgpu::Texture {
    let device = &ctx.device;
    let size = wgpu::Extent3d { width: app::SHADOW_SIZE, height: app::SHADOW_SIZE, depth_or_array_layers: 1 };
    let array = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("cascade array"),
        size: wgpu::Extent3d { depth_or_array_layers: layers, ..size },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: app::DEPTH,
        usage: wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_DST
            | wgpu::TextureUsages::RENDER_ATTACHMENT,
        view_formats: &[],
    });
    let mut enc = device.create_command_encoder(&Default::default());
    for layer in 0..layers {
        if layer == 0 || copy_rest {
            let dst =
                wgpu::TexelCopyTextureInfo { origin: wgpu::Origin3d { x: 0, y: 0, z: layer }, ..array.as_image_copy() };
            enc.copy_texture_to_texture(scene.shadow_view.texture().as_image_copy(), dst, size);
        } else {
            let view = array.create_view(&wgpu::TextureViewDescriptor {
                dimension: Some(wgpu::TextureViewDimension::D2),
                base_array_layer: layer,
                array_layer_count: Some(1),
                ..Default::default()
            });
            enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("far cascade cleared"),
                color_attachments: &[],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &view,
                    depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Store }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
        }
    }
    ctx.queue.submit([enc.finish()]);
    array
}

/// Σ luminance of an image.
fn total(img: &Image) -> f64 {
    img.texels().map(luminance).sum()
}

#[test]
fn cascades_handed_over_as_an_array_are_each_read_in_their_range() {
    let ctx = ctx();
    let scene = drawn_scene(&ctx);
    let mut o = options(BETA_MIE);
    o.volumetric.temporal = false;
    let mut lib = LightShafts::new(&ctx.device, &ctx.queue, &o, app::HDR).unwrap();
    let single = shafts_with(&ctx, &mut lib, &scene, &scene.depth_view, standard_shadow(&scene));
    let light = app::light_view_proj();
    let far_cascade = [CascadeInput { light_view_proj: light, far_bound: f32::INFINITY }];
    let cascades = |overlap| Cascades { rest: &far_cascade, first_far_bound: 2.0, overlap };
    let array = |copy_rest| cascade_array(&ctx, &scene, 2, copy_rest).create_view(&Default::default());
    // The same map in both layers: the single map's shafts.
    let same = array(true);
    let e = relative(
        &shafts_with(
            &ctx,
            &mut lib,
            &scene,
            &scene.depth_view,
            ShadowInput { map: &same, cascades: cascades(0.0), ..standard_shadow(&scene) },
        ),
        &single,
    );
    assert!(e < 1e-4, "two copies of the map as two cascades differ from the single map by {:.4}%", 100.0 * e);
    // Nothing casts in the far layer: the air beyond 12 m is lit, so the shafts brighten;
    // across an overlap the far layer takes part of the band, less than past it.
    let empty = array(false);
    let hard = shafts_with(
        &ctx,
        &mut lib,
        &scene,
        &scene.depth_view,
        ShadowInput { map: &empty, cascades: cascades(0.0), ..standard_shadow(&scene) },
    );
    let blended = shafts_with(
        &ctx,
        &mut lib,
        &scene,
        &scene.depth_view,
        ShadowInput { map: &empty, cascades: cascades(0.3), ..standard_shadow(&scene) },
    );
    let (t_single, t_hard, t_blend) = (total(&single), total(&hard), total(&blended));
    assert!(t_hard > 1.01 * t_single, "the far layer is not read: {t_hard} against {t_single}");
    assert!(t_blend > t_hard, "an overlap reads the far layer from earlier: {t_blend} against {t_hard}");
}

#[test]
fn bad_cascades_are_errors_that_say_what_to_change() {
    let ctx = ctx();
    let scene = drawn_scene(&ctx);
    let mut lib = LightShafts::new(&ctx.device, &ctx.queue, &ShaftOptions::default(), app::HDR).unwrap();
    let (hdr, out) = (app::hdr_target(&ctx.device, W, H), app::hdr_target(&ctx.device, W, H));
    let (color, output) = (hdr.create_view(&Default::default()), out.create_view(&Default::default()));
    let light = app::light_view_proj();
    let two_layers = cascade_array(&ctx, &scene, 2, true).create_view(&Default::default());
    let mut run = |shadow: ShadowInput, needle: &str| {
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        let e = lib.render(&ctx.device, &ctx.queue, &mut enc, &AppFrame { shadow, ..frame(&scene, &color, &output) });
        let e = e.expect_err(needle).to_string();
        assert!(e.contains(needle), "`{needle}` missing from: {e}");
    };
    let next = |far_bound| CascadeInput { light_view_proj: light, far_bound };
    let cascades = |rest, first_far_bound| Cascades { rest, first_far_bound, overlap: 0.1 };
    let on = |map, c| ShadowInput { map, cascades: c, ..standard_shadow(&scene) };
    let four = [next(20.0), next(30.0), next(40.0), next(50.0)];
    run(on(&two_layers, cascades(&four, 10.0)), "pass at most 4");
    run(on(&scene.shadow_view, cascades(&four[..1], 10.0)), "1 layers for 2 cascades");
    run(on(&two_layers, cascades(&four[..1], f32::NAN)), "must be positive, finite and rising");
    run(on(&two_layers, Cascades { overlap: 0.9, ..cascades(&four[..1], 10.0) }), "the overlap 0 to 0.5");
    let three = cascade_array(&ctx, &scene, 3, true).create_view(&Default::default());
    let falling = [next(5.0), next(f32::INFINITY)];
    run(on(&three, cascades(&falling, 10.0)), "rising");
    let turned = glam::Mat4::from_rotation_y(0.3) * light;
    let rotated = [CascadeInput { light_view_proj: turned, far_bound: 1e9 }];
    run(on(&two_layers, cascades(&rotated, 10.0)), "cascade 1's light_view_proj looks along another direction");
    let perspective = [CascadeInput {
        light_view_proj: glam::camera::rh::proj::directx::perspective(1.0, 1.0, 1.0, 50.0),
        far_bound: 1e9,
    }];
    run(on(&two_layers, cascades(&perspective, 10.0)), "cascade 1's light_view_proj is not an orthographic");
}

/// On GL a single-layer shadow map cannot be bound as the array every reader takes (GL
/// fixes a one-layer texture as `TEXTURE_2D`): the library copies it into an array each
/// frame, and the shafts are Vulkan's.
#[test]
fn on_gl_a_single_map_is_copied_into_an_array_and_gives_the_vulkan_shafts() {
    let shafts_on = |ctx: &GpuContext| {
        let scene = drawn_scene(ctx);
        let mut o = options(BETA_MIE);
        o.volumetric.temporal = false;
        let mut lib = LightShafts::new(&ctx.device, &ctx.queue, &o, app::HDR).unwrap();
        shafts_with(ctx, &mut lib, &scene, &scene.depth_view, standard_shadow(&scene))
    };
    let gl = common::strict(GpuContext::headless_on(wgpu::Backends::GL).unwrap_or_else(|e| panic!("GL: {e}")));
    let (on_gl, on_vulkan) = (shafts_on(&gl), shafts_on(&ctx()));
    assert!(total(&on_vulkan) > 0.0, "the shafts are there");
    let e = relative(&on_gl, &on_vulkan);
    assert!(e < 0.01, "the shafts on GL differ from Vulkan's by {:.2}%", 100.0 * e);
}
