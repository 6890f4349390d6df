//! The CANDY `.tem` template file format: reading and writing (here), and turning files into
//! programs (`run`).
//!
//! A file is a list of blocks in any order: `neighborhood: r`, `feedback:` and `control:`
//! followed by `2r + 1` rows, `current: z`, and for multi-layer files `nrlayers: n`,
//! `layer: k`, `feedback from k` and `control from k`. Keywords are case-insensitive and the
//! colon is optional. Lines starting with `%` are comments; `%Setting:` and `%CNNModel:` carry
//! metadata. Nonlinear templates (`nonlin_feedback:` and the like) hold symbols such as `a-`
//! in their matrices, defined by function lines after them (`a 0 2  0.95 0  1 0.05`); every
//! kind is read, written back faithfully, and run (see [`TemFile::program`]).
//!
//! # How the file's notation is read
//!
//! As [`TemFile::program`] reads it:
//!
//! - **Matrices.** `feedback` reads the outputs of its layer (or of `from k`), `control` the
//!   input image. A number in a `nonlin_…` matrix is a linear weight.
//! - **Nonlinear entries.** A symbol `a-` is the function `a` of the difference between the
//!   cell and the neighbour, `a(v_ij − v_kl)`; `a0` is the function of the neighbour's value,
//!   `a(v_kl)`; `v` is the output y for `nonlin_feedback` and the input u for
//!   `nonlin_control`. The reading is the one under which the library's documented
//!   behaviours come out: MAXLOC finds local maxima, GLOBMAX raises every cell to the global
//!   maximum, HISTOGR moves black pixels left, LIFE_1L is Conway's Life.
//! - **Functions.** `a 1 3  -1 0.125  0 0  1 0` is the function `a`, interpolation 1
//!   (straight lines between the points, constant beyond) or 0 (a staircase: each point's
//!   value holds up to it, the point included, the last one beyond: MatCNN's convention),
//!   3 points, then the points `x y`. MatCNN extends a linear function's last segment
//!   beyond its last point instead of holding it; in the library only RETINA_3's functions
//!   have a sloped last segment.
//! - **D templates.** `nonlin_d` has a header `p-q#r-s`: each `d` entry adds
//!   `d(p_ij − q_kl) · (r_ij − s_kl)`, the factor 1 when nothing follows `#`; the letters are
//!   `x` (the layer's state), `y` (its output) and `u` (the input).
//! - **Delays.** `delay: n` sets the delay of the `delayed_feedback` and `delayed_control`
//!   matrices after it to n steps of the run ([`crate::Delay::Steps`]: n · dt in continuous time).
//!   The unit is not stated in the files; read in time units, HERRING's delayed inhibition
//!   (total weight 4, `delay: 3`) oscillates for ever, as a delay equation
//!   `x' = −x − 4x(t − τ)` does for τ > 0.47, while read in steps it settles to the steady
//!   state that the Hermann-grid illusion describes. The input images are static, so a
//!   delayed control `B^τ ⊛ u(t − τ)` is `B^τ ⊛ u`, added to the control.
//! - **Layers.** In a multi-layer file each layer's x(0) is the `%Setting:`'s `IniState`
//!   (the input when there is no setting); a run returns the layer whose `layer` line carries
//!   a note with "active" (`LAYER 1  % active layer`), or else the last.
//! - **Settings.** `BiasMap:P` (or `P2`) adds that image to the bias; `FixedStateMap:P2` keeps
//!   the cells where P2 is black at their initial state.
//! - **Sequences.** `template: T` then `new` starts a template run for T time units, each
//!   from the state the previous one ended in; `label n` marks a place and `loop: n k` runs
//!   the templates from label n onwards k times in all (CENTER.tem). `comment` lines are
//!   comments.
//! - **Discrete maps.** PARITY and HISTOGR switch their cells by staircases that only work
//!   as a map, x(k + 1) = the sum of the terms: run them with Euler steps of dt = 1
//!   ([`crate::RunOptions::with_dt`]). At small steps HISTOGR's swap stalls where both cells reach
//!   ±0.75 (where `−x + y` is flat). PARITY then moves a wave from the right end that leaves
//!   each row's parity in its first column, given x(0) = −0.5 and a `Fixed(0)` boundary;
//!   from its file's own setting (x(0) = P, zero flux) every cell is at rest from the start.
//!   The settings are not changed for you: the tests show both behaviours.
//!
//! # Files that never settle
//!
//! Run with their defaults ([`crate::RunOptions::default`], the file's
//! [`crate::Program::suggested_dt`]) on a random 48 × 48 image, gray and black-and-white,
//! 155 of the 165 CANDY files settle by the state residual. The others, and why:
//!
//! - **MEDIAN, D_MEDIAN**: a staircase of the cell's own state against each neighbour's
//!   input pulls the state to the median from both sides, so in fixed steps it chatters
//!   about it for ever (by about twice the step). [`crate::Program::until`] runs them until
//!   the output holds ([`crate::Until::OutputStable`]), at a step of at most
//!   [`crate::CHATTER_DT`]: they give the filtered image by default.
//! - **PARITY**: the same kind of staircase; on a gray image its output holds by t ≈ 20
//!   under the same rule. The parity itself needs Euler steps of `dt` = 1
//!   ([`TemFile::program`]).
//! - **LIFE_1L, LIFE_DT**: the Game of Life, whose boards keep changing or blink: run them
//!   for a number of generations (`Program::run_to`, `apply --time T`).
//! - **T2_RACC3, TX_HCLC, TX_RACC3, TX_RACC5**: texture templates with non-symmetric
//!   feedback that oscillate on these inputs (their residual stays above 1): run them to a
//!   time.
//! - **PEELHOR** on a gray image: it settles slowly (residual 4·10⁻⁴ at the step limit):
//!   a larger tolerance or a time.
//!
//! A run that does not settle fails with [`TemplateError::NotSettled`], which names the
//! program and these ways out.

pub use crate::error::TemError;
use crate::error::TemplateError;

mod run;
use cnn_core::Boundary;
use ndarray::Array2;
pub use run::{Sequence, run_file};
use std::fmt::Write as _;

/// One entry of a template matrix.
#[derive(Debug, Clone, PartialEq)]
pub enum Entry {
    /// A number.
    Number(f64),
    /// A symbol of a nonlinear template, defined by a function line.
    Symbol(String),
}

/// The blocks of a `.tem` file, in file order.
#[derive(Debug, Clone, PartialEq)]
pub enum Block {
    /// `neighborhood: r`.
    Neighborhood(usize),
    /// `nrlayers: n`.
    NrLayers(usize),
    /// `layer: k` (1-based, as in the file).
    Layer(usize),
    /// A template matrix.
    Matrix(MatrixBlock),
    /// `current: z`, the bias.
    Current(f64),
    /// Any other keyword line (`template: 1`, `new`, `label 1`, `loop: …`): kept as written.
    Directive {
        /// The keyword, lower case, without colon.
        keyword: String,
        /// The rest of the line.
        value: String,
    },
}

/// A template matrix of a `.tem` file: `feedback`, `control`, `nonlin_feedback`, … (lower
/// case), with an optional `from k` (1-based), an optional header line (as in `nonlin_d:`),
/// the rows, and the function lines that define its symbols.
#[derive(Debug, Clone, PartialEq)]
pub struct MatrixBlock {
    /// The keyword, lower case, without colon.
    pub kind: String,
    /// The source layer or input of `… from k`.
    pub from: Option<usize>,
    /// A header line between the keyword and the rows.
    pub header: Option<String>,
    /// The `2r + 1` rows.
    pub rows: Vec<Vec<Entry>>,
    /// Function lines, as written.
    pub functions: Vec<String>,
}

impl MatrixBlock {
    /// The block as the file writes it: the keyword line, the header, the rows, the
    /// function lines.
    fn write(&self, out: &mut String) {
        let kind = &self.kind;
        let _ = match self.from {
            Some(n) => writeln!(out, "{kind} from {n}"),
            None => writeln!(out, "{kind}:"),
        };
        if let Some(h) = &self.header {
            let _ = writeln!(out, "{h}");
        }
        for row in &self.rows {
            let cells: Vec<String> = row
                .iter()
                .map(|e| match e {
                    Entry::Number(v) => format!("{v:?}"),
                    Entry::Symbol(s) => s.clone(),
                })
                .collect();
            let _ = writeln!(out, "{}", cells.join(" "));
        }
        for f in &self.functions {
            let _ = writeln!(out, "{f}");
        }
    }
}

/// The `%Setting:` metadata line.
#[derive(Debug, Clone, PartialEq)]
pub struct Setting {
    /// `Input:` (for example `P`, `P1`, `-`).
    pub input: String,
    /// `IniState:` (for example `P`, `1`, `Arbitrary(0)`).
    pub initial: String,
    /// `Boundary:` as written (`Fixed(0)`, `Zero-flux`, …).
    pub boundary: String,
    /// Any further `key:value` pairs.
    pub extra: Vec<(String, String)>,
}

impl Setting {
    /// The boundary as the engine's type, if it is one the engine knows.
    pub fn boundary(&self) -> Option<Boundary<f64>> {
        parse_boundary(&self.boundary)
    }
}

/// Reads `Fixed(v)`, `Zero-flux` or `Periodic` (any case).
pub fn parse_boundary(text: &str) -> Option<Boundary<f64>> {
    let t = text.trim().to_ascii_lowercase();
    if let Some(v) = t.strip_prefix("fixed(").and_then(|r| r.strip_suffix(')')) {
        return v
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .map(Boundary::Fixed);
    }
    match t.as_str() {
        "zero-flux" | "zeroflux" | "zero_flux" => Some(Boundary::ZeroFlux),
        "periodic" | "torus" => Some(Boundary::Periodic),
        _ => None,
    }
}

/// The text of the file at `path` ([`TemFile::text`]).
fn read_file(path: &std::path::Path) -> Result<String, TemplateError> {
    std::fs::read(path)
        .map(|bytes| TemFile::text(&bytes))
        .map_err(|e| TemplateError::TemFile {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })
}

/// A parse error of the file at `path`.
fn in_file(path: &std::path::Path, e: &TemError) -> TemplateError {
    TemplateError::TemFile {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

/// A parsed `.tem` file.
#[derive(Debug, Clone, PartialEq)]
pub struct TemFile {
    /// The comment lines, without the leading `%`, in order.
    pub comments: Vec<String>,
    /// The blocks, in order.
    pub blocks: Vec<Block>,
    /// Comments at the end of a keyword line (`LAYER 1  % active layer`): the index of the
    /// block whose line it ends, and the text after the `%`.
    pub notes: Vec<(usize, String)>,
    /// The file it was read from ([`TemFile::from_file`]); `None` for parsed text.
    pub path: Option<std::path::PathBuf>,
}

const MATRIX_WORDS: [&str; 2] = ["feedback", "control"];

fn is_matrix_keyword(k: &str) -> bool {
    MATRIX_WORDS.iter().any(|w| k.contains(w))
        || k.starts_with("nonlin")
        || k.starts_with("delayed")
}

fn parse_entry(token: &str) -> Entry {
    match token.parse::<f64>() {
        Ok(v) => Entry::Number(v),
        Err(_) => Entry::Symbol(token.to_string()),
    }
}

/// `keyword`, `from`, and the rest of a keyword line, or `None` if the line starts with a
/// number or a symbol-like token that is not a keyword.
fn keyword(line: &str) -> Option<(String, Option<String>, String)> {
    let trimmed = line.trim();
    let first_end = trimmed
        .find(|c: char| c.is_whitespace() || c == ':')
        .unwrap_or(trimmed.len());
    let word = trimmed[..first_end].to_ascii_lowercase();
    if word.is_empty() || !word.chars().next().is_some_and(|c| c.is_ascii_alphabetic()) {
        return None;
    }
    let rest = trimmed[first_end..].trim_start();
    let rest = rest.strip_prefix(':').unwrap_or(rest).trim().to_string();
    // `feedback from 3`
    let lower = rest.to_ascii_lowercase();
    if let Some(n) = lower.strip_prefix("from") {
        let n = n.trim().trim_end_matches(':').trim();
        return Some((word, Some(n.to_string()), String::new()));
    }
    Some((word, None, rest))
}

const KEYWORDS: [&str; 4] = ["neighborhood", "nrlayers", "layer", "current"];

fn is_keyword(word: &str) -> bool {
    KEYWORDS.contains(&word)
        || is_matrix_keyword(word)
        || ["template", "new", "label", "loop", "delay", "end"].contains(&word)
}

impl TemFile {
    /// Reads a `.tem` file.
    ///
    /// ```
    /// let t = cnn_templates::TemFile::parse("Neighborhood: 1\nFeedback:\n0 0 0\n0 2 0\n0 0 0\nCurrent: -1\n")?;
    /// let layer = &t.linear_layers()?[0];
    /// assert_eq!(layer.current, -1.0);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    ///
    /// # Errors
    /// [`TemError`] with the line number and what was expected there.
    pub fn parse(text: &str) -> Result<TemFile, TemError> {
        Self::read(text, false).map(|(file, _)| file)
    }

    /// Reads and parses the `.tem` file at `path` ([`TemFile::text`], then
    /// [`TemFile::parse`]).
    ///
    /// # Errors
    /// [`TemplateError::TemFile`] naming the path: the I/O error, or the line and what was
    /// expected there.
    pub fn from_file(path: impl AsRef<std::path::Path>) -> Result<TemFile, TemplateError> {
        let path = path.as_ref();
        let text = read_file(path)?;
        let file = TemFile::parse(&text).map_err(|e| in_file(path, &e))?;
        Ok(file.read_from(path))
    }

    /// This file, as read from `path`.
    fn read_from(mut self, path: &std::path::Path) -> Self {
        self.path = Some(path.to_path_buf());
        self
    }

    /// Reads the `.tem` file at `path` as [`TemFile::parse_lenient`] does: the file, and the
    /// lines read leniently.
    ///
    /// # Errors
    /// [`TemplateError::TemFile`] naming the path.
    pub fn from_file_lenient(
        path: impl AsRef<std::path::Path>,
    ) -> Result<(TemFile, Vec<TemError>), TemplateError> {
        let path = path.as_ref();
        let text = read_file(path)?;
        let (file, warnings) = TemFile::parse_lenient(&text).map_err(|e| in_file(path, &e))?;
        Ok((file.read_from(path), warnings))
    }

    /// The name the file gives itself: its `%TemLibName:` comment (CANDY's), when that holds
    /// a name, or else the name of the file it was read from (`D_MEDIAN.tem`, whose
    /// `%TemLibName` is `- ?`). Programs from the file carry it ([`crate::Program::name`]),
    /// so that their errors say which template failed.
    ///
    /// ```
    /// let t = cnn_templates::TemFile::parse("%TemLibName:\tMedianFilter\nNeighborhood: 1\n")?;
    /// assert_eq!(t.name(), Some("MedianFilter"));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn name(&self) -> Option<&str> {
        self.comments
            .iter()
            .find_map(|c| {
                let rest = c.trim_start().strip_prefix("TemLibName")?;
                let name = rest.trim_start().strip_prefix(':').unwrap_or(rest).trim();
                name.chars().any(char::is_alphanumeric).then_some(name)
            })
            .or_else(|| self.path.as_ref()?.file_name()?.to_str())
    }

    /// The text of a `.tem` file's bytes: UTF-8, or else Latin-1 (every byte one character),
    /// so that a comment in any 8-bit encoding never stops a file — MULLER.tem's "Müller"
    /// is the byte 0xFC. The numbers and keywords are ASCII either way.
    ///
    /// ```
    /// assert_eq!(cnn_templates::TemFile::text(b"%M\xfcller"), "%Müller");
    /// assert_eq!(cnn_templates::TemFile::text("%Müller".as_bytes()), "%Müller");
    /// ```
    pub fn text(bytes: &[u8]) -> String {
        match std::str::from_utf8(bytes) {
            Ok(text) => text.to_string(),
            Err(_) => bytes.iter().map(|&b| char::from(b)).collect(),
        }
    }

    /// Like [`TemFile::parse`], but a matrix row with more entries than the neighbourhood
    /// needs is reported, line by line, instead of failing: one entry too many where two
    /// neighbouring entries are bare integers is read as a decimal split by a stray space
    /// (EDGEA's `0 0` for `0.0`), and otherwise the first `2r + 1` are kept; and a matrix
    /// whose first row has another odd length than the neighbourhood says is read at its own
    /// size, also reported. A few files of the CANDY library need this (5 × 5 matrices under
    /// `Neighborhood: 1`).
    ///
    /// # Errors
    /// [`TemError`] for anything else that is wrong.
    pub fn parse_lenient(text: &str) -> Result<(TemFile, Vec<TemError>), TemError> {
        Self::read(text, true)
    }

    fn read(text: &str, lenient: bool) -> Result<(TemFile, Vec<TemError>), TemError> {
        let mut warnings = Vec::new();
        let lines: Vec<(usize, &str)> = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
            .collect();
        let mut comments = Vec::new();
        let mut blocks = Vec::new();
        let mut notes = Vec::new();
        let mut radius = 1usize;
        let mut k = 0;
        let err = |line: usize, expected: &str, found: &str| TemError {
            line,
            expected: expected.to_string(),
            found: found.trim().to_string(),
        };
        let number = |line: usize, what: &str, text: &str| -> Result<f64, TemError> {
            text.split_whitespace()
                .next()
                .and_then(|t| t.parse::<f64>().ok())
                .filter(|v| v.is_finite())
                .ok_or_else(|| err(line, what, text))
        };
        let count = |line: usize, what: &str, text: &str| -> Result<usize, TemError> {
            text.split_whitespace()
                .next()
                .and_then(|t| t.parse::<usize>().ok())
                .filter(|&n| n <= 64)
                .ok_or_else(|| err(line, what, text))
        };
        while k < lines.len() {
            let (line, raw) = lines[k];
            k += 1;
            let t = raw.trim();
            // Blank lines, and the DOS end-of-file mark some files carry.
            if t.is_empty() || t == "\u{1a}" {
                continue;
            }
            if let Some(c) = raw.trim_start().strip_prefix('%') {
                comments.push(c.to_string());
                continue;
            }
            // A comment at the end of a keyword line is a note on that block.
            let (t, note) = match t.find('%') {
                Some(i) if i > 0 => (t[..i].trim_end(), Some(t[i + 1..].trim().to_string())),
                _ => (t, None),
            };
            if let Some(note) = note {
                notes.push((blocks.len(), note));
            }
            let Some((word, from, rest)) = keyword(t) else {
                return Err(err(
                    line,
                    "a keyword (neighborhood, feedback, control, current, …)",
                    t,
                ));
            };
            // A value that may sit on this line or alone on the next.
            let value_here_or_next = |k: &mut usize| -> (usize, String) {
                if !rest.is_empty() {
                    return (line, rest.clone());
                }
                while *k < lines.len() && lines[*k].1.trim().is_empty() {
                    *k += 1;
                }
                match lines.get(*k) {
                    Some(&(l, v)) if keyword(v).is_none() && !v.trim().starts_with('%') => {
                        *k += 1;
                        (l, v.trim().to_string())
                    }
                    _ => (line, String::new()),
                }
            };
            match word.as_str() {
                "neighborhood" => {
                    let (l, v) = value_here_or_next(&mut k);
                    radius = count(l, "a neighbourhood radius", &v)?;
                    blocks.push(Block::Neighborhood(radius));
                }
                "nrlayers" => {
                    let (l, v) = value_here_or_next(&mut k);
                    blocks.push(Block::NrLayers(count(l, "a number of layers", &v)?));
                }
                "layer" => {
                    let (l, v) = value_here_or_next(&mut k);
                    blocks.push(Block::Layer(count(l, "a layer number", &v)?));
                }
                "current" => {
                    let (l, v) = value_here_or_next(&mut k);
                    blocks.push(Block::Current(number(l, "a number for the current", &v)?));
                }
                w if is_matrix_keyword(w) => {
                    let from = match from {
                        Some(n) => Some(count(line, "a layer number after `from`", &n)?),
                        None => None,
                    };
                    let mut side = 2 * radius + 1;
                    let mut header = None;
                    let mut rows: Vec<Vec<Entry>> = Vec::with_capacity(side);
                    while rows.len() < side {
                        while k < lines.len() && lines[k].1.trim().is_empty() {
                            k += 1;
                        }
                        let Some(&(l, r)) = lines.get(k) else {
                            return Err(err(
                                line + 1,
                                &format!("{side} rows of the {word} matrix"),
                                "the end of the file",
                            ));
                        };
                        let mut tokens: Vec<String> =
                            r.split_whitespace().map(str::to_string).collect();
                        let known = keyword(r).is_some_and(|(w, _, _)| is_keyword(&w));
                        if rows.is_empty()
                            && header.is_none()
                            && tokens.len() == 1
                            && side > 1
                            && !known
                        {
                            header = Some(r.trim().to_string());
                            k += 1;
                            continue;
                        }
                        if lenient
                            && rows.is_empty()
                            && tokens.len() % 2 == 1
                            && tokens.len() != side
                            && !r.trim().starts_with('%')
                        {
                            // A matrix of another size than the neighbourhood says: believe the matrix.
                            warnings.push(err(l, &format!("a row of {side} entries of the {word} matrix (the neighbourhood's size)"), r));
                            side = tokens.len();
                        }
                        let expected = format!("a row of {side} entries of the {word} matrix");
                        if tokens.len() < side
                            || r.trim().starts_with('%')
                            || (tokens.len() > side && !lenient)
                        {
                            return Err(err(l, &expected, r));
                        }
                        if tokens.len() == side + 1
                            && let Some(i) = split_decimal(&tokens)
                        {
                            // EDGEA's `0.0  0 0  0.15 0.0  0.0`: a decimal point typed as
                            // a space. Joining the pair keeps every other entry in its
                            // column, and gives EDGEA the symmetric control its rows and
                            // its feedback have.
                            let joined = format!("{}.{}", tokens[i], tokens[i + 1]);
                            warnings.push(err(
                                    l,
                                    &format!(
                                        "{expected}; read \"{} {}\" as the decimal {joined} split by a stray space",
                                        tokens[i],
                                        tokens[i + 1]
                                    ),
                                    r,
                                ));
                            tokens.splice(i..i + 2, [joined]);
                        }
                        if tokens.len() > side {
                            warnings.push(err(
                                l,
                                &format!("{expected}; the first {side} are kept"),
                                r,
                            ));
                        }
                        let row: Vec<Entry> =
                            tokens.iter().take(side).map(|t| parse_entry(t)).collect();
                        if row
                            .iter()
                            .any(|e| matches!(e, Entry::Number(v) if !v.is_finite()))
                        {
                            return Err(err(l, &format!("finite numbers in the {word} matrix"), r));
                        }
                        rows.push(row);
                        k += 1;
                    }
                    // Function lines define the symbols: `name flag count pairs…`.
                    let mut functions = Vec::new();
                    let has_symbols = rows.iter().flatten().any(|e| matches!(e, Entry::Symbol(_)));
                    while has_symbols && k < lines.len() {
                        let r = lines[k].1.trim();
                        if r.is_empty() {
                            k += 1;
                            continue;
                        }
                        // A function line is a name and then numbers only: `a 0 2 0.95 0 1 0.05`.
                        let mut tokens = r.split_whitespace();
                        let first = tokens.next().unwrap_or("");
                        let starts_like_name = first
                            .chars()
                            .next()
                            .is_some_and(|c| c.is_ascii_alphabetic())
                            && !first.contains(':');
                        let rest: Vec<&str> = tokens.collect();
                        let numeric = !rest.is_empty()
                            && rest
                                .iter()
                                .all(|t| t.parse::<f64>().is_ok_and(f64::is_finite));
                        if !starts_like_name || !numeric || is_keyword(&first.to_ascii_lowercase())
                        {
                            break;
                        }
                        functions.push(r.split_whitespace().collect::<Vec<_>>().join(" "));
                        k += 1;
                    }
                    blocks.push(Block::Matrix(MatrixBlock {
                        kind: word,
                        from,
                        header,
                        rows,
                        functions,
                    }));
                }
                _ => {
                    let value = match from {
                        Some(n) => format!("from {n}"),
                        None => rest,
                    };
                    blocks.push(Block::Directive {
                        keyword: word,
                        value,
                    });
                }
            }
        }
        Ok((
            TemFile {
                comments,
                blocks,
                notes,
                path: None,
            },
            warnings,
        ))
    }

    /// Writes the file back in a canonical layout that [`TemFile::parse`] reads to the same
    /// value.
    pub fn write(&self) -> String {
        let mut out = String::new();
        for c in &self.comments {
            let _ = writeln!(out, "%{c}");
        }
        for (i, b) in self.blocks.iter().enumerate() {
            let start = out.len();
            self.write_block(b, &mut out);
            for (_, note) in self.notes.iter().filter(|(k, _)| *k == i) {
                let end = out[start..].find('\n').map_or(out.len(), |e| start + e);
                out.insert_str(end, &format!(" % {note}"));
            }
        }
        out
    }

    fn write_block(&self, b: &Block, out: &mut String) {
        {
            match b {
                Block::Neighborhood(r) => {
                    let _ = writeln!(out, "neighborhood: {r}");
                }
                Block::NrLayers(n) => {
                    let _ = writeln!(out, "nrlayers: {n}");
                }
                Block::Layer(n) => {
                    let _ = writeln!(out, "layer: {n}");
                }
                Block::Current(z) => {
                    let _ = writeln!(out, "current: {z:?}");
                }
                Block::Matrix(m) => m.write(out),
                Block::Directive { keyword, value } => {
                    if value.is_empty() {
                        let _ = writeln!(out, "{keyword}");
                    } else {
                        let _ = writeln!(out, "{keyword}: {value}");
                    }
                }
            }
        }
    }

    /// The `%Setting:` metadata, if the file has it.
    pub fn setting(&self) -> Option<Setting> {
        let line = self
            .comments
            .iter()
            .find_map(|c| c.trim().strip_prefix("Setting:").map(str::trim))?;
        let mut setting = Setting {
            input: String::new(),
            initial: String::new(),
            boundary: String::new(),
            extra: Vec::new(),
        };
        for part in line.split(',') {
            let Some((key, value)) = part.split_once(':') else {
                continue;
            };
            let (key, value) = (key.trim(), value.trim().to_string());
            match key.to_ascii_lowercase().as_str() {
                "input" => setting.input = value,
                "inistate" => setting.initial = value,
                "boundary" => setting.boundary = value,
                _ => setting.extra.push((key.to_string(), value)),
            }
        }
        Some(setting)
    }

    /// The `%CNNModel:` metadata (for example `Single-layer, CT-CNN`), if present.
    pub fn model(&self) -> Option<&str> {
        self.comments
            .iter()
            .find_map(|c| c.trim().strip_prefix("CNNModel:").map(str::trim))
    }

    /// Whether the model is a discrete-time CNN (`DT-CNN` in `%CNNModel:`).
    pub fn is_discrete(&self) -> bool {
        self.model()
            .is_some_and(|m| m.to_ascii_uppercase().contains("DT-CNN"))
    }

    /// The linear layers of the file: single-layer files give one layer whose feedback reads
    /// itself and whose control reads input 0.
    ///
    /// # Errors
    /// [`TemplateError::Unsupported`] for nonlinear, delayed or sequenced templates, which
    /// are read but are not linear layers; [`TemplateError::InvalidFile`] for a layer 0, a
    /// matrix or current before any layer, or a ragged matrix.
    pub fn linear_layers(&self) -> Result<Vec<LinearLayer>, TemplateError> {
        let mut layers: Vec<LinearLayer> = Vec::new();
        let multi = self
            .blocks
            .iter()
            .any(|b| matches!(b, Block::Layer(_) | Block::NrLayers(_)));
        let mut current = if multi { None } else { Some(0usize) };
        if !multi {
            layers.push(LinearLayer::default());
        }
        for b in &self.blocks {
            match b {
                Block::Neighborhood(_) | Block::NrLayers(_) => {}
                Block::Layer(k) => {
                    let index = k.checked_sub(1).ok_or(TemplateError::InvalidFile {
                        problem: "layer 0 (layers count from 1)".to_string(),
                    })?;
                    while layers.len() <= index {
                        layers.push(LinearLayer::default());
                    }
                    current = Some(index);
                }
                Block::Current(z) => {
                    let l = current.ok_or(TemplateError::InvalidFile {
                        problem: "a current before any layer".to_string(),
                    })?;
                    layers[l].current = *z;
                }
                Block::Matrix(MatrixBlock {
                    kind, from, rows, ..
                }) => {
                    let l = current.ok_or(TemplateError::InvalidFile {
                        problem: format!("a {kind} matrix before any layer"),
                    })?;
                    if kind != "feedback" && kind != "control" {
                        return Err(TemplateError::Unsupported {
                            feature: format!("{kind} templates"),
                        });
                    }
                    let side = rows.len();
                    let values: Vec<f64> = rows
                        .iter()
                        .flatten()
                        .map(|e| match e {
                            Entry::Number(v) => Ok(*v),
                            Entry::Symbol(s) => Err(TemplateError::Unsupported {
                                feature: format!("symbol {s} in a linear template"),
                            }),
                        })
                        .collect::<Result<_, _>>()?;
                    let matrix = Array2::from_shape_vec((side, side), values).map_err(|_| {
                        TemplateError::InvalidFile {
                            problem: format!("a ragged {kind} matrix of {side} rows"),
                        }
                    })?;
                    let source = from.map_or(if kind == "feedback" { l } else { 0 }, |n| {
                        n.saturating_sub(1)
                    });
                    if kind == "feedback" {
                        layers[l].feedback.push((source, matrix));
                    } else {
                        layers[l].control.push((source, matrix));
                    }
                }
                Block::Directive { keyword, .. } => {
                    return Err(TemplateError::Unsupported {
                        feature: format!("the `{keyword}` directive"),
                    });
                }
            }
        }
        Ok(layers)
    }
}

/// One linear layer of a `.tem` file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LinearLayer {
    /// `(source layer, A)`, 0-based.
    pub feedback: Vec<(usize, Array2<f64>)>,
    /// `(source input, B)`, 0-based.
    pub control: Vec<(usize, Array2<f64>)>,
    /// The bias z.
    pub current: f64,
}

/// The first pair of neighbouring tokens that look like one decimal split by a space: two
/// bare integers (`0 0`, `-1 5`).
fn split_decimal(tokens: &[String]) -> Option<usize> {
    let bare = |t: &str, sign: bool| {
        let digits = if sign {
            t.strip_prefix('-').unwrap_or(t)
        } else {
            t
        };
        !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit())
    };
    (0..tokens.len().saturating_sub(1))
        .find(|&i| bare(&tokens[i], true) && bare(&tokens[i + 1], false))
}
