//! Procedural material textures, generated at start-up: bark, grass, leaf, path, wall.
//!
//! All layers share one size so they fit a texture array (one bind, one draw per
//! pipeline). Mip levels are box-filtered on the CPU; the leaf's alpha is
//! renormalised per level so that distant canopies do not thin out (alpha-to-coverage
//! style "alpha preservation"), which would otherwise let light leak through far trees.

use super::layer;

/// Width and height of every layer's level 0, texels.
pub const SIZE: u32 = 256;

/// RGBA8 (sRGB) layers, each a full mip chain, level 0 first.
pub struct TextureSet {
    /// Width and height of level 0, texels; level k is `size >> k`.
    pub size: u32,
    /// Per layer (indexed by the [`super::layer`] constants) its mip chain; each level's
    /// texels row by row.
    pub layers: Vec<Vec<Vec<[u8; 4]>>>,
}

impl TextureSet {
    /// Number of mip levels in each chain (the same for every layer), down to 1×1.
    pub fn mip_count(&self) -> u32 {
        self.layers[0].len() as u32
    }
}

fn hash(x: i32, y: i32, seed: u32) -> f32 {
    let mut h =
        (x as u32).wrapping_mul(0x8da6b343) ^ (y as u32).wrapping_mul(0xd8163841) ^ seed.wrapping_mul(0xcb1ab31f);
    h ^= h >> 13;
    h = h.wrapping_mul(0x5bd1e995);
    h ^= h >> 15;
    (h & 0xffff) as f32 / 65535.0
}

/// Tileable value noise with period `period` cells.
fn value_noise(u: f32, v: f32, period: i32, seed: u32) -> f32 {
    let (x, y) = (u * period as f32, v * period as f32);
    let (xi, yi) = (x.floor() as i32, y.floor() as i32);
    let (fx, fy) = (x - xi as f32, y - yi as f32);
    let s = |t: f32| t * t * (3.0 - 2.0 * t);
    let at = |i: i32, j: i32| hash(i.rem_euclid(period), j.rem_euclid(period), seed);
    let a = at(xi, yi) + (at(xi + 1, yi) - at(xi, yi)) * s(fx);
    let b = at(xi, yi + 1) + (at(xi + 1, yi + 1) - at(xi, yi + 1)) * s(fx);
    a + (b - a) * s(fy)
}

fn fbm(u: f32, v: f32, base: i32, seed: u32) -> f32 {
    (0..4).map(|o| value_noise(u, v, base << o, seed + o as u32) / (1 << o) as f32).sum::<f32>() / 1.875
}

fn rgb(c: [f32; 3], a: f32) -> [u8; 4] {
    let q = |x: f32| (x.clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
    [q(c[0]), q(c[1]), q(c[2]), q(a)]
}

fn mix(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t]
}

fn texel(layer_id: u32, u: f32, v: f32) -> [u8; 4] {
    match layer_id {
        layer::BARK => {
            let streak = value_noise(u * 8.0, v * 0.5, 8, 1) * 0.6 + fbm(u, v, 8, 2) * 0.4;
            rgb(mix([0.13, 0.09, 0.06], [0.36, 0.28, 0.2], streak), 1.0)
        }
        layer::GRASS => {
            let n = fbm(u, v, 8, 3);
            let blades = hash((u * 256.0) as i32, (v * 256.0) as i32, 4);
            rgb(mix([0.12, 0.24, 0.05], [0.3, 0.42, 0.12], n * 0.7 + blades * 0.3), 1.0)
        }
        layer::PATH => {
            let n = fbm(u, v, 16, 5);
            let pebble = (value_noise(u, v, 32, 6) > 0.7) as u8 as f32;
            rgb(mix([0.42, 0.35, 0.26], [0.62, 0.56, 0.46], n * 0.8 + pebble * 0.2), 1.0)
        }
        layer::WALL => {
            let n = fbm(u, v, 4, 7);
            rgb(mix([0.55, 0.52, 0.48], [0.68, 0.65, 0.6], n), 1.0)
        }
        _ => leaf_texel(u, v),
    }
}

/// A pointed oval leaf along the card's diagonal-free vertical axis with a midrib.
fn leaf_texel(u: f32, v: f32) -> [u8; 4] {
    let x = (u - 0.5) * 2.0;
    let y = v * 2.0 - 1.0;
    let half_width = 0.85 * (1.0 - y * y).max(0.0).powf(0.8);
    let inside = x.abs() < half_width && v > 0.02;
    let vein = (x.abs() < 0.035) as u8 as f32;
    let n = fbm(u, v, 4, 8);
    let c = mix([0.16, 0.33, 0.05], [0.32, 0.5, 0.1], n);
    let c = mix(c, [0.45, 0.55, 0.2], vein * 0.6);
    rgb(c, inside as u8 as f32)
}

fn downsample(src: &[[u8; 4]], size: u32, keep_coverage: Option<f32>) -> Vec<[u8; 4]> {
    let half = size / 2;
    let mut out = Vec::with_capacity((half * half) as usize);
    let lin = |c: u8| (c as f32 / 255.0).powf(2.2);
    for y in 0..half {
        for x in 0..half {
            let mut acc = [0.0f32; 4];
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let p = src[((y * 2 + dy) * size + x * 2 + dx) as usize];
                for c in 0..3 {
                    acc[c] += lin(p[c]) * 0.25;
                }
                acc[3] += p[3] as f32 / 255.0 * 0.25;
            }
            let a = match keep_coverage {
                Some(_) => acc[3],
                None => 1.0,
            };
            out.push(rgb([acc[0].powf(1.0 / 2.2), acc[1].powf(1.0 / 2.2), acc[2].powf(1.0 / 2.2)], a));
        }
    }
    if let Some(target) = keep_coverage {
        rescale_alpha_to_coverage(&mut out, target);
    }
    out
}

fn coverage(px: &[[u8; 4]]) -> f32 {
    px.iter().filter(|p| p[3] >= 128).count() as f32 / px.len() as f32
}

/// Scales alpha so that the share of texels passing the 0.5 test matches `target`.
fn rescale_alpha_to_coverage(px: &mut [[u8; 4]], target: f32) {
    let (mut lo, mut hi) = (0.0f32, 8.0f32);
    let orig: Vec<u8> = px.iter().map(|p| p[3]).collect();
    for _ in 0..20 {
        let mid = 0.5 * (lo + hi);
        let c = orig.iter().filter(|&&a| a as f32 * mid >= 128.0).count() as f32 / orig.len() as f32;
        if c < target {
            lo = mid
        } else {
            hi = mid
        }
    }
    for (p, &a) in px.iter_mut().zip(&orig) {
        p[3] = (a as f32 * hi).min(255.0) as u8;
    }
}

/// Generates every material layer with its full mip chain; the same every time.
pub fn generate() -> TextureSet {
    generate_with(&[])
}

/// The generated layers, then `extra` base levels (an imported scene's materials, each
/// [`SIZE`]²), all with their mip chains; an extra layer with alpha holes keeps its
/// coverage down the chain as the leaf's does.
pub fn generate_with(extra: &[Vec<[u8; 4]>]) -> TextureSet {
    let built_in = (0..layer::COUNT).map(|id| {
        let mut level0 = Vec::with_capacity((SIZE * SIZE) as usize);
        for y in 0..SIZE {
            for x in 0..SIZE {
                let (u, v) = ((x as f32 + 0.5) / SIZE as f32, (y as f32 + 0.5) / SIZE as f32);
                level0.push(texel(id, u, v));
            }
        }
        let masked = id == layer::LEAF;
        mip_chain(level0, masked)
    });
    let imported = extra.iter().map(|l| mip_chain(l.clone(), l.iter().any(|t| t[3] < 255)));
    TextureSet { size: SIZE, layers: built_in.chain(imported).collect() }
}

/// A layer's full mip chain from its base level; `masked` keeps alpha coverage.
fn mip_chain(level0: Vec<[u8; 4]>, masked: bool) -> Vec<Vec<[u8; 4]>> {
    let target = masked.then(|| coverage(&level0));
    let mut chain = vec![level0];
    let mut size = SIZE;
    while size > 1 {
        let next = downsample(chain.last().unwrap(), size, target);
        chain.push(next);
        size /= 2;
    }
    chain
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn leaf_has_holes_and_mips_keep_coverage() {
        let t = generate();
        assert_eq!(t.mip_count(), 9);
        let leaf = &t.layers[layer::LEAF as usize];
        let c0 = coverage(&leaf[0]);
        assert!(c0 > 0.3 && c0 < 0.9, "coverage {c0}");
        let c4 = coverage(&leaf[4]);
        assert!((c4 - c0).abs() < 0.1, "mip 4 coverage {c4} vs {c0}");
    }
}
