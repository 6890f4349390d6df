//! Discrete-time local rules: `x(t+1) = rule(neighbourhood of x(t))`. The trait is in
//! `local`; each rule has a file: a closure (`closure`), the paper's (max, +) diffusion
//! (`maxplus`) and the discrete-time CNN (`dtcnn`).

mod closure;
mod dtcnn;
mod local;
mod maxplus;

pub use closure::FnRule;
pub use dtcnn::DtCnnRule;
pub use local::LocalRule;
pub(crate) use local::{check_per_cell, is_floor, per_cell, per_cell_owned};
pub use maxplus::MaxPlusRule;
