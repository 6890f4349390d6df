//! The distance-weight templates of the paper's eq. 3: `a_kl = dist(p_ij, p_kl)`.

use crate::error::TemplateError;
use cnn_core::{CloningTemplate, Neighbourhood, Real};

/// How the distance between two areas of the map is measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[non_exhaustive]
pub enum Metric {
    /// The straight-line distance between the centres of the areas: the paper's choice.
    #[default]
    Euclidean,
    /// The sum of the distances along the axes (taxicab).
    Manhattan,
    /// The larger of the distances along the axes.
    Chebyshev,
    /// Diagonal steps as far as possible, then straight ones: the length of the shortest
    /// 8-connected path between the two areas. Equal to Euclidean on the 3×3 neighbourhood.
    Octile,
}

/// The size of one area of the map (one cell): the paper divides the environment into
/// rectangular areas, so a cell is `width × height`, with width along the columns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellSize {
    width: f64,
    height: f64,
}

impl CellSize {
    /// The unit square, 1 × 1.
    pub const UNIT: CellSize = CellSize {
        width: 1.0,
        height: 1.0,
    };

    /// A `width × height` cell.
    ///
    /// # Errors
    /// [`TemplateError::InvalidCellSize`] unless both sides are finite and positive.
    pub fn new(width: f64, height: f64) -> Result<Self, TemplateError> {
        if width.is_finite() && height.is_finite() && width > 0.0 && height > 0.0 {
            Ok(CellSize { width, height })
        } else {
            Err(TemplateError::InvalidCellSize { width, height })
        }
    }

    /// The width, along the columns.
    pub fn width(&self) -> f64 {
        self.width
    }

    /// The height, along the rows.
    pub fn height(&self) -> f64 {
        self.height
    }
}

impl Default for CellSize {
    fn default() -> Self {
        CellSize::UNIT
    }
}

impl Metric {
    /// The distance between the centre cell and the cell at `(rows, cols)` from it.
    pub fn distance(self, rows: isize, cols: isize, cell: CellSize) -> f64 {
        let dy = rows.unsigned_abs() as f64 * cell.height;
        let dx = cols.unsigned_abs() as f64 * cell.width;
        match self {
            Metric::Euclidean => dy.hypot(dx),
            Metric::Manhattan => dy + dx,
            Metric::Chebyshev => dy.max(dx),
            Metric::Octile => {
                let (ry, rx) = (rows.unsigned_abs(), cols.unsigned_abs());
                let diagonal = ry.min(rx) as f64;
                let straight = if ry > rx {
                    (ry - rx) as f64 * cell.height
                } else {
                    (rx - ry) as f64 * cell.width
                };
                diagonal * cell.height.hypot(cell.width) + straight
            }
        }
    }
}

/// The distance template of the paper's eq. 3 over a 2-D neighbourhood: `a_kl` is the distance
/// between the centre area and area `kl`, and 0 at the centre.
///
/// ```
/// use cnn_core::Moore;
/// use cnn_templates::{CellSize, DistanceTemplate, Metric};
/// let t = DistanceTemplate::new(Moore(1), Metric::Euclidean, CellSize::UNIT)?;
/// assert_eq!(t.distances(), &[2f64.sqrt(), 1.0, 2f64.sqrt(), 1.0, 0.0, 1.0, 2f64.sqrt(), 1.0, 2f64.sqrt()]);
/// // The (max, +) diffusion of eq. 6 reads x_kl − a_kl: the weights are −a.
/// let w = t.max_plus::<f32>()?;
/// assert_eq!(w.weight_at(&[0, 1]), Some(-1.0));
/// # Ok::<(), cnn_templates::TemplateError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct DistanceTemplate {
    offsets: cnn_core::Offsets,
    distances: Vec<f64>,
    metric: Metric,
    cell: CellSize,
}

impl DistanceTemplate {
    /// The distances over `neighbourhood` (for example `Moore(1)` or `VonNeumann(2)`).
    ///
    /// # Errors
    /// The neighbourhood's error on a 2-D lattice.
    pub fn new(
        neighbourhood: impl Neighbourhood,
        metric: Metric,
        cell: CellSize,
    ) -> Result<Self, TemplateError> {
        let offsets = neighbourhood.offsets(2)?;
        let distances = offsets
            .iter()
            .map(|o| metric.distance(o[0], o[1], cell))
            .collect();
        Ok(DistanceTemplate {
            offsets,
            distances,
            metric,
            cell,
        })
    }

    /// The distances `a_kl`, in the order of the neighbourhood's offsets.
    pub fn distances(&self) -> &[f64] {
        &self.distances
    }

    /// The offsets, `(row, col)` each.
    pub fn offsets(&self) -> &cnn_core::Offsets {
        &self.offsets
    }

    /// The metric.
    pub fn metric(&self) -> Metric {
        self.metric
    }

    /// The cell size.
    pub fn cell(&self) -> CellSize {
        self.cell
    }

    /// The distance to the tap at `offset`, if the neighbourhood has it.
    pub fn distance_at(&self, offset: [isize; 2]) -> Option<f64> {
        self.offsets
            .iter()
            .position(|o| o == offset)
            .map(|k| self.distances[k])
    }

    /// The smallest distance to a tap other than the centre: the least cost of one move.
    pub fn min_step(&self) -> f64 {
        self.distances
            .iter()
            .copied()
            .filter(|&d| d > 0.0)
            .fold(f64::INFINITY, f64::min)
    }

    /// The template of the weights `a_kl` themselves, as `T`.
    ///
    /// # Errors
    /// Never in practice; the engine's checks are passed through.
    pub fn weights<T: Real>(&self) -> Result<CloningTemplate<T>, TemplateError> {
        self.template(|d| d)
    }

    /// The (max, +) weights `−a_kl`, so that the correlation computes `max_kl (x_kl − a_kl)`
    /// as the paper's eqs. 6 and 10 do.
    ///
    /// # Errors
    /// Never in practice; the engine's checks are passed through.
    pub fn max_plus<T: Real>(&self) -> Result<CloningTemplate<T>, TemplateError> {
        self.template(|d| -d)
    }

    fn template<T: Real>(
        &self,
        f: impl Fn(f64) -> f64,
    ) -> Result<CloningTemplate<T>, TemplateError> {
        let weights = self
            .distances
            .iter()
            .map(|&d| T::from_f64(f(d)).unwrap_or_else(T::nan))
            .collect();
        Ok(CloningTemplate::new(self.offsets.clone(), weights)?)
    }
}
