//! The paper's test beds, as models and simulated records.
//!
//! - [`smd`]: the three-mass spring-mass-damper system of Section III (method.md section 4)
//!   and the failure profile of Fig. 2.
//! - [`truss`]: the cantilevered eight-bay truss of Section IV (method.md section 7).
//! - [`faults`]: failure intervals and what a failed actuator does.
//! - [`signals`]: seeded random commanded inputs and measurement noise.
//! - [`random`]: seeded random systems for tests and benchmarks.
#![deny(missing_docs)]

pub mod faults;
pub mod random;
pub mod signals;
pub mod smd;
pub mod truss;
