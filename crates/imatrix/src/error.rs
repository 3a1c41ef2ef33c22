use thiserror::Error;

/// Why detection equations cannot be built from a model.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum SynthesisError {
    /// Fewer outputs than actuators: the existence condition `p (q - r + 1) >= ...` (Eq. 12)
    /// cannot hold for any horizon.
    #[error("the model has q = {q} outputs and r = {r} actuators; isolating every actuator needs at least as many sensors as actuators (q >= r, Eq. 12)")]
    TooFewOutputs {
        /// Outputs.
        q: usize,
        /// Inputs.
        r: usize,
    },
    /// The horizon asked for is too short for the interaction matrix to exist.
    #[error("horizon p = {p} is too short for n = {n}, q = {q}, r = {r} ({variant} variant needs {condition}); use --horizon {minimal} or more")]
    InfeasibleHorizon {
        /// Horizon asked for.
        p: usize,
        /// Smallest feasible horizon.
        minimal: usize,
        /// States.
        n: usize,
        /// Outputs.
        q: usize,
        /// Inputs.
        r: usize,
        /// `displacement` or `acceleration`.
        variant: &'static str,
        /// The condition, as text.
        condition: &'static str,
    },
    /// Actuator `name`'s influence lies in the span of the others' (`C B_i` or `D_i` in the
    /// span of the other columns, Eq. 14): no output combination sees it alone.
    #[error("actuator {name:?} cannot be isolated: its direct influence ({what}) lies in the span of the other actuators' (what remains after projecting them out is {ratio:.1e} of it); add a sensor that sees it differently, or drop an actuator")]
    NotIsolable {
        /// The actuator's input name.
        name: String,
        /// `C B_i` or `D_i`.
        what: &'static str,
        /// Norm of the projected column over the norm of the column.
        ratio: f64,
    },
    /// A parameter is out of range.
    #[error("invalid synthesis parameter: {0}")]
    BadParameter(String),
    /// The SVD did not converge (a numerical failure, not a property of the model).
    #[error("the singular value decomposition of the {rows}x{cols} interaction system for actuator {name:?} did not converge")]
    Svd {
        /// Actuator.
        name: String,
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
    },
}
