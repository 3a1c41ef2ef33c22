//! fdi's files: what every command reads and writes, apart from the model types of [`lti`].
//!
//! - [`record`]: the data CSV (a header of channel names, one row per sample) and MAT records;
//! - [`model_file`]: the model file (JSON) every fdi command reads and writes;
//! - [`coherence`]: each output's coherence with the inputs, as model and detector files keep it;
//! - [`atomic`]: output files written to a temporary file and renamed when complete.
#![deny(missing_docs)]

pub mod atomic;
pub mod coherence;
pub mod model_file;
pub mod operating_point;
pub mod record;
