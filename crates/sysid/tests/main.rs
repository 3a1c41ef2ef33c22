//! The integration tests of `sysid`: the identification chain on the Section III system, the
//! truss and broadband data. One binary, so that they link once and their cases run side by
//! side (`cargo test -p sysid --test main NAME`).

mod alarms;
mod broadband;
mod common;
mod section3;
mod sweep;
mod truss;
