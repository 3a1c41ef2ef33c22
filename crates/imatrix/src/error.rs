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
    #[error("horizon p = {p} is too short for n = {n}, q = {q}, r = {r} ({variant} variant needs {condition}): the smallest feasible horizon is {minimal}")]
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
    /// The horizon needs an interaction system larger than the limit
    /// ([`crate::SynthesisParams::max_system_entries`]).
    #[error("horizon p = {p} needs an interaction system of {} entries per actuator (Eq. 9), above the limit of {limit}; {}", entries.map_or("more than 2^64".to_string(), |e| e.to_string()), largest.map_or("even the smallest feasible horizon exceeds it: the model has too many states or channels for this machine".to_string(), |l| format!("the largest horizon within it is {l}")))]
    TooLarge {
        /// Horizon asked for.
        p: usize,
        /// Entries it needs (`None`: more than `usize` holds).
        entries: Option<usize>,
        /// The limit.
        limit: usize,
        /// The largest feasible horizon within the limit, if any.
        largest: Option<usize>,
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
