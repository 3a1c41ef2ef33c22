//! Reading and writing the files that several subcommands share.

use anyhow::{bail, Context};
use files::record::{Record, TIME_STEP_TOLERANCE};
use monitoring::monitor::Events;
use monitoring::Detector;
use std::path::{Path, PathBuf};

/// The input and output channels of one record.
type Channels<'a> = (Vec<&'a [f64]>, Vec<&'a [f64]>);

/// Reads the `inputs` and `outputs` channels of records that must share one sample time
/// (identification and design data), and that sample time.
pub fn read_records(
    paths: &[PathBuf],
    inputs: &[String],
    outputs: &[String],
    columns: Option<&[String]>,
    dt: Option<f64>,
) -> anyhow::Result<(Vec<Record>, f64)> {
    let mut wanted = inputs.to_vec();
    wanted.extend(outputs.iter().cloned());
    for (k, name) in wanted.iter().enumerate() {
        if wanted[..k].contains(name) {
            bail!("channel {name:?} is named twice in --inputs/--outputs; each channel is an input or an output, once");
        }
    }
    let mut records = Vec::with_capacity(paths.len());
    let mut first: Option<(f64, &Path)> = None;
    for path in paths {
        let rec = Record::read_any(path, Some(&wanted), columns)?;
        let (step, _) = rec.timing(dt)?;
        match first {
            None => first = Some((step, path)),
            Some((f, first_path)) if (step - f).abs() > TIME_STEP_TOLERANCE * f => bail!(
                "{}: sample time {step} s differs from {}'s {f} s; records used together need one sample time",
                path.display(),
                first_path.display()
            ),
            Some(_) => {}
        }
        records.push(rec);
    }
    let Some((dt, _)) = first else {
        bail!("no records given")
    };
    Ok((records, dt))
}

/// Reads the records as [`read_records`] does and hands `job` their input/output channels
/// and sample time.
pub fn with_records<T>(
    paths: &[PathBuf],
    inputs: &[String],
    outputs: &[String],
    columns: Option<&[String]>,
    dt: Option<f64>,
    job: impl FnOnce(&[lti::IoRecord<'_>], f64) -> anyhow::Result<T>,
) -> anyhow::Result<T> {
    let (records, dt) = read_records(paths, inputs, outputs, columns, dt)?;
    let chans: Vec<Channels> = records
        .iter()
        .map(|rec| Ok((rec.channels(inputs)?, rec.channels(outputs)?)))
        .collect::<Result<_, files::record::RecordError>>()?;
    let io: Vec<lti::IoRecord> = chans
        .iter()
        .map(|(u, y)| lti::IoRecord {
            inputs: u,
            outputs: y,
        })
        .collect();
    job(&io, dt)
}

/// Writes a model file with the identification's metadata and the records it came from.
pub fn write_model(path: &Path, id: &sysid::Identified, records: &[PathBuf]) -> anyhow::Result<()> {
    let mut file = id.model_file();
    file.extra.insert(
        "records".into(),
        serde_json::json!(records
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()),
    );
    file.write(path)?;
    eprintln!("wrote {}", path.display());
    Ok(())
}

/// Reads the detector's channels (and the time column) of a data CSV or MAT file.
pub fn read_for(det: &Detector, path: &Path, columns: Option<&[String]>) -> anyhow::Result<Record> {
    read_channels(&det.outputs, &det.inputs, path, columns)
}

/// Reads the named output and input channels (and the time column) of a data CSV or MAT file.
pub fn read_channels(
    outputs: &[String],
    inputs: &[String],
    path: &Path,
    columns: Option<&[String]>,
) -> anyhow::Result<Record> {
    let wanted: Vec<String> = outputs.iter().chain(inputs).cloned().collect();
    Ok(Record::read_any(path, Some(&wanted), columns)?)
}

/// Writes the events file (atomically).
pub fn write_events(path: &Path, events: &Events) -> anyhow::Result<()> {
    files::atomic::write_string(path, &events.to_json())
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
    files::record::write_csv(path, &header, &cols)
        .with_context(|| format!("writing {}", path.display()))
}

/// Writes the delivered-fraction CSV: `t,<input>,<input>_lo,<input>_hi,...`, the estimate over
/// the longest full window ending at each sample and its 95% interval; empty fields until a
/// window is full.
pub fn write_delivered(
    path: &Path,
    det: &Detector,
    time: &[f64],
    delivered: &[Vec<Option<monitoring::delivered::Estimate>>],
) -> anyhow::Result<()> {
    let mut header = vec!["t".to_string()];
    let mut cols: Vec<Vec<f64>> = Vec::with_capacity(3 * det.inputs.len());
    for (name, est) in det.inputs.iter().zip(delivered) {
        header.extend([name.clone(), format!("{name}_lo"), format!("{name}_hi")]);
        let pick = |f: fn(&monitoring::delivered::Estimate) -> f64| {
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
    files::record::write_csv(path, &header, &refs)
        .with_context(|| format!("writing {}", path.display()))
}
