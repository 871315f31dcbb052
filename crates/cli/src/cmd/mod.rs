//! One module per command: its arguments and how its results are printed.

pub mod bench;
pub mod check;
pub mod eval;
pub mod render;
pub mod report;
pub mod run;
pub mod sweep;
pub mod train;
