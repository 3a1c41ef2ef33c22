//! Row-by-row monitoring: the real-time mode (`fdi monitor DETECTOR.json - --stream`) and
//! the bounded-memory batch mode of `fdi monitor` share this loop.
//!
//! Rows are read as they arrive (a header first). For each sample from the first with a full
//! history it writes one residual row (`t,<inputs>`) and, with a calibrated detector, each
//! alarm change as a comment line, `# alarm on <name> t=<s> level=<x>` or
//! `# alarm off <name> start=<s> end=<s> peak=<x>`, which CSV readers that skip `#` lines
//! ignore (batch files get no comment lines: their alarms go to `--events`). Memory and work
//! per row are constant. A bad row stops the loop with its line number; in the real-time
//! mode everything written before it stays written.

use crate::args::MonitorArgs;
use anyhow::{bail, Context};
use imatrix::alarm::{Alarm, AlarmChange, AlarmMonitor};
use imatrix::{Detector, ResidualFilter};
use lti::record::{
    csv_error, csv_reader, format_number, header_column, is_time_name, parse_field, read_header,
    RecordError, TIME_STEP_TOLERANCE,
};
use std::io::Write;
use std::path::{Path, PathBuf};

/// What a pass over the rows saw.
#[derive(Debug, Default)]
pub struct Outcome {
    /// Residual rows written.
    pub rows: usize,
    /// Per actuator: sum of squares of the residual.
    pub sum_sq: Vec<f64>,
    /// Per actuator: largest |e|.
    pub max_abs: Vec<f64>,
    /// Per actuator: the alarms (with a calibrated detector), open ones last with no end.
    pub alarms: Vec<Vec<Alarm>>,
}

/// How the loop writes.
pub struct Sink<'a> {
    /// Where the residual rows go.
    pub out: &'a mut dyn Write,
    /// Flush after every row (real time).
    pub flush_each_row: bool,
    /// Write alarm changes as `# alarm` lines.
    pub alarm_lines: bool,
}

/// Runs the detector over CSV rows from `input`; `source` names it in messages.
pub fn process(
    det: &Detector,
    input: impl std::io::Read,
    source: &Path,
    dt: Option<f64>,
    sink: &mut Sink<'_>,
    outcome: &mut Outcome,
) -> anyhow::Result<()> {
    let mut rdr = csv_reader(input);
    let header = read_header(&mut rdr, source)?.ok_or_else(|| RecordError::Empty {
        path: source.to_owned(),
        what: "the file is empty",
    })?;
    let find = |name: &str| header_column(&header, name, source);
    let ycols = det
        .outputs
        .iter()
        .map(|n| find(n))
        .collect::<Result<Vec<_>, _>>()?;
    let ucols = det
        .inputs
        .iter()
        .map(|n| find(n))
        .collect::<Result<Vec<_>, _>>()?;
    let tcol = header.iter().position(|h| is_time_name(h));
    if let Some(dt) = dt {
        if !(dt.is_finite() && dt > 0.0) {
            bail!(RecordError::BadDt(dt));
        }
        if (dt - det.dt).abs() > TIME_STEP_TOLERANCE * det.dt {
            bail!("--dt {dt} s differs from the detector's {} s; the equations hold at the sample time they were built for", det.dt);
        }
    }
    if tcol.is_none() && dt.is_none() {
        bail!(RecordError::NoTime {
            path: source.to_owned()
        });
    }
    let r = det.inputs.len();
    outcome.sum_sq = vec![0.0; r];
    outcome.max_abs = vec![0.0; r];
    outcome.alarms = vec![Vec::new(); r];
    let mut filter = ResidualFilter::new(det);
    let mut monitor = det.calibration.as_ref().map(AlarmMonitor::new);
    writeln!(sink.out, "t,{}", det.inputs.join(","))?;
    if sink.flush_each_row {
        sink.out.flush()?;
    }
    let (mut y, mut u) = (vec![0.0; ycols.len()], vec![0.0; ucols.len()]);
    let mut row = csv::StringRecord::new();
    let mut line_buf = String::new();
    let mut num = ryu::Buffer::new();
    let mut k: u64 = 0;
    let mut last_t: Option<f64> = None;
    let step = dt.unwrap_or(det.dt);
    loop {
        match rdr.read_record(&mut row) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => return Err(csv_error(e, source, header.len()).into()),
        }
        let line = row.position().map_or(0, |p| p.line());
        if row.len() != header.len() {
            return Err(RecordError::Ragged {
                path: source.to_owned(),
                line,
                found: row.len(),
                expected: header.len(),
            }
            .into());
        }
        for (v, &c) in y.iter_mut().zip(&ycols) {
            *v = parse_field(&row[c], &header[c], line, source)?;
        }
        for (v, &c) in u.iter_mut().zip(&ucols) {
            *v = parse_field(&row[c], &header[c], line, source)?;
        }
        let t = match tcol {
            Some(c) => parse_field(&row[c], &header[c], line, source)?,
            None => k as f64 * step,
        };
        if let Some(prev) = last_t {
            let dt_row = t - prev;
            if dt_row <= 0.0 {
                bail!(RecordError::TimeNotIncreasing {
                    path: source.to_owned(),
                    line,
                    time: t,
                    previous: prev
                });
            }
            if (dt_row - det.dt).abs() > TIME_STEP_TOLERANCE * det.dt {
                bail!(
                    "{}: line {line}: time step {dt_row} s from the previous row, but the detector's sample time is {} s (tolerance {TIME_STEP_TOLERANCE} of it); resample the data or identify at this rate",
                    source.display(),
                    det.dt
                );
            }
        }
        last_t = Some(t);
        k += 1;
        let Some(e) = filter.push(&y, &u) else {
            continue;
        };
        line_buf.clear();
        line_buf.push_str(format_number(&mut num, t));
        for (i, v) in e.iter().enumerate() {
            line_buf.push(',');
            line_buf.push_str(format_number(&mut num, *v));
            outcome.sum_sq[i] += v * v;
            outcome.max_abs[i] = outcome.max_abs[i].max(v.abs());
        }
        line_buf.push('\n');
        sink.out.write_all(line_buf.as_bytes())?;
        outcome.rows += 1;
        if let Some(mon) = monitor.as_mut() {
            for change in mon.push(t, e) {
                match *change {
                    AlarmChange::On { actuator, t, level } => {
                        if sink.alarm_lines {
                            writeln!(
                                sink.out,
                                "# alarm on {} t={} level={:.6e}",
                                det.inputs[actuator], t, level
                            )?;
                        }
                    }
                    AlarmChange::Off { actuator, alarm } => {
                        outcome.alarms[actuator].push(alarm);
                        if sink.alarm_lines {
                            let end = alarm.end.unwrap_or(t);
                            writeln!(
                                sink.out,
                                "# alarm off {} start={} end={} peak={:.6e}",
                                det.inputs[actuator], alarm.start, end, alarm.peak
                            )?;
                        }
                    }
                }
            }
        }
        if sink.flush_each_row {
            sink.out.flush()?;
        }
    }
    if let Some(mon) = &monitor {
        for (i, open) in mon.open_alarms().into_iter().enumerate() {
            if let Some(a) = open {
                outcome.alarms[i].push(a);
            }
        }
    }
    if k == 0 {
        bail!(RecordError::Empty {
            path: source.to_owned(),
            what: "the file has a header but no data rows"
        });
    }
    if outcome.rows == 0 {
        bail!(RecordError::TooShort {
            path: source.to_owned(),
            found: k as usize,
            needed: det.horizon + 1,
            why: format!(
                "horizon p = {} needs p + 1 samples for one residual",
                det.horizon
            ),
        });
    }
    Ok(())
}

/// The real-time mode.
pub fn run(det: &Detector, args: &MonitorArgs) -> anyhow::Result<()> {
    let (source, input): (PathBuf, Box<dyn std::io::Read>) = if args.data.as_os_str() == "-" {
        ("<stdin>".into(), Box::new(std::io::stdin().lock()))
    } else {
        let f = std::fs::File::open(&args.data).map_err(|source| RecordError::Io {
            path: args.data.clone(),
            source,
        })?;
        (args.data.clone(), Box::new(f))
    };
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let mut outcome = Outcome::default();
    let result = process(
        det,
        input,
        &source,
        args.dt,
        &mut Sink {
            out: &mut out,
            flush_each_row: true,
            alarm_lines: true,
        },
        &mut outcome,
    );
    out.flush()?;
    if let (Some(path), Some(cal)) = (&args.events, &det.calibration) {
        // Also for a stream stopped by a bad row: the alarms up to it are real.
        crate::cmd::monitor::write_events(path, cal, &outcome.alarms)
            .context("writing the events of the stream")?;
    }
    result
}
