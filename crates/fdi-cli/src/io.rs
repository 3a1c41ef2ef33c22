//! Reading and writing the files that several subcommands share.

use anyhow::Context;
use imatrix::monitor::Events;
use imatrix::Detector;
use lti::record::Record;
use std::path::Path;

/// Reads the detector's channels (and the time column) of a data CSV or MAT file.
pub fn read_for(det: &Detector, path: &Path, columns: Option<&[String]>) -> anyhow::Result<Record> {
    let mut wanted = det.outputs.clone();
    wanted.extend(det.inputs.iter().cloned());
    Ok(Record::read_any(path, Some(&wanted), columns)?)
}

/// Writes the events file (atomically).
pub fn write_events(path: &Path, events: &Events) -> anyhow::Result<()> {
    lti::atomic::write_string(path, &events.to_json())
        .with_context(|| format!("writing {}", path.display()))
}

/// Writes the residuals CSV: `t,<input 1>,<input 2>,...` (atomically).
pub fn write_residuals(
    path: &Path,
    det: &Detector,
    time: &[f64],
    residuals: &[Vec<f64>],
) -> anyhow::Result<()> {
    let mut header = vec!["t".to_string()];
    header.extend(det.inputs.iter().cloned());
    let mut cols: Vec<&[f64]> = vec![time];
    cols.extend(residuals.iter().map(Vec::as_slice));
    lti::record::write_csv(path, &header, &cols)
        .with_context(|| format!("writing {}", path.display()))
}

/// Writes the delivered-fraction CSV: `t,<input>,<input>_lo,<input>_hi,...`, the estimate over
/// the longest full window ending at each sample and its 95% interval; empty fields until a
/// window is full.
pub fn write_delivered(
    path: &Path,
    det: &Detector,
    time: &[f64],
    delivered: &[Vec<Option<imatrix::delivered::Estimate>>],
) -> anyhow::Result<()> {
    let mut header = vec!["t".to_string()];
    let mut cols: Vec<Vec<f64>> = Vec::with_capacity(3 * det.inputs.len());
    for (name, est) in det.inputs.iter().zip(delivered) {
        header.extend([name.clone(), format!("{name}_lo"), format!("{name}_hi")]);
        let pick = |f: fn(&imatrix::delivered::Estimate) -> f64| {
            est.iter()
                .map(|e| e.as_ref().map_or(f64::NAN, f))
                .collect::<Vec<f64>>()
        };
        cols.push(pick(|e| e.delivered));
        cols.push(pick(|e| e.ci[0]));
        cols.push(pick(|e| e.ci[1]));
    }
    let mut refs: Vec<&[f64]> = vec![time];
    refs.extend(cols.iter().map(Vec::as_slice));
    lti::record::write_csv(path, &header, &refs)
        .with_context(|| format!("writing {}", path.display()))
}
