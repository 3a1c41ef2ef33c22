//! Discrete linear time-invariant state-space models, the core types of fdi.
//!
//! $$x(k+1) = A x(k) + B u(k), \qquad y(k) = C x(k) + D u(k)$$
//!
//! with `n` states, `r` inputs and `q` outputs (Koh et al. 2005, Eq. 1, with the direct
//! term of Eq. 25). This crate holds:
//!
//! - [`StateSpace`]: the model, with its sample time and channel names, validated on
//!   construction, its Markov parameters ([`StateSpace::markov`]) and its simulation
//!   ([`StateSpace::simulate`]);
//! - [`zoh`]: exact zero-order-hold discretisation of a continuous model through the matrix
//!   exponential of the augmented matrix;
//! - [`model_file`]: the model file (JSON) every fdi command reads and writes;
//! - [`record`]: the data CSV (a header of channel names, one row per sample);
//! - [`atomic`]: output files written to a temporary file and renamed when complete;
//! - [`kernel`]: the inner product the residual filters and OKID's correlations share;
//! - [`search`]: the bisection behind the limits that errors report.
//!
//! Matrices are [`faer::Mat<f64>`] throughout.
#![deny(missing_docs)]

pub mod atomic;
mod error;
pub mod kernel;
pub mod model_file;
pub mod record;
pub mod search;
mod statespace;
pub mod zoh;

pub use error::ModelError;
pub use statespace::StateSpace;

/// Re-export of the matrix type used across fdi's crates.
pub use faer::Mat;
