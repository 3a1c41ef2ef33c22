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

/// The one value a channel holds over every sample of every record (its records' pieces in
/// turn), `None` where it varies or has no samples: a dead, disconnected or stuck channel.
pub fn constant_value<'a>(pieces: impl IntoIterator<Item = &'a [f64]>) -> Option<f64> {
    let mut samples = pieces.into_iter().flatten();
    let &first = samples.next()?;
    samples.all(|&v| v == first).then_some(first)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_channel_is_constant_only_if_every_piece_holds_one_value() {
        let (a, b, c) = ([0.5, 0.5], [0.5], [0.5, 0.25]);
        assert_eq!(constant_value([&a[..], &b[..]]), Some(0.5));
        assert_eq!(constant_value([&a[..], &c[..]]), None);
        assert_eq!(constant_value([&[0.0, -0.0][..]]), Some(0.0));
        assert_eq!(constant_value([&[][..]]), None);
        assert_eq!(constant_value([&[f64::NAN, f64::NAN][..]]), None);
    }
}
