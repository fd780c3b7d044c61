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
    AppFrame, CameraInput, DepthConvention, GpuContext, LibraryError, LightShafts, ShadowInput, ShaftOptions, SunInput,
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
