//! Occupancy grid maps: Moving AI `.map` and `.scen` files, and a plain ASCII form.

use crate::error::{Coord, MapError, PlanningError};
use ndarray::Array2;

/// The largest map accepted by the parsers, in cells (2²⁶ ≈ 67 million, an 8192² map).
pub const MAX_CELLS: usize = 1 << 26;

/// Where a map came from, which decides its default movement rule
/// ([`crate::SimConfig::for_map`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum MapOrigin {
    /// Built from an array.
    #[default]
    Array,
    /// The plain ASCII form of the paper's figures ([`AsciiMap`]).
    Ascii,
    /// A Moving AI `.map` file.
    MovingAi,
}

/// An occupancy grid: which cells are free. Indexing is `(row, col)`, (0, 0) at the top left.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GridMap {
    free: Array2<bool>,
    origin: MapOrigin,
}

impl GridMap {
    /// A map from a passability array (`true` = free).
    ///
    /// # Errors
    /// [`MapError::Size`] for an empty array or one over [`MAX_CELLS`].
    pub fn new(free: Array2<bool>) -> Result<Self, MapError> {
        let (rows, cols) = free.dim();
        check_size(rows, cols)?;
        Ok(GridMap {
            free,
            origin: MapOrigin::Array,
        })
    }

    /// Reads a Moving AI `.map` file ([`GridMap::parse_movingai`]).
    ///
    /// # Errors
    /// [`MapError::Io`] naming the file, or the parser's error.
    pub fn from_file(path: impl AsRef<std::path::Path>) -> Result<Self, MapError> {
        let text = read_text(path.as_ref())?;
        Self::parse_movingai(&text)
    }

    /// Where the map came from.
    pub fn origin(&self) -> MapOrigin {
        self.origin
    }

    /// The same map, marked as coming from `origin`.
    pub fn with_origin(mut self, origin: MapOrigin) -> Self {
        self.origin = origin;
        self
    }

    /// Reads a Moving AI `.map` file (`type`, `height`, `width`, `map`, then the rows).
    ///
    /// Passable: `.`, `G`, `S`. Blocked: `@`, `O`, `T`, `W` (water is treated as blocked).
    ///
    /// ```
    /// let map = cnn_planning::GridMap::parse_movingai("type octile\nheight 2\nwidth 3\nmap\n..@\nT.G\n")?;
    /// assert_eq!((map.rows(), map.cols()), (2, 3));
    /// assert!(map.is_free((1, 2)) && !map.is_free((0, 2)));
    /// # Ok::<(), cnn_planning::MapError>(())
    /// ```
    ///
    /// # Errors
    /// A [`MapError`] naming the line of a missing header, an unknown character, a row of the
    /// wrong width, or a truncated file.
    pub fn parse_movingai(text: &str) -> Result<Self, MapError> {
        Self::parse_movingai_limited(text, MAX_CELLS)
    }

    /// [`GridMap::parse_movingai`] with another cell limit than [`MAX_CELLS`]: the header is
    /// checked against it before anything is allocated.
    ///
    /// # Errors
    /// As for [`GridMap::parse_movingai`].
    pub fn parse_movingai_limited(text: &str, max_cells: usize) -> Result<Self, MapError> {
        let mut lines = text
            .lines()
            .map(|l| l.trim_end_matches('\r'))
            .enumerate()
            .map(|(i, l)| (i + 1, l));
        let mut header = |expected: &'static str| -> Result<(usize, String), MapError> {
            match lines.next() {
                Some((line, text)) => Ok((line, text.trim().to_string())),
                None => Err(MapError::Header {
                    line: 0,
                    expected,
                    found: String::new(),
                }),
            }
        };
        let (line, t) = header("type octile")?;
        if !t.starts_with("type ") {
            return Err(MapError::Header {
                line,
                expected: "type octile",
                found: t,
            });
        }
        let mut dims = [0usize; 2];
        for (slot, key) in dims.iter_mut().zip(["height", "width"]) {
            let expected = if key == "height" {
                "height H"
            } else {
                "width W"
            };
            let (line, t) = header(expected)?;
            let value = t
                .strip_prefix(key)
                .and_then(|v| v.trim().parse::<usize>().ok())
                .ok_or(MapError::Header {
                    line,
                    expected,
                    found: t.clone(),
                })?;
            *slot = value;
        }
        let [rows, cols] = dims;
        check_size_limited(rows, cols, max_cells)?;
        let (line, t) = header("map")?;
        if t != "map" {
            return Err(MapError::Header {
                line,
                expected: "map",
                found: t,
            });
        }
        let mut free = Vec::with_capacity(rows * cols);
        let mut last = line;
        for r in 0..rows {
            let (line, row) = lines.next().ok_or(MapError::Truncated {
                line: last + 1,
                expected: rows,
                found: r,
            })?;
            last = line;
            let mut count = 0;
            for (c, ch) in row.chars().enumerate() {
                free.push(match ch {
                    '.' | 'G' | 'S' => true,
                    '@' | 'O' | 'T' | 'W' => false,
                    other => return Err(unknown_character(line, c, other)),
                });
                count += 1;
            }
            if count != cols {
                return Err(MapError::WrongWidth {
                    line,
                    expected: cols,
                    found: count,
                });
            }
        }
        if let Some((line, _)) = lines.find(|(_, l)| !l.trim().is_empty()) {
            return Err(MapError::TrailingText { line });
        }
        Ok(GridMap {
            free: Array2::from_shape_vec((rows, cols), free).map_err(|_| size_error(rows, cols))?,
            origin: MapOrigin::MovingAi,
        })
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.free.nrows()
    }

    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.free.ncols()
    }

    /// Whether `cell` is inside the map and free.
    pub fn is_free(&self, cell: Coord) -> bool {
        self.free.get(cell).copied().unwrap_or(false)
    }

    /// Whether `cell` is inside the map.
    pub fn contains(&self, cell: Coord) -> bool {
        cell.0 < self.rows() && cell.1 < self.cols()
    }

    /// `Ok` for a cell inside the map, else [`PlanningError::OutsideMap`] naming it as `what`.
    pub(crate) fn check_inside(&self, what: &str, cell: Coord) -> Result<(), PlanningError> {
        if self.contains(cell) {
            return Ok(());
        }
        Err(PlanningError::OutsideMap {
            what: what.to_string(),
            cell,
            rows: self.rows(),
            cols: self.cols(),
        })
    }

    /// `Ok` for a free cell, else [`PlanningError::OutsideMap`] or
    /// [`PlanningError::OnObstacle`] naming it as `what`.
    pub(crate) fn check_free(&self, what: &str, cell: Coord) -> Result<(), PlanningError> {
        self.check_inside(what, cell)?;
        if self.is_free(cell) {
            return Ok(());
        }
        Err(PlanningError::OnObstacle {
            what: what.to_string(),
            cell,
        })
    }

    /// The passability array (`true` = free).
    pub fn free(&self) -> &Array2<bool> {
        &self.free
    }

    /// The number of free cells.
    pub fn free_count(&self) -> usize {
        self.free.iter().filter(|&&f| f).count()
    }
}

fn size_error(rows: usize, cols: usize) -> MapError {
    MapError::Size {
        rows,
        cols,
        limit: MAX_CELLS,
    }
}

fn check_size(rows: usize, cols: usize) -> Result<(), MapError> {
    check_size_limited(rows, cols, MAX_CELLS)
}

fn check_size_limited(rows: usize, cols: usize, limit: usize) -> Result<(), MapError> {
    match rows.checked_mul(cols) {
        Some(n) if n > 0 && n <= limit => Ok(()),
        _ => Err(MapError::Size { rows, cols, limit }),
    }
}

/// A map in the plain ASCII form used by the examples and tests, with its markers.
///
/// - `.` free, `#` (or `@`) obstacle;
/// - `G` the goal (free), at most once;
/// - `R` a robot (free), numbered in reading order; or the digits `0`–`9`, numbered by digit.
///
/// Rows may be indented and must all have the same length; blank lines are skipped.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AsciiMap {
    /// The occupancy grid.
    pub map: GridMap,
    /// The goal, if the text marks one.
    pub goal: Option<Coord>,
    /// The robots' start cells.
    pub robots: Vec<Coord>,
}

impl AsciiMap {
    /// Reads the ASCII form.
    ///
    /// ```
    /// let world = cnn_planning::AsciiMap::parse("
    ///     R..#
    ///     .#.G
    /// ")?;
    /// assert_eq!(world.goal, Some((1, 3)));
    /// assert_eq!(world.robots, vec![(0, 0)]);
    /// # Ok::<(), cnn_planning::MapError>(())
    /// ```
    ///
    /// # Errors
    /// [`MapError::UnknownCharacter`], [`MapError::WrongWidth`] or [`MapError::Marker`] with
    /// the line, or [`MapError::Size`] for an empty text.
    pub fn parse(text: &str) -> Result<Self, MapError> {
        let mut free = Vec::new();
        let mut goals = Vec::new();
        let mut robots: Vec<(usize, Coord)> = Vec::new();
        let mut lettered = 0usize;
        let mut width = None;
        let mut rows = 0;
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let row = raw.trim();
            if row.is_empty() {
                continue;
            }
            let mut count = 0;
            for (c, ch) in row.chars().enumerate() {
                let cell = (rows, c);
                free.push(match ch {
                    '.' => true,
                    '#' | '@' => false,
                    'G' => {
                        goals.push(cell);
                        true
                    }
                    'R' => {
                        robots.push((10 + lettered, cell));
                        lettered += 1;
                        true
                    }
                    d @ '0'..='9' => {
                        robots.push((d as usize - '0' as usize, cell));
                        true
                    }
                    other => return Err(unknown_character(line, c, other)),
                });
                count += 1;
            }
            match width {
                None => width = Some(count),
                Some(w) if w != count => {
                    return Err(MapError::WrongWidth {
                        line,
                        expected: w,
                        found: count,
                    });
                }
                _ => {}
            }
            rows += 1;
        }
        let cols = width.unwrap_or(0);
        check_size(rows, cols)?;
        if goals.len() > 1 {
            return Err(MapError::Marker {
                marker: 'G',
                count: goals.len(),
            });
        }
        robots.sort_by_key(|&(k, cell)| (k, cell));
        let mut map = GridMap::new(
            Array2::from_shape_vec((rows, cols), free).map_err(|_| size_error(rows, cols))?,
        )?;
        map.origin = MapOrigin::Ascii;
        Ok(AsciiMap {
            map,
            goal: goals.first().copied(),
            robots: robots.into_iter().map(|(_, c)| c).collect(),
        })
    }
}

/// One row of a Moving AI `.scen` file.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioRow {
    /// `floor(optimal_length / 4)`.
    pub bucket: usize,
    /// The map path as the publisher wrote it.
    pub map: String,
    /// The map width the row was made for.
    pub width: usize,
    /// The map height the row was made for.
    pub height: usize,
    /// The start, as `(row, col)` (the file gives x = col, y = row).
    pub start: Coord,
    /// The goal, as `(row, col)`.
    pub goal: Coord,
    /// The published optimal octile length (no corner cutting).
    pub optimal: f64,
}

/// Checks that every row of a scenario was made for the map read from `path`: the same file
/// name (the last part of the row's map path, whatever its separators) and the same size.
///
/// # Errors
/// [`MapError::OtherMap`] for the first row that names another map or size, with both maps'
/// names and sizes.
pub fn check_scenario_map(
    rows: &[ScenarioRow],
    path: impl AsRef<std::path::Path>,
    map: &GridMap,
) -> Result<(), MapError> {
    let path = path.as_ref();
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
    let file = |p: &str| p.rsplit(['/', '\\']).next().unwrap_or(p).to_string();
    for (row, r) in rows.iter().enumerate() {
        let same_name = name.as_deref().is_none_or(|n| file(&r.map) == n);
        if !same_name || (r.height, r.width) != (map.rows(), map.cols()) {
            return Err(MapError::OtherMap {
                row,
                scen_map: r.map.clone(),
                scen_rows: r.height,
                scen_cols: r.width,
                map: path.display().to_string(),
                rows: map.rows(),
                cols: map.cols(),
            });
        }
    }
    Ok(())
}

/// Reads the text of a file, with any I/O error as a [`MapError::Io`] naming the file.
pub(crate) fn read_text(path: &std::path::Path) -> Result<String, MapError> {
    std::fs::read_to_string(path).map_err(|e| MapError::Io {
        path: path.to_path_buf(),
        kind: e.kind(),
        message: e.to_string(),
    })
}

/// Reads a Moving AI `.scen` file from disk ([`parse_scenarios`]).
///
/// # Errors
/// [`MapError::Io`] naming the file, or the parser's error.
pub fn read_scenarios(path: impl AsRef<std::path::Path>) -> Result<Vec<ScenarioRow>, MapError> {
    parse_scenarios(&read_text(path.as_ref())?)
}

/// Reads a Moving AI `.scen` file (`version 1`, then 9 tab-separated fields a row).
///
/// # Errors
/// [`MapError::Header`] for a missing version line, [`MapError::Scenario`] naming the line
/// and the field for a malformed row.
pub fn parse_scenarios(text: &str) -> Result<Vec<ScenarioRow>, MapError> {
    let mut lines = text
        .lines()
        .map(|l| l.trim_end_matches('\r'))
        .enumerate()
        .map(|(i, l)| (i + 1, l));
    match lines.next() {
        Some((_, v)) if v.trim().starts_with("version") => {}
        Some((line, v)) => {
            return Err(MapError::Header {
                line,
                expected: "version 1",
                found: v.to_string(),
            });
        }
        None => {
            return Err(MapError::Header {
                line: 1,
                expected: "version 1",
                found: String::new(),
            });
        }
    }
    let mut rows = Vec::new();
    for (line, text) in lines {
        if text.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = if text.contains('\t') {
            text.split('\t').collect()
        } else {
            text.split_whitespace().collect()
        };
        if fields.len() != 9 {
            return Err(MapError::Scenario {
                line,
                problem: format!("expected 9 fields, found {}", fields.len()),
            });
        }
        let int = |k: usize, name: &str| {
            fields[k]
                .trim()
                .parse::<usize>()
                .map_err(|_| MapError::Scenario {
                    line,
                    problem: format!(
                        "field {name} is not a non-negative integer: {:?}",
                        fields[k]
                    ),
                })
        };
        let optimal = fields[8]
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite() && *v >= 0.0)
            .ok_or_else(|| MapError::Scenario {
                line,
                problem: format!("field optimal_length is not a length: {:?}", fields[8]),
            })?;
        let row = ScenarioRow {
            bucket: int(0, "bucket")?,
            map: fields[1].to_string(),
            width: int(2, "width")?,
            height: int(3, "height")?,
            start: (int(5, "start_y")?, int(4, "start_x")?),
            goal: (int(7, "goal_y")?, int(6, "goal_x")?),
            optimal,
        };
        for (what, (r, c)) in [("start", row.start), ("goal", row.goal)] {
            if r >= row.height || c >= row.width {
                return Err(MapError::Scenario {
                    line,
                    problem: format!(
                        "{what} (x {c}, y {r}) is outside the {} × {} map",
                        row.width, row.height
                    ),
                });
            }
        }
        rows.push(row);
    }
    Ok(rows)
}

/// The error for a character `found` that no map uses, at column `c` (0-based) of `line`.
fn unknown_character(line: usize, c: usize, found: char) -> MapError {
    MapError::UnknownCharacter {
        line,
        column: c + 1,
        found,
    }
}
