//! Pictures of maps, fields and robots, and animations of runs.
//!
//! Drawing conventions follow the paper's figures: obstacles are dark squares, the field is a
//! heatmap with a colour bar (fig. 3), robots are coloured squares, the goal is a black
//! circle, and trajectories are dotted lines (figs. 4–7). PNG and GIF files are written by the
//! `png` and `gif` crates.

mod canvas;
mod colormap;

pub use canvas::{Animation, Canvas, Rgb, write_atomically};
pub use colormap::{robot_colour, viridis};

use cnn_planning::{Coord, Field, GridMap, Simulator};
use ndarray::Array2;

const WHITE: Rgb = [255, 255, 255];
const BLACK: Rgb = [0, 0, 0];
const OBSTACLE: Rgb = [70, 70, 70];
const GRID: Rgb = [225, 225, 225];
const UNREACHED: Rgb = [200, 200, 200];

/// Where the cells of a map are on a canvas.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// Left edge of column 0, in pixels.
    pub x0: i64,
    /// Top edge of row 0, in pixels.
    pub y0: i64,
    /// Side of one cell, in pixels.
    pub cell: i64,
}

impl Layout {
    /// The top-left pixel of a cell.
    pub fn corner(&self, c: Coord) -> (i64, i64) {
        (
            self.x0 + c.1 as i64 * self.cell,
            self.y0 + c.0 as i64 * self.cell,
        )
    }

    /// The centre pixel of a cell.
    pub fn centre(&self, c: Coord) -> (i64, i64) {
        let (x, y) = self.corner(c);
        (x + self.cell / 2, y + self.cell / 2)
    }
}

/// The cell size in pixels that fits a map into about `target` pixels across.
pub fn cell_size(map: &GridMap, target: usize) -> i64 {
    (target / map.rows().max(map.cols())).clamp(2, 32) as i64
}

/// A canvas for a map with a title line, and where the map goes on it. `extra` pixels are
/// kept free on the right (for a colour bar).
pub fn frame(map: &GridMap, cell: i64, title: &str, extra: i64) -> (Canvas, Layout) {
    let margin = 8;
    let title_h = 22;
    let w = map.cols() as i64 * cell + 2 * margin + extra;
    let h = map.rows() as i64 * cell + 2 * margin + title_h;
    let mut canvas = Canvas::new(w as usize, h as usize, WHITE);
    canvas.text(margin, 6, title, 2, BLACK);
    (
        canvas,
        Layout {
            x0: margin,
            y0: margin + title_h,
            cell,
        },
    )
}

/// Draws the occupancy grid: free cells white with a light grid, obstacles dark.
pub fn draw_map(canvas: &mut Canvas, layout: &Layout, map: &GridMap) {
    for i in 0..map.rows() {
        for j in 0..map.cols() {
            let (x, y) = layout.corner((i, j));
            let colour = if map.is_free((i, j)) { WHITE } else { OBSTACLE };
            canvas.fill_rect(x, y, layout.cell, layout.cell, colour);
            if layout.cell >= 6 && map.is_free((i, j)) {
                canvas.rect(x, y, layout.cell, layout.cell, 1, GRID);
            }
        }
    }
}

/// The range of the reachable values of a field: (lowest, G).
pub fn field_range(field: &Field) -> (f64, f64) {
    let lo = field
        .values()
        .iter()
        .map(|v| v.abs())
        .filter(|&v| v > 0.0)
        .fold(f64::INFINITY, f64::min);
    (if lo.is_finite() { lo } else { 0.0 }, field.g())
}

/// Paints a field as a heatmap over the free cells: `|x|` from `lo` (dark) to `hi` (bright);
/// unreached free cells are grey and obstacles stay dark.
pub fn draw_heatmap(
    canvas: &mut Canvas,
    layout: &Layout,
    map: &GridMap,
    values: &Array2<f64>,
    lo: f64,
    hi: f64,
) {
    for ((i, j), &v) in values.indexed_iter() {
        if !map.is_free((i, j)) {
            continue;
        }
        let (x, y) = layout.corner((i, j));
        let y_abs = v.abs();
        let colour = if y_abs > 0.0 {
            viridis((y_abs - lo) / (hi - lo).max(f64::MIN_POSITIVE))
        } else {
            UNREACHED
        };
        canvas.fill_rect(x, y, layout.cell, layout.cell, colour);
    }
}

/// A vertical colour bar at `(x, y)`, `h` pixels high, labelled with the path lengths `G − x`
/// that its ends stand for.
pub fn draw_colour_bar(canvas: &mut Canvas, x: i64, y: i64, h: i64, lo: f64, hi: f64, g: f64) {
    for k in 0..h {
        let t = 1.0 - k as f64 / (h - 1).max(1) as f64;
        canvas.fill_rect(x, y + k, 14, 1, viridis(t));
    }
    canvas.rect(x, y, 14, h, 1, BLACK);
    canvas.text(x + 18, y, &format!("{:.0}", g - hi), 1, BLACK);
    canvas.text(x + 18, y + h - 7, &format!("{:.0}", g - lo), 1, BLACK);
    canvas.text(x + 18, y + h / 2 - 3, "G-X", 1, BLACK);
}

/// Draws each robot's path up to tick `upto` as a dotted line in its colour.
pub fn draw_trails(canvas: &mut Canvas, layout: &Layout, trajectories: &[Vec<Coord>], upto: usize) {
    for (i, t) in trajectories.iter().enumerate() {
        if t.is_empty() {
            continue;
        }
        let colour = robot_colour(i);
        let mut phase = 0;
        let end = upto.min(t.len() - 1);
        for w in t[..=end].windows(2) {
            if w[0] != w[1] {
                phase = canvas.line(
                    layout.centre(w[0]),
                    layout.centre(w[1]),
                    2,
                    colour,
                    Some((3, 3)),
                    phase,
                );
            }
        }
    }
}

/// Draws robots as squares in their colours; a robot that stopped working gets a black cross.
pub fn draw_robots(canvas: &mut Canvas, layout: &Layout, positions: &[Coord], failed: &[bool]) {
    let inset = (layout.cell / 6).max(1);
    for (i, &p) in positions.iter().enumerate() {
        let (x, y) = layout.corner(p);
        let side = layout.cell - 2 * inset;
        canvas.fill_rect(x + inset, y + inset, side, side, robot_colour(i));
        canvas.rect(x + inset, y + inset, side, side, 1, BLACK);
        if failed.get(i).copied().unwrap_or(false) {
            canvas.line(
                (x + inset, y + inset),
                (x + inset + side - 1, y + inset + side - 1),
                2,
                BLACK,
                None,
                0,
            );
            canvas.line(
                (x + inset + side - 1, y + inset),
                (x + inset, y + inset + side - 1),
                2,
                BLACK,
                None,
                0,
            );
        }
    }
}

/// Draws the goal as a black circle. Drawn after the robots, it stays visible (with a white
/// halo) when a robot stands on it.
pub fn draw_goal(canvas: &mut Canvas, layout: &Layout, goal: Coord) {
    let (cx, cy) = layout.centre(goal);
    let r = (layout.cell * 2 / 5).max(2);
    let t = (r / 3).max(1);
    canvas.ring(cx, cy, r + 1, t + 2, WHITE);
    canvas.ring(cx, cy, r, t, BLACK);
    canvas.disc(cx, cy, t, BLACK);
}

/// Marks formation slots with small hollow squares.
pub fn draw_slots(canvas: &mut Canvas, layout: &Layout, slots: &[Coord]) {
    let inset = layout.cell / 3;
    for &s in slots {
        let (x, y) = layout.corner(s);
        canvas.rect(
            x + inset,
            y + inset,
            layout.cell - 2 * inset,
            layout.cell - 2 * inset,
            1,
            [200, 0, 0],
        );
    }
}

/// A picture of a run at tick `tick`: the map (with the last tick's goal field as a heatmap
/// when `heatmap` is set), the trails so far, the slots, the goal and the robots.
pub fn snapshot(sim: &Simulator, tick: usize, title: &str, cell: i64, heatmap: bool) -> Canvas {
    let map = sim.diffusion().map();
    let (mut canvas, layout) = frame(map, cell, title, 0);
    draw_map(&mut canvas, &layout, map);
    if heatmap && let Some(field) = &sim.goal_field() {
        let (lo, hi) = field_range(field);
        draw_heatmap(&mut canvas, &layout, map, field.values(), lo, hi);
    }
    draw_trails(&mut canvas, &layout, sim.trajectories(), tick);
    if tick == sim.tick() {
        draw_slots(&mut canvas, &layout, &sim.slots());
    }
    let at: Vec<Coord> = sim
        .trajectories()
        .iter()
        .map(|t| t[tick.min(t.len() - 1)])
        .collect();
    let failed: Vec<bool> = (0..at.len()).map(|i| !sim.working(i)).collect();
    draw_robots(&mut canvas, &layout, &at, &failed);
    let goal = sim
        .goal_track()
        .get(tick)
        .copied()
        .unwrap_or_else(|| sim.goal());
    draw_goal(&mut canvas, &layout, goal);
    canvas
}

/// Fig. 3a/b as a plan: the map with the field as a heatmap and a colour bar.
pub fn field_picture(map: &GridMap, field: &Field, title: &str, cell: i64) -> (Canvas, Layout) {
    let (mut canvas, layout) = frame(map, cell, title, 60);
    draw_map(&mut canvas, &layout, map);
    let (lo, hi) = field_range(field);
    draw_heatmap(&mut canvas, &layout, map, field.values(), lo, hi);
    let bar_x = layout.x0 + map.cols() as i64 * cell + 10;
    draw_colour_bar(
        &mut canvas,
        bar_x,
        layout.y0,
        map.rows() as i64 * cell,
        lo,
        hi,
        field.g(),
    );
    (canvas, layout)
}

/// Fig. 3b as a 3-D surface: every cell a column of height `|x|` (obstacles at 0), seen from
/// above the south-east corner, coloured by value and shaded on its sides.
pub fn surface(map: &GridMap, field: &Field, title: &str, width: usize) -> Canvas {
    let (rows, cols) = (map.rows(), map.cols());
    let (lo, hi) = field_range(field);
    let span = (hi - lo).max(f64::MIN_POSITIVE);
    // Isometric axes: column j goes right and down, row i goes left and down.
    let unit = (width as f64 / (rows + cols) as f64).max(1.0);
    let (ux, uy) = (unit, unit * 0.5);
    let height_px = width as f64 * 0.35;
    let origin_x = rows as f64 * ux + 10.0;
    let origin_y = 30.0 + height_px;
    let total_h = origin_y + (rows + cols) as f64 * uy + 20.0;
    let mut canvas = Canvas::new(
        (2.0 * origin_x + (cols as f64 - rows as f64) * ux).max(width as f64) as usize + 10,
        total_h as usize,
        WHITE,
    );
    canvas.text(8, 6, title, 2, BLACK);
    let project = |i: f64, j: f64, z: f64| {
        (
            origin_x + (j - i) * ux,
            origin_y + (i + j) * uy - z * height_px,
        )
    };
    let z_of = |i: usize, j: usize| -> f64 {
        let v = field.value((i, j)).abs();
        if map.is_free((i, j)) && v > 0.0 {
            0.08 + 0.92 * (v - lo) / span
        } else {
            0.0
        }
    };
    let shade = |c: Rgb, f: f64| {
        [
            (c[0] as f64 * f) as u8,
            (c[1] as f64 * f) as u8,
            (c[2] as f64 * f) as u8,
        ]
    };
    // Painter's order: far cells (small i + j) first.
    let mut cells: Vec<(usize, usize)> = (0..rows)
        .flat_map(|i| (0..cols).map(move |j| (i, j)))
        .collect();
    cells.sort_by_key(|&(i, j)| (i + j, i));
    for (i, j) in cells {
        let z = z_of(i, j);
        let (fi, fj) = (i as f64, j as f64);
        let top_colour = if !map.is_free((i, j)) {
            OBSTACLE
        } else if z > 0.0 {
            viridis((z - 0.08) / 0.92)
        } else {
            UNREACHED
        };
        // The two visible sides (south and east), then the top.
        let south = [
            project(fi + 1.0, fj, z),
            project(fi + 1.0, fj + 1.0, z),
            project(fi + 1.0, fj + 1.0, 0.0),
            project(fi + 1.0, fj, 0.0),
        ];
        let east = [
            project(fi, fj + 1.0, z),
            project(fi + 1.0, fj + 1.0, z),
            project(fi + 1.0, fj + 1.0, 0.0),
            project(fi, fj + 1.0, 0.0),
        ];
        canvas.polygon(&south, shade(top_colour, 0.75));
        canvas.polygon(&east, shade(top_colour, 0.6));
        let top = [
            project(fi, fj, z),
            project(fi, fj + 1.0, z),
            project(fi + 1.0, fj + 1.0, z),
            project(fi + 1.0, fj, z),
        ];
        canvas.polygon(&top, top_colour);
    }
    canvas
}

/// Lays canvases side by side, left to right, with a gap.
pub fn side_by_side(parts: &[Canvas], gap: usize) -> Canvas {
    let w = parts.iter().map(Canvas::width).sum::<usize>() + gap * parts.len().saturating_sub(1);
    let h = parts.iter().map(Canvas::height).max().unwrap_or(0);
    let mut out = Canvas::new(w.max(1), h.max(1), WHITE);
    let mut x = 0;
    for p in parts {
        out.blit(p, x as i64, 0);
        x += p.width() + gap;
    }
    out
}
