//! `fdi synthesize`.

use crate::args::SynthesizeArgs;
use anyhow::Context;
use imatrix::alarm::CalibrationParams;
use imatrix::SynthesisParams;
use lti::model_file::ModelFile;

pub fn run(args: &SynthesizeArgs) -> anyhow::Result<()> {
    let file = ModelFile::read(&args.model)?;
    let params = SynthesisParams {
        horizon: args.horizon,
        variant: args.variant.variant(),
        rel_tol: args.rel_tol,
        // An identified model's file carries the standard errors of its D: the automatic
        // variant then needs D to stand out of them.
        direct_term_se: imatrix::direct_term_se_of(&file),
        ..Default::default()
    };
    let mut det = imatrix::synthesize(&file.model, &params)
        .with_context(|| format!("synthesizing detectors from {}", args.model.display()))?;
    if args.sensor_banks == crate::args::SensorBanks::Auto {
        if imatrix::banks::possible(&file.model) {
            det.sensor_banks = imatrix::banks::synthesize_banks(&file.model, &det, &params)
                .with_context(|| {
                    format!(
                        "synthesizing the sensor banks from {} (--sensor-banks off builds the full detectors only)",
                        args.model.display()
                    )
                })?;
            eprintln!(
                "sensor banks: {} banks of {} detectors, each without one sensor (horizon {}), to tell a failed sensor from a failed actuator",
                det.sensor_banks.len(),
                det.inputs.len(),
                det.sensor_banks[0].detector.horizon
            );
        } else {
            eprintln!(
                "note: {} outputs for {} inputs: sensor faults cannot be told apart from actuator faults (that needs at least one more sensor than actuators)",
                det.outputs.len(),
                det.inputs.len()
            );
        }
    }
    let mut contrast = None;
    if !args.calibrate.is_empty() {
        let mut healthy = Vec::with_capacity(args.calibrate.len());
        for path in &args.calibrate {
            let rec = crate::io::read_for(&det, path, None)?;
            healthy.push(imatrix::monitor::monitor_record(&det, &rec, args.dt)?);
        }
        let done = imatrix::healthy::calibrate_monitored(
            &det,
            healthy,
            &CalibrationParams {
                window: args.window,
                false_alarm_rate: args.false_alarm_rate,
                ..Default::default()
            },
        )
        .context("calibrating the alarm thresholds")?;
        // Without enough data for the delivered-fraction test, the energy test alone (as
        // before it existed), said in one line.
        if let Some(why) = &done.no_delivered {
            eprintln!("warning: no delivered-fraction test: {why}");
        }
        contrast = Some(done.contrast.clone());
        done.apply(&mut det);
    }
    let problems = imatrix::check::check(&det, contrast.as_deref().map(|c| (c, args.min_contrast)));
    crate::report::synthesis(&det);
    match &contrast {
        Some(c) => crate::report::contrast(&det, c),
        None => eprintln!(
            "note: without healthy records (--calibrate HEALTHY.csv) the contrast, what a total failure would show over the healthy residual, is not measured; `fdi design` measures and maximises it"
        ),
    }
    let errors: Vec<&str> = problems
        .iter()
        .filter(|p| p.severity == imatrix::check::Severity::Error)
        .map(|p| p.message.as_str())
        .collect();
    for p in &problems {
        if p.severity == imatrix::check::Severity::Warning {
            eprintln!("warning: {}", p.message);
        }
    }
    if !errors.is_empty() {
        anyhow::bail!(
            "{} (no detector written from {})",
            errors.join("; and "),
            args.model.display()
        );
    }
    det.write(&args.out)?;
    eprintln!("wrote {}", args.out.display());
    Ok(())
}
