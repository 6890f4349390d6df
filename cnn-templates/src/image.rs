//! Images as lattices, in every common format (PNG, JPEG, TIFF, BMP and the PNM family,
//! through the `image` crate): black = +1, white = −1, grays linear in between.
//!
//! Reading converts colour to gray by luminance with the Rec. 601 weights
//! (0.299 R + 0.587 G + 0.114 B), ignores alpha, and keeps 16-bit samples at their
//! precision (a level `v` of `0..=M` becomes `1 − 2v/M`, `M` = 255 or 65535). Writing gives
//! 8-bit gray, or 16-bit gray for [`PixelMode::Gray`] where the format holds it (PNG, TIFF,
//! PNM); JPEG and BMP are 8-bit.

use ndarray::{Array2, ArrayView2};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

/// Why an image could not be read or written. The I/O and codec errors are kept, and
/// [`std::error::Error::source`] returns them (an [`std::io::Error`] for [`ImageError::Io`],
/// the codec's error for [`ImageError::Decode`] and [`ImageError::Encode`]).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ImageError {
    /// The file could not be opened, read, created or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The system's error.
        source: std::io::Error,
    },
    /// The file is not an image the decoders can read.
    #[error("{path}: not a readable image: {source}")]
    Decode {
        /// The file.
        path: String,
        /// The decoder's error.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The encoder could not write the image in the format the path names.
    #[error("{path}: could not be written as {format}: {source}")]
    Encode {
        /// The file.
        path: String,
        /// The format, from the path's extension.
        format: String,
        /// The encoder's error.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A path whose extension names no format that is written.
    #[error("{path}: unknown image format; use .png, .jpg, .tif, .bmp, .pgm or .pnm")]
    UnknownFormat {
        /// The file.
        path: String,
    },
    /// An image larger than the limit.
    #[error("{path}: {width} × {height} pixels is more than the {limit} allowed")]
    TooLarge {
        /// The file.
        path: String,
        /// Its width.
        width: u32,
        /// Its height.
        height: u32,
        /// The most pixels accepted.
        limit: usize,
    },
}

/// The largest image read, in pixels (2²⁶, an 8192 × 8192 image).
pub const MAX_PIXELS: usize = 1 << 26;

/// How lattice values become pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PixelMode {
    /// Black where the value is > 0, white elsewhere.
    #[default]
    Threshold,
    /// Grays: −1 is white, +1 is black, linear in between (clamped).
    Gray,
}

#[cfg(feature = "image")]
fn io(path: &Path, e: std::io::Error) -> ImageError {
    ImageError::Io {
        path: path.display().to_string(),
        source: e,
    }
}

/// Reads an image in any format the module reads (found from its content, not its name) as
/// a lattice: black = +1, white = −1, grays by luminance linear in between; 16-bit samples
/// keep their precision.
///
/// # Errors
/// [`ImageError`] naming the file.
#[cfg(feature = "image")]
pub fn read_image(path: &Path) -> Result<Array2<f64>, ImageError> {
    read_image_limited(path, MAX_PIXELS)
}

/// [`read_image`] with another pixel limit than [`MAX_PIXELS`], checked on the header before
/// the image is decoded.
///
/// # Errors
/// As for [`read_image`].
#[cfg(feature = "image")]
pub fn read_image_limited(path: &Path, max_pixels: usize) -> Result<Array2<f64>, ImageError> {
    let decode = |e: ::image::ImageError| match e {
        ::image::ImageError::IoError(e) => io(path, e),
        e => ImageError::Decode {
            path: path.display().to_string(),
            source: Box::new(e),
        },
    };
    let mut reader = ::image::ImageReader::open(path)
        .map_err(|e| io(path, e))?
        .with_guessed_format()
        .map_err(|e| io(path, e))?;
    // The size is checked here, on the header, before anything is decoded; the decoder's own
    // limits would refuse large images that the caller allowed.
    reader.no_limits();
    let decoder = reader.into_decoder().map_err(decode)?;
    let (width, height) = ::image::ImageDecoder::dimensions(&decoder);
    if (width as usize).saturating_mul(height as usize) > max_pixels {
        return Err(ImageError::TooLarge {
            path: path.display().to_string(),
            width,
            height,
            limit: max_pixels,
        });
    }
    let picture = ::image::DynamicImage::from_decoder(decoder).map_err(decode)?;
    let (w, h) = (picture.width() as usize, picture.height() as usize);
    // Black = +1, white = −1 from a level of 0..=max.
    let lattice = |levels: &mut dyn Iterator<Item = f64>, max: f64| {
        let values: Vec<f64> = levels.map(|v| 1.0 - 2.0 * v / max).collect();
        Array2::from_shape_vec((h, w), values).map_err(|e| ImageError::Decode {
            path: path.display().to_string(),
            source: Box::new(e),
        })
    };
    // Luminance with the weights in thousandths, so that a gray pixel (r = g = b) is exact.
    let luminance = |p: [f64; 3]| (299.0 * p[0] + 587.0 * p[1] + 114.0 * p[2]) / 1000.0;
    match picture {
        ::image::DynamicImage::ImageLuma8(g) => {
            lattice(&mut g.as_raw().iter().map(|&v| f64::from(v)), 255.0)
        }
        ::image::DynamicImage::ImageLuma16(g) => {
            lattice(&mut g.as_raw().iter().map(|&v| f64::from(v)), 65535.0)
        }
        picture if picture.color().bytes_per_pixel() / picture.color().channel_count() > 1 => {
            let rgb = picture.into_rgb16();
            let mut levels = rgb.pixels().map(|p| luminance(p.0.map(f64::from)));
            lattice(&mut levels, 65535.0)
        }
        picture => {
            let rgb = picture.into_rgb8();
            let mut levels = rgb.pixels().map(|p| luminance(p.0.map(f64::from)));
            lattice(&mut levels, 255.0)
        }
    }
}

/// [`read_image`], under the name the crate first had: any format is read.
///
/// # Errors
/// As for [`read_image`].
#[cfg(feature = "image")]
pub fn read_png(path: &Path) -> Result<Array2<f64>, ImageError> {
    read_image(path)
}

/// [`read_image_limited`], under the name the crate first had.
///
/// # Errors
/// As for [`read_image`].
#[cfg(feature = "image")]
pub fn read_png_limited(path: &Path, max_pixels: usize) -> Result<Array2<f64>, ImageError> {
    read_image_limited(path, max_pixels)
}

/// The 8-bit gray level of a lattice value.
pub fn gray_level(v: f64, mode: PixelMode) -> u8 {
    match mode {
        PixelMode::Threshold => {
            if v > 0.0 {
                0
            } else {
                255
            }
        }
        PixelMode::Gray => ((1.0 - v.clamp(-1.0, 1.0)) / 2.0 * 255.0).round() as u8,
    }
}

/// The 16-bit gray level of a lattice value ([`gray_level`] at 16 bits).
pub fn gray_level16(v: f64, mode: PixelMode) -> u16 {
    match mode {
        PixelMode::Threshold => u16::from(gray_level(v, mode)) * 257,
        PixelMode::Gray => ((1.0 - v.clamp(-1.0, 1.0)) / 2.0 * 65535.0).round() as u16,
    }
}

/// Writes a lattice as a gray image in the format the path's extension names (`.png`,
/// `.jpg`/`.jpeg`, `.tif`/`.tiff`, `.bmp`, `.pgm`/`.pnm`), whole or not at all (a temporary
/// file beside it, then renamed): 16-bit gray for [`PixelMode::Gray`] in PNG, TIFF and PNM,
/// 8-bit otherwise.
///
/// # Errors
/// [`ImageError::UnknownFormat`] for another extension, [`ImageError::Io`] or
/// [`ImageError::Encode`] naming the file.
#[cfg(feature = "image")]
pub fn write_image(
    path: &Path,
    lattice: ArrayView2<'_, f64>,
    mode: PixelMode,
) -> Result<(), ImageError> {
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let format = match extension.as_deref() {
        Some("png") => ::image::ImageFormat::Png,
        Some("jpg" | "jpeg") => ::image::ImageFormat::Jpeg,
        Some("tif" | "tiff") => ::image::ImageFormat::Tiff,
        Some("bmp") => ::image::ImageFormat::Bmp,
        Some("pgm" | "pnm") => ::image::ImageFormat::Pnm,
        _ => {
            return Err(ImageError::UnknownFormat {
                path: path.display().to_string(),
            });
        }
    };
    write_as(path, lattice, mode, format)
}

/// Writes a lattice as a gray PNG, whatever the path's extension, whole or not at all:
/// [`write_image`] in PNG.
///
/// # Errors
/// [`ImageError::Io`] or [`ImageError::Encode`] naming the file.
#[cfg(feature = "image")]
pub fn write_png(
    path: &Path,
    lattice: ArrayView2<'_, f64>,
    mode: PixelMode,
) -> Result<(), ImageError> {
    write_as(path, lattice, mode, ::image::ImageFormat::Png)
}

#[cfg(feature = "image")]
fn write_as(
    path: &Path,
    lattice: ArrayView2<'_, f64>,
    mode: PixelMode,
    format: ::image::ImageFormat,
) -> Result<(), ImageError> {
    let (h, w) = lattice.dim();
    let (w, h) = (w as u32, h as u32);
    let wide = mode == PixelMode::Gray
        && matches!(
            format,
            ::image::ImageFormat::Png | ::image::ImageFormat::Tiff | ::image::ImageFormat::Pnm
        );
    let picture: ::image::DynamicImage = if wide {
        let levels = lattice.iter().map(|&v| gray_level16(v, mode)).collect();
        ::image::ImageBuffer::<::image::Luma<u16>, Vec<u16>>::from_raw(w, h, levels)
            .map(::image::DynamicImage::ImageLuma16)
    } else {
        let levels = lattice.iter().map(|&v| gray_level(v, mode)).collect();
        ::image::GrayImage::from_raw(w, h, levels).map(::image::DynamicImage::ImageLuma8)
    }
    .ok_or_else(|| ImageError::Encode {
        path: path.display().to_string(),
        format: format!("{format:?}"),
        source: "the lattice is too large for the format".into(),
    })?;
    let mut failure = None;
    replace(path, |out| {
        let written = if format == ::image::ImageFormat::Pnm {
            // A binary PGM (P5; Netpbm's samples are big-endian), not the PAM (P7) that the
            // format's default encoder writes, nor its 8 bits only.
            let (top, body): (u32, Vec<u8>) = match &picture {
                ::image::DynamicImage::ImageLuma16(g) => (
                    65535,
                    g.as_raw().iter().flat_map(|v| v.to_be_bytes()).collect(),
                ),
                other => (255, other.to_luma8().into_raw()),
            };
            write!(out, "P5\n{w} {h}\n{top}\n")
                .and_then(|()| out.write_all(&body))
                .map_err(::image::ImageError::IoError)
        } else {
            picture.write_to(&mut *out, format)
        };
        written.map_err(|e| match e {
            ::image::ImageError::IoError(e) => e,
            e => {
                failure = Some(e);
                std::io::Error::other("encoder")
            }
        })
    })
    .map_err(|e| match failure.take() {
        Some(e) => ImageError::Encode {
            path: path.display().to_string(),
            format: format!("{format:?}"),
            source: Box::new(e),
        },
        None => io(path, e),
    })
}

/// Runs `write` on a temporary file beside `path`, then renames it to `path`: a reader never
/// sees a half-written file, and a failed write leaves nothing behind.
///
/// # Errors
/// The I/O error of creating, writing or renaming, with the path in its message.
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> std::io::Result<()> {
    replace(path, write)
        .map_err(|e| std::io::Error::new(e.kind(), format!("{}: {e}", path.display())))
}

/// [`write_atomically`] with the bare I/O error, for callers that name the path themselves.
fn replace(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let name = path
        .file_name()
        .ok_or_else(|| std::io::Error::other("not a file path"))?;
    let tmp = path.with_file_name(format!(".{}.tmp", name.to_string_lossy()));
    let result = (|| {
        let mut out = BufWriter::new(File::create(&tmp)?);
        write(&mut out)?;
        out.flush()?;
        out.into_inner().map_err(|e| e.into_error())?.sync_all()
    })();
    match result {
        Ok(()) => std::fs::rename(&tmp, path),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

/// `left | gap | right` side by side, the gap mid-gray, the shorter image padded with white.
pub fn side_by_side(
    left: ArrayView2<'_, f64>,
    right: ArrayView2<'_, f64>,
    gap: usize,
) -> Array2<f64> {
    let h = left.nrows().max(right.nrows());
    let (lw, w) = (left.ncols(), left.ncols() + gap + right.ncols());
    Array2::from_shape_fn((h, w), |(i, j)| {
        if j < lw {
            left.get((i, j)).copied().unwrap_or(-1.0)
        } else if j < lw + gap {
            0.0
        } else {
            right.get((i, j - lw - gap)).copied().unwrap_or(-1.0)
        }
    })
}
