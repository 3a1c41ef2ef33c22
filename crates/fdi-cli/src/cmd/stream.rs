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
use anyhow::Context;
use files::record::{
    csv_error, csv_reader, format_number, header_column, is_time_name, read_header, sniffed,
    Dialect, RecordError,
};
use monitoring::alarm::AlarmChange;
use monitoring::drift::GridCache;
use monitoring::isolation::SensorChange;
use monitoring::monitor::{check_sample_time, Monitor, MonitorError};
use monitoring::Detector;
use std::io::Write;
use std::path::{Path, PathBuf};

/// How the loop writes.
pub struct Sink<'a> {
    /// Where the residual rows go.
    pub out: &'a mut dyn Write,
    /// Flush after every row (real time).
    pub flush_each_row: bool,
    /// Write alarm changes as `# alarm` lines.
    pub alarm_lines: bool,
}

/// Runs the detector over CSV rows from `input` through `monitor`; `source` names it in
/// messages. On an error the monitor holds what the rows before it produced.
pub fn process(
    det: &Detector,
    monitor: &mut Monitor,
    input: impl std::io::Read + Send,
    source: &Path,
    dt: Option<f64>,
    sink: &mut Sink<'_>,
) -> anyhow::Result<()> {
    let (dialect, input) = sniffed(std::io::BufReader::new(input), source)?;
    let mut rdr = csv_reader(input, dialect);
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
        check_sample_time(det, dt).context("--dt")?;
    }
    if tcol.is_none() && dt.is_none() {
        return Err(RecordError::NoTime {
            path: source.to_owned(),
        }
        .into());
    }
    writeln!(sink.out, "t,{}", det.inputs.join(","))?;
    if sink.flush_each_row {
        sink.out.flush()?;
    }
    let cols = Columns {
        dialect,
        header,
        ycols,
        ucols,
        tcol,
        step: dt.unwrap_or(det.record_dt()),
    };
    let mut rows = Rows {
        det,
        source,
        monitor,
        line_buf: String::new(),
        num: ryu::Buffer::new(),
        sink,
        offsets_written: false,
        decided_written: false,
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
    if rows.monitor.samples() == 0 {
        return Err(RecordError::Empty {
            path: source.to_owned(),
            what: "the file has a header but no data rows",
        }
        .into());
    }
    rows.monitor
        .finish()
        .map_err(|e| anyhow::anyhow!("{}: {e}", source.display()))?;
    Ok(())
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
    rows: &mut Rows<'_, '_, '_>,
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
            let mut k = 0;
            while k < block.lines.len() {
                // The filters take the clean rows together; the rest go one by one.
                let ahead = rows.monitor.prefilter(&block.values[k * width..]).max(1);
                for (row, &line) in block.values[k * width..(k + ahead) * width]
                    .chunks_exact(width)
                    .zip(&block.lines[k..k + ahead])
                {
                    rows.push(row[0], &row[1..1 + q], &row[1 + q..], line)?;
                }
                k += ahead;
            }
        }
        Ok(())
    })
}

/// Where the detector's channels are in each row, and the sample time for files without a
/// time column.
struct Columns {
    dialect: Dialect,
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
        // An empty or non-finite sensor value is a dropout of that sensor (NaN here; the
        // monitor pauses the detectors that use it); text that is no number is an error.
        for (v, &c) in y.iter_mut().zip(&self.ycols) {
            let field = record[c].trim();
            *v = if field.is_empty() {
                f64::NAN
            } else {
                match field.parse::<f64>() {
                    Ok(x) => x,
                    Err(_) => self.dialect.parse(field, &header[c], line, source)?,
                }
            };
        }
        for (v, &c) in u.iter_mut().zip(&self.ucols) {
            *v = self.dialect.parse(&record[c], &header[c], line, source)?;
        }
        Ok(match self.tcol {
            Some(c) => self.dialect.parse(&record[c], &header[c], line, source)?,
            None => k as f64 * self.step,
        })
    }
}

/// The monitor and the writer, fed one parsed row at a time.
struct Rows<'d, 'm, 's> {
    det: &'d Detector,
    source: &'d Path,
    monitor: &'m mut Monitor,
    line_buf: String,
    num: ryu::Buffer,
    sink: &'d mut Sink<'s>,
    /// Whether the offset check's verdict has been written.
    offsets_written: bool,
    /// Whether the `# structure decided_from` line (the end of the first search) is out.
    decided_written: bool,
}

impl Rows<'_, '_, '_> {
    /// One sample (from line `line`): the monitor checks its time step and runs the filters
    /// and alarms; the residual row and any alarm change are written.
    fn push(&mut self, t: f64, y: &[f64], u: &[f64], line: u64) -> anyhow::Result<()> {
        let (det, source) = (self.det, self.source);
        let step = match self.monitor.push(t, y, u) {
            Ok(Some(step)) => step,
            Ok(None) => return Ok(()),
            Err(MonitorError::Time { source: why, .. }) => {
                anyhow::bail!(
                    "{}: line {line}: {why}; resample the data or identify at the detector's rate",
                    source.display()
                )
            }
            Err(e) => anyhow::bail!("{}: line {line}: {e}", source.display()),
        };
        let sink = &mut *self.sink;
        self.line_buf.clear();
        self.line_buf.push_str(format_number(&mut self.num, step.t));
        for v in step.residuals {
            self.line_buf.push(',');
            // A paused detector (a sensor dropped out): an empty field, never NaN.
            if !v.is_nan() {
                self.line_buf.push_str(format_number(&mut self.num, *v));
            }
        }
        self.line_buf.push('\n');
        sink.out.write_all(self.line_buf.as_bytes())?;
        // Copied (no allocation when empty) so that the monitor can be asked below.
        let sensor_changes = step.sensor_changes.to_vec();
        let t_step = step.t;
        let structure_change = step.structure_change;
        let local_change = step.local_change;
        if sink.alarm_lines && !step.changes.is_empty() {
            let t_now = step.t;
            let changes = step.changes.to_vec();
            for change in changes {
                match change {
                    AlarmChange::On { actuator, t, level } => {
                        let est = self
                            .monitor
                            .delivered(actuator)
                            .map_or(String::new(), |e| format!(" delivered={:.4}", e.delivered));
                        writeln!(
                            sink.out,
                            "# alarm on {} t={} level={:.6e}{est}",
                            det.inputs[actuator], t, level
                        )?
                    }
                    AlarmChange::Off { actuator, alarm } => {
                        let est = match (alarm.delivered, alarm.delivered_ci, alarm.explained) {
                            (Some(g), Some([lo, hi]), Some(r2)) => format!(
                                " delivered={g:.4} delivered_ci={lo:.4},{hi:.4} explained={r2:.3}{}{}",
                                alarm.kind.map_or(String::new(), |k| format!(" kind={}", k.name())),
                                alarm
                                    .excitation
                                    .map_or(String::new(), |x| format!(" excitation={x:.3}"))
                            ),
                            _ => String::new(),
                        };
                        writeln!(
                            sink.out,
                            "# alarm off {} start={} end={} peak={:.6e}{est}",
                            det.inputs[actuator],
                            alarm.start,
                            alarm.end.unwrap_or(t_now),
                            alarm.peak
                        )?
                    }
                }
            }
        }
        if sink.alarm_lines {
            for change in &sensor_changes {
                match change {
                    SensorChange::On {
                        sensor,
                        t,
                        start,
                        dropout,
                    } => writeln!(
                        sink.out,
                        "# sensor alarm on {} t={t} start={start}{}",
                        det.outputs[*sensor],
                        if *dropout { " kind=dropout" } else { "" }
                    )?,
                    SensorChange::Off { sensor, alarm } => writeln!(
                        sink.out,
                        "# sensor alarm off {} start={} end={} peak={:.6e} kind={}{}",
                        det.outputs[*sensor],
                        alarm.start,
                        alarm.end.unwrap_or(t_step),
                        alarm.peak,
                        alarm.kind,
                        alarm
                            .gain
                            .map_or(String::new(), |g| format!(" gain={g:.4}"))
                    )?,
                }
            }
        }
        if sink.alarm_lines && !self.decided_written {
            if let Some(first) = self.monitor.scale_series().and_then(|s| s.first()) {
                self.decided_written = true;
                let fit = self
                    .monitor
                    .scale_fit()
                    .map_or(String::new(), |f| format!(" fit={}", f.name()));
                writeln!(
                    sink.out,
                    "# structure decided_from t={} frequency_scale={:.5}{fit}",
                    first.t, first.scale
                )?;
                if let Some(text) = self.monitor.fit_warning() {
                    eprintln!("warning: {text}");
                }
            }
        }
        for (change, kind) in [(structure_change, "drift"), (local_change, "change")] {
            if let (true, Some(on)) = (sink.alarm_lines, change) {
                writeln!(
                    sink.out,
                    "# structure {} kind={kind} t={t_step} frequency_scale={:.5}",
                    if on { "on" } else { "off" },
                    self.monitor.scale().unwrap_or(1.0)
                )?;
            }
        }
        if sink.alarm_lines && !self.offsets_written && self.monitor.offsets_complete() {
            self.offsets_written = true;
            if let Some(o) = self.monitor.offsets() {
                let shift = o.worst().map_or(0.0, |(_, s)| s.abs());
                writeln!(
                    sink.out,
                    "# offsets {} t={t_step} over={:.3} largest_shift={shift:.4}",
                    if o.plausible {
                        "plausible"
                    } else {
                        "implausible"
                    },
                    o.over_s
                )?;
                if let Some(text) = o.warning(det) {
                    eprintln!("warning: {text}");
                }
            }
        }
        if sink.flush_each_row {
            sink.out.flush()?;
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
    let mut monitor = crate::cmd::tracking::monitor_for(det, args, &GridCache::new())?;
    let result = process(
        det,
        &mut monitor,
        input,
        &source,
        args.dt,
        &mut Sink {
            out: &mut out,
            flush_each_row: true,
            alarm_lines: true,
        },
    );
    out.flush()?;
    if let (Some(path), Some(cal), Some(alarms)) =
        (&args.events, &det.calibration, monitor.alarms())
    {
        // Also for a stream stopped by a bad row: the alarms up to it are real.
        let events = monitoring::monitor::Events::new(cal, &alarms)
            .with_sensors(det, monitor.sensor_alarms().as_deref())
            .with_structure(monitoring::monitor::Structure::of(&monitor).as_ref())
            .with_offsets(det, monitor.offsets().as_ref());
        crate::io::write_events(path, &events).context("writing the events of the stream")?;
    }
    result
}
