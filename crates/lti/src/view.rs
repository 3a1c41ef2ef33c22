//! The record view every stage takes: borrowed channels of one input/output record.

/// One input/output record: `inputs[j]` and `outputs[c]` are channels of equal length,
/// borrowed from wherever the record lives (a parsed file, numpy arrays, a slice of a longer
/// record).
#[derive(Debug, Clone, Copy)]
pub struct IoRecord<'a> {
    /// Input channels (`r` of them).
    pub inputs: &'a [&'a [f64]],
    /// Output channels (`q` of them).
    pub outputs: &'a [&'a [f64]],
}
