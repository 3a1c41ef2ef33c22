//! `fdi monitor`.

use crate::args::MonitorArgs;
use anyhow::{bail, Context};
use imatrix::Detector;
use lti::record::{Record, TIME_STEP_TOLERANCE};
use std::path::Path;

pub fn run(args: &MonitorArgs) -> anyhow::Result<()> {
    let det = Detector::read(&args.detector)?;
    let mut wanted = det.outputs.clone();
    wanted.extend(det.inputs.iter().cloned());
    let rec = Record::read_csv_channels(&args.data, Some(&wanted))?;
    let out = residuals(&det, &rec, args.dt)?;
    write(&args.out, &det, &out)?;
    crate::report::monitor(&det, &out.residuals);
    eprintln!("wrote {} ({} rows)", args.out.display(), out.time.len());
    Ok(())
}

/// Residuals of a record with their times.
pub struct Residuals {
    /// Time of each residual sample (`t0 + p dt` first).
    pub time: Vec<f64>,
    /// One vector per actuator.
    pub residuals: Vec<Vec<f64>>,
}

/// Finds the detector's channels in the record, checks the sample time, runs the filter.
pub fn residuals(det: &Detector, rec: &Record, dt: Option<f64>) -> anyhow::Result<Residuals> {
    let (dt, t0) = rec.timing(dt)?;
    if (dt - det.dt).abs() > TIME_STEP_TOLERANCE * det.dt {
        bail!(
            "{}: sample time {dt} s differs from the detector's {} s; the equations hold at the sample time they were built for (resample the data or identify at this rate)",
            rec.source.display(),
            det.dt
        );
    }
    let y = rec.channels(&det.outputs)?;
    let u = rec.channels(&det.inputs)?;
    let residuals = imatrix::residuals(det, &y, &u)
        .with_context(|| format!("monitoring {}", rec.source.display()))?;
    let p = det.horizon;
    let time = (p..rec.len())
        .map(|k| match &rec.time {
            Some(t) => t[k],
            None => t0 + k as f64 * dt,
        })
        .collect();
    Ok(Residuals { time, residuals })
}

/// Writes the residuals CSV: `t,<input 1>,<input 2>,...`.
pub fn write(path: &Path, det: &Detector, res: &Residuals) -> anyhow::Result<()> {
    let mut header = vec!["t".to_string()];
    header.extend(det.inputs.iter().cloned());
    let mut cols: Vec<&[f64]> = vec![&res.time];
    cols.extend(res.residuals.iter().map(Vec::as_slice));
    lti::record::write_csv(path, &header, &cols)
        .with_context(|| format!("writing {}", path.display()))
}
