use thiserror::Error;

/// What is wrong with a state-space model's matrices, sample time or channel names.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum ModelError {
    /// A matrix does not have the shape the model's dimensions require.
    #[error("matrix `{name}` is {rows}x{cols}, expected {expected_rows}x{expected_cols} ({why})")]
    Shape {
        /// `a`, `b`, `c` or `d`.
        name: &'static str,
        /// Rows found.
        rows: usize,
        /// Columns found.
        cols: usize,
        /// Rows expected.
        expected_rows: usize,
        /// Columns expected.
        expected_cols: usize,
        /// Where the expectation comes from.
        why: &'static str,
    },
    /// A matrix entry is NaN or infinite.
    #[error("matrix `{name}` has a non-finite entry ({value}) at row {row}, column {col}")]
    NonFinite {
        /// `a`, `b`, `c` or `d`.
        name: &'static str,
        /// Row, 0-based.
        row: usize,
        /// Column, 0-based.
        col: usize,
        /// The offending value.
        value: f64,
    },
    /// The sample time is not a positive finite number.
    #[error("sample time dt = {0} is not a positive finite number of seconds")]
    BadSampleTime(f64),
    /// Two channels share a name, or a name is empty.
    #[error(
        "{kind} channel name {name:?} is {problem}; every channel needs a distinct, non-empty name"
    )]
    BadName {
        /// `input` or `output`.
        kind: &'static str,
        /// The name.
        name: String,
        /// `empty` or `duplicated`.
        problem: &'static str,
    },
    /// The model has no inputs or no outputs.
    #[error("the model has {inputs} inputs and {outputs} outputs; it needs at least one of each")]
    Empty {
        /// Number of inputs.
        inputs: usize,
        /// Number of outputs.
        outputs: usize,
    },
}
