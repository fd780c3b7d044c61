//! Temporal accumulation of the volumetric march: convergence, camera cuts,
//! disocclusion, and flicker under wind.

mod common;

use common::*;
use komorebi::bench::stability::{flicker, masked_mean, mean_image, shaft_mask};
use komorebi::gpu::readback::Image;
use komorebi::headless::Headless;

const W: u32 = 160;
const H: u32 = 90;

/// Full resolution and no blur: the error against the converged march is then all
/// sampling error, which accumulation removes (the default's half-resolution upsampling
/// adds a bias that no number of frames changes).
const SHARP: [&str; 3] = ["technique=volumetric", "volumetric.resolution_scale=1", "volumetric.blur=none"];

/// The image with negative values set to 0, as a single frame clamps its march.
fn clamped(mut image: Image) -> Image {
    image.data.iter_mut().for_each(|v| *v = v.max(0.0));
    image
}

/// The converged march: 1024 samples, no jitter, no blur, full resolution, no history.
fn converged(overrides: &[&str]) -> Image {
    let mut o = overrides.to_vec();
    o.extend([
        "volumetric.samples=1024",
        "volumetric.jitter=none",
        "volumetric.blur=none",
        "volumetric.resolution_scale=1",
        "volumetric.temporal=false",
    ]);
    let mut h = headless(&o, W, H);
    h.render().unwrap();
    buffer(&h, "inscatter")
}

/// Renders `n` frames at 30 frames per second; returns each frame's `name` buffer.
fn frames(h: &mut Headless, n: u32, name: &str) -> Vec<Image> {
    (0..n)
        .map(|i| {
            h.renderer.time_s = i as f32 / 30.0;
            h.render().unwrap();
            if name == "ldr" {
                h.read_ldr()
            } else {
                buffer(h, name)
            }
        })
        .collect()
}

#[test]
fn still_view_converges_within_32_frames() {
    let mut h = headless(&["technique=volumetric"], W, H);
    let seq = frames(&mut h, 33, "inscatter");
    let changes: Vec<f64> = seq.windows(2).map(|w| relative_difference(&w[1], &w[0])).collect();
    eprintln!("default settings, relative change per frame: {changes:.5?}");
    assert!(changes[0] > 1e-3, "the jitter must advance: frame 1 changed by only {:.2e}", changes[0]);
    assert!(changes[31] < 1e-3, "frame 32 still changes by {:.2e} relative", changes[31]);
}

#[test]
fn accumulated_error_at_frame_32_is_below_every_single_frame() {
    let reference = converged(&SHARP);
    let mut h = headless(&SHARP, W, H);
    let (mut singles, mut accumulated) = (Vec::new(), 0.0);
    for i in 0..33 {
        h.render().unwrap();
        // This frame's own march (full resolution: one texel per pixel) as a single frame
        // shows it (the raw march keeps the sign for the accumulation), and the result.
        singles.push(relative_difference(&clamped(buffer(&h, "inscatter_raw")), &reference));
        accumulated = relative_difference(&buffer(&h, "inscatter"), &reference);
        if i == 0 {
            let d = (accumulated - singles[0]).abs();
            assert!(d < 1e-5, "frame 0 has no history, so it is the single frame (differs by {d:.2e})");
        }
    }
    let best = singles.iter().cloned().fold(f64::INFINITY, f64::min);
    eprintln!(
        "single frames: best {best:.5}, worst {:.5}; accumulated at 32: {accumulated:.5}",
        singles.iter().cloned().fold(0.0, f64::max)
    );
    assert!(
        accumulated < 0.5 * best,
        "frame 32's error {accumulated:.5} is not well below the best single frame's {best:.5}"
    );
}

/// `shadow_contrast` makes a shadowed ray's sum negative; a frame clamps it to 0. With
/// four steps a ray's sum is noisy, so clamping each frame and then averaging brightens
/// every shadowed shaft: the accumulation must average the signed sums and clamp their
/// mean. Measured at 32 frames: the mean in-scatter −0.05% from the converged march's and
/// relative error 0.016, where clamping each frame gave +2.0% and 0.034 (and, in the
/// bench's FLIP against the brute force at 320×180 and 8 steps, 0.048 against 0.008).
#[test]
fn few_steps_accumulate_to_the_converged_march_without_bias() {
    let mut o = SHARP.to_vec();
    o.push("volumetric.samples=4");
    let reference = converged(&o);
    let mut h = headless(&o, W, H);
    let last = frames(&mut h, 33, "inscatter").pop().unwrap();
    let total = |i: &Image| i.data.iter().enumerate().filter(|(k, _)| k % 4 != 3).map(|(_, v)| *v as f64).sum::<f64>();
    let bias = total(&last) / total(&reference) - 1.0;
    let error = relative_difference(&last, &reference);
    eprintln!("4 steps, 32 frames: mean {:+.2}% from the converged march, relative error {error:.4}", bias * 100.0);
    assert!(bias.abs() < 0.005, "the accumulated mean is {:+.2}% off", bias * 100.0);
    assert!(error < 0.025, "relative error {error:.4}");
}

#[test]
fn a_camera_cut_drops_the_history_bit_for_bit() {
    let grid = QUARTER_FROXEL_GRID; // a cut is exact at any grid
    for technique in ["volumetric", "froxel"] {
        let t = format!("technique={technique}");
        let mut fresh = headless(&[&t, grid, "camera.position=[3.0, 2.5, 6.0]"], W, H);
        fresh.render().unwrap();
        let expected = (fresh.read_ldr(), buffer(&fresh, "inscatter"));
        for explicit in [true, false] {
            let mut h = headless(&[&t, grid], W, H);
            frames(&mut h, 6, "ldr");
            let moved = h.renderer.settings.with_override("camera.position", "[3.0, 2.5, 6.0]").unwrap();
            h.set_settings(&moved).unwrap();
            if explicit {
                h.renderer.cut_history();
            } // else: a 12 m jump is a teleport, which cuts on its own.
            h.renderer.time_s = 0.0;
            h.render().unwrap();
            let how = if explicit { "an explicit cut" } else { "a teleport" };
            assert_eq!(
                h.read_ldr().data,
                expected.0.data,
                "{technique}: after {how}, the frame differs from a history-free one"
            );
            assert_eq!(
                buffer(&h, "inscatter").data,
                expected.1.data,
                "{technique}: after {how}, the in-scatter differs"
            );
        }
    }
}

/// A sideways step moves the near trunks across the shafts behind them. Where a trunk
/// stood in the first frame and the background shows in the last, the history holds the
/// trunk's short, dim ray: it must be rejected, not blended in.
#[test]
fn disoccluded_background_matches_a_history_free_render_within_4_frames() {
    let start = [0.4f32, 1.7, 18.0];
    let step = 0.3;
    let mut h = headless(&SHARP, W, H);
    frames(&mut h, 8, "inscatter"); // a converged history of the first view
    let first_depth = h.read_linear_depth();
    for i in 1..=4 {
        let x = start[0] + step * i as f32;
        let pos = format!("[{x}, {}, {}]", start[1], start[2]);
        let target = format!("[{}, 4.5, -20.0]", x - 0.4);
        let s = h.renderer.settings.with_override("camera.position", &pos).unwrap();
        h.set_settings(&s.with_override("camera.target", &target).unwrap()).unwrap();
        h.render().unwrap();
    }
    let last_depth = h.read_linear_depth();
    let result = buffer(&h, "inscatter");
    let view = [
        format!("camera.position=[{}, 1.7, 18.0]", start[0] + 4.0 * step),
        format!("camera.target=[{}, 4.5, -20.0]", start[0] + 4.0 * step - 0.4),
    ];
    let mut o: Vec<&str> = SHARP.to_vec();
    o.extend(view.iter().map(|s| s.as_str()));
    let reference = converged(&o);
    let uncovered: Vec<bool> =
        first_depth.data.iter().zip(&last_depth.data).map(|(a, b)| *a < 25.0 && *b > 2.0 * *a).collect();
    let count = uncovered.iter().filter(|m| **m).count();
    assert!(count > 40, "the step uncovered only {count} pixels; the test needs a trunk in view");
    let (got, want) = (masked_mean(&[result], &uncovered), masked_mean(&[reference], &uncovered));
    let rel = (got - want).abs() / want;
    eprintln!("{count} uncovered pixels: temporal {got:.5}, converged {want:.5}, relative {rel:.4}");
    assert!(rel < 0.05, "the uncovered region is {:.1}% off a history-free converged render", rel * 100.0);
}

#[test]
fn temporal_march_flickers_less_under_wind_and_keeps_the_shafts() {
    let run = |temporal: &str| {
        let mut h = headless(&["technique=volumetric", temporal], W, H);
        h.renderer.wind = 1.0;
        let seq: Vec<(Image, Image)> = (0..24)
            .map(|i| {
                h.renderer.time_s = i as f32 / 30.0;
                h.render().unwrap();
                (h.read_ldr(), buffer(&h, "inscatter"))
            })
            .skip(8)
            .collect();
        seq.into_iter().unzip::<_, _, Vec<_>, Vec<_>>()
    };
    let (ldr_off, added_off) = run("volumetric.temporal=false");
    let (ldr_on, added_on) = run("volumetric.temporal=true");
    let mask = shaft_mask(&mean_image(&added_off).unwrap());
    let (f_off, f_on) = (flicker(&ldr_off, &mask), flicker(&ldr_on, &mask));
    let (m_off, m_on) = (masked_mean(&added_off, &mask), masked_mean(&added_on, &mask));
    eprintln!("flicker: non-temporal {f_off:.5}, temporal {f_on:.5}; shaft mean {m_off:.5} vs {m_on:.5}");
    assert!(f_on < f_off, "temporal flicker {f_on:.5} is not below the non-temporal {f_off:.5}");
    let rel = (m_on - m_off).abs() / m_off;
    assert!(rel < 0.03, "temporal accumulation changed the mean shaft brightness by {:.1}%", rel * 100.0);
}

/// #17: the drifting noise does not flicker more than the homogeneous medium under the
/// temporal techniques (the wind sways the leaves and moves the noise at 1 m/s; flicker
/// is the mean frame-to-frame change of displayed luminance where the shafts are).
#[test]
fn drifting_noise_flickers_no_more_than_the_homogeneous_haze() {
    use komorebi::bench::stability::{flicker, shaft_mask, wind_animation, StabilityOptions};
    let o = StabilityOptions { warmup: 8, frames: 12, ..Default::default() };
    let small = ["shadow.resolution=1024", "scene.leaves_per_tree=400", QUARTER_FROXEL_GRID];
    for technique in ["volumetric", "froxel"] {
        let t = format!("technique={technique}");
        let mut measured = Vec::new();
        for medium in [&["atmosphere.noise=0"][..], &["atmosphere.noise=0.6", "atmosphere.noise_scale_m=16"]] {
            let mut h = headless(&[&small[..], &[t.as_str()], medium].concat(), 96, 54);
            let (ldr, added) = wind_animation(&mut h, &o).unwrap();
            measured.push(flicker(&ldr, &shaft_mask(&added[0])));
        }
        println!("{technique}: flicker {:.5} homogeneous, {:.5} with drifting noise", measured[0], measured[1]);
        assert!(measured[1] <= measured[0] * 1.1, "{technique}: the noise flickers more: {measured:?}");
    }
}

/// bench's ghosting metric (`bench::stability::ghosting`, FLIP of the last frame of a
/// sideways pan against the converged render of its view) says what it claims: exactly
/// 0 for a technique without history, more for the temporal march than for the same
/// march without history, and more again for a history blind to disocclusion
/// (`volumetric.disocclusion_tolerance=1000` keeps every reprojected tap).
#[test]
fn ghosting_is_zero_without_history_and_grows_as_the_history_trails() {
    use komorebi::bench::stability::{ghosting, StabilityOptions};
    let o = StabilityOptions { warmup: 6, frames: 12, steady: 12, pan_speed_m_s: 2.0, ..Default::default() };
    let base = [
        "scene.leaves_per_tree=600",
        "shadow.resolution=1024",
        "technique=volumetric",
        "volumetric.resolution_scale=1",
        "volumetric.blur=none",
    ];
    let mut h = headless(&base, W, H);
    let mut score = |extra: &[&str]| {
        let s = settings(&[&base[..], extra].concat());
        ghosting(&mut h, &s, &o).unwrap()
    };
    let none = score(&["technique=none"]);
    let single = score(&["volumetric.temporal=false"]);
    let epipolar = score(&["technique=epipolar"]);
    let temporal = score(&["volumetric.temporal=true"]);
    let blind = score(&["volumetric.temporal=true", "volumetric.disocclusion_tolerance=1000"]);
    println!(
        "ghosting: none {none}, single frame {single}, epipolar {epipolar}, temporal {temporal:.4}, blind {blind:.4}"
    );
    assert_eq!((none, single, epipolar), (0.0, 0.0, 0.0), "no history, no ghosting");
    assert!(temporal > 0.0, "the temporal march trails its history: {temporal}");
    assert!(blind > 1.2 * temporal, "a history blind to disocclusion trails more: {blind} against {temporal}");
}
