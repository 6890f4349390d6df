//! The classic CNN template library as ready recipes: A, B, z, the initial state, the
//! boundaries, the output function and a stop rule, run on an image in one call.
//!
//! Values and conventions are those of the CANDY library (MTA SZTAKI) and its documentation:
//! templates are correlations, black = +1 and white = −1.
//!
//! The boundaries differ from the library's table where the documented behaviour needs it,
//! and say so: HOLE and CCD_HOR/VERT/DIAG read a white state outside (`Fixed(−1)`), so that
//! their waves start at the border, and FIGREC a white output outside; CORNER, FIGDEL,
//! DILATION and EROSION read a white input outside, so that border pixels see white, not
//! gray, neighbours; EDGE, EDGEGRAY, SHADSIM and PROP1 use zero flux; the rest `Fixed(0)`. Every recipe prints its A, B, z, x(0) and boundaries with
//! `recipe.program()?.to_string()` (`apply --template NAME --show`).

use crate::error::TemplateError;
use crate::options::{Initial, RunOptions};
use crate::program::{Outcome, Program};
use cnn_core::{Boundaries, Boundary, ChuaYang, CloningTemplate, Output};
use ndarray::{ArrayView2, arr2};

/// A classic template, ready to run.
#[derive(Debug, Clone, PartialEq)]
pub struct Recipe {
    /// The name, as in the CANDY library.
    pub name: &'static str,
    /// The feedback template A, rows top to bottom.
    pub a: [[f64; 3]; 3],
    /// The control template B.
    pub b: [[f64; 3]; 3],
    /// The bias z.
    pub z: f64,
    /// x(0).
    pub initial: Initial,
    /// The state/output and input boundaries.
    pub boundaries: Boundaries<f64>,
    /// The output function (the standard saturation for every classic template).
    pub output: Output,
    /// What it does.
    pub summary: &'static str,
    /// Where the values come from.
    pub source: &'static str,
}

const O: [[f64; 3]; 3] = [[0.0; 3]; 3];

const fn centre(v: f64) -> [[f64; 3]; 3] {
    [[0.0, 0.0, 0.0], [0.0, v, 0.0], [0.0, 0.0, 0.0]]
}

const fn ring(r: f64, c: f64) -> [[f64; 3]; 3] {
    [[r, r, r], [r, c, r], [r, r, r]]
}

const fn cross(r: f64, c: f64) -> [[f64; 3]; 3] {
    [[0.0, r, 0.0], [r, c, r], [0.0, r, 0.0]]
}

const FIXED0: Boundaries<f64> = Boundaries::both(Boundary::Fixed(0.0));
/// White outside for the state: what makes waves start at the border (HOLE, CCD).
const WHITE_STATE: Boundaries<f64> = Boundaries {
    state: Boundary::Fixed(-1.0),
    input: Boundary::Fixed(0.0),
};
/// White outside for the input: border pixels see white, not gray, neighbours.
const WHITE_INPUT: Boundaries<f64> = Boundaries {
    state: Boundary::Fixed(0.0),
    input: Boundary::Fixed(-1.0),
};
const ZERO_FLUX: Boundaries<f64> = Boundaries::both(Boundary::ZeroFlux);
const CANDY: &str = "CANDY template library (temlib_candy, as shipped with MatCNN 2.1)";

macro_rules! recipe {
    ($name:literal, $a:expr, $b:expr, $z:expr, $init:expr, $bound:expr, $summary:literal, $source:expr) => {
        Recipe {
            name: $name,
            a: $a,
            b: $b,
            z: $z,
            initial: $init,
            boundaries: $bound,
            output: Output::Saturation,
            summary: $summary,
            source: $source,
        }
    };
}

/// Every recipe of the reference table, in its order.
pub static LIBRARY: &[Recipe] = &[
    recipe!(
        "EDGE",
        centre(1.0),
        ring(-1.0, 8.0),
        -1.0,
        Initial::Constant(0.0),
        ZERO_FLUX,
        "Black pixels with at least one white 8-neighbour: the edges of a binary image.",
        "CANDY (EDGE.tem); PyCNN agrees"
    ),
    recipe!(
        "EDGEGRAY",
        centre(2.0),
        ring(-1.0, 8.0),
        -0.5,
        Initial::Constant(0.0),
        ZERO_FLUX,
        "Edges of a gray-scale image, as a binary image.",
        "CANDY (EDGEGRAY.tem); PyCNN agrees"
    ),
    recipe!(
        "CORNER",
        centre(1.0),
        ring(-1.0, 4.0),
        -5.0,
        Initial::Constant(0.0),
        WHITE_INPUT,
        "Convex corners: black pixels with at most three black 8-neighbours (white outside the image; CANDY's Fixed(0) leaves ties undecided on the border).",
        "CANDY (CORNER.tem); PyCNN agrees"
    ),
    recipe!(
        "HOLE",
        cross(1.0, 3.0),
        centre(4.0),
        -1.0,
        Initial::Constant(1.0),
        WHITE_STATE,
        "Fills the holes: white regions not 4-connected to the border turn black. The state is white outside the image: with CANDY's Fixed(0) the white wave cannot start from the border.",
        "CANDY (HOLE.tem); H2CO3/CNNSim agrees"
    ),
    recipe!(
        "CCD_HOR",
        [[0.0, 0.0, 0.0], [1.0, 2.0, -1.0], [0.0, 0.0, 0.0]],
        O,
        0.0,
        Initial::Input,
        WHITE_STATE,
        "Connected-component detection along rows: each run of black pixels becomes one black pixel, packed towards the east edge, one white pixel apart (white outside the image, without which the pixels at the west edge stick).",
        CANDY
    ),
    recipe!(
        "CCD_VERT",
        [[0.0, 1.0, 0.0], [0.0, 2.0, 0.0], [0.0, -1.0, 0.0]],
        O,
        0.0,
        Initial::Input,
        WHITE_STATE,
        "Connected-component detection along columns, packed towards the south edge.",
        CANDY
    ),
    recipe!(
        "CCD_DIAG",
        [[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, -1.0]],
        O,
        0.0,
        Initial::Input,
        WHITE_STATE,
        "Connected-component detection along the diagonals that run to the south-east, packed towards the south-east.",
        CANDY
    ),
    recipe!(
        "SHADOW",
        [[0.0, 0.0, 0.0], [0.0, 2.0, 2.0], [0.0, 0.0, 0.0]],
        centre(2.0),
        0.0,
        Initial::Constant(1.0),
        FIXED0,
        "Left shadow: a pixel turns black when any black pixel lies at it or to its east in its row.",
        "CANDY (SHADOW.tem); H2CO3/CNNSim agrees"
    ),
    recipe!(
        "SHADSIM",
        [[0.0, 1.0, 0.0], [0.0, 2.0, 0.0], [0.0, 1.0, 0.0]],
        O,
        2.0,
        Initial::Input,
        ZERO_FLUX,
        "Vertical shadow, up and down: a column with a black pixel turns black.",
        CANDY
    ),
    recipe!(
        "DILATION",
        O,
        cross(1.0, 1.0),
        4.0,
        Initial::Constant(0.0),
        Boundaries {
            state: Boundary::Fixed(0.0),
            input: Boundary::Fixed(-1.0)
        },
        "Binary dilation by the plus-shaped structuring element.",
        "MatCNN 2.1 temlib.m (the symmetric form)"
    ),
    recipe!(
        "EROSION",
        O,
        cross(1.0, 1.0),
        -4.0,
        Initial::Constant(0.0),
        Boundaries {
            state: Boundary::Fixed(0.0),
            input: Boundary::Fixed(-1.0)
        },
        "Binary erosion by the plus-shaped structuring element.",
        "MatCNN 2.1 temlib.m (the symmetric form)"
    ),
    recipe!(
        "AVERAGE",
        cross(1.0, 2.0),
        O,
        0.0,
        Initial::Input,
        FIXED0,
        "Smoothing with a binary output: isolated pixels flip, large regions stay.",
        CANDY
    ),
    recipe!(
        "THRESHOLD",
        centre(2.0),
        O,
        0.0,
        Initial::Input,
        FIXED0,
        "Black where the gray level P exceeds the threshold t (z = −t; t = 0 here, see Recipe::threshold).",
        CANDY
    ),
    recipe!(
        "CONNECTIVITY",
        cross(0.5, 3.0),
        cross(-0.5, 3.0),
        -4.5,
        Initial::Second,
        FIXED0,
        "Deletes the marked objects: input = the mask P1, x(0) = the marker image P2, which is the mask with a pixel of each object to delete turned white; the white spreads through those objects.",
        "CANDY (CONNECTI.tem)"
    ),
    recipe!(
        "FIGREC",
        ring(0.5, 4.0),
        centre(4.0),
        3.0,
        Initial::Second,
        Boundaries {
            state: Boundary::Fixed(-1.0),
            input: Boundary::Fixed(0.0)
        },
        "Figure reconstruction: keeps the marked objects of the input, x(0) = the marker image.",
        "CANDY (FIGREC.tem), with the output boundary white (Fixed(−1))"
    ),
    recipe!(
        "LOGNOT",
        centre(1.0),
        centre(-2.0),
        0.0,
        Initial::Constant(0.0),
        FIXED0,
        "Logical NOT.",
        CANDY
    ),
    recipe!(
        "LOGAND",
        centre(2.0),
        centre(1.0),
        -1.0,
        Initial::Second,
        FIXED0,
        "Logical AND of the input P1 and the initial state P2.",
        CANDY
    ),
    recipe!(
        "LOGOR",
        centre(2.0),
        centre(1.0),
        1.0,
        Initial::Second,
        FIXED0,
        "Logical OR of the input P1 and the initial state P2.",
        CANDY
    ),
    recipe!(
        "FIGDEL",
        centre(1.0),
        ring(-1.0, 1.0),
        -8.0,
        Initial::Constant(0.0),
        WHITE_INPUT,
        "Keeps only the isolated black pixels (white outside the image, so that isolated pixels on the border count too).",
        CANDY
    ),
    recipe!(
        "DIFFUS",
        [[0.1, 0.15, 0.1], [0.15, 0.0, 0.15], [0.1, 0.15, 0.1]],
        O,
        0.0,
        Initial::Input,
        FIXED0,
        "Heat diffusion of a gray-scale image.",
        CANDY
    ),
    recipe!(
        "PROP1",
        ring(0.25, 3.0),
        O,
        3.75,
        Initial::Input,
        ZERO_FLUX,
        "A trigger wave: black regions grow until the image is black.",
        CANDY
    ),
];

impl Recipe {
    /// The recipe called `name`, case-insensitively.
    ///
    /// ```
    /// let edge = cnn_templates::Recipe::lookup("edge")?;
    /// assert_eq!(edge.z, -1.0);
    /// # Ok::<(), cnn_templates::TemplateError>(())
    /// ```
    ///
    /// # Errors
    /// [`TemplateError::UnknownTemplate`], listing the known names.
    pub fn lookup(name: &str) -> Result<&'static Recipe, TemplateError> {
        LIBRARY
            .iter()
            .find(|r| r.name.eq_ignore_ascii_case(name))
            .ok_or_else(|| TemplateError::UnknownTemplate {
                name: name.to_string(),
                known: LIBRARY
                    .iter()
                    .map(|r| r.name)
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }

    /// THRESHOLD with threshold `t`: black where P > t.
    ///
    /// # Errors
    /// [`TemplateError::NonFinite`] for a NaN or infinite `t`.
    pub fn threshold(t: f64) -> Result<Recipe, TemplateError> {
        if !t.is_finite() {
            return Err(TemplateError::NonFinite {
                what: "threshold",
                value: t,
            });
        }
        let mut r = Recipe::lookup("THRESHOLD")?.clone();
        r.z = -t;
        Ok(r)
    }

    /// The Chua–Yang template (A, B, z).
    ///
    /// # Errors
    /// [`TemplateError::NonFinite`] if a value is NaN or infinite.
    pub fn template(&self) -> Result<ChuaYang<f64>, TemplateError> {
        for v in self
            .a
            .iter()
            .chain(&self.b)
            .flatten()
            .chain(std::iter::once(&self.z))
        {
            if !v.is_finite() {
                return Err(TemplateError::NonFinite {
                    what: "template value",
                    value: *v,
                });
            }
        }
        Ok(ChuaYang {
            a: CloningTemplate::from_dense(arr2(&self.a).view())?,
            b: CloningTemplate::from_dense(arr2(&self.b).view())?,
            z: self.z,
        })
    }

    /// Runs the recipe on `input` until stable with the default options. `second` is P2 (the
    /// logic operations) or the marker image (CONNECTIVITY, FIGREC).
    ///
    /// ```
    /// use cnn_templates::Recipe;
    /// use ndarray::Array2;
    /// let mut image = Array2::from_elem((7, 7), -1.0);
    /// image[(3, 3)] = 1.0; // one isolated black pixel
    /// image.slice_mut(ndarray::s![0..2, 0..2]).fill(1.0); // and a 2 × 2 block
    /// let out = Recipe::lookup("FIGDEL")?.run(image.view(), None)?;
    /// assert!(out.output[(3, 3)] > 0.0 && out.output[(0, 0)] < 0.0);
    /// # Ok::<(), cnn_templates::TemplateError>(())
    /// ```
    ///
    /// `input` is a view or an owned array; an owned one is dropped before the run, as for
    /// [`Program::run`].
    ///
    /// # Errors
    /// [`TemplateError::MissingSecondImage`], shape mismatches, or a run that does not settle.
    pub fn run<'a>(
        &self,
        input: impl Into<ndarray::CowArray<'a, f64, ndarray::Ix2>>,
        second: Option<ArrayView2<'_, f64>>,
    ) -> Result<Outcome, TemplateError> {
        self.run_with(input, second, &RunOptions::default())
    }

    /// The recipe as a [`Program`]: its template, initial state, boundaries and output.
    ///
    /// # Errors
    /// [`TemplateError::NonFinite`] if a value is NaN or infinite.
    pub fn program(&self) -> Result<Program, TemplateError> {
        Ok(Program::new(self.template()?)
            .with_name(self.name)
            .with_initial(self.initial)
            .with_boundaries(self.boundaries)
            .with_output(self.output))
    }

    /// Runs the recipe with explicit options: [`Program::run`] of [`Recipe::program`].
    ///
    /// # Errors
    /// As for [`Recipe::run`], plus [`TemplateError::Core`] for a bad `dt` or tolerance.
    pub fn run_with<'a>(
        &self,
        input: impl Into<ndarray::CowArray<'a, f64, ndarray::Ix2>>,
        second: Option<ArrayView2<'_, f64>>,
        options: &RunOptions,
    ) -> Result<Outcome, TemplateError> {
        self.program()?.run(input, second, options)
    }
}
