//! Labelled figure grids: panels side by side, each with its caption drawn in, and a
//! title across the top.

use super::text::{draw_text, fill};
use image::RgbaImage;

/// Margin between panels and around the grid, pixels.
pub const GAP: u32 = 8;
/// Height of the title strip across the top, pixels.
pub const TITLE_H: u32 = 34;
/// Height of the caption strip under each panel, pixels.
pub const CAPTION_H: u32 = 26;
const BACKGROUND: [u8; 3] = [250, 250, 248];
const INK: [u8; 3] = [20, 20, 20];

/// A panel and its caption.
pub struct Panel {
    /// The panel's picture (all panels of a grid share the first one's size).
    pub image: RgbaImage,
    /// Text drawn under the panel.
    pub caption: String,
}

/// Lays out `panels` in `columns` columns under `title`. All panels share the first
/// panel's size.
pub fn compose(title: &str, panels: &[Panel], columns: u32) -> RgbaImage {
    let (pw, ph) = panels[0].image.dimensions();
    let rows = (panels.len() as u32).div_ceil(columns);
    let width = columns * pw + (columns + 1) * GAP;
    let height = TITLE_H + rows * (ph + CAPTION_H + GAP) + GAP;
    let mut img = RgbaImage::new(width, height);
    fill(&mut img, 0, 0, width, height, BACKGROUND);
    draw_text(&mut img, GAP as f32, 6.0, 22.0, INK, title);
    for (i, p) in panels.iter().enumerate() {
        let (c, r) = (i as u32 % columns, i as u32 / columns);
        let x = GAP + c * (pw + GAP);
        let y = TITLE_H + r * (ph + CAPTION_H + GAP);
        image::imageops::overlay(&mut img, &p.image, x as i64, y as i64);
        draw_text(&mut img, x as f32, (y + ph + 4) as f32, 17.0, INK, &p.caption);
    }
    img
}

/// The size `compose` gives `n` panels of `pw`×`ph` in `columns` columns.
pub fn composed_size(n: u32, columns: u32, pw: u32, ph: u32) -> (u32, u32) {
    let rows = n.div_ceil(columns);
    (columns * pw + (columns + 1) * GAP, TITLE_H + rows * (ph + CAPTION_H + GAP) + GAP)
}
