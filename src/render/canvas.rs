//! An RGB raster to draw on, written out through the `png` and `gif` crates.

use super::font::glyph;
use std::path::Path;

/// An RGB colour.
pub type Rgb = [u8; 3];

/// A width × height RGB image, row-major, drawn with integer primitives.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Canvas {
    width: usize,
    height: usize,
    data: Vec<u8>,
}

impl Canvas {
    /// A canvas filled with `background`.
    pub fn new(width: usize, height: usize, background: Rgb) -> Self {
        let mut data = Vec::with_capacity(width * height * 3);
        for _ in 0..width * height {
            data.extend_from_slice(&background);
        }
        Canvas {
            width,
            height,
            data,
        }
    }

    /// The width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// The height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The pixels, RGB, row-major.
    pub fn rgb(&self) -> &[u8] {
        &self.data
    }

    /// The colour at `(x, y)`, if inside.
    pub fn get(&self, x: usize, y: usize) -> Option<Rgb> {
        (x < self.width && y < self.height).then(|| {
            let k = (y * self.width + x) * 3;
            [self.data[k], self.data[k + 1], self.data[k + 2]]
        })
    }

    /// Sets one pixel; pixels outside the canvas are ignored.
    pub fn set(&mut self, x: i64, y: i64, c: Rgb) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            let k = (y as usize * self.width + x as usize) * 3;
            self.data[k..k + 3].copy_from_slice(&c);
        }
    }

    /// Fills the rectangle with corner `(x, y)` and size `w × h`.
    pub fn fill_rect(&mut self, x: i64, y: i64, w: i64, h: i64, c: Rgb) {
        for yy in y.max(0)..(y + h).min(self.height as i64) {
            for xx in x.max(0)..(x + w).min(self.width as i64) {
                self.set(xx, yy, c);
            }
        }
    }

    /// Draws the outline of a rectangle, `t` pixels thick.
    pub fn rect(&mut self, x: i64, y: i64, w: i64, h: i64, t: i64, c: Rgb) {
        self.fill_rect(x, y, w, t, c);
        self.fill_rect(x, y + h - t, w, t, c);
        self.fill_rect(x, y, t, h, c);
        self.fill_rect(x + w - t, y, t, h, c);
    }

    /// Fills the disc of radius `r` around `(cx, cy)`.
    pub fn disc(&mut self, cx: i64, cy: i64, r: i64, c: Rgb) {
        for dy in -r..=r {
            for dx in -r..=r {
                if dx * dx + dy * dy <= r * r {
                    self.set(cx + dx, cy + dy, c);
                }
            }
        }
    }

    /// Draws a ring between radii `r − t` and `r`.
    pub fn ring(&mut self, cx: i64, cy: i64, r: i64, t: i64, c: Rgb) {
        let inner = (r - t).max(0);
        for dy in -r..=r {
            for dx in -r..=r {
                let d = dx * dx + dy * dy;
                if d <= r * r && d >= inner * inner {
                    self.set(cx + dx, cy + dy, c);
                }
            }
        }
    }

    /// A line from `a` to `b` (Bresenham), `t` pixels thick; with `dash = Some((on, off))` it is
    /// dotted: `on` pixels drawn, then `off` skipped, continuing from `phase`. Returns the phase
    /// after the line so that polylines dot evenly.
    pub fn line(
        &mut self,
        a: (i64, i64),
        b: (i64, i64),
        t: i64,
        c: Rgb,
        dash: Option<(i64, i64)>,
        mut phase: i64,
    ) -> i64 {
        let (mut x, mut y) = a;
        let (dx, dy) = ((b.0 - a.0).abs(), -(b.1 - a.1).abs());
        let (sx, sy) = (
            if a.0 < b.0 { 1 } else { -1 },
            if a.1 < b.1 { 1 } else { -1 },
        );
        let mut err = dx + dy;
        loop {
            let draw = dash.is_none_or(|(on, off)| phase.rem_euclid(on + off) < on);
            if draw {
                self.fill_rect(x - t / 2, y - t / 2, t, t, c);
            }
            phase += 1;
            if (x, y) == b {
                return phase;
            }
            let e2 = 2 * err;
            if e2 >= dy {
                err += dy;
                x += sx;
            }
            if e2 <= dx {
                err += dx;
                y += sy;
            }
        }
    }

    /// Fills a convex polygon (scanline; vertices in any order around it).
    pub fn polygon(&mut self, points: &[(f64, f64)], c: Rgb) {
        if points.len() < 3 {
            return;
        }
        let top = points
            .iter()
            .map(|p| p.1)
            .fold(f64::INFINITY, f64::min)
            .floor()
            .max(0.0) as i64;
        let bottom = points
            .iter()
            .map(|p| p.1)
            .fold(f64::NEG_INFINITY, f64::max)
            .ceil()
            .min(self.height as f64) as i64;
        for y in top..bottom {
            let yc = y as f64 + 0.5;
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for k in 0..points.len() {
                let (p, q) = (points[k], points[(k + 1) % points.len()]);
                if (p.1 <= yc && q.1 > yc) || (q.1 <= yc && p.1 > yc) {
                    let x = p.0 + (yc - p.1) / (q.1 - p.1) * (q.0 - p.0);
                    lo = lo.min(x);
                    hi = hi.max(x);
                }
            }
            if lo <= hi {
                for x in lo.round() as i64..hi.round() as i64 {
                    self.set(x, y, c);
                }
            }
        }
    }

    /// Writes `text` with its top left at `(x, y)`, each font pixel `scale × scale`. Returns
    /// the width drawn.
    pub fn text(&mut self, x: i64, y: i64, text: &str, scale: i64, c: Rgb) -> i64 {
        let mut pen = x;
        for ch in text.chars() {
            if let Some(rows) = glyph(ch).or_else(|| glyph('?')).or(Some([0; 7])) {
                for (r, bits) in rows.iter().enumerate() {
                    for col in 0..5 {
                        if bits & (0x10 >> col) != 0 {
                            self.fill_rect(
                                pen + col * scale,
                                y + r as i64 * scale,
                                scale,
                                scale,
                                c,
                            );
                        }
                    }
                }
            }
            pen += 6 * scale;
        }
        pen - x
    }

    /// The width `text` takes at `scale`.
    pub fn text_width(text: &str, scale: i64) -> i64 {
        text.chars().count() as i64 * 6 * scale
    }

    /// Copies `other` onto this canvas with its top left at `(x, y)`.
    pub fn blit(&mut self, other: &Canvas, x: i64, y: i64) {
        for yy in 0..other.height {
            for xx in 0..other.width {
                if let Some(c) = other.get(xx, yy) {
                    self.set(x + xx as i64, y + yy as i64, c);
                }
            }
        }
    }

    /// Writes the canvas as an 8-bit RGB PNG. The file is written whole or not at all: to a
    /// temporary file beside it, then renamed.
    ///
    /// # Errors
    /// Any I/O or encoding error, with the path.
    pub fn save_png(&self, path: &Path) -> std::io::Result<()> {
        write_atomically(path, |out| {
            let mut encoder = png::Encoder::new(out, self.width as u32, self.height as u32);
            encoder.set_color(png::ColorType::Rgb);
            encoder.set_depth(png::BitDepth::Eight);
            let mut writer = encoder.write_header().map_err(std::io::Error::other)?;
            writer
                .write_image_data(&self.data)
                .map_err(std::io::Error::other)?;
            writer.finish().map_err(std::io::Error::other)
        })
    }
}

/// Runs `write` on a temporary file beside `path`, then renames it to `path`: a reader never
/// sees a half-written file, and a failed write leaves nothing behind. (The one atomic write
/// of the workspace, from `cnn-templates`.)
pub use crate::templates::write_atomically;

/// An animated GIF assembled from canvases of one size.
pub struct Animation {
    width: usize,
    height: usize,
    frames: Vec<(Vec<u8>, u16)>,
}

impl Animation {
    /// An empty animation of frames `width × height`.
    pub fn new(width: usize, height: usize) -> Self {
        Animation {
            width,
            height,
            frames: Vec::new(),
        }
    }

    /// Adds a frame shown for `delay` hundredths of a second. A canvas of another size is
    /// cropped or padded with white.
    pub fn push(&mut self, canvas: &Canvas, delay: u16) {
        let mut frame = Canvas::new(self.width, self.height, [255, 255, 255]);
        frame.blit(canvas, 0, 0);
        self.frames.push((frame.data, delay));
    }

    /// The number of frames.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// Whether there are no frames.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// Writes the animation, looping forever, whole or not at all.
    ///
    /// # Errors
    /// Any I/O or encoding error, with the path.
    pub fn save_gif(&self, path: &Path) -> std::io::Result<()> {
        // GIF sizes are 16-bit: a larger canvas is an error, never a truncated size.
        let size = |v: usize, what: &str| {
            u16::try_from(v).map_err(|_| {
                std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    format!(
                        "{}: a GIF is at most 65535 pixels {what}, this animation is {v}",
                        path.display()
                    ),
                )
            })
        };
        let (w, h) = (size(self.width, "wide")?, size(self.height, "high")?);
        write_atomically(path, |out| {
            let mut encoder = gif::Encoder::new(out, w, h, &[]).map_err(std::io::Error::other)?;
            encoder
                .set_repeat(gif::Repeat::Infinite)
                .map_err(std::io::Error::other)?;
            for (rgb, delay) in &self.frames {
                let mut frame = gif::Frame::from_rgb_speed(w, h, rgb, 10);
                frame.delay = *delay;
                encoder.write_frame(&frame).map_err(std::io::Error::other)?;
            }
            Ok(())
        })
    }
}
