//! The drift tracking's settings and outputs for `fdi monitor` (batch and `--stream`).

use crate::args::{DriftArg, DriftFitArg, MonitorArgs};
use anyhow::{bail, Context};
use monitoring::drift::{DriftOptions, GridCache, ScaleFit, ScalePoint};
use monitoring::monitor::Monitor;
use monitoring::Detector;
use std::path::Path;

/// The drift tracking `--drift`, `--drift-range` and `--drift-fit` ask for.
pub fn drift_options(args: &MonitorArgs) -> anyhow::Result<Option<DriftOptions>> {
    if args.drift == DriftArg::Off {
        return Ok(None);
    }
    let opts = DriftOptions {
        range: args.drift_range,
        fit: match args.drift_fit {
            DriftFitArg::Auto => None,
            DriftFitArg::Output => Some(ScaleFit::Output),
            DriftFitArg::Residuals => Some(ScaleFit::Residuals),
        },
        ..DriftOptions::default()
    };
    opts.validate()
        .map_err(|e| anyhow::anyhow!("--drift-range: {e}"))?;
    Ok(Some(opts))
}

/// A monitor for the command's settings (dropouts, drift), on the drift grid `grids` keeps.
pub fn monitor_for(
    det: &Detector,
    args: &MonitorArgs,
    grids: &GridCache,
) -> anyhow::Result<Monitor> {
    let mut monitor = Monitor::new(det)?.with_dropouts();
    if let Some(opts) = drift_options(args)? {
        monitor = monitor.with_drift_cached(det, opts, grids)?;
    }
    if args.structure.is_some() && !monitor.is_tracking() {
        bail!("{}", no_tracking(det, args));
    }
    Ok(monitor)
}

pub fn no_tracking(det: &Detector, args: &MonitorArgs) -> String {
    let why = if args.drift == DriftArg::Off {
        "--drift off"
    } else if det.drift.is_none() {
        "the detector has no drift model (detector files from before drift tracking; make it again with `fdi synthesize --calibrate` or `fdi design`)"
    } else {
        "the detector has no calibration (`fdi synthesize MODEL.json --calibrate HEALTHY.csv`)"
    };
    format!(
        "--structure needs drift tracking, and {}: {why}",
        args.detector.display()
    )
}

/// Writes the tracked scale: `t,frequency_scale,ci_low,ci_high`.
pub fn write_structure(path: &Path, series: &[ScalePoint]) -> anyhow::Result<()> {
    let header: Vec<String> = ["t", "frequency_scale", "ci_low", "ci_high"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let cols: Vec<Vec<f64>> = vec![
        series.iter().map(|p| p.t).collect(),
        series.iter().map(|p| p.scale).collect(),
        series.iter().map(|p| p.ci[0]).collect(),
        series.iter().map(|p| p.ci[1]).collect(),
    ];
    let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
    files::record::write_csv(path, &header, &refs)
        .with_context(|| format!("writing {}", path.display()))
}
