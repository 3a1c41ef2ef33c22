//! The integration tests of `imatrix`: detection equations and residual filters on random and
//! paper systems. One binary, so that they link once and their cases run side by
//! side (`cargo test -p imatrix --test main NAME`).

mod common;
mod errors;
mod filter_forms;
mod paper_section3;
mod random_systems;
