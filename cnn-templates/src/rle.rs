//! Golly's RLE pattern format: reading and writing.
//!
//! ```text
//! #N Glider
//! x = 3, y = 3, rule = B3/S23:T10,10
//! bo$2bo$3o!
//! ```
//!
//! `b` (or `.`) is a dead cell, `o` a live one, `A`…`X` the states 1…24 of multi-state rules,
//! `$` ends a row and `!` the pattern; a number before a tag repeats it. The rule may end in a
//! bounded-grid suffix: `:TW,H` for a torus, `:PW,H` for a plane with dead cells outside.

use ndarray::Array2;
use std::fmt::Write as _;

/// The most cells a pattern (or its bounded grid) may have by default: 2²⁶ (an 8192 × 8192
/// grid); [`Pattern::parse_limited`] takes another limit.
pub const MAX_PATTERN_CELLS: usize = 1 << 26;

/// Why an RLE file could not be read. Lines and columns are 1-based.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("line {line}, column {column}: {problem}")]
pub struct RleError {
    /// The line.
    pub line: usize,
    /// The column.
    pub column: usize,
    /// What is wrong.
    pub problem: String,
}

/// A bounded grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Topology {
    /// A torus of `width × height` cells.
    Torus {
        /// Columns.
        width: usize,
        /// Rows.
        height: usize,
    },
    /// A plane of `width × height` cells with dead cells outside.
    Plane {
        /// Columns.
        width: usize,
        /// Rows.
        height: usize,
    },
}

impl Topology {
    /// `(width, height)`.
    pub fn size(&self) -> (usize, usize) {
        match *self {
            Topology::Torus { width, height } | Topology::Plane { width, height } => {
                (width, height)
            }
        }
    }

    /// Reads `TW,H` or `PW,H` (the part after the rule's colon).
    pub fn parse(text: &str) -> Option<Topology> {
        let t = text.trim();
        let (kind, size) = t.split_at_checked(1)?;
        let (w, h) = size.split_once(',')?;
        let (width, height): (usize, usize) = (w.trim().parse().ok()?, h.trim().parse().ok()?);
        if width == 0
            || height == 0
            || width
                .checked_mul(height)
                .is_none_or(|n| n > MAX_PATTERN_CELLS)
        {
            return None;
        }
        match kind {
            "T" | "t" => Some(Topology::Torus { width, height }),
            "P" | "p" => Some(Topology::Plane { width, height }),
            _ => None,
        }
    }

    fn suffix(&self) -> String {
        match *self {
            Topology::Torus { width, height } => format!(":T{width},{height}"),
            Topology::Plane { width, height } => format!(":P{width},{height}"),
        }
    }
}

/// An RLE pattern.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Pattern {
    /// The `#` lines, without the `#`.
    pub comments: Vec<String>,
    /// The rule, without the bounded-grid suffix.
    pub rule: Option<String>,
    /// The bounded grid, if the rule has a suffix.
    pub topology: Option<Topology>,
    /// The cells, `height × width`, row 0 at the top: 0 dead, 1 alive, higher for the states
    /// of multi-state rules.
    pub cells: Array2<u8>,
}

impl Pattern {
    /// Reads an RLE file.
    ///
    /// ```
    /// let p = cnn_templates::Pattern::parse("x = 3, y = 3, rule = B3/S23:T8,8\nbo$2bo$3o!")?;
    /// assert_eq!(p.cells.iter().filter(|&&c| c == 1).count(), 5);
    /// assert_eq!(p.topology, Some(cnn_templates::Topology::Torus { width: 8, height: 8 }));
    /// # Ok::<(), cnn_templates::RleError>(())
    /// ```
    ///
    /// # Errors
    /// [`RleError`] with the line and column of the problem.
    pub fn parse(text: &str) -> Result<Pattern, RleError> {
        Self::parse_limited(text, MAX_PATTERN_CELLS)
    }

    /// [`Pattern::parse`] with another cell limit than [`MAX_PATTERN_CELLS`], checked on the header
    /// (and on a bounded grid) before anything is allocated.
    ///
    /// # Errors
    /// As for [`Pattern::parse`].
    pub fn parse_limited(text: &str, max_cells: usize) -> Result<Pattern, RleError> {
        let err = |line: usize, column: usize, problem: String| RleError {
            line,
            column,
            problem,
        };
        let mut comments = Vec::new();
        let mut header = None;
        let mut body_start = None;
        for (i, raw) in text.lines().enumerate() {
            let line = raw.trim_end_matches('\r');
            let t = line.trim_start();
            if t.is_empty() {
                continue;
            }
            if let Some(c) = t.strip_prefix('#') {
                comments.push(c.to_string());
                continue;
            }
            if header.is_none() && t.starts_with('x') {
                header = Some((i + 1, line.to_string()));
                continue;
            }
            body_start = Some(i);
            break;
        }
        let (hline, htext) =
            header.ok_or_else(|| err(1, 1, "missing the header `x = W, y = H`".into()))?;
        let (mut width, mut height, mut rule, mut topology) = (None, None, None, None);
        let mut column = 1;
        for part in htext.split(',') {
            let part_column = column;
            column += part.len() + 1;
            let Some((key, value)) = part.split_once('=') else {
                // The rule's own commas (the bounded-grid suffix `:T10,10`) continue the rule.
                if let Some(r) = rule.as_mut() {
                    let r: &mut String = r;
                    r.push(',');
                    r.push_str(part.trim());
                    continue;
                }
                return Err(err(
                    hline,
                    part_column,
                    format!("expected key = value, found {:?}", part.trim()),
                ));
            };
            let value = value.trim();
            let size = |v: &str| -> Result<usize, RleError> {
                v.parse::<usize>()
                    .ok()
                    .filter(|&n| n <= MAX_PATTERN_CELLS)
                    .ok_or_else(|| {
                        err(
                            hline,
                            part_column,
                            format!("{:?} is not a size up to {MAX_PATTERN_CELLS}", v),
                        )
                    })
            };
            match key.trim() {
                "x" => width = Some(size(value)?),
                "y" => height = Some(size(value)?),
                "rule" => rule = Some(value.to_string()),
                other => {
                    return Err(err(
                        hline,
                        part_column,
                        format!("unknown header key {other:?}"),
                    ));
                }
            }
        }
        if let Some(r) = rule.take() {
            match r.split_once(':') {
                Some((name, grid)) => {
                    topology = Some(Topology::parse(grid).ok_or_else(|| {
                        err(
                            hline,
                            htext.find(':').map_or(1, |c| c + 2),
                            format!("bad bounded grid {grid:?}: expected TW,H or PW,H"),
                        )
                    })?);
                    rule = Some(name.trim().to_string());
                }
                None => rule = Some(r),
            }
        }
        let (w, h) = match (width, height) {
            (Some(w), Some(h)) => (w, h),
            _ => return Err(err(hline, 1, "the header needs both x and y".into())),
        };
        if w.checked_mul(h).is_none_or(|n| n > max_cells) {
            return Err(err(
                hline,
                1,
                format!("a {w} × {h} pattern has more than {max_cells} cells"),
            ));
        }
        if let Some(t) = topology {
            let (gw, gh) = t.size();
            if gw.checked_mul(gh).is_none_or(|n| n > max_cells) {
                return Err(err(
                    hline,
                    1,
                    format!("a {gw} × {gh} grid has more than {max_cells} cells"),
                ));
            }
        }
        let mut cells = Array2::<u8>::zeros((h, w));
        let (mut row, mut col) = (0usize, 0usize);
        let mut count: Option<usize> = None;
        let lines: Vec<&str> = text.lines().collect();
        let mut ended = false;
        'body: for (i, raw) in lines
            .iter()
            .enumerate()
            .skip(body_start.unwrap_or(lines.len()))
        {
            let t = raw.trim_end_matches('\r');
            if t.trim_start().starts_with('#') {
                continue;
            }
            for (k, ch) in t.chars().enumerate() {
                let (line, column) = (i + 1, k + 1);
                if ch.is_whitespace() {
                    continue;
                }
                if let Some(d) = ch.to_digit(10) {
                    let next = count
                        .unwrap_or(0)
                        .checked_mul(10)
                        .and_then(|n| n.checked_add(d as usize));
                    count = Some(next.filter(|&n| n <= MAX_PATTERN_CELLS).ok_or_else(|| {
                        err(line, column, "a run count that is too large".into())
                    })?);
                    continue;
                }
                let n = count.take().unwrap_or(1);
                let state = match ch {
                    'b' | '.' => 0,
                    'o' => 1,
                    'A'..='X' => ch as u8 - b'A' + 1,
                    '$' => {
                        row += n;
                        col = 0;
                        continue;
                    }
                    '!' => {
                        ended = true;
                        break 'body;
                    }
                    other => {
                        return Err(err(
                            line,
                            column,
                            format!("unexpected {other:?} in the pattern body"),
                        ));
                    }
                };
                if n == 0 {
                    continue;
                }
                if row >= h || col + n > w {
                    return Err(err(
                        line,
                        column,
                        format!(
                            "the pattern goes past its {w} × {h} size (row {}, column {})",
                            row + 1,
                            col + n
                        ),
                    ));
                }
                if state != 0 {
                    for c in col..col + n {
                        cells[(row, c)] = state;
                    }
                }
                col += n;
            }
        }
        if !ended {
            return Err(err(
                lines.len().max(1),
                1,
                "the pattern does not end with '!'".into(),
            ));
        }
        Ok(Pattern {
            comments,
            rule,
            topology,
            cells,
        })
    }

    /// Writes the pattern as RLE, 70 characters a line at most.
    pub fn write(&self) -> String {
        let mut out = String::new();
        for c in &self.comments {
            let _ = writeln!(out, "#{c}");
        }
        let (h, w) = self.cells.dim();
        let _ = write!(out, "x = {w}, y = {h}");
        if self.rule.is_some() || self.topology.is_some() {
            let _ = write!(
                out,
                ", rule = {}{}",
                self.rule.as_deref().unwrap_or("B3/S23"),
                self.topology.map(|t| t.suffix()).unwrap_or_default()
            );
        }
        out.push('\n');
        let multi = self.cells.iter().any(|&c| c > 1);
        let tag = |s: u8| -> char {
            match (s, multi) {
                (0, false) => 'b',
                (0, true) => '.',
                (1, false) => 'o',
                (s, _) => char::from(b'A' + s.min(24) - 1),
            }
        };
        let mut body = String::new();
        let mut at_row = 0usize;
        for r in 0..h {
            let row: Vec<u8> = self.cells.row(r).to_vec();
            let end = row.iter().rposition(|&c| c != 0).map_or(0, |p| p + 1);
            if end == 0 {
                continue;
            }
            match r - at_row {
                0 => {}
                1 => body.push('$'),
                n => {
                    let _ = write!(body, "{n}$");
                }
            }
            at_row = r;
            let mut j = 0;
            while j < end {
                let s = row[j];
                let run = row[j..end].iter().take_while(|&&c| c == s).count();
                if run > 1 {
                    let _ = write!(body, "{run}");
                }
                body.push(tag(s));
                j += run;
            }
        }
        body.push('!');
        // Wrap at 70 characters without splitting a run from its tag.
        let mut line = String::new();
        let mut token = String::new();
        for ch in body.chars() {
            token.push(ch);
            if !ch.is_ascii_digit() {
                if line.len() + token.len() > 70 {
                    out.push_str(&line);
                    out.push('\n');
                    line.clear();
                }
                line.push_str(&token);
                token.clear();
            }
        }
        out.push_str(&line);
        out.push('\n');
        out
    }

    /// The number of cells in state 1 (the population of a two-state pattern).
    pub fn population(&self) -> usize {
        self.cells.iter().filter(|&&c| c == 1).count()
    }
}
