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
    input: impl std::io::Read + Send,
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
    writeln!(sink.out, "t,{}", det.inputs.join(","))?;
    if sink.flush_each_row {
        sink.out.flush()?;
    }
    let cols = Columns {
        header,
        ycols,
        ucols,
        tcol,
        step: dt.unwrap_or(det.dt),
    };
    let mut rows = Rows {
        det,
        source,
        filter: ResidualFilter::new(det),
        monitor: det.calibration.as_ref().map(AlarmMonitor::new),
        samples: 0,
        last_t: None,
        line_buf: String::new(),
        num: ryu::Buffer::new(),
        sink,
        outcome,
    };
    if rows.sink.flush_each_row {
        // Real time: each row is written before the next is read.
        let (mut y, mut u) = (vec![0.0; cols.ycols.len()], vec![0.0; cols.ucols.len()]);
        let mut record = csv::StringRecord::new();
        let mut k = 0u64;
        while let Some(line) = cols.read(&mut rdr, &mut record, source)? {
            let t = cols.parse(&record, line, k, source, &mut y, &mut u)?;
            k += 1;
            rows.push(t, &y, &u, line)?;
        }
    } else {
        pipelined(&cols, rdr, source, &mut rows)?;
    }
    rows.finish()
}

/// Rows parsed on one thread while the filter runs on this one (files: nothing waits on a
/// row there), in blocks of this many rows.
const BLOCK: usize = 1024;

/// A block of parsed rows: per row `t`, the outputs, the inputs (`width` values), and its line.
struct Block {
    values: Vec<f64>,
    lines: Vec<u64>,
}

impl Block {
    fn with_width(width: usize) -> Self {
        Self {
            values: Vec::with_capacity(BLOCK * width),
            lines: Vec::with_capacity(BLOCK),
        }
    }
}

/// Reads and parses on a second thread, in blocks sent over a bounded channel (so memory stays
/// bounded), and runs the filter on this one. A bad row ends the blocks with its error, after
/// the rows before it: what they produce is written first, as in the row-by-row loop.
fn pipelined<R: std::io::Read + Send>(
    cols: &Columns,
    mut rdr: csv::Reader<R>,
    source: &Path,
    rows: &mut Rows<'_, '_>,
) -> anyhow::Result<()> {
    let (q, r) = (cols.ycols.len(), cols.ucols.len());
    let width = 1 + q + r;
    std::thread::scope(|scope| -> anyhow::Result<()> {
        let (tx, rx) = std::sync::mpsc::sync_channel::<anyhow::Result<Block>>(8);
        scope.spawn(move || {
            let mut record = csv::StringRecord::new();
            let (mut y, mut u) = (vec![0.0; q], vec![0.0; r]);
            let mut k = 0u64;
            let mut block = Block::with_width(width);
            let mut step = |block: &mut Block| -> anyhow::Result<bool> {
                let Some(line) = cols.read(&mut rdr, &mut record, source)? else {
                    return Ok(false);
                };
                let t = cols.parse(&record, line, k, source, &mut y, &mut u)?;
                k += 1;
                block.values.push(t);
                block.values.extend_from_slice(&y);
                block.values.extend_from_slice(&u);
                block.lines.push(line);
                Ok(true)
            };
            loop {
                let more = step(&mut block);
                let done = !matches!(more, Ok(true));
                if done || block.lines.len() == BLOCK {
                    let full = std::mem::replace(&mut block, Block::with_width(width));
                    // A closed channel means the consumer stopped (an error of its own).
                    if !full.lines.is_empty() && tx.send(Ok(full)).is_err() {
                        return;
                    }
                }
                if done {
                    if let Err(e) = more {
                        let _ = tx.send(Err(e));
                    }
                    return;
                }
            }
        });
        for block in rx {
            let block = block?;
            for (row, &line) in block.values.chunks_exact(width).zip(&block.lines) {
                rows.push(row[0], &row[1..1 + q], &row[1 + q..], line)?;
            }
        }
        Ok(())
    })
}

/// Where the detector's channels are in each row, and the sample time for files without a
/// time column.
struct Columns {
    header: Vec<String>,
    ycols: Vec<usize>,
    ucols: Vec<usize>,
    tcol: Option<usize>,
    step: f64,
}

impl Columns {
    /// The next record and its line, `None` at the end.
    fn read<R: std::io::Read>(
        &self,
        rdr: &mut csv::Reader<R>,
        record: &mut csv::StringRecord,
        source: &Path,
    ) -> anyhow::Result<Option<u64>> {
        match rdr.read_record(record) {
            Ok(false) => Ok(None),
            Ok(true) => Ok(Some(record.position().map_or(0, |p| p.line()))),
            Err(e) => Err(csv_error(e, source, self.header.len()).into()),
        }
    }

    /// Parses row number `k` (line `line`) into `y` and `u`; returns its time.
    fn parse(
        &self,
        record: &csv::StringRecord,
        line: u64,
        k: u64,
        source: &Path,
        y: &mut [f64],
        u: &mut [f64],
    ) -> anyhow::Result<f64> {
        let header = &self.header;
        if record.len() != header.len() {
            return Err(RecordError::Ragged {
                path: source.to_owned(),
                line,
                found: record.len(),
                expected: header.len(),
            }
            .into());
        }
        for (v, &c) in y.iter_mut().zip(&self.ycols) {
            *v = parse_field(&record[c], &header[c], line, source)?;
        }
        for (v, &c) in u.iter_mut().zip(&self.ucols) {
            *v = parse_field(&record[c], &header[c], line, source)?;
        }
        Ok(match self.tcol {
            Some(c) => parse_field(&record[c], &header[c], line, source)?,
            None => k as f64 * self.step,
        })
    }
}

/// The filter, the alarms and the writer, fed one parsed row at a time.
struct Rows<'d, 's> {
    det: &'d Detector,
    source: &'d Path,
    filter: ResidualFilter,
    monitor: Option<AlarmMonitor>,
    samples: u64,
    last_t: Option<f64>,
    line_buf: String,
    num: ryu::Buffer,
    sink: &'d mut Sink<'s>,
    outcome: &'d mut Outcome,
}

impl Rows<'_, '_> {
    /// One sample: checks its time step, runs the filter, writes the residual row and any
    /// alarm change.
    fn push(&mut self, t: f64, y: &[f64], u: &[f64], line: u64) -> anyhow::Result<()> {
        let (det, source) = (self.det, self.source);
        if let Some(prev) = self.last_t {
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
        self.last_t = Some(t);
        self.samples += 1;
        let Some(e) = self.filter.push(y, u) else {
            return Ok(());
        };
        let (sink, outcome) = (&mut *self.sink, &mut *self.outcome);
        self.line_buf.clear();
        self.line_buf.push_str(format_number(&mut self.num, t));
        for (i, v) in e.iter().enumerate() {
            self.line_buf.push(',');
            self.line_buf.push_str(format_number(&mut self.num, *v));
            outcome.sum_sq[i] += v * v;
            outcome.max_abs[i] = outcome.max_abs[i].max(v.abs());
        }
        self.line_buf.push('\n');
        sink.out.write_all(self.line_buf.as_bytes())?;
        outcome.rows += 1;
        if let Some(mon) = self.monitor.as_mut() {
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
        Ok(())
    }

    /// After the last row: the alarms still open, and the errors of a record too short for
    /// one residual.
    fn finish(self) -> anyhow::Result<()> {
        let (det, source) = (self.det, self.source);
        if let Some(mon) = &self.monitor {
            for (i, open) in mon.open_alarms().into_iter().enumerate() {
                if let Some(a) = open {
                    self.outcome.alarms[i].push(a);
                }
            }
        }
        if self.samples == 0 {
            bail!(RecordError::Empty {
                path: source.to_owned(),
                what: "the file has a header but no data rows"
            });
        }
        if self.outcome.rows == 0 {
            bail!(RecordError::TooShort {
                path: source.to_owned(),
                found: self.samples as usize,
                needed: det.horizon + 1,
                why: format!(
                    "horizon p = {} needs p + 1 samples for one residual",
                    det.horizon
                ),
            });
        }
        Ok(())
    }
}

/// The real-time mode.
pub fn run(det: &Detector, args: &MonitorArgs) -> anyhow::Result<()> {
    let (source, input): (PathBuf, Box<dyn std::io::Read + Send>) = if args.data.as_os_str() == "-"
    {
        ("<stdin>".into(), Box::new(std::io::stdin()))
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
