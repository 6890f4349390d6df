//! Nonlinear cell interactions: templates whose taps are functions, not weights.
//!
//! A linear template adds `Σ_k a_k · y_{ij+k}` to a cell. A nonlinear one adds
//! `Σ_k f_k(arg_k)`, where `f_k` is a [`Piecewise`] function of one variable and the argument
//! is a neighbour's value or a difference between the cell and a neighbour, read from a
//! layer's state, a layer's output or a static image (an [`Operand`]). Optionally each term
//! is multiplied by a second such argument. These are the nonlinear feedback and control
//! templates (`â(y_kl − y_ij)`, `b̂(u_kl − u_ij)`) and the difference-controlled "D" templates
//! (`d(x_ij − u_kl)`, `d(x_ij − x_kl)·(x_ij − x_kl)`) of the CNN literature
//! (T. Roska, L. O. Chua, "The CNN universal machine", 1993; the CANDY template library).
//!
//! Add one to a network with [`crate::NetworkBuilder::interaction`].

use crate::cell::{Real, real};
use crate::error::CoreError;

/// How a [`Piecewise`] function goes from one breakpoint to the next.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Interpolation {
    /// Straight lines between the points, constant beyond the first and the last.
    Linear,
    /// A staircase: `f(v) = y_i` for the first point with `v ≤ x_i`, and `y_n` for
    /// `v > x_n`. The value of each point holds on the interval that ends at it, the point
    /// included: the convention of MatCNN's nonlinear-template routines (`tnlinab`, `tnlind`),
    /// from the lab whose CANDY library uses these staircases.
    Step,
}

/// A function of one variable given by its breakpoints `(x_i, y_i)`, with `x` strictly
/// increasing.
///
/// ```
/// use cnn_core::{Interpolation, Piecewise};
/// // |v| on [−2, 2], 2 beyond: the gradient template's function.
/// let f = Piecewise::<f64>::new(Interpolation::Linear, &[(-2.0, 2.0), (0.0, 0.0), (2.0, 2.0)])?;
/// assert_eq!(f.eval(-0.5), 0.5);
/// assert_eq!(f.eval(5.0), 2.0);
/// // A staircase: −1 up to 0, +1 above.
/// let s = Piecewise::<f64>::new(Interpolation::Step, &[(0.0, -1.0), (1.0, 1.0)])?;
/// assert_eq!((s.eval(-0.1), s.eval(0.0), s.eval(1e-9), s.eval(7.0)), (-1.0, -1.0, 1.0, 1.0));
/// # Ok::<(), cnn_core::CoreError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Piecewise<T> {
    interpolation: Interpolation,
    xs: Vec<T>,
    ys: Vec<T>,
    /// `(y_{i+1} − y_i) / (x_{i+1} − x_i)` for linear interpolation.
    slopes: Vec<T>,
}

impl<T: Real> Piecewise<T> {
    /// The function through `points`.
    ///
    /// # Errors
    /// [`CoreError::InvalidFunction`] for no points, a non-finite coordinate, or `x` values
    /// that do not strictly increase, naming the point.
    pub fn new(interpolation: Interpolation, points: &[(f64, f64)]) -> Result<Self, CoreError> {
        if points.is_empty() {
            return Err(CoreError::InvalidFunction {
                point: None,
                reason: "a piecewise function needs at least one point".to_string(),
            });
        }
        for (i, &(x, y)) in points.iter().enumerate() {
            if !(x.is_finite() && y.is_finite()) {
                return Err(CoreError::InvalidFunction {
                    point: Some(i),
                    reason: format!("point ({x}, {y}) is not finite"),
                });
            }
            if i > 0 && x <= points[i - 1].0 {
                return Err(CoreError::InvalidFunction {
                    point: Some(i),
                    reason: format!(
                        "x = {x} does not increase past the previous point's {}",
                        points[i - 1].0
                    ),
                });
            }
        }
        let xs: Vec<T> = points.iter().map(|p| real(p.0)).collect();
        let ys: Vec<T> = points.iter().map(|p| real(p.1)).collect();
        let slopes = points
            .windows(2)
            .map(|w| real((w[1].1 - w[0].1) / (w[1].0 - w[0].0)))
            .collect();
        Ok(Piecewise {
            interpolation,
            xs,
            ys,
            slopes,
        })
    }

    /// A constant function: the weight of a linear tap written as a function.
    pub fn constant(value: T) -> Self {
        Piecewise {
            interpolation: Interpolation::Step,
            xs: vec![T::zero()],
            ys: vec![value],
            slopes: Vec::new(),
        }
    }

    /// The interpolation between the points.
    pub fn interpolation(&self) -> Interpolation {
        self.interpolation
    }

    /// The breakpoints, in order.
    pub fn points(&self) -> impl ExactSizeIterator<Item = (T, T)> + '_ {
        self.xs.iter().copied().zip(self.ys.iter().copied())
    }

    /// `f(v)`. A NaN argument gives NaN, so that divergence is never hidden.
    #[inline(always)]
    pub fn eval(&self, v: T) -> T {
        let mut y = [v];
        self.eval_into(&[v], &mut y);
        y[0]
    }

    /// `out[j] = f(args[j])` for every `j` (the shorter of the two sets the length). A
    /// function of few points (CANDY's staircases have two to four) is taken a breakpoint at
    /// a time over the whole slice, each pass a compare and a select the compiler vectorises
    /// and no branch to mispredict on a noisy image; one of many, by binary search.
    #[inline(always)]
    pub fn eval_into(&self, args: &[T], out: &mut [T]) {
        let n = self.xs.len();
        let len = args.len().min(out.len());
        let out = &mut out[..len];
        if n > 8 {
            for (y, &v) in out.iter_mut().zip(args) {
                *y = self.search(v);
            }
            return;
        }
        let (xs, ys) = (&self.xs[..n], &self.ys[..n]);
        out.fill(ys[0]);
        match self.interpolation {
            Interpolation::Step => {
                for (&x, &next) in xs.iter().zip(&ys[1..]) {
                    for (y, &v) in out.iter_mut().zip(args) {
                        *y = if x < v { next } else { *y };
                    }
                }
            }
            Interpolation::Linear => {
                for ((&x, &at), &slope) in xs.iter().zip(ys).zip(&self.slopes) {
                    for (y, &v) in out.iter_mut().zip(args) {
                        *y = if x <= v { at + slope * (v - x) } else { *y };
                    }
                }
                let (last, top) = (xs[n - 1], ys[n - 1]);
                for (y, &v) in out.iter_mut().zip(args) {
                    *y = if last <= v { top } else { *y };
                }
            }
        }
        for (y, &v) in out.iter_mut().zip(args) {
            *y = if v.is_nan() { v } else { *y };
        }
    }

    /// [`Piecewise::eval`] by binary search, for functions of many points; the same values.
    #[inline(never)]
    fn search(&self, v: T) -> T {
        if v.is_nan() {
            return v;
        }
        match self.interpolation {
            Interpolation::Step => {
                // The first breakpoint at or above v.
                let i = self.xs.partition_point(|&x| x < v);
                self.ys[i.min(self.ys.len() - 1)]
            }
            Interpolation::Linear => {
                // The first breakpoint above v.
                let i = self.xs.partition_point(|&x| x <= v);
                if i == 0 {
                    self.ys[0]
                } else if i == self.xs.len() {
                    self.ys[i - 1]
                } else {
                    self.ys[i - 1] + self.slopes[i - 1] * (v - self.xs[i - 1])
                }
            }
        }
    }
}

/// What an interaction reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Operand {
    /// The state `x` of a layer.
    State(usize),
    /// The output `y = f(x)` of a layer.
    Output(usize),
    /// A static image registered with [`crate::NetworkBuilder::input`], by its index.
    Input(usize),
}

/// The argument of an interaction's functions, for the cell `ij` and its neighbour `kl`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Argument {
    /// The neighbour's value, `v_kl`.
    Value(Operand),
    /// The cell's value less the neighbour's, `p_ij − q_kl`.
    Difference {
        /// `p`, read at the cell.
        centre: Operand,
        /// `q`, read at the neighbour.
        neighbour: Operand,
    },
}

impl Argument {
    /// `v_ij − v_kl`: the same operand at the cell and the neighbour.
    pub fn difference(of: Operand) -> Self {
        Argument::Difference {
            centre: of,
            neighbour: of,
        }
    }

    /// The operands the argument reads: the neighbour's, after the centre's for a difference.
    pub fn operands(self) -> impl Iterator<Item = Operand> {
        let pair = match self {
            Argument::Value(q) => [None, Some(q)],
            Argument::Difference { centre, neighbour } => [Some(centre), Some(neighbour)],
        };
        pair.into_iter().flatten()
    }
}

/// A nonlinear interaction: the cell `ij` receives `Σ_k f_k(arg_k) · m_k` over the taps `k`,
/// where `arg_k` is the [`Argument`] for the neighbour `kl = ij + offset_k` and `m_k` is the
/// optional `factor` argument for the same neighbour (1 without one).
///
/// ```
/// use cnn_core::{Argument, Interaction, Interpolation, Operand, Piecewise};
/// // Σ_k f(x_ij − u_kl) over the 8 neighbours, f a step from +½ to −½: the median filter's
/// // D template.
/// let f = Piecewise::<f64>::new(Interpolation::Step, &[(0.0, 0.5), (2.5, -0.5)])?;
/// let ring = (-1..=1).flat_map(|r| (-1..=1).map(move |c| vec![r, c])).filter(|o| o != &vec![0, 0]);
/// let median = Interaction::new(
///     Argument::Difference { centre: Operand::State(0), neighbour: Operand::Input(0) },
///     ring.map(|o| (o, f.clone())),
/// );
/// assert_eq!(median.taps().len(), 8);
/// # Ok::<(), cnn_core::CoreError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Interaction<T> {
    argument: Argument,
    factor: Option<Argument>,
    taps: Vec<(Vec<isize>, Piecewise<T>)>,
}

impl<T: Real> Interaction<T> {
    /// An interaction with the given argument and `(offset, function)` taps.
    pub fn new(
        argument: Argument,
        taps: impl IntoIterator<Item = (Vec<isize>, Piecewise<T>)>,
    ) -> Self {
        Interaction {
            argument,
            factor: None,
            taps: taps.into_iter().collect(),
        }
    }

    /// Multiplies every term by `factor`, read for the same neighbour.
    pub fn with_factor(mut self, factor: Argument) -> Self {
        self.factor = Some(factor);
        self
    }

    /// The argument.
    pub fn argument(&self) -> Argument {
        self.argument
    }

    /// The factor, if any.
    pub fn factor(&self) -> Option<Argument> {
        self.factor
    }

    /// The `(offset, function)` taps.
    pub fn taps(&self) -> &[(Vec<isize>, Piecewise<T>)] {
        &self.taps
    }

    /// Every operand the interaction reads: the argument's, then the factor's.
    pub fn operands(&self) -> impl Iterator<Item = Operand> + '_ {
        self.argument
            .operands()
            .chain(self.factor.into_iter().flat_map(Argument::operands))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_interpolation_is_exact_at_points_and_flat_beyond() {
        let f = Piecewise::<f64>::new(
            Interpolation::Linear,
            &[(-1.0, 3.0), (0.0, 1.0), (2.0, 2.0)],
        )
        .unwrap();
        assert_eq!(f.eval(-5.0), 3.0);
        assert_eq!(f.eval(-1.0), 3.0);
        assert_eq!(f.eval(-0.5), 2.0);
        assert_eq!(f.eval(0.0), 1.0);
        assert_eq!(f.eval(1.0), 1.5);
        assert_eq!(f.eval(2.0), 2.0);
        assert_eq!(f.eval(9.0), 2.0);
        assert!(f.eval(f64::NAN).is_nan());
    }

    #[test]
    fn a_step_holds_each_value_up_to_its_point() {
        let f = Piecewise::<f64>::new(Interpolation::Step, &[(-0.2, 1.0), (0.2, -1.0), (1.0, 0.5)])
            .unwrap();
        assert_eq!(f.eval(-3.0), 1.0);
        assert_eq!(f.eval(-0.2), 1.0);
        assert_eq!(f.eval(-0.19), -1.0);
        assert_eq!(f.eval(0.0), -1.0);
        assert_eq!(f.eval(0.2), -1.0);
        assert_eq!(f.eval(0.21), 0.5);
        assert_eq!(f.eval(1.0), 0.5);
        assert_eq!(f.eval(4.0), 0.5);
        assert!(f.eval(f64::NAN).is_nan());
        assert_eq!(Piecewise::constant(0.25f64).eval(-9.0), 0.25);
    }

    #[test]
    fn bad_points_are_refused_by_index() {
        let e = Piecewise::<f64>::new(Interpolation::Linear, &[(0.0, 1.0), (0.0, 2.0)]);
        assert!(matches!(
            e,
            Err(CoreError::InvalidFunction { point: Some(1), .. })
        ));
        let e = Piecewise::<f64>::new(Interpolation::Step, &[(f64::NAN, 1.0)]);
        assert!(matches!(
            e,
            Err(CoreError::InvalidFunction { point: Some(0), .. })
        ));
        let e = Piecewise::<f64>::new(Interpolation::Step, &[(0.0, f64::INFINITY)]);
        assert!(e.unwrap_err().to_string().contains("inf"));
        assert!(Piecewise::<f64>::new(Interpolation::Step, &[]).is_err());
    }
}
