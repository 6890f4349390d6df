//! A parsed `.tem` file as programs: every kind of template of the CANDY library, and the
//! sequences of templates some files describe.
//!
//! (How the notation is read is documented on [`TemFile::program`].)

use super::{Block, Entry, Setting, TemFile};
use crate::error::TemplateError;
use crate::options::{Initial, RunOptions};
use crate::program::{Delay, InputImage, Layer, Outcome, Program};
use cnn_core::{
    Argument, Boundaries, Boundary, CloningTemplate, Interaction, Interpolation, Operand, Output,
    Piecewise,
};
use ndarray::{Array2, ArrayView2, CowArray, Ix2};
use std::collections::HashMap;

/// A file defect, as opposed to a feature the runner lacks.
fn invalid(problem: impl Into<String>) -> TemplateError {
    TemplateError::InvalidFile {
        problem: problem.into(),
    }
}

fn unsupported(feature: impl Into<String>) -> TemplateError {
    TemplateError::Unsupported {
        feature: feature.into(),
    }
}

/// The templates of a `.tem` file in the order they run, with the time each runs for (`None`:
/// until stable), and the loop that repeats part of them.
#[derive(Debug, Clone, PartialEq)]
pub struct Sequence {
    /// The programs, with their run times.
    pub stages: Vec<(Program, Option<f64>)>,
    /// `(first stage, count)`: the stages from `first` onwards run `count` times in all.
    pub repeat: Option<(usize, usize)>,
}

impl Sequence {
    /// The stages in the order they run, loops unrolled.
    pub fn order(&self) -> Vec<usize> {
        let n = self.stages.len();
        let mut order: Vec<usize> = (0..n).collect();
        if let Some((first, count)) = self.repeat {
            for _ in 1..count {
                order.extend(first..n);
            }
        }
        order
    }

    /// Runs the stages on `input`: the first from its own x(0) (`second` when given), each
    /// later one from the state the previous one ended in. A stage with a time runs for that
    /// time; one without runs until stable. The outcome is the last stage's, with the steps
    /// and the simulated time of all of them.
    ///
    /// `input` is a view or an owned array, as for [`Program::run`]: every stage reads it,
    /// and the last one is handed it, so an owned input is dropped before the last stage
    /// runs (before the only one, for a file of one template).
    ///
    /// # Errors
    /// As for [`Program::run`] and [`Program::run_to`], for the first stage that fails.
    pub fn run<'a>(
        &self,
        input: impl Into<CowArray<'a, f64, Ix2>>,
        second: Option<ArrayView2<'_, f64>>,
        options: &RunOptions,
    ) -> Result<Outcome, TemplateError> {
        let order = self.order();
        let Some((&final_stage, before)) = order.split_last() else {
            return Err(invalid("a file without templates"));
        };
        let input = input.into();
        let (mut steps, mut elapsed) = (0, 0.0);
        // Stage `i` from the outcome of the one before it, if any.
        let mut stage = |i: usize,
                         input: CowArray<'_, f64, Ix2>,
                         previous: Option<&Outcome>|
         -> Result<Outcome, TemplateError> {
            let (program, time) = &self.stages[i];
            let (program, from) = match previous {
                Some(previous) => (
                    program.clone().with_initial(Initial::Second),
                    Some(previous.state.view()),
                ),
                None => (program.clone(), second),
            };
            let outcome = match time {
                Some(t) => program.run_to(input, from, options, *t)?,
                None => program.run(input, from, options)?,
            };
            steps += outcome.steps;
            elapsed += outcome.time;
            Ok(outcome)
        };
        // The stages before the last borrow the input; the last takes it.
        let mut last: Option<Outcome> = None;
        for &i in before {
            last = Some(stage(i, input.view().into(), last.as_ref())?);
        }
        // The last stage's state and report, with the steps and time of the whole sequence.
        let mut outcome = stage(final_stage, input, last.as_ref())?;
        outcome.steps = steps;
        outcome.time = elapsed;
        Ok(outcome)
    }
}

impl TemFile {
    /// This file as a [`Program`], as its `%Setting:` says: x(0) is the input (`P`), a
    /// constant (`1`, `Arbitrary(0)`), or the second image (`P2`); the boundary is the
    /// file's (default `Fixed(0)`) for state and input; a `%CNNModel:` DT-CNN is stepped in
    /// discrete time (with the hard limiter, or the saturation when its feedback is
    /// nonlinear, as its functions then read graded outputs), the others integrated with the
    /// saturation. Nonlinear, difference-controlled, delayed and multi-layer files all run.
    ///
    /// How the file's notation is read (matrices, nonlinear entries, functions, D
    /// templates, delays, layers, settings, sequences, discrete maps) is set out in the
    /// [module docs](crate::tem#how-the-files-notation-is-read).
    ///
    /// # Errors
    /// [`TemplateError::IsSequence`] for a sequence of templates (see
    /// [`TemFile::sequence`]), or the errors of [`TemFile::sequence`].
    pub fn program(&self) -> Result<Program, TemplateError> {
        let sequence = self.sequence()?;
        match sequence.stages.as_slice() {
            [(program, None)] => Ok(program.clone()),
            stages => Err(TemplateError::IsSequence {
                stages: stages.len(),
            }),
        }
    }

    /// The templates of the file in the order they run: one for most files, several for a
    /// file of `template:`/`new` sections (CENTER.tem).
    ///
    /// # Errors
    /// [`TemplateError::InvalidFile`] naming what the file gets wrong (a symbol without a
    /// function line or with an unknown suffix, a delayed matrix before any `delay`, a loop to
    /// a label that does not exist, ...), or [`TemplateError::Unsupported`] naming a
    /// construct the runner does not have (an unknown directive or setting, a second input
    /// image for `control from 2`).
    pub fn sequence(&self) -> Result<Sequence, TemplateError> {
        let setting = self.setting();
        let mut stages: Vec<(Program, Option<f64>)> = Vec::new();
        let mut labels: HashMap<String, usize> = HashMap::new();
        let mut repeat = None;
        let mut group: Vec<(usize, &Block)> = Vec::new();
        let mut time: Option<f64> = None;
        let mut sectioned = false;
        let flush = |group: &mut Vec<(usize, &Block)>,
                     time: Option<f64>,
                     stages: &mut Vec<(Program, Option<f64>)>|
         -> Result<(), TemplateError> {
            if group
                .iter()
                .any(|(_, b)| !matches!(b, Block::Directive { .. }))
            {
                stages.push((self.group_program(group, setting.as_ref())?, time));
            }
            group.clear();
            Ok(())
        };
        for (i, block) in self.blocks.iter().enumerate() {
            let Block::Directive { keyword, value } = block else {
                group.push((i, block));
                continue;
            };
            match keyword.as_str() {
                "template" => {
                    flush(&mut group, time, &mut stages)?;
                    sectioned = true;
                    let t = value.trim();
                    time = Some(
                        t.parse::<f64>()
                            .ok()
                            .filter(|t| t.is_finite() && *t > 0.0)
                            .ok_or_else(|| {
                                invalid(format!("template time {t:?}: it must be a number > 0"))
                            })?,
                    );
                }
                "new" => {}
                "label" => {
                    flush(&mut group, time, &mut stages)?;
                    labels.insert(value.trim().to_string(), stages.len());
                }
                "loop" => {
                    flush(&mut group, time, &mut stages)?;
                    let mut parts = value.split_whitespace();
                    let label = parts.next().unwrap_or("").to_string();
                    let count = parts
                        .next()
                        .and_then(|c| c.parse::<usize>().ok())
                        .filter(|&c| c >= 1)
                        .ok_or_else(|| {
                            invalid(format!(
                                "loop count in `loop: {value}`: it must be a whole number ≥ 1"
                            ))
                        })?;
                    let first = *labels.get(&label).ok_or_else(|| {
                        invalid(format!("a loop to label {label:?}, which is not defined"))
                    })?;
                    repeat = Some((first, count));
                }
                "comment" => {}
                _ => group.push((i, block)),
            }
        }
        flush(&mut group, time, &mut stages)?;
        if stages.is_empty() {
            return Err(invalid("a file without templates"));
        }
        if !sectioned && stages.len() == 1 {
            stages[0].1 = None;
        }
        Ok(Sequence { stages, repeat })
    }

    /// The program of one template section: its blocks, by index into the file.
    fn group_program(
        &self,
        blocks: &[(usize, &Block)],
        setting: Option<&Setting>,
    ) -> Result<Program, TemplateError> {
        let mut layers: Vec<Layer> = Vec::new();
        let mut current: Option<usize> = None;
        let mut active = None;
        let mut delay: Option<f64> = None;
        let multi = blocks
            .iter()
            .any(|(_, b)| matches!(b, Block::Layer(_) | Block::NrLayers(_)));
        if !multi {
            layers.push(Layer::default());
            current = Some(0);
        }
        let layer_of = |current: Option<usize>, what: &str| {
            current.ok_or_else(|| invalid(format!("{what} before any `layer`")))
        };
        for &(index, block) in blocks {
            match block {
                Block::Neighborhood(_) => {}
                Block::NrLayers(n) => {
                    while layers.len() < *n {
                        layers.push(Layer::default());
                    }
                }
                Block::Layer(k) => {
                    let k = k
                        .checked_sub(1)
                        .ok_or_else(|| invalid("layer 0 (layers count from 1)"))?;
                    while layers.len() <= k {
                        layers.push(Layer::default());
                    }
                    current = Some(k);
                    if self.notes.iter().any(|(b, note)| {
                        *b == index && note.to_ascii_lowercase().contains("active")
                    }) {
                        active = Some(k);
                    }
                }
                Block::Current(z) => layers[layer_of(current, "a current")?].z = *z,
                Block::Directive { keyword, value } if keyword == "delay" => {
                    let t = value.trim();
                    delay = Some(
                        t.parse::<f64>()
                            .ok()
                            .filter(|t| t.is_finite() && *t > 0.0)
                            .ok_or_else(|| {
                                invalid(format!("delay {t:?}: it must be a number > 0"))
                            })?,
                    );
                }
                Block::Directive { keyword, .. } => {
                    return Err(unsupported(format!("the `{keyword}` directive")));
                }
                Block::Matrix(m) => {
                    let k = layer_of(current, &m.kind)?;
                    let matrix = ParsedMatrix {
                        kind: &m.kind,
                        rows: &m.rows,
                        functions: parse_functions(&m.functions)?,
                    };
                    add_matrix(&mut layers, k, m.from, m.header.as_deref(), &matrix, delay)?;
                }
            }
        }
        let n = layers.len();
        if let Some(index) = layers
            .iter()
            .flat_map(|l| l.feedback.iter().map(|(m, _)| *m))
            .find(|&m| m >= n)
        {
            return Err(cnn_core::CoreError::NoSuchLayer { index, layers: n }.into());
        }
        apply_setting(&mut layers, setting)?;
        let discrete = self.is_discrete();
        // A nonlinear feedback reads graded outputs (or states): such a DT-CNN keeps the
        // saturation. Interactions of the images alone do not count.
        let graded = layers.iter().any(|l| {
            l.interactions
                .iter()
                .flat_map(Interaction::operands)
                .any(|op| !matches!(op, Operand::Input(_)))
        });
        let output = if discrete && !graded {
            Output::Step
        } else {
            Output::Saturation
        };
        let boundary = setting
            .and_then(Setting::boundary)
            .unwrap_or(Boundary::Fixed(0.0));
        let mut program = Program::from_layers(layers)?
            .with_name(self.name().unwrap_or(".tem file"))
            .with_boundaries(Boundaries::both(boundary))
            .with_output(output)
            .discrete(discrete);
        if let Some(k) = active {
            program = program.with_result_layer(k)?;
        }
        Ok(program)
    }
}

/// One matrix of a file with its functions parsed.
struct ParsedMatrix<'a> {
    kind: &'a str,
    rows: &'a [Vec<Entry>],
    functions: HashMap<String, Piecewise<f64>>,
}

impl ParsedMatrix<'_> {
    fn side(&self) -> usize {
        self.rows.len()
    }

    /// The numbers of the matrix, symbols as 0, and whether any is not 0.
    fn numbers(&self) -> Result<(CloningTemplate<f64>, bool), TemplateError> {
        let side = self.side();
        let values: Vec<f64> = self
            .rows
            .iter()
            .flatten()
            .map(|e| match e {
                Entry::Number(v) => *v,
                Entry::Symbol(_) => 0.0,
            })
            .collect();
        let any = values.iter().any(|&v| v != 0.0);
        let dense = Array2::from_shape_vec((side, side), values)
            .map_err(|_| invalid(format!("a ragged {} matrix", self.kind)))?;
        Ok((CloningTemplate::from_dense(dense.view())?, any))
    }

    /// `(offset, symbol)` of every symbolic entry.
    fn symbols(&self) -> Vec<(Vec<isize>, &str)> {
        let r = (self.side() / 2) as isize;
        self.rows
            .iter()
            .enumerate()
            .flat_map(|(i, row)| {
                row.iter().enumerate().filter_map(move |(j, e)| match e {
                    Entry::Symbol(s) => Some((vec![i as isize - r, j as isize - r], s.as_str())),
                    Entry::Number(_) => None,
                })
            })
            .collect()
    }

    fn function(&self, name: &str) -> Result<Piecewise<f64>, TemplateError> {
        self.functions.get(name).cloned().ok_or_else(|| {
            invalid(format!(
                "symbol {name:?} of the {} matrix has no function line",
                self.kind
            ))
        })
    }
}

/// `name interpolation count x1 y1 …` lines.
fn parse_functions(lines: &[String]) -> Result<HashMap<String, Piecewise<f64>>, TemplateError> {
    let mut out = HashMap::new();
    for line in lines {
        let mut tokens = line.split_whitespace();
        let name = tokens.next().unwrap_or("").to_string();
        let numbers: Vec<f64> = tokens.filter_map(|t| t.parse().ok()).collect();
        let bad = |why: &str| invalid(format!("function line {line:?}: {why}"));
        let [kind, count, points @ ..] = numbers.as_slice() else {
            return Err(bad("it needs an interpolation, a count and points"));
        };
        let interpolation = if *kind == 0.0 {
            Interpolation::Step
        } else if *kind == 1.0 {
            Interpolation::Linear
        } else {
            return Err(bad(
                "the interpolation must be 0 (steps) or 1 (straight lines)",
            ));
        };
        if *count < 1.0 || count.fract() != 0.0 || points.len() != 2 * (*count as usize) {
            return Err(bad(&format!(
                "{count} points announced, {} numbers follow",
                points.len()
            )));
        }
        let pairs: Vec<(f64, f64)> = points.chunks_exact(2).map(|p| (p[0], p[1])).collect();
        out.insert(name, Piecewise::new(interpolation, &pairs)?);
    }
    Ok(out)
}

/// Adds one matrix of layer `k` to the layers.
fn add_matrix(
    layers: &mut [Layer],
    k: usize,
    from: Option<usize>,
    header: Option<&str>,
    m: &ParsedMatrix<'_>,
    delay: Option<f64>,
) -> Result<(), TemplateError> {
    let source = from.map_or(k, |n| n.saturating_sub(1));
    let layer = &mut layers[k];
    let control_input = || match from {
        None | Some(1) => Ok(()),
        Some(n) => Err(unsupported(format!(
            "control from input {n}: a .tem run has one input image"
        ))),
    };
    match m.kind {
        "feedback" | "control" | "delayed_feedback" | "delayed_control" => {
            if let Some((_, s)) = m.symbols().first() {
                return Err(invalid(format!(
                    "symbol {s:?} in the linear {} matrix",
                    m.kind
                )));
            }
            let (template, any) = m.numbers()?;
            match m.kind {
                "feedback" => layer.feedback.push((source, template)),
                "control" => {
                    control_input()?;
                    layer.control.push(template);
                }
                delayed => {
                    let tau = delay
                        .ok_or_else(|| invalid(format!("a {delayed} matrix before any `delay`")))?;
                    if !any {
                        return Ok(());
                    }
                    if delayed == "delayed_feedback" {
                        layer.delayed.push((source, template, Delay::Steps(tau)));
                    } else {
                        control_input()?;
                        layer.control.push(template);
                    }
                }
            }
        }
        "nonlin_feedback" | "nonlin_control" => {
            let operand = if m.kind == "nonlin_feedback" {
                Operand::Output(source)
            } else {
                control_input()?;
                InputImage::Input.operand()
            };
            let (template, any) = m.numbers()?;
            if any {
                if m.kind == "nonlin_feedback" {
                    layer.feedback.push((source, template));
                } else {
                    layer.control.push(template);
                }
            }
            let (mut differences, mut values) = (Vec::new(), Vec::new());
            for (offset, symbol) in m.symbols() {
                let (name, list) = if let Some(name) = symbol.strip_suffix('-') {
                    (name, &mut differences)
                } else if let Some(name) = symbol.strip_suffix('0') {
                    (name, &mut values)
                } else {
                    return Err(invalid(format!(
                        "symbol {symbol:?} of the {} matrix: it must end in `-` (a difference) or `0` (a value)",
                        m.kind
                    )));
                };
                list.push((offset, m.function(name)?));
            }
            if !differences.is_empty() {
                layer
                    .interactions
                    .push(Interaction::new(Argument::difference(operand), differences));
            }
            if !values.is_empty() {
                layer
                    .interactions
                    .push(Interaction::new(Argument::Value(operand), values));
            }
        }
        "nonlin_d" => {
            let header = header
                .ok_or_else(|| invalid("a nonlin_d matrix without its `p-q#r-s` header line"))?;
            let (argument, factor) = d_header(header, k)?;
            let (_, any) = m.numbers()?;
            if any {
                return Err(unsupported(
                    "a number other than 0 in a nonlin_d matrix".to_string(),
                ));
            }
            let taps = m
                .symbols()
                .into_iter()
                .map(|(offset, name)| Ok((offset, m.function(name)?)))
                .collect::<Result<Vec<_>, TemplateError>>()?;
            if !taps.is_empty() {
                let interaction = Interaction::new(argument, taps);
                layer.interactions.push(match factor {
                    Some(f) => interaction.with_factor(f),
                    None => interaction,
                });
            }
        }
        other => return Err(unsupported(format!("{other} templates"))),
    }
    Ok(())
}

/// `x-u#` or `x-x#x-x`: the argument and the factor of a D template of layer `k`.
fn d_header(header: &str, k: usize) -> Result<(Argument, Option<Argument>), TemplateError> {
    let bad = || {
        invalid(format!(
            "nonlin_d header {header:?}: it must read `p-q#` or `p-q#r-s` with p, q, r, s in x, y, u"
        ))
    };
    let letter = |c: &str| match c.trim() {
        "x" => Ok(Operand::State(k)),
        "y" => Ok(Operand::Output(k)),
        "u" => Ok(InputImage::Input.operand()),
        _ => Err(bad()),
    };
    let difference = |part: &str| -> Result<Argument, TemplateError> {
        let (p, q) = part.split_once('-').ok_or_else(bad)?;
        Ok(Argument::Difference {
            centre: letter(p)?,
            neighbour: letter(q)?,
        })
    };
    let (argument, factor) = header.trim().split_once('#').ok_or_else(bad)?;
    let factor = factor.trim();
    Ok((
        difference(argument)?,
        if factor.is_empty() {
            None
        } else {
            Some(difference(factor)?)
        },
    ))
}

/// `IniState`, `BiasMap` and `FixedStateMap` of the `%Setting:` line.
fn apply_setting(layers: &mut [Layer], setting: Option<&Setting>) -> Result<(), TemplateError> {
    let Some(setting) = setting else {
        return Ok(());
    };
    let initial = initial(&setting.initial);
    for l in layers.iter_mut() {
        l.initial = initial;
    }
    let image = |key: &str, value: &str| -> Result<Option<InputImage>, TemplateError> {
        match value.trim().to_ascii_uppercase().as_str() {
            "-" | "" => Ok(None),
            "P" | "P1" => Ok(Some(InputImage::Input)),
            "P2" => Ok(Some(InputImage::Second)),
            other => Err(invalid(format!(
                "{key}:{other}: it must name an image, P, P1 or P2"
            ))),
        }
    };
    for (key, value) in &setting.extra {
        match key.to_ascii_lowercase().as_str() {
            "biasmap" => layers[0].bias_map = image(key, value)?,
            "fixedstatemap" => layers[0].fixed = image(key, value)?,
            _ => return Err(unsupported(format!("the setting {key}:{value}"))),
        }
    }
    Ok(())
}

/// `IniState:` as an [`Initial`].
fn initial(text: &str) -> Initial {
    let s = text.trim().to_ascii_uppercase();
    if s.is_empty() || s == "P" || s == "P1" {
        return Initial::Input;
    }
    if s.starts_with('P') {
        return Initial::Second;
    }
    let inner = s
        .strip_prefix("ARBITRARY(")
        .and_then(|r| r.strip_suffix(')'))
        .unwrap_or(&s);
    Initial::Constant(
        inner
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .unwrap_or(0.0),
    )
}

/// Runs a `.tem` file on `input`: [`TemFile::sequence`], with `initial` as the first x(0)
/// whenever it is given. `input` is a view or an owned array, as for [`Sequence::run`].
///
/// # Errors
/// [`TemplateError::InvalidFile`] or [`TemplateError::Unsupported`] as for
/// [`TemFile::sequence`], [`TemplateError::MissingSecondImage`] for a file that needs P2 without one, shape errors,
/// or a run that does not settle.
pub fn run_file<'a>(
    file: &TemFile,
    input: impl Into<CowArray<'a, f64, Ix2>>,
    initial: Option<ArrayView2<'_, f64>>,
    options: &RunOptions,
) -> Result<Outcome, TemplateError> {
    let mut sequence = file.sequence()?;
    if initial.is_some()
        && let Some((first, _)) = sequence.stages.first_mut()
    {
        *first = first.clone().with_initial(Initial::Second);
    }
    sequence.run(input, initial, options)
}
