//! PNG images as lattices: black = +1, white = −1, grays linear in between.

use ndarray::{Array2, ArrayView2};
use std::fs::File;
#[cfg(feature = "png")]
use std::io::BufReader;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::sync::Arc;

/// Why an image could not be read or written. The I/O and decoder errors are kept, and
/// [`std::error::Error::source`] returns them (an [`std::io::Error`] for [`ImageError::Io`]);
/// they are shared (`Arc`) so that the error stays `Clone`.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub enum ImageError {
    /// The file could not be opened, read, created or written.
    Io {
        /// The file.
        path: String,
        /// The system's error.
        source: Arc<std::io::Error>,
    },
    /// The file is not a PNG the decoder can read.
    Decode {
        /// The file.
        path: String,
        /// The decoder's error.
        source: Arc<dyn std::error::Error + Send + Sync>,
    },
    /// An image larger than the limit.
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

impl std::fmt::Display for ImageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ImageError::Io { path, source } => write!(f, "{path}: {source}"),
            ImageError::Decode { path, source } => {
                write!(f, "{path}: not a readable PNG: {source}")
            }
            ImageError::TooLarge {
                path,
                width,
                height,
                limit,
            } => write!(
                f,
                "{path}: {width} × {height} pixels is more than the {limit} allowed"
            ),
        }
    }
}

impl std::error::Error for ImageError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ImageError::Io { source, .. } => Some(source.as_ref()),
            ImageError::Decode { source, .. } => Some(source.as_ref()),
            ImageError::TooLarge { .. } => None,
        }
    }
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

#[cfg(feature = "png")]
fn io(path: &Path, e: std::io::Error) -> ImageError {
    ImageError::Io {
        path: path.display().to_string(),
        source: Arc::new(e),
    }
}

/// Reads an 8- or 16-bit gray, gray-alpha, RGB, RGBA or palette PNG as a lattice: black = +1,
/// white = −1, grays (luminance, Rec. 601 weights) linear in between; alpha is ignored.
///
/// # Errors
/// [`ImageError`] naming the file.
#[cfg(feature = "png")]
pub fn read_png(path: &Path) -> Result<Array2<f64>, ImageError> {
    read_png_limited(path, MAX_PIXELS)
}

/// [`read_png`] with another pixel limit than [`MAX_PIXELS`], checked on the header before the
/// image is decoded.
///
/// # Errors
/// As for [`read_png`].
#[cfg(feature = "png")]
pub fn read_png_limited(path: &Path, max_pixels: usize) -> Result<Array2<f64>, ImageError> {
    let file = File::open(path).map_err(|e| io(path, e))?;
    let mut decoder = png::Decoder::new(BufReader::new(file));
    decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let decode = |e: png::DecodingError| ImageError::Decode {
        path: path.display().to_string(),
        source: Arc::new(e),
    };
    let header = decoder.read_header_info().map_err(decode)?;
    let (width, height) = (header.width, header.height);
    if (width as usize).saturating_mul(height as usize) > max_pixels {
        return Err(ImageError::TooLarge {
            path: path.display().to_string(),
            width,
            height,
            limit: max_pixels,
        });
    }
    let mut reader = decoder.read_info().map_err(decode)?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| ImageError::TooLarge {
            path: path.display().to_string(),
            width,
            height,
            limit: max_pixels,
        })?;
    let mut buf = vec![0; size];
    let info = reader.next_frame(&mut buf).map_err(decode)?;
    let channels = info.color_type.samples();
    let (w, h) = (info.width as usize, info.height as usize);
    let line = info.line_size;
    Ok(Array2::from_shape_fn((h, w), |(i, j)| {
        let p = &buf[i * line + j * channels..];
        let luminance = match channels {
            1 | 2 => f64::from(p[0]),
            _ => 0.299 * f64::from(p[0]) + 0.587 * f64::from(p[1]) + 0.114 * f64::from(p[2]),
        };
        1.0 - 2.0 * luminance / 255.0
    }))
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

/// Writes a lattice as an 8-bit gray PNG, whole or not at all (a temporary file beside it,
/// then renamed).
///
/// # Errors
/// [`ImageError::Io`] naming the file.
#[cfg(feature = "png")]
pub fn write_png(
    path: &Path,
    lattice: ArrayView2<'_, f64>,
    mode: PixelMode,
) -> Result<(), ImageError> {
    let (h, w) = lattice.dim();
    let pixels: Vec<u8> = lattice.iter().map(|&v| gray_level(v, mode)).collect();
    replace(path, |out| {
        let mut encoder = png::Encoder::new(out, w as u32, h as u32);
        encoder.set_color(png::ColorType::Grayscale);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(std::io::Error::other)?;
        writer
            .write_image_data(&pixels)
            .map_err(std::io::Error::other)?;
        writer.finish().map_err(std::io::Error::other)
    })
    .map_err(|e| io(path, e))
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
