//! The integration tests of `monitoring`: the monitor on random systems (batch and sample by
//! sample, sensor banks) and the detector file. One binary (`cargo test -p monitoring --test
//! main NAME`).

mod detector_file;
mod monitor;
