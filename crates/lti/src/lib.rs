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
//! - [`coherence`]: each output's coherence with the inputs (the share of its energy they
//!   explain), to find channels that carry mostly unmeasured excitation;
//! - [`drift`]: the model at another frequency scale (stiffness drift, method.md section 9);
//! - [`offsets`]: the operating point (each channel's healthy mean) records are worked about;
//! - [`spikes`]: spikes in healthy records, found with robust statistics and repaired;
//! - [`threads`]: results that do not depend on the number of threads;
//! - [`kernel`]: the inner product the residual filters and OKID's correlations share;
//! - [`search`]: the bisection behind the limits that errors report.
//!
//! ```
//! use lti::{Mat, StateSpace};
//!
//! // x(k+1) = 0.5 x(k) + u(k), y(k) = 2 x(k): Markov parameters Y_k = C A^(k-1) B = 2 (0.5)^(k-1).
//! let sys = StateSpace::with_default_names(
//!     Mat::from_fn(1, 1, |_, _| 0.5),
//!     Mat::from_fn(1, 1, |_, _| 1.0),
//!     Mat::from_fn(1, 1, |_, _| 2.0),
//!     Mat::zeros(1, 1),
//!     0.01,
//! )?;
//! let y = sys.markov(4);
//! assert_eq!((y[0][(0, 0)], y[1][(0, 0)], y[3][(0, 0)]), (0.0, 2.0, 0.5));
//! // The simulated impulse response from rest is the same sequence.
//! let impulse = [1.0, 0.0, 0.0, 0.0];
//! assert_eq!(sys.simulate(&[&impulse], None)[0], vec![0.0, 2.0, 1.0, 0.5]);
//! # Ok::<(), lti::ModelError>(())
//! ```
//!
//! Matrices are [`faer::Mat<f64>`] throughout. The files (data CSV, model JSON) are in the
//! `files` crate.
#![deny(missing_docs)]

pub mod cancel;
pub mod coherence;
pub mod drift;
pub mod eigen;
mod error;
pub mod kernel;
pub mod offsets;
pub mod resample;
pub mod search;
pub mod spikes;
mod statespace;
pub mod threads;
pub mod timing;
mod view;
pub mod zoh;

pub use eigen::Eigen;
pub use error::ModelError;
pub use statespace::{lowest_mode_hz, pole_frequency_damping, StateSpace};
pub use view::{constant_value, with_mapped, IoRecord};

/// Re-export of the matrix type used across fdi's crates.
pub use faer::Mat;
