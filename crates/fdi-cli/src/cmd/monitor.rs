//! `fdi monitor`.

use crate::args::MonitorArgs;
use crate::cmd::tracking::{drift_options, monitor_for, no_tracking, write_structure};
use anyhow::{bail, Context};
use monitoring::drift::GridCache;
use monitoring::monitor::{Events, Structure};
use monitoring::Detector;
use std::path::Path;

/// The true frequency scale of a simulated record, from its truth file's `structure`.
fn read_true_scale(path: &Path) -> anyhow::Result<Option<f64>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let truth: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a truth file (JSON)", path.display()))?;
    Ok(truth["structure"]["frequency_scale"].as_f64())
}

pub fn run(args: &MonitorArgs) -> anyhow::Result<()> {
    if !args.more.is_empty() && args.out_dir.is_none() {
        bail!(
            "{} data files given: monitoring several records needs --out-dir DIR (each record's residuals and events go there under its name)",
            1 + args.more.len()
        );
    }
    let det = Detector::read(&args.detector)?;
    let drift = drift_options(args)?;
    // With the drift tracked, the thresholds (events, reports, plots) are the ones learnt
    // with it.
    let det = if drift.is_some() { det.tracking() } else { det };
    if args.structure.is_some()
        && (drift.is_none() || det.drift.is_none() || det.calibration.is_none())
    {
        bail!("{}", no_tracking(&det, args));
    }
    if args.events.is_some() && det.calibration.is_none() {
        bail!(
            "{}: the detector has no alarm thresholds, so --events has nothing to decide with; make it with `fdi synthesize MODEL.json --calibrate HEALTHY.csv ...`",
            args.detector.display()
        );
    }
    if args.stream {
        return crate::cmd::stream::run(&det, args);
    }
    if let Some(dir) = &args.out_dir {
        return many(&det, args, dir);
    }
    let Some(out_path) = &args.out else {
        bail!("--out RESIDUALS.csv is required (or --stream)")
    };
    let is_mat = is_mat(&args.data);
    if args.delivered.is_some()
        && det
            .calibration
            .as_ref()
            .is_none_or(|c| c.delivered.is_none())
    {
        bail!(
            "{}: the detector has no delivered-fraction calibration, so --delivered has nothing to estimate with; calibrate it with `fdi synthesize MODEL.json --calibrate HEALTHY.csv ...`",
            args.detector.display()
        );
    }
    if args.plot.is_none()
        && args.truth.is_none()
        && args.delivered.is_none()
        && !is_mat
        && args.columns.is_none()
    {
        let to = Outputs {
            residuals: out_path,
            events: args.events.as_deref(),
            structure: args.structure.as_deref(),
        };
        return bounded(&det, args, &args.data, &to, &GridCache::new());
    }
    if let Some(plot) = &args.plot {
        // Check the extension before any work is written.
        crate::plot::check_extension(plot)?;
    }
    let faults = match &args.truth {
        Some(path) => read_truth(path, &det)?,
        None => Vec::new(),
    };
    let rec = crate::io::read_for(&det, &args.data, args.columns.as_deref())
        .map_err(|e| dropout_advice(e, &det))?;
    let out = monitoring::monitor::monitor_record_with(&det, &rec, args.dt, drift)?;
    crate::io::write_residuals(out_path, &det, &out.time, &out.residuals)?;
    if let (Some(path), Some(cal), Some(found)) = (&args.events, &det.calibration, &out.alarms) {
        let events = Events::new(cal, found)
            .with_sensors(&det, out.sensor_alarms.as_deref())
            .with_structure(out.structure.as_ref())
            .with_offsets(&det, out.offsets.as_ref());
        crate::io::write_events(path, &events)?;
    }
    if let (Some(path), Some(s)) = (&args.structure, &out.structure) {
        write_structure(path, &s.series)?;
    }
    let delivered = if args.delivered.is_some() || args.plot.is_some() {
        monitoring::monitor::delivered_series(&det, &out)
    } else {
        None
    };
    if let (Some(path), Some(est)) = (&args.delivered, &delivered) {
        crate::io::write_delivered(path, &det, &out.time, est)?;
    }
    let alarm_bands: Vec<(usize, f64, f64)> = out
        .alarms
        .iter()
        .flat_map(|f| {
            f.iter().enumerate().flat_map(|(i, list)| {
                list.iter()
                    .map(move |a| (i, a.start, a.end.unwrap_or(f64::INFINITY)))
            })
        })
        .map(|(i, a, b)| (i, a, b.min(out.time.last().copied().unwrap_or(a))))
        .collect();
    let end_of_record = out.time.last().copied().unwrap_or(0.0);
    let mut sensor_bands: Vec<(String, f64, f64)> = Vec::new();
    for (name, list) in det.outputs.iter().zip(out.sensor_alarms.iter().flatten()) {
        for a in list {
            let end = a.end.unwrap_or(end_of_record).min(end_of_record);
            sensor_bands.push((name.clone(), a.start, end));
        }
    }
    // The no-alarm band of the delivered fraction: the longest window's threshold at the
    // calibration's excitation.
    let bands: Option<Vec<f64>> = det
        .calibration
        .as_ref()
        .and_then(|c| c.delivered.as_ref())
        .map(|d| d.actuators.iter().map(|a| a.no_alarm_band()).collect());
    let thresholds: Option<Vec<f64>> = det
        .calibration
        .as_ref()
        .map(|cal| cal.actuators.iter().map(|a| a.threshold).collect());
    let structure_alarms: Vec<(f64, f64)> = out
        .structure
        .iter()
        .flat_map(|s| &s.alarms)
        .map(|a| (a.start, a.end.unwrap_or(end_of_record)))
        .collect();
    let true_scale = match &args.truth {
        Some(path) => read_true_scale(path)?,
        None => None,
    };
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
                sensor_alarms: &sensor_bands,
                delivered: delivered.as_deref().zip(bands.as_deref()),
                truth_fraction: &faults
                    .iter()
                    .map(|f| (f.actuator, f.start, f.end, f.delivered))
                    .collect::<Vec<_>>(),
                statistic: out
                    .levels
                    .as_ref()
                    .zip(thresholds.as_ref())
                    .map(|(l, t)| (l.as_slice(), t.as_slice())),
                scale: out.structure.as_ref().map(|st| crate::plot::ScalePanel {
                    series: &st.series,
                    healthy: det
                        .drift
                        .as_ref()
                        .and_then(|d| d.healthy)
                        .map(|h| (h.low, h.high)),
                    alarms: &structure_alarms,
                    truth: true_scale,
                }),
            },
        )?;
    }
    crate::report::monitor(&det, &out.summary);
    if let (Some(cal), Some(found)) = (&det.calibration, &out.alarms) {
        crate::report::alarms(cal, found);
    }
    if let Some(sensors) = &out.sensor_alarms {
        crate::report::sensor_alarms(&det, sensors);
    }
    crate::report::structure(out.structure.as_ref());
    crate::report::offsets(&det, out.offsets.as_ref());
    if args.truth.is_some() {
        crate::report::against_truth(&det, &out.time, &out.residuals, &faults);
    }
    eprintln!("wrote {} ({} rows)", out_path.display(), out.time.len());
    let extra = [&args.events, &args.structure, &args.delivered, &args.plot];
    for path in extra.into_iter().flatten() {
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

/// `fdi monitor` without a plot or truth: one pass over the rows, memory independent of the
/// record's length, residuals written to a temporary file renamed when complete.
/// Whether `path` names a MAT file (by its extension).
fn is_mat(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("mat"))
}

/// Where [`bounded`] writes one record's results.
struct Outputs<'a> {
    residuals: &'a Path,
    events: Option<&'a Path>,
    structure: Option<&'a Path>,
}

/// `--out-dir`: each record given monitored in turn, on one drift grid ([`GridCache`]: the
/// syntheses of a record serve the next; each record's numbers are its own), its residuals
/// and events written in `dir` under the record's file stem.
fn many(det: &Detector, args: &MonitorArgs, dir: &Path) -> anyhow::Result<()> {
    let mut stems: Vec<(String, &Path)> = Vec::new();
    for path in std::iter::once(&args.data).chain(&args.more) {
        if is_mat(path) {
            bail!(
                "{}: --out-dir takes data CSVs (a MAT file: monitor it alone, with --out)",
                path.display()
            );
        }
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .filter(|s| !s.is_empty() && *s != "-")
            .with_context(|| {
                format!(
                    "{}: --out-dir needs a file name to name its outputs by",
                    path.display()
                )
            })?;
        if let Some((_, other)) = stems.iter().find(|(s, _)| *s == stem) {
            bail!(
                "{} and {}: both would write {}/{stem}.csv; give records of different names",
                other.display(),
                path.display(),
                dir.display()
            );
        }
        stems.push((stem, path.as_path()));
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let grids = GridCache::new();
    for (stem, path) in &stems {
        let residuals = dir.join(format!("{stem}.csv"));
        let events = det
            .calibration
            .as_ref()
            .map(|_| dir.join(format!("{stem}.events.json")));
        let to = Outputs {
            residuals: &residuals,
            events: events.as_deref(),
            structure: None,
        };
        eprintln!("{}:", path.display());
        bounded(det, args, path, &to, &grids)?;
    }
    Ok(())
}

fn bounded(
    det: &Detector,
    args: &MonitorArgs,
    data: &Path,
    to: &Outputs<'_>,
    grids: &GridCache,
) -> anyhow::Result<()> {
    let out_path = to.residuals;
    let file = std::fs::File::open(data).map_err(|source| files::record::RecordError::Io {
        path: data.to_path_buf(),
        source,
    })?;
    let size = file.metadata().map(|m| m.len()).unwrap_or(0);
    let bar = crate::progress::bytes(size, "monitoring");
    let file = bar.wrap_read(file);
    let mut monitor = monitor_for(det, args, grids)?;
    files::atomic::write_with(out_path, |w| -> anyhow::Result<()> {
        let mut sink = crate::cmd::stream::Sink {
            out: w,
            flush_each_row: false,
            alarm_lines: false,
        };
        crate::cmd::stream::process(
            det,
            &mut monitor,
            std::io::BufReader::with_capacity(1 << 16, file),
            data,
            args.dt,
            &mut sink,
        )
    })?;
    bar.finish_and_clear();
    let summary = monitor.summary();
    let alarms = monitor.alarms();
    let sensors = monitor.sensor_alarms();
    let structure = Structure::of(&monitor);
    let offsets = monitor.offsets();
    if let (Some(path), Some(cal), Some(found)) = (to.events, &det.calibration, &alarms) {
        let events = Events::new(cal, found)
            .with_sensors(det, sensors.as_deref())
            .with_structure(structure.as_ref())
            .with_offsets(det, offsets.as_ref());
        crate::io::write_events(path, &events)?;
    }
    if let (Some(path), Some(s)) = (to.structure, &structure) {
        write_structure(path, &s.series)?;
    }
    crate::report::monitor(det, &summary);
    if let (Some(cal), Some(found)) = (&det.calibration, &alarms) {
        crate::report::alarms(cal, found);
    }
    if let Some(sensors) = &sensors {
        crate::report::sensor_alarms(det, sensors);
    }
    crate::report::structure(structure.as_ref());
    crate::report::offsets(det, offsets.as_ref());
    eprintln!("wrote {} ({} rows)", out_path.display(), summary.rows);
    for path in [to.events, to.structure].into_iter().flatten() {
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

/// A sensor field that is empty or not finite is a dropout where monitoring reads row by row;
/// the whole-record path (plot, truth, delivered fraction, MAT, --columns) needs every value:
/// say so beside the file's row and column.
fn dropout_advice(e: anyhow::Error, det: &Detector) -> anyhow::Error {
    use files::record::RecordError;
    let column = match e.downcast_ref::<RecordError>() {
        Some(RecordError::NotNumber { column, value, .. }) if value.trim().is_empty() => column,
        Some(RecordError::NonFinite { column, .. }) => column,
        _ => return e,
    };
    if !det.outputs.contains(column) {
        return e;
    }
    anyhow::anyhow!(
        "{e}: a sensor dropout; `fdi monitor` without --plot, --truth, --delivered or --columns (and --stream) pauses the detectors that use the sensor and goes on, but those flags and MAT files need every value"
    )
}

/// The fault intervals of a truth file, by the detector's input names.
fn read_truth(path: &Path, det: &Detector) -> anyhow::Result<Vec<testbeds::faults::FaultInterval>> {
    #[derive(serde::Deserialize)]
    struct Fault {
        actuator: String,
        start: f64,
        end: f64,
        #[serde(default)]
        delivered: f64,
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
            Some(actuator)
                if f.start.is_finite() && f.end.is_finite() && f.delivered.is_finite() =>
            {
                Ok(testbeds::faults::FaultInterval {
                    actuator,
                    start: f.start,
                    end: f.end,
                    delivered: f.delivered,
                })
            }
            Some(_) => bail!(
                "{}: fault of {:?} has a non-finite start, end or delivered fraction",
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
