#![doc = include_str!("../README.md")]
#![deny(missing_docs)]
#![forbid(unsafe_code)]
#![deny(clippy::unwrap_used, clippy::expect_used)]

mod automata;
mod distance;
mod error;
mod image;
mod library;
mod options;
mod program;
mod rle;
#[cfg(feature = "proptest")]
pub mod strategy;
pub mod tem;

pub use crate::image::{
    ImageError, MAX_PIXELS, PixelMode, gray_level, gray_level16, side_by_side, write_atomically,
};
#[cfg(feature = "image")]
pub use crate::image::{
    read_image, read_image_limited, read_png, read_png_limited, write_image, write_png,
};
pub use automata::{Elementary, Generations, LifeLike, Rule, RuleError};
pub use distance::{CellSize, DistanceTemplate, Metric};
pub use error::TemplateError;
pub use library::{LIBRARY, Recipe};
pub use options::{Initial, RunOptions, Schedule, Until};
pub use program::{
    CHATTER_DT, CHATTER_WINDOW, Delay, InputImage, Layer, OUTPUT_BAND, Outcome, Program, Progress,
};
pub use rle::{MAX_PATTERN_CELLS, Pattern, RleError, Topology};
pub use tem::{Sequence, TemError, TemFile, run_file};
