//! FLIP against the converged reference for each technique at its defaults, with one to
//! four sun cascades and the single map's texel count split four ways (issue #34's
//! table): what the cascades buy each technique on the avenue.
//!
//! `cargo run --release --example cascade_flip -- [WIDTH HEIGHT [TECHNIQUE ... KEY=VALUE ...]]`
//! (default 1280 720 and every technique; each KEY=VALUE overrides a setting in every frame,
//! the reference's included). Each frame is scored as `bench` scores it:
//! tonemapped, after 32 still frames so the temporal ones have converged, against
//! `komorebi reference`'s image of the same view.

use komorebi::bench::{metrics, stability, sweep};
use komorebi::headless::Headless;
use komorebi::settings::Settings;

/// (cascades, resolution): one 2048² map, two to four of them, and four of 1024².
const MAPS: [(u32, u32); 5] = [(1, 2048), (2, 2048), (3, 2048), (4, 2048), (4, 1024)];

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let size = |i: usize, default: u32| args.get(i).map_or(Ok(default), |a| a.parse::<u32>());
    let (width, height) = (size(0, 1280)?, size(1, 720)?);
    let all = ["none", "radial-blur", "volumetric", "epipolar", "froxel"];
    let rest = args.get(2..).unwrap_or_default();
    let (keys, named): (Vec<&String>, Vec<&String>) = rest.iter().partition(|a| a.contains('='));
    let techniques: Vec<&str> =
        if named.is_empty() { all.to_vec() } else { named.iter().map(|t| t.as_str()).collect() };
    let base = Settings::load(None, &keys.into_iter().cloned().collect::<Vec<_>>())?;
    let mut h = Headless::new(&base, width, height)?;
    let reference = sweep::reference_image(&mut h, &base)?;
    let steady = stability::StabilityOptions::default();
    println!("{width}x{height}, FLIP against the reference");
    println!("technique | {}", MAPS.map(|(n, r)| format!("{n} x {r}²")).join(" | "));
    for technique in techniques {
        let mut row = Vec::new();
        for (cascades, resolution) in MAPS {
            let (n, r) = (cascades.to_string(), resolution.to_string());
            let keys = [("technique", technique), ("shadow.cascades", &n), ("shadow.resolution", &r)];
            h.set_settings(&sweep::apply(&base, &keys)?)?;
            let image = stability::steady_image(&mut h, &steady)?;
            row.push(format!("{:.4}", metrics::flip_mean(&reference, &image)));
        }
        println!("{technique} | {}", row.join(" | "));
    }
    Ok(())
}
