//! The integration tests of `fdi-cli`: the command line, end to end (each case runs the `fdi`
//! binary). One binary, so that they link once and their cases run side by side (`cargo test -p
//! fdi-cli --test main NAME`).

mod cli;
mod cli_reference;
mod common;
mod delivered;
mod design;
mod drift;
mod identify;
mod limits;
mod offsets;
mod real_records;
mod robustness;
mod sensor_checks;
mod sensors;
mod threads;
mod time_steps;
