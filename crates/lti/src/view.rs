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

/// Runs `f` on the records with every channel mapped by `map` (each record's inputs, then its
/// outputs, channel by channel): the records decimated, or their offsets removed, without
/// the caller keeping the copies. `map` is given the record's index, the channel's index
/// (inputs `0..r`, then outputs `r..r + q`) and the channel.
pub fn with_mapped<T>(
    io: &[IoRecord<'_>],
    map: impl Fn(usize, usize, &[f64]) -> Vec<f64>,
    f: impl FnOnce(&[IoRecord<'_>]) -> T,
) -> T {
    // Per record, its inputs and its outputs.
    type Channels<T> = (Vec<T>, Vec<T>);
    let owned: Vec<Channels<Vec<f64>>> = io
        .iter()
        .enumerate()
        .map(|(k, r)| {
            let ni = r.inputs.len();
            (
                r.inputs
                    .iter()
                    .enumerate()
                    .map(|(j, c)| map(k, j, c))
                    .collect(),
                r.outputs
                    .iter()
                    .enumerate()
                    .map(|(j, c)| map(k, ni + j, c))
                    .collect(),
            )
        })
        .collect();
    let refs: Vec<Channels<&[f64]>> = owned
        .iter()
        .map(|(u, y)| {
            (
                u.iter().map(Vec::as_slice).collect(),
                y.iter().map(Vec::as_slice).collect(),
            )
        })
        .collect();
    let records: Vec<IoRecord<'_>> = refs
        .iter()
        .map(|(u, y)| IoRecord {
            inputs: u,
            outputs: y,
        })
        .collect();
    f(&records)
}
