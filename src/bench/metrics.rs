//! Image error against a reference on the tonemapped (sRGB 8-bit) frame: FLIP (Andersson
//! et al. 2020, via `nv-flip`) and PSNR.

use crate::gpu::readback::Image;

fn rgb8(img: &Image) -> Vec<u8> {
    img.texels().flat_map(|t| [0, 1, 2].map(|k| (t[k] * 255.0).round().clamp(0.0, 255.0) as u8)).collect()
}

/// Mean FLIP error in 0..1 (0 for identical images).
pub fn flip_mean(reference: &Image, test: &Image) -> f64 {
    assert_eq!((reference.width, reference.height), (test.width, test.height), "FLIP needs equal sizes");
    let r = nv_flip::FlipImageRgb8::with_data(reference.width, reference.height, &rgb8(reference));
    let t = nv_flip::FlipImageRgb8::with_data(test.width, test.height, &rgb8(test));
    let error = nv_flip::flip(r, t, nv_flip::DEFAULT_PIXELS_PER_DEGREE);
    nv_flip::FlipPool::from_image(&error).mean() as f64
}

/// PSNR in dB over RGB of the 8-bit images; infinite for identical images.
pub fn psnr_db(reference: &Image, test: &Image) -> f64 {
    let (a, b) = (rgb8(reference), rgb8(test));
    let mse = a.iter().zip(&b).map(|(x, y)| (*x as f64 - *y as f64).powi(2)).sum::<f64>() / a.len() as f64;
    10.0 * (255.0f64 * 255.0 / mse).log10()
}
