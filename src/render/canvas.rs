//! An RGB raster to draw on, written out through the `png` and `gif` crates.

use embedded_graphics::Drawable;
use embedded_graphics::mono_font::{MonoTextStyle, ascii::FONT_5X7};
use embedded_graphics::pixelcolor::Rgb888;
use embedded_graphics::prelude::{
    DrawTarget, OriginDimensions, Pixel, Point, PointsIter, Primitive, RgbColor, Size,
};
use embedded_graphics::primitives::{
    Circle, Line, PrimitiveStyle, PrimitiveStyleBuilder, Rectangle, StrokeAlignment, Triangle,
};
use embedded_graphics::text::{Baseline, Text};
use std::convert::Infallible;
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
        if w > 0 && h > 0 {
            rectangle(x, y, w, h)
                .into_styled(PrimitiveStyle::with_fill(colour(c)))
                .draw(self)
                .unwrap_or_else(|never| match never {});
        }
    }

    /// Draws the outline of a rectangle, `t` pixels thick, inside its bounds.
    pub fn rect(&mut self, x: i64, y: i64, w: i64, h: i64, t: i64, c: Rgb) {
        if w > 0 && h > 0 && t > 0 {
            let style = inside_stroke(c, t);
            rectangle(x, y, w, h)
                .into_styled(style)
                .draw(self)
                .unwrap_or_else(|never| match never {});
        }
    }

    /// Fills the disc of radius `r` around `(cx, cy)`.
    pub fn disc(&mut self, cx: i64, cy: i64, r: i64, c: Rgb) {
        if r >= 0 {
            circle(cx, cy, r)
                .into_styled(PrimitiveStyle::with_fill(colour(c)))
                .draw(self)
                .unwrap_or_else(|never| match never {});
        }
    }

    /// Draws a ring between radii `r − t` and `r`.
    pub fn ring(&mut self, cx: i64, cy: i64, r: i64, t: i64, c: Rgb) {
        if r >= 0 && t > 0 {
            let style = inside_stroke(c, t);
            circle(cx, cy, r)
                .into_styled(style)
                .draw(self)
                .unwrap_or_else(|never| match never {});
        }
    }

    /// A line from `a` to `b`, `t` pixels thick (a `t × t` square on every point of the
    /// line's Bresenham path); with `dash = Some((on, off))` it is dotted: `on` points drawn,
    /// then `off` skipped, continuing from `phase`. Returns the phase after the line so that
    /// polylines dot evenly.
    pub fn line(
        &mut self,
        a: (i64, i64),
        b: (i64, i64),
        t: i64,
        c: Rgb,
        dash: Option<(i64, i64)>,
        mut phase: i64,
    ) -> i64 {
        for p in Line::new(point(a.0, a.1), point(b.0, b.1)).points() {
            if dash.is_none_or(|(on, off)| phase.rem_euclid(on + off) < on) {
                self.fill_rect(i64::from(p.x) - t / 2, i64::from(p.y) - t / 2, t, t, c);
            }
            phase += 1;
        }
        phase
    }

    /// Fills a convex polygon (vertices in order around it, rounded to pixels), as a fan of
    /// triangles from its first vertex.
    pub fn polygon(&mut self, points: &[(f64, f64)], c: Rgb) {
        let at = |p: (f64, f64)| point(p.0.round() as i64, p.1.round() as i64);
        let style = PrimitiveStyle::with_fill(colour(c));
        for pair in points.windows(2).skip(1) {
            Triangle::new(at(points[0]), at(pair[0]), at(pair[1]))
                .into_styled(style)
                .draw(self)
                .unwrap_or_else(|never| match never {});
        }
    }

    /// Writes `text` with its top left at `(x, y)` in the 5 × 7 mono font, each font pixel
    /// `scale × scale`. Characters the font lacks are drawn as `?`. Returns the width drawn.
    pub fn text(&mut self, x: i64, y: i64, text: &str, scale: i64, c: Rgb) -> i64 {
        let style = MonoTextStyle::new(&FONT_5X7, colour(c));
        let scale = scale.max(1);
        let mut target = Scaled {
            canvas: self,
            origin: (x, y),
            scale,
        };
        Text::with_baseline(text, Point::zero(), style, Baseline::Top)
            .draw(&mut target)
            .unwrap_or_else(|never| match never {});
        Canvas::text_width(text, scale)
    }

    /// The width `text` takes at `scale`.
    pub fn text_width(text: &str, scale: i64) -> i64 {
        let advance = i64::from(FONT_5X7.character_size.width + FONT_5X7.character_spacing);
        text.chars().count() as i64 * advance * scale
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

/// The canvas is an embedded-graphics target: every primitive and the font draw on it.
impl OriginDimensions for Canvas {
    fn size(&self) -> Size {
        Size::new(self.width as u32, self.height as u32)
    }
}

impl DrawTarget for Canvas {
    type Color = Rgb888;
    type Error = Infallible;

    fn draw_iter<I: IntoIterator<Item = Pixel<Rgb888>>>(
        &mut self,
        pixels: I,
    ) -> Result<(), Infallible> {
        for Pixel(p, c) in pixels {
            self.set(i64::from(p.x), i64::from(p.y), [c.r(), c.g(), c.b()]);
        }
        Ok(())
    }
}

/// A view of a canvas whose pixels are `scale × scale` blocks from `origin`: text drawn on
/// it is scaled up.
struct Scaled<'a> {
    canvas: &'a mut Canvas,
    origin: (i64, i64),
    scale: i64,
}

impl OriginDimensions for Scaled<'_> {
    fn size(&self) -> Size {
        let side = |n: usize| (n as i64 / self.scale).max(0) as u32 + 1;
        Size::new(side(self.canvas.width), side(self.canvas.height))
    }
}

impl DrawTarget for Scaled<'_> {
    type Color = Rgb888;
    type Error = Infallible;

    fn draw_iter<I: IntoIterator<Item = Pixel<Rgb888>>>(
        &mut self,
        pixels: I,
    ) -> Result<(), Infallible> {
        let s = self.scale;
        for Pixel(p, c) in pixels {
            let (x, y) = (
                self.origin.0 + i64::from(p.x) * s,
                self.origin.1 + i64::from(p.y) * s,
            );
            self.canvas.fill_rect(x, y, s, s, [c.r(), c.g(), c.b()]);
        }
        Ok(())
    }
}

/// A stroke `t` pixels wide, inside the shape's bounds.
fn inside_stroke(c: Rgb, t: i64) -> PrimitiveStyle<Rgb888> {
    PrimitiveStyleBuilder::new()
        .stroke_color(colour(c))
        .stroke_width(t as u32)
        .stroke_alignment(StrokeAlignment::Inside)
        .build()
}

fn colour([r, g, b]: Rgb) -> Rgb888 {
    Rgb888::new(r, g, b)
}

/// A point, clamped into embedded-graphics's `i32` coordinates.
fn point(x: i64, y: i64) -> Point {
    let clamp = |v: i64| v.clamp(i64::from(i32::MIN / 2), i64::from(i32::MAX / 2)) as i32;
    Point::new(clamp(x), clamp(y))
}

fn rectangle(x: i64, y: i64, w: i64, h: i64) -> Rectangle {
    let side = |v: i64| v.clamp(0, i64::from(i32::MAX / 2)) as u32;
    Rectangle::new(point(x, y), Size::new(side(w), side(h)))
}

/// The circle of radius `r` around `(cx, cy)`: diameter `2r + 1`, centred on the pixel.
fn circle(cx: i64, cy: i64, r: i64) -> Circle {
    let d = (2 * r + 1).clamp(0, i64::from(i32::MAX / 2)) as u32;
    Circle::with_center(point(cx, cy), d)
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
