//! `fdi monitor`.

use crate::args::MonitorArgs;
use anyhow::{bail, Context};
use imatrix::Detector;
use lti::record::{Record, TIME_STEP_TOLERANCE};
use std::path::Path;

pub fn run(args: &MonitorArgs) -> anyhow::Result<()> {
    let det = Detector::read(&args.detector)?;
    if args.events.is_some() && det.calibration.is_none() {
        bail!(
            "{}: the detector has no alarm thresholds, so --events has nothing to decide with; make it with `fdi synthesize MODEL.json --calibrate HEALTHY.csv ...`",
            args.detector.display()
        );
    }
    if args.stream {
        return crate::cmd::stream::run(&det, args);
    }
    let Some(out_path) = &args.out else {
        bail!("--out RESIDUALS.csv is required (or --stream)")
    };
    let is_mat = args
        .data
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("mat"));
    if args.plot.is_none() && args.truth.is_none() && !is_mat && args.columns.is_none() {
        return bounded(&det, args, out_path);
    }
    if let Some(plot) = &args.plot {
        // Check the extension before any work is written.
        crate::plot::check_extension(plot)?;
    }
    let faults = match &args.truth {
        Some(path) => read_truth(path, &det)?,
        None => Vec::new(),
    };
    let rec = read_for(&det, &args.data, args.columns.as_deref())?;
    let out = residuals(&det, &rec, args.dt)?;
    let found = det
        .calibration
        .as_ref()
        .map(|cal| imatrix::alarm::alarms(cal, &out.time, &out.residuals));
    write(out_path, &det, &out)?;
    if let (Some(path), Some(cal), Some(found)) = (&args.events, &det.calibration, &found) {
        write_events(path, cal, found)?;
    }
    let alarm_bands: Vec<(usize, f64, f64)> = found
        .iter()
        .flat_map(|f| {
            f.iter().enumerate().flat_map(|(i, list)| {
                list.iter()
                    .map(move |a| (i, a.start, a.end.unwrap_or(f64::INFINITY)))
            })
        })
        .map(|(i, a, b)| (i, a, b.min(out.time.last().copied().unwrap_or(a))))
        .collect();
    let levels = det
        .calibration
        .as_ref()
        .map(|cal| imatrix::alarm::levels(cal, &out.residuals));
    let thresholds: Option<Vec<f64>> = det
        .calibration
        .as_ref()
        .map(|cal| cal.actuators.iter().map(|a| a.threshold).collect());
    if let Some(plot) = &args.plot {
        let name = |p: &Path| {
            p.file_name().map_or_else(
                || p.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            )
        };
        let title = format!(
            "residuals of {} (detector {})",
            name(&args.data),
            name(&args.detector)
        );
        crate::plot::residuals(
            plot,
            &crate::plot::ResidualPlot {
                title: &title,
                y_label: "residual (output units)",
                time: &out.time,
                residuals: &out.residuals,
                names: &det.inputs,
                shaded: &faults
                    .iter()
                    .map(|f| (f.actuator, f.start, f.end))
                    .collect::<Vec<_>>(),
                alarms: &alarm_bands,
                statistic: levels
                    .as_ref()
                    .zip(thresholds.as_ref())
                    .map(|(l, t)| (l.as_slice(), t.as_slice())),
            },
        )?;
    }
    let stats: Vec<(f64, f64)> = out
        .residuals
        .iter()
        .map(|e| {
            (
                testbeds::signals::rms(e),
                e.iter().fold(0.0f64, |m, v| m.max(v.abs())),
            )
        })
        .collect();
    crate::report::monitor(&det, &stats);
    if let (Some(cal), Some(found)) = (&det.calibration, &found) {
        crate::report::alarms(cal, found);
    }
    if args.truth.is_some() {
        crate::report::against_truth(&det, &out.time, &out.residuals, &faults);
    }
    eprintln!("wrote {} ({} rows)", out_path.display(), out.time.len());
    Ok(())
}

/// `fdi monitor` without a plot or truth: one pass over the rows, memory independent of the
/// record's length, residuals written to a temporary file renamed when complete.
fn bounded(det: &Detector, args: &MonitorArgs, out_path: &Path) -> anyhow::Result<()> {
    let file = std::fs::File::open(&args.data).map_err(|source| lti::record::RecordError::Io {
        path: args.data.clone(),
        source,
    })?;
    let size = file.metadata().map(|m| m.len()).unwrap_or(0);
    let bar = crate::progress::bytes(size, "monitoring");
    let file = bar.wrap_read(file);
    let mut outcome = crate::cmd::stream::Outcome::default();
    lti::atomic::write_with(out_path, |w| -> anyhow::Result<()> {
        let mut sink = crate::cmd::stream::Sink {
            out: w,
            flush_each_row: false,
            alarm_lines: false,
        };
        crate::cmd::stream::process(
            det,
            std::io::BufReader::with_capacity(1 << 16, file),
            &args.data,
            args.dt,
            &mut sink,
            &mut outcome,
        )
    })?;
    bar.finish_and_clear();
    if let (Some(path), Some(cal)) = (&args.events, &det.calibration) {
        write_events(path, cal, &outcome.alarms)?;
    }
    let stats: Vec<(f64, f64)> = outcome
        .sum_sq
        .iter()
        .zip(&outcome.max_abs)
        .map(|(s, m)| ((s / outcome.rows.max(1) as f64).sqrt(), *m))
        .collect();
    crate::report::monitor(det, &stats);
    if let Some(cal) = &det.calibration {
        crate::report::alarms(cal, &outcome.alarms);
    }
    eprintln!("wrote {} ({} rows)", out_path.display(), outcome.rows);
    Ok(())
}

/// Reads the detector's channels (and the time column) of a data CSV or MAT file.
pub fn read_for(det: &Detector, path: &Path, columns: Option<&[String]>) -> anyhow::Result<Record> {
    let mut wanted = det.outputs.clone();
    wanted.extend(det.inputs.iter().cloned());
    Ok(Record::read_any(path, Some(&wanted), columns)?)
}

/// Writes the events file, keys in this order:
/// `{"actuators": [{"name", "threshold", "alarms": [{"start", "end", "peak"}]}]}`
/// (`end` is null for an alarm still on at the end of the record).
pub fn write_events(
    path: &Path,
    cal: &imatrix::alarm::Calibration,
    alarms: &[Vec<imatrix::alarm::Alarm>],
) -> anyhow::Result<()> {
    #[derive(serde::Serialize)]
    struct Events<'a> {
        actuators: Vec<Actuator<'a>>,
    }
    #[derive(serde::Serialize)]
    struct Actuator<'a> {
        name: &'a str,
        threshold: f64,
        alarms: &'a [imatrix::alarm::Alarm],
    }
    let events = Events {
        actuators: cal
            .actuators
            .iter()
            .zip(alarms)
            .map(|(a, list)| Actuator {
                name: &a.name,
                threshold: a.threshold,
                alarms: list,
            })
            .collect(),
    };
    let text = serde_json::to_string_pretty(&events)? + "\n";
    lti::atomic::write_string(path, &text).with_context(|| format!("writing {}", path.display()))
}

/// The fault intervals of a truth file, by the detector's input names.
fn read_truth(path: &Path, det: &Detector) -> anyhow::Result<Vec<testbeds::faults::FaultInterval>> {
    #[derive(serde::Deserialize)]
    struct Fault {
        actuator: String,
        start: f64,
        end: f64,
    }
    #[derive(serde::Deserialize)]
    struct Truth {
        faults: Vec<Fault>,
    }
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let truth: Truth = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a truth file (expected {{\"faults\": [{{\"actuator\", \"start\", \"end\"}}]}})", path.display()))?;
    truth
        .faults
        .into_iter()
        .map(|f| match det.inputs.iter().position(|n| *n == f.actuator) {
            Some(actuator) if f.start.is_finite() && f.end.is_finite() => {
                Ok(testbeds::faults::FaultInterval {
                    actuator,
                    start: f.start,
                    end: f.end,
                })
            }
            Some(_) => bail!(
                "{}: fault of {:?} has a non-finite start or end",
                path.display(),
                f.actuator
            ),
            None => bail!(
                "{}: fault of {:?}, which is not one of the detector's inputs ({})",
                path.display(),
                f.actuator,
                det.inputs.join(", ")
            ),
        })
        .collect()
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
