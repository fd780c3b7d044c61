//! Writing files so that a failure never leaves a half-written one behind: each file is
//! written beside its destination under a temporary name, then renamed into place.

use crate::gpu::readback::Image;
use std::path::{Path, PathBuf};

/// Failures writing output files; each says which file.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// Creating, encoding or renaming the file failed.
    #[error("cannot write `{path}`: {message}")]
    Write {
        /// The destination.
        path: PathBuf,
        /// Why it failed: the encoder's or the file system's error.
        message: String,
    },
    /// The path's extension names no image format this output can be written as.
    #[error("cannot write `{path}`: {reason}; Komorebi writes images as {kinds}")]
    UnsupportedFormat {
        /// The destination.
        path: PathBuf,
        /// What is wrong with the name.
        reason: String,
        /// The extensions that would do.
        kinds: &'static str,
    },
    /// Reading the image back from the GPU failed.
    #[error(transparent)]
    Gpu(#[from] crate::gpu::GpuError),
}

/// The image files Komorebi writes, picked by the path's extension: what the name says
/// is what the file holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageKind {
    /// 8-bit sRGB with alpha.
    Png,
    /// 8-bit sRGB, quality 95, no alpha.
    Jpeg,
    /// 32-bit float linear radiance (OpenEXR).
    Exr,
}

impl ImageKind {
    const KINDS: &'static str = ".png, .jpg/.jpeg (8-bit sRGB) or .exr (32-bit float)";

    /// The kind a path's extension names, or an error that lists the ones written.
    pub fn of(path: &Path) -> Result<Self, OutputError> {
        let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
        match ext.as_deref() {
            Some("png") => Ok(ImageKind::Png),
            Some("jpg" | "jpeg") => Ok(ImageKind::Jpeg),
            Some("exr") => Ok(ImageKind::Exr),
            other => Err(OutputError::UnsupportedFormat {
                path: path.to_path_buf(),
                reason: match other {
                    Some(e) => format!("`.{e}` is not an image format Komorebi writes"),
                    None => "the name has no extension".into(),
                },
                kinds: Self::KINDS,
            }),
        }
    }

    /// Like [`ImageKind::of`], for outputs that only have an 8-bit image (screenshots, plots).
    pub fn of_ldr(path: &Path) -> Result<Self, OutputError> {
        match Self::of(path)? {
            ImageKind::Exr => Err(OutputError::UnsupportedFormat {
                path: path.to_path_buf(),
                reason: "this output is an 8-bit image, not a float one".into(),
                kinds: ".png or .jpg/.jpeg",
            }),
            kind => Ok(kind),
        }
    }
}

/// Writes via a temporary sibling and renames it over `path` once complete. Only a
/// regular file (or nothing) at `path` is ever replaced: a directory, device node, FIFO,
/// socket or symbolic link there is refused, since the rename would put a file in its
/// place (`--out /dev/full` as root once turned the device node into a PNG).
pub fn write_atomic(path: &Path, write: impl FnOnce(&Path) -> Result<(), String>) -> Result<(), OutputError> {
    let err = |message: String| OutputError::Write { path: path.to_path_buf(), message };
    check_target(path)?;
    let name = path.file_name().ok_or_else(|| err("not a file name".into()))?;
    let ext = path.extension().map(|e| e.to_string_lossy().to_string()).unwrap_or_default();
    // Keep the extension last: image encoders pick the format from it.
    let tmp = path.with_file_name(format!(".{}.partial.{}", name.to_string_lossy(), ext));
    // Creating the temporary file first tells a missing or unwritable directory from a
    // failed encode, in words that say what to change.
    std::fs::File::create(&tmp).map_err(|e| err(why_not_writable(path, &e)))?;
    let result = write(&tmp).and_then(|_| std::fs::rename(&tmp, path).map_err(|e| e.to_string()));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    // ENOSPC while encoding: the encoders pass the OS's words on.
    let full = |m: String| {
        if m.contains("os error 28") {
            format!("the disk is full ({m}); free some space or choose another path")
        } else {
            m
        }
    };
    result.map_err(|m| err(full(m)))
}

/// Why a file could not be created next to `path`, naming the directory at fault.
fn why_not_writable(path: &Path, e: &std::io::Error) -> String {
    use std::io::ErrorKind as K;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.display().to_string(),
        _ => ".".into(),
    };
    match e.kind() {
        K::NotFound => format!("its directory `{dir}` does not exist ({e}); create it first or choose another path"),
        K::NotADirectory => format!("`{dir}` is not a directory ({e}); choose another path"),
        K::PermissionDenied => format!("the directory `{dir}` is not writable ({e}); choose another path"),
        K::ReadOnlyFilesystem => {
            format!("the directory `{dir}` is on a read-only file system ({e}); choose another path")
        }
        K::StorageFull => format!("the disk holding `{dir}` is full ({e}); free some space or choose another path"),
        _ => e.to_string(),
    }
}

/// Refuses an output path that exists and is not a regular file (see [`write_atomic`]);
/// front ends call it before rendering, so the refusal costs nothing.
pub fn check_target(path: &Path) -> Result<(), OutputError> {
    let err = |message: String| OutputError::Write { path: path.to_path_buf(), message };
    if let Ok(meta) = std::fs::symlink_metadata(path) {
        let t = meta.file_type();
        if !t.is_file() {
            let what = if t.is_dir() {
                "a directory"
            } else if t.is_symlink() {
                "a symbolic link"
            } else {
                "not a regular file (a device node, FIFO or socket)"
            };
            return Err(err(format!("it exists and is {what}, which Komorebi never replaces; give a file path")));
        }
    }
    Ok(())
}

/// An 8-bit sRGB RGBA image (already encoded) as PNG.
pub fn write_png_rgba8(path: &Path, width: u32, height: u32, rgba: &[u8]) -> Result<(), OutputError> {
    write_atomic(path, |tmp| {
        // Encoded in memory, then written with `fs::write`: `image::save_buffer` drops its
        // BufWriter unflushed and so reports success on a full disk, leaving an empty file.
        let mut png = Vec::new();
        image::ImageEncoder::write_image(
            image::codecs::png::PngEncoder::new(&mut png),
            rgba,
            width,
            height,
            image::ExtendedColorType::Rgba8,
        )
        .map_err(|e| e.to_string())?;
        std::fs::write(tmp, &png).map_err(|e| e.to_string())
    })
}

/// An 8-bit sRGB RGBA image as the PNG or JPEG its extension names (JPEG drops alpha).
pub fn write_ldr(path: &Path, width: u32, height: u32, rgba: &[u8]) -> Result<(), OutputError> {
    match ImageKind::of_ldr(path)? {
        ImageKind::Jpeg => write_atomic(path, |tmp| {
            let rgb: Vec<u8> = rgba.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect();
            let file = std::fs::File::create(tmp).map_err(|e| e.to_string())?;
            let mut writer = std::io::BufWriter::new(file);
            image::codecs::jpeg::JpegEncoder::new_with_quality(&mut writer, 95)
                .encode(&rgb, width, height, image::ExtendedColorType::Rgb8)
                .map_err(|e| e.to_string())?;
            std::io::Write::flush(&mut writer).map_err(|e| e.to_string())
        }),
        _ => write_png_rgba8(path, width, height, rgba),
    }
}

/// Quantizes a readback of an 8-bit texture (values 0..1) to bytes.
pub fn to_rgba8(img: &Image) -> Vec<u8> {
    img.texels()
        .flat_map(|t| {
            let g = |i: usize| (t.get(i).copied().unwrap_or(t[0]) * 255.0).round().clamp(0.0, 255.0) as u8;
            [g(0), g(1), g(2), if t.len() == 4 { g(3) } else { 255 }]
        })
        .collect()
}

/// A float image as a 32-bit float OpenEXR (RGBA; single-channel images go to R).
pub fn write_exr(path: &Path, img: &Image) -> Result<(), OutputError> {
    write_atomic(path, |tmp| {
        let c = img.channels as usize;
        exr::prelude::write_rgba_file(tmp, img.width as usize, img.height as usize, |x, y| {
            let t = &img.data[(y * img.width as usize + x) * c..][..c];
            let at = |k: usize, default: f32| t.get(k).copied().unwrap_or(default);
            (t[0], at(1, 0.0), at(2, 0.0), at(3, 1.0))
        })
        .map_err(|e| e.to_string())
    })
}

/// A greyscale PNG preview of one channel, mapped by `f` to 0..1.
pub fn write_preview(path: &Path, img: &Image, f: impl Fn(&[f32]) -> [f32; 3]) -> Result<(), OutputError> {
    let bytes: Vec<u8> = img
        .texels()
        .flat_map(|t| {
            let c = f(t);
            let q = |v: f32| (v.clamp(0.0, 1.0).powf(1.0 / 2.2) * 255.0).round() as u8;
            [q(c[0]), q(c[1]), q(c[2]), 255]
        })
        .collect();
    write_png_rgba8(path, img.width, img.height, &bytes)
}

/// Smallest and largest value of a depth image, ignoring cleared texels (1.0): the
/// range a preview should stretch to be readable.
pub fn depth_range(img: &Image) -> (f32, f32) {
    img.data.iter().filter(|v| **v < 1.0).fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), v| (a.min(*v), b.max(*v)))
}
