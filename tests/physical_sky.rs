//! The physical atmosphere (`sky.model = physical`, Hillaire 2020) against its f64
//! reference (src/atmosphere/physical/): the GPU's sky against the f64 model at 640×360,
//! its transmittance table against the closed forms of its layers, Hillaire's f_ms
//! approximation against multiple scattering by iterated orders, one atmosphere for the
//! sky, the sunlight and the shafts' air, and no NaN for any sun or eye.

mod common;

use common::*;
use glam::{DVec3, Vec2, Vec3};
use komorebi::atmosphere::physical::luts::{direction, sun_direction, LutSizes, Luts};
use komorebi::atmosphere::physical::orders::{OrderSizes, Orders};
use komorebi::atmosphere::physical::sky::{to_local, MIN_EYE_KM};
use komorebi::atmosphere::physical::{luminance, par_map, Atmosphere};
use std::sync::OnceLock;

/// The settings' default atmosphere: Hillaire's Earth, g from `atmosphere.mie_g`, a
/// forest's albedo.
fn default_atmosphere() -> Atmosphere {
    let s = settings(&[]);
    Atmosphere::from_settings(&s.sky, &s.atmosphere)
}

/// The f64 reference: fine tables, and every scattering order iterated on its grid
/// (about 30 s on two cores, once per test process).
fn reference() -> &'static (Luts, Orders) {
    static R: OnceLock<(Luts, Orders)> = OnceLock::new();
    R.get_or_init(|| {
        let luts = Luts::new(default_atmosphere(), LutSizes::REFERENCE);
        let orders = Orders::new(&luts, OrderSizes::TEST);
        (luts, orders)
    })
}

const EYE: f64 = 6360.0 + MIN_EYE_KM;
const STEPS: usize = 192;

/// "PSNR" as Bruneton's model test defines it: the reference's peak over the
/// root-mean-square error, in dB.
fn psnr(reference: &[f64], test: &[f64]) -> f64 {
    let peak = reference.iter().cloned().fold(0.0, f64::max);
    let mse = reference.iter().zip(test).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / reference.len() as f64;
    20.0 * (peak / mse.sqrt()).log10()
}

/// One frame's sky pixels: the GPU's radiance with Hillaire's multiple scattering and
/// with the iterated orders, and the f64 references of both.
struct SkyFrame {
    gpu_hillaire: Vec<DVec3>,
    gpu_orders: Vec<DVec3>,
    hillaire: Vec<DVec3>,
    all_orders: Vec<DVec3>,
}

/// A 640×360 frame of sky only (the open scene, looking 26° up over its ground, 50° of
/// vertical field), the sun `elevation` degrees up and 30° to the side: the GPU's
/// radiance with either `sky.multiple_scattering` and, per sky pixel away from the disk,
/// the f64 model's (Hillaire's approximation, fine tables, 192 steps) and every order's.
fn sky_frame(elevation: f32) -> SkyFrame {
    let (w, h) = (640u32, 360u32);
    let sun = format!("sun.elevation_deg={elevation}");
    let base =
        ["scene.kind=open", "technique=none", "sky.model=physical", "shadow.resolution=256", "camera.fov_deg=50"];
    let mut o: Vec<&str> = base.to_vec();
    o.push(&sun);
    let mut hd = headless(&o, w, h);
    let to_sun = hd.render().unwrap().sun_direction;
    let flat = Vec3::new(to_sun.x, 0.0, to_sun.z).normalize();
    let side = glam::Quat::from_rotation_y(30f32.to_radians()) * flat;
    let eye = Vec3::from(hd.renderer.settings.camera.position);
    let target = eye + (side * 26f32.to_radians().cos() + Vec3::Y * 26f32.to_radians().sin()) * 10.0;
    let s = hd.renderer.settings.with_override("camera.target", &format!("[{}, {}, {}]", target.x, target.y, target.z));
    hd.set_settings(&s.unwrap()).unwrap();
    let info = hd.render().unwrap().clone();
    let (hdr, depth) = (hd.read_hdr(), hd.read_linear_depth());
    let s = hd.renderer.settings.with_override("sky.multiple_scattering", "orders");
    hd.set_settings(&s.unwrap()).unwrap();
    hd.render().unwrap();
    let hdr_orders = hd.read_hdr();
    let to_sun = info.sun_direction.as_dvec3();
    let night = DVec3::new(0.0004, 0.0006, 0.0012);
    let e = hd.renderer.settings.atmosphere.sun_intensity as f64;
    let pixels: Vec<(u32, u32)> = (0..w * h).map(|i| (i % w, i / w)).collect();
    let (luts, orders) = reference();
    let rows = par_map(pixels.len(), |i| {
        let (x, y) = pixels[i];
        let uv = Vec2::new((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32);
        let dir = info.camera.ray_dir(uv).normalize().as_dvec3();
        if depth.at(x, y)[0] < info.camera.far || dir.dot(to_sun) > 1f64.to_radians().cos() {
            return None;
        }
        let (view, sun) = to_local(dir, to_sun);
        let got = |hdr: &komorebi::gpu::readback::Image| {
            DVec3::from(std::array::from_fn::<f64, 3, _>(|c| hdr.at(x, y)[c] as f64))
        };
        let hillaire = luts.sky(EYE, view, sun, STEPS) * e + night;
        Some([got(&hdr), got(&hdr_orders), hillaire, orders.sky(luts, EYE, view, sun, STEPS) * e + night])
    });
    let kept: Vec<_> = rows.into_iter().flatten().collect();
    assert!(kept.len() > (w * h) as usize * 9 / 10, "{} sky pixels", kept.len());
    let column = |i: usize| kept.iter().map(|k| k[i]).collect();
    SkyFrame { gpu_hillaire: column(0), gpu_orders: column(1), hillaire: column(2), all_orders: column(3) }
}

/// Per channel (680, 550, 440 nm) and for luminance.
fn psnr_all(reference: &[DVec3], test: &[DVec3]) -> [f64; 4] {
    let channel = |f: &dyn Fn(DVec3) -> f64| {
        psnr(&reference.iter().map(|&v| f(v)).collect::<Vec<_>>(), &test.iter().map(|&v| f(v)).collect::<Vec<_>>())
    };
    [channel(&|v| v.x), channel(&|v| v.y), channel(&|v| v.z), channel(&luminance)]
}

#[test]
fn gpu_sky_matches_the_f64_reference_at_sun_zenith_65_88_and_96() {
    // And in twilight, the sun 6° down, where only the orders above the first light the sky.
    for zenith in [65.0f32, 88.0, 96.0] {
        let f = sky_frame(90.0 - zenith);
        let orders = psnr_all(&f.all_orders, &f.gpu_orders);
        let same_model = psnr_all(&f.hillaire, &f.gpu_hillaire);
        let hillaire = psnr_all(&f.all_orders, &f.gpu_hillaire);
        eprintln!(
            "sun zenith {zenith}°: PSNR R/G/B/luminance against every order: the GPU's orders {orders:.1?} dB, \
             the GPU's Hillaire {hillaire:.1?} dB; Hillaire's against its own f64 model {same_model:.1?} dB"
        );
        // Bruneton's thresholds for radiance at 680, 550 and 440 nm are 47, 46 and 40 dB;
        // 40 dB of each channel here, against the reference with every order, for
        // `sky.multiple_scattering = orders`. Hillaire's GPU sky is held to its own f64
        // model by day, which isolates the GPU (its tables' sizes, f16 and sample counts)
        // from his approximation; that approximation (blue 25–29 dB against every order by
        // day, 15 dB in twilight) is reported here and measured by the next test.
        assert!(orders[..3].iter().all(|&p| p >= 40.0), "zenith {zenith}, orders: {orders:?}");
        if zenith < 90.0 {
            assert!(same_model[..3].iter().all(|&p| p >= 40.0), "zenith {zenith}, Hillaire: {same_model:?}");
        }
    }
}

/// The transmittance table read back from the GPU.
fn gpu_transmittance(overrides: &[&str]) -> (komorebi::gpu::readback::Image, Atmosphere) {
    let mut o = vec!["scene.kind=open", "technique=none", "sky.model=physical", "shadow.resolution=256"];
    o.extend_from_slice(overrides);
    let mut h = headless(&o, 32, 18);
    h.render().unwrap();
    let t = &h.renderer.atmosphere_luts().transmittance.texture;
    let s = &h.renderer.settings;
    (
        komorebi::gpu::readback::read_texture(&h.ctx.device, &h.ctx.queue, t),
        Atmosphere::from_settings(&s.sky, &s.atmosphere),
    )
}

#[test]
fn transmittance_table_is_exact_against_its_layers_closed_forms() {
    // Texel (0, 0) is the vertical ray from the ground.
    let column = |atm: &Atmosphere| {
        let layer = |beta: DVec3, hs: f64| beta * hs * (1.0 - (-(atm.top_km - atm.bottom_km) / hs).exp());
        layer(atm.rayleigh_scattering, atm.rayleigh_height_km)
            + layer(atm.mie_extinction, atm.mie_height_km)
            + atm.ozone_absorption * 15.0
    };
    for overrides in [&[][..], &["atmosphere.rayleigh_scale=0", "atmosphere.mie_scale=0"][..]] {
        let (table, atm) = gpu_transmittance(overrides);
        let exact = (-column(&atm)).exp();
        let got = DVec3::from(std::array::from_fn::<f64, 3, _>(|c| table.at(0, 0)[c] as f64));
        // Rgba16Float keeps 11 bits: 5e-4 of the value.
        assert!(((got - exact) / exact).abs().max_element() < 1e-3, "{overrides:?}: {got} vs {exact}");
    }
    // Every slant ray against the f64 integral (4096 steps): the table's 64 steps at
    // t = d·u² hold to f16's precision where the value is above 1e-3.
    let (table, atm) = gpu_transmittance(&[]);
    let mut worst: f64 = 0.0;
    for y in (0..table.height).step_by(7) {
        for x in (0..table.width).step_by(15) {
            let (u, v) = (x as f64 / (table.width - 1) as f64, y as f64 / (table.height - 1) as f64);
            let (r, mu) = komorebi::atmosphere::physical::luts::transmittance_ray(&atm, u, v);
            let exact = (-atm.optical_depth(r, mu, atm.distance_to_top(r, mu), 4096)).exp();
            for c in 0..3 {
                if exact[c] > 1e-3 {
                    worst = worst.max((table.at(x, y)[c] as f64 / exact[c] - 1.0).abs());
                }
            }
        }
    }
    assert!(worst < 4e-3, "worst relative error {worst}");
}

/// The sky's luminance over a grid of directions (elevations 1° to 89°, azimuths from
/// the sun 0° to 180°) at the ground, by Hillaire's approximation and by every order.
fn fms_against_orders(sun_elevation: f64) -> (f64, f64, f64) {
    let (luts, orders) = reference();
    let sun = sun_direction(sun_elevation.to_radians().sin());
    let (mut dome, mut dome_ref, mut worst_above_10, mut worst) = (0.0, 0.0, 0.0f64, 0.0f64);
    for e in (1..90).step_by(4) {
        for a in (0..=180).step_by(20) {
            let v = direction((90.0 - e as f64).to_radians(), (a as f64).to_radians().cos());
            let (h, o) = (luminance(luts.sky(EYE, v, sun, STEPS)), luminance(orders.sky(luts, EYE, v, sun, STEPS)));
            let weight = (e as f64).to_radians().sin() * (e as f64).to_radians().cos();
            (dome, dome_ref) = (dome + h * weight, dome_ref + o * weight);
            worst = worst.max((h / o - 1.0).abs());
            if e > 10 {
                worst_above_10 = worst_above_10.max((h / o - 1.0).abs());
            }
        }
    }
    (dome / dome_ref - 1.0, worst_above_10, worst)
}

#[test]
fn hillaires_multiple_scattering_is_within_5_percent_of_every_order() {
    for elevation in [0.5, 2.0, 5.0, 10.0, 20.0, 30.0, 45.0, 60.0] {
        let (dome, above_10, worst) = fms_against_orders(elevation);
        eprintln!(
            "sun {elevation}°: the sky's illuminance {:+.2}%, worst direction above 10° {:.2}%, worst above 1° {:.2}%",
            dome * 100.0,
            above_10 * 100.0,
            worst * 100.0
        );
        assert!(dome.abs() < 0.05 && above_10 < 0.05, "sun {elevation}°: {dome} {above_10}");
    }
    // Twilight, reported: the isotropic approximation misses the glow's shape.
    for elevation in [-2.0, -6.0, -12.0, -18.0] {
        let (dome, _, worst) = fms_against_orders(elevation);
        eprintln!(
            "twilight, sun {elevation}°: the sky's illuminance {:+.1}%, worst direction {:.1}%",
            dome * 100.0,
            worst * 100.0
        );
    }
    // The iterated series converges: each order below a third of the one before.
    let o = &reference().1.order_luminance;
    assert!(o.windows(2).all(|w| w[1] < w[0] / 3.0), "{o:?}");
}

#[test]
fn one_atmosphere_gives_the_sunlight_and_the_shafts_air() {
    let mut h = headless(&["scene.kind=open", "technique=none", "sky.model=physical", "sun.elevation_deg=20"], 32, 18);
    let info = h.render().unwrap().clone();
    let atm = default_atmosphere();
    let s = &h.renderer.settings;
    // Sunlight: the f64 transmittance to the top (not the Preetham air mass).
    let exact = atm.transmittance_to_top(EYE, info.sun_direction.y as f64, 4096);
    let t = info.sun_transmittance.as_dvec3();
    assert!(((t - exact) / exact).abs().max_element() < 2e-3, "{t} vs {exact}");
    let expect = t * s.atmosphere.sun_intensity as f64;
    assert!((info.sun_color.as_dvec3() - expect).abs().max_element() < 1e-3 * expect.max_element());
    // The shafts' air: the sky's Rayleigh and Mie at the ground, per metre, plus the haze.
    let ground = atm.medium(MIN_EYE_KM);
    assert!((info.medium.beta_rayleigh - ground.rayleigh * 1e-3).abs().max_element() < 1e-12);
    let mie = ground.mie * 1e-3 + DVec3::splat(s.atmosphere.haze as f64);
    assert!((info.medium.beta_mie - mie).abs().max_element() < 1e-12);
    // And Preetham's frame keeps its own.
    let mut p = headless(&["scene.kind=open", "technique=none", "sun.elevation_deg=20"], 32, 18);
    let preetham = p.render().unwrap().clone();
    assert_eq!(preetham.medium, komorebi::atmosphere::Coefficients::from_settings(&s.atmosphere));
    assert!((preetham.sun_transmittance - info.sun_transmittance).abs().max_element() > 1e-3);
}

#[test]
fn no_nan_for_any_sun_or_eye() {
    let luts = Luts::new(default_atmosphere(), LutSizes::GPU);
    for eye_km in [0.0f64, 0.5, 2.0, 10.0] {
        let r = 6360.0 + eye_km.max(MIN_EYE_KM);
        for el in (-20..=90).step_by(5) {
            let sun = sun_direction((el as f64).to_radians().sin());
            for e in (-90..=90).step_by(15) {
                let v = direction((90.0 - e as f64).to_radians(), 0.3);
                let l = luts.sky(r, v, sun, 40);
                assert!(l.is_finite() && l.min_element() >= 0.0, "eye {eye_km} km, sun {el}°, view {e}°: {l}");
            }
        }
    }
    for altitude in ["sky.altitude_m=0", "sky.altitude_m=10000"] {
        for el in ["-20", "-18", "-6", "0", "0.5", "10", "90"] {
            let sun = format!("sun.elevation_deg={el}");
            let mut h = headless(
                &["technique=volumetric", "sky.model=physical", altitude, &sun, "scene.leaves_per_tree=200"],
                64,
                36,
            );
            h.render().unwrap();
            assert!(all_finite(&h.read_hdr()), "{altitude}, sun {el}°");
        }
    }
    // The iterated orders, built once: the sun moves through them.
    let mut h = headless(&["technique=volumetric", "sky.model=physical", "sky.multiple_scattering=orders"], 64, 36);
    for el in ["-20", "-18", "-6", "0", "0.5", "10", "90"] {
        let s = h.renderer.settings.with_override("sun.elevation_deg", el).unwrap();
        h.set_settings(&s).unwrap();
        h.render().unwrap();
        assert!(all_finite(&h.read_hdr()), "orders, sun {el}°");
    }
}

/// The aerial-perspective volume read back: 32³ texels of f16 RGBA.
fn read_aerial(h: &komorebi::headless::Headless) -> Vec<[f32; 4]> {
    let (device, queue) = (&h.ctx.device, &h.ctx.queue);
    let texture = &h.renderer.atmosphere_luts().aerial.texture;
    let n = texture.width();
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("aerial readback"),
        size: (n * n * n * 8) as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut enc = device.create_command_encoder(&Default::default());
    enc.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(n * 8), rows_per_image: Some(n) },
        },
        texture.size(),
    );
    queue.submit([enc.finish()]);
    buffer.slice(..).map_async(wgpu::MapMode::Read, |r| r.unwrap());
    device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    let bytes = buffer.slice(..).get_mapped_range().expect("mapped above").to_vec();
    bytes
        .chunks_exact(8)
        .map(|t| std::array::from_fn(|c| half::f16::from_le_bytes([t[2 * c], t[2 * c + 1]]).to_f32()))
        .collect()
}

#[test]
fn aerial_perspective_volume_matches_the_f64_march() {
    for multiple in ["hillaire", "orders"] {
        let worst = aerial_error(multiple);
        assert!(
            worst.0 < 0.02 && worst.1 < 2e-3,
            "{multiple}: in-scattering {:.4}, transmittance {:.5}",
            worst.0,
            worst.1
        );
    }
}

/// The aerial-perspective volume with `sky.multiple_scattering = multiple` against the
/// f64 march of the same orders at 16 texels: the worst relative error of its
/// in-scattering and the worst absolute error of its mean transmittance.
fn aerial_error(multiple: &str) -> (f64, f64) {
    let m = format!("sky.multiple_scattering={multiple}");
    let o = ["scene.kind=open", "technique=none", "sky.model=physical", "sun.elevation_deg=15", "camera.far=5000", &m];
    let mut h = headless(&o, 64, 36);
    let info = h.render().unwrap().clone();
    let volume = read_aerial(&h);
    let (luts, orders) = reference();
    let e = h.renderer.settings.atmosphere.sun_intensity as f64;
    let range = info.camera.far as f64 / 1000.0;
    let sun = info.sun_direction.as_dvec3();
    let mut worst: (f64, f64) = (0.0, 0.0);
    for (x, y) in [(3u32, 2u32), (16, 5), (28, 12), (10, 14)] {
        let uv = Vec2::new((x as f32 + 0.5) / 32.0, (y as f32 + 0.5) / 32.0);
        let view = info.camera.ray_dir(uv).normalize().as_dvec3();
        assert!(view.y > 0.0, "texel {x},{y} looks down");
        for k in [0u32, 7, 15, 31] {
            let d = range * ((k + 1) as f64 / 32.0).powi(2);
            let m = match multiple {
                "orders" => orders.march(luts, EYE, view, sun, 256, d),
                _ => luts.march(EYE, view, sun, 256, d, &komorebi::atmosphere::physical::luts::HillaireOrders(luts)),
            };
            let texel = volume[((k * 32 + y) * 32 + x) as usize];
            let got = DVec3::new(texel[0] as f64, texel[1] as f64, texel[2] as f64);
            let expect = m.radiance * e;
            worst.0 = worst.0.max(((got - expect).abs() / expect).max_element());
            worst.1 = worst.1.max((texel[3] as f64 - m.transmittance.element_sum() / 3.0).abs());
        }
    }
    eprintln!(
        "aerial perspective, {multiple}: in-scattering within {:.4}, transmittance within {:.5}",
        worst.0, worst.1
    );
    worst
}

#[test]
fn tables_are_rebuilt_only_when_what_they_hold_changes() {
    let mut h = headless(&["scene.kind=open", "technique=none", "sky.model=physical"], 32, 18);
    let frame = |h: &mut komorebi::headless::Headless, set: Option<(&str, &str)>| {
        if let Some((k, v)) = set {
            let s = h.renderer.settings.with_override(k, v).unwrap();
            h.set_settings(&s).unwrap();
        }
        h.render().unwrap();
        let r = h.renderer.atmosphere_luts().rebuilt;
        [r.air, r.orders, r.sky_view, r.aerial]
    };
    let all = [true; 4];
    let hillaire = [true, false, true, true];
    assert_eq!(frame(&mut h, None), hillaire, "the first frame builds every table Hillaire's sky reads");
    assert_eq!(frame(&mut h, None), [false; 4], "a still frame pays for no table");
    assert_eq!(frame(&mut h, Some(("camera.target", "[1, 2, 30]"))), [false, false, false, true]);
    assert_eq!(
        frame(&mut h, Some(("sun.azimuth_deg", "40"))),
        [false, false, false, true],
        "the sky view is the sun's azimuth's own"
    );
    assert_eq!(frame(&mut h, Some(("sun.elevation_deg", "12"))), [false, false, true, true]);
    assert_eq!(frame(&mut h, Some(("atmosphere.turbidity", "4"))), hillaire);
    assert_eq!(frame(&mut h, Some(("sky.ground_albedo", "0.3"))), hillaire);
    // The iterated orders span every sun: iterated with the air, not with the sun.
    assert_eq!(frame(&mut h, Some(("sky.multiple_scattering", "orders"))), all);
    assert_eq!(frame(&mut h, Some(("sun.elevation_deg", "30"))), [false, false, true, true]);
    assert_eq!(frame(&mut h, Some(("sky.ground_albedo", "0.2"))), all);
}
