//! `fdi synthesize`.

use crate::args::{SynthesizeArgs, VariantArg};
use anyhow::Context;
use imatrix::alarm::CalibrationParams;
use imatrix::{SynthesisParams, Variant};
use lti::model_file::ModelFile;

pub fn run(args: &SynthesizeArgs) -> anyhow::Result<()> {
    let file = ModelFile::read(&args.model)?;
    let params = SynthesisParams {
        horizon: args.horizon,
        variant: match args.variant {
            VariantArg::Auto => None,
            VariantArg::Displacement => Some(Variant::Displacement),
            VariantArg::Acceleration => Some(Variant::Acceleration),
        },
        rel_tol: args.rel_tol,
        ..Default::default()
    };
    let mut det = imatrix::synthesize(&file.model, &params)
        .with_context(|| format!("synthesizing detectors from {}", args.model.display()))?;
    if !args.calibrate.is_empty() {
        let mut residuals = Vec::with_capacity(args.calibrate.len());
        let mut signatures = Vec::with_capacity(args.calibrate.len());
        for path in &args.calibrate {
            let rec = crate::io::read_for(&det, path, None)?;
            let out = imatrix::monitor::monitor_record(&det, &rec, args.dt)?;
            residuals.push(out.residuals);
            signatures.push(out.signatures);
        }
        let mut cal = imatrix::alarm::calibrate(
            &det,
            &residuals,
            &CalibrationParams {
                window: args.window,
                false_alarm_rate: args.false_alarm_rate,
                ..Default::default()
            },
        )
        .context("calibrating the alarm thresholds")?;
        // Without enough data for the delivered-fraction test, the energy test alone (as
        // before it existed), said in one line.
        match imatrix::delivered::calibrate(
            &det.inputs,
            det.dt,
            &residuals,
            &signatures,
            args.false_alarm_rate,
        ) {
            Ok(d) => cal.delivered = Some(d),
            Err(why) => eprintln!("warning: no delivered-fraction test: {why}"),
        }
        det.calibration = Some(cal);
    }
    det.write(&args.out)?;
    crate::report::synthesis(&det);
    eprintln!("wrote {}", args.out.display());
    Ok(())
}
