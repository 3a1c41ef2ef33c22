//! The use cases of fdi, written once for every front end (the `fdi` command line and the
//! Python package): each is one function with an options struct, returning typed results and
//! typed problems. The front ends parse their arguments, read and write files, and word the
//! problems in their own vocabulary (flags for the command line, keywords for Python): no
//! message of this crate names a flag, a keyword or a command.
//!
//! - [`scenario::simulate`]: a test bed's record with its faults, sensor faults, noise and
//!   truth, as `fdi simulate` and `fdi.simulate` write it.
//! - [`detector::build`]: synthesis (Eq. 9-28), the leave-one-sensor-out banks, calibration
//!   on healthy records and the checks, as `fdi synthesize`, `fdi design`, `fdi demo` and
//!   `fdi.synthesize` / `Detector.calibrate` / `fdi.design` all need it.
//! - [`report::report`]: an error with its causes, each said once, as both front ends print
//!   it.
//!
//! Identification (`sysid::identify`), the design search (`design::design`, which ends in
//! [`detector::build`]) and monitoring ([`monitoring::monitor`]) are single functions already,
//! called by both front ends.
#![deny(missing_docs)]

pub mod detector;
pub mod report;
pub mod scenario;
