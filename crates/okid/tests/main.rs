//! The integration tests of `okid`: OKID on simulated records. One binary, so that they link
//! once and their cases run side by side (`cargo test -p okid --test main NAME`).

mod initial_state;
mod round_trip;
mod spectral;
