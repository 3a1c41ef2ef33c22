//! `fdi monitor DETECTOR.json - --stream`: the real-time mode.
//!
//! Reads CSV rows from standard input as they arrive (a header first), and writes to standard
//! output, flushed at once: the header `t,<inputs>`, one residual row per sample from the
//! first with a full history, and each alarm change as a comment line,
//! `# alarm on <name> t=<s> level=<x>` or `# alarm off <name> start=<s> end=<s> peak=<x>`,
//! which CSV readers that skip `#` lines ignore. Memory and work per row are constant. A bad
//! row stops the stream with its line number on standard error (exit 2); everything written
//! before it stays written.

use crate::args::MonitorArgs;
use anyhow::{bail, Context};
use imatrix::alarm::{AlarmChange, AlarmMonitor};
use imatrix::{Detector, ResidualFilter};
use lti::record::{
    csv_error, csv_reader, format_number, is_time_name, parse_field, read_header, RecordError,
    TIME_STEP_TOLERANCE,
};
use std::io::Write;
use std::path::Path;

pub fn run(det: &Detector, args: &MonitorArgs) -> anyhow::Result<()> {
    let stdin = std::io::stdin();
    let source = if args.data.as_os_str() == "-" {
        Path::new("<stdin>").to_owned()
    } else {
        args.data.clone()
    };
    let input: Box<dyn std::io::Read> = if args.data.as_os_str() == "-" {
        Box::new(stdin.lock())
    } else {
        Box::new(
            std::fs::File::open(&args.data).map_err(|source| RecordError::Io {
                path: args.data.clone(),
                source,
            })?,
        )
    };
    let mut rdr = csv_reader(input);
    let header = read_header(&mut rdr, &source)?.ok_or_else(|| RecordError::Empty {
        path: source.clone(),
        what: "the stream is empty",
    })?;
    let find = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| RecordError::MissingChannel {
                path: source.clone(),
                name: name.to_owned(),
                available: header.join(", "),
            })
    };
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
    if tcol.is_none() && args.dt.is_none() {
        bail!(RecordError::NoTime { path: source });
    }
    if let Some(dt) = args.dt {
        if (dt - det.dt).abs() > TIME_STEP_TOLERANCE * det.dt {
            bail!("--dt {dt} s differs from the detector's {} s", det.dt);
        }
    }

    let mut filter = ResidualFilter::new(det);
    let mut alarms = det.calibration.as_ref().map(AlarmMonitor::new);
    let mut found: Vec<Vec<imatrix::alarm::Alarm>> = vec![Vec::new(); det.inputs.len()];
    let out = std::io::stdout();
    let mut out = std::io::BufWriter::new(out.lock());
    writeln!(out, "t,{}", det.inputs.join(","))?;
    out.flush()?;
    let (mut y, mut u) = (vec![0.0; ycols.len()], vec![0.0; ucols.len()]);
    let mut row = csv::StringRecord::new();
    let mut line_buf = String::new();
    let mut num = ryu_buffer();
    let mut k: u64 = 0;
    let mut last_t: Option<f64> = None;
    let result = loop {
        match rdr.read_record(&mut row) {
            Ok(false) => break Ok(()),
            Ok(true) => {}
            Err(e) => break Err(csv_error(e, &source, header.len()).into()),
        }
        let line = row.position().map_or(0, |p| p.line());
        if row.len() != header.len() {
            break Err(RecordError::Ragged {
                path: source.clone(),
                line,
                found: row.len(),
                expected: header.len(),
            }
            .into());
        }
        let parsed = (|| -> Result<f64, RecordError> {
            for (v, &c) in y.iter_mut().zip(&ycols) {
                *v = parse_field(&row[c], &header[c], line, &source)?;
            }
            for (v, &c) in u.iter_mut().zip(&ucols) {
                *v = parse_field(&row[c], &header[c], line, &source)?;
            }
            match (tcol, args.dt) {
                (Some(c), _) => parse_field(&row[c], &header[c], line, &source),
                (None, Some(dt)) => Ok(k as f64 * dt),
                (None, None) => unreachable!("checked above"),
            }
        })();
        let t = match parsed {
            Ok(t) => t,
            Err(e) => break Err(e.into()),
        };
        if let Some(prev) = last_t {
            let step = t - prev;
            if step <= 0.0 || (step - det.dt).abs() > TIME_STEP_TOLERANCE * det.dt {
                break Err(anyhow::anyhow!(
                    "{}: line {line}: time step {step} s from the previous row, the detector's sample time is {} s",
                    source.display(),
                    det.dt
                ));
            }
        }
        last_t = Some(t);
        k += 1;
        if let Some(e) = filter.push(&y, &u) {
            line_buf.clear();
            line_buf.push_str(format_number(&mut num, t));
            for v in e {
                line_buf.push(',');
                line_buf.push_str(format_number(&mut num, *v));
            }
            line_buf.push('\n');
            out.write_all(line_buf.as_bytes())?;
            if let Some(mon) = alarms.as_mut() {
                for change in mon.push(t, e) {
                    match *change {
                        AlarmChange::On { actuator, t, level } => writeln!(
                            out,
                            "# alarm on {} t={} level={:.6e}",
                            det.inputs[actuator], t, level
                        )?,
                        AlarmChange::Off { actuator, alarm } => {
                            found[actuator].push(alarm);
                            writeln!(
                                out,
                                "# alarm off {} start={} end={} peak={:.6e}",
                                det.inputs[actuator],
                                alarm.start,
                                alarm.end.unwrap_or(t),
                                alarm.peak
                            )?
                        }
                    }
                }
            }
            out.flush()?;
        }
    };
    out.flush()?;
    if let (Some(mon), Some(cal)) = (&alarms, &det.calibration) {
        for (i, open) in mon.open_alarms().into_iter().enumerate() {
            if let Some(a) = open {
                found[i].push(a);
            }
        }
        if let Some(path) = &args.events {
            // Also on a stopped stream: the alarms up to the bad row are real.
            crate::cmd::monitor::write_events(path, cal, &found)
                .context("writing the events of the stream")?;
        }
    }
    result
}

fn ryu_buffer() -> ryu::Buffer {
    ryu::Buffer::new()
}
