//! `fdi synthesize`.

use crate::args::SynthesizeArgs;
use files::model_file::ModelFile;
use imatrix::check::{Problem, Severity};
use imatrix::SynthesisParams;
use monitoring::alarm::CalibrationParams;
use usecases::detector::{BuildError, Built, DetectorOptions, Healthy, OperatingPointFrom};

pub fn run(args: &SynthesizeArgs) -> anyhow::Result<()> {
    let file = ModelFile::read(&args.model)?;
    let opts = DetectorOptions {
        synthesis: SynthesisParams {
            horizon: args.horizon,
            variant: args.variant.variant(),
            rel_tol: args.rel_tol,
            taper: args.taper,
            // An identified model's file carries the standard errors of its D: the automatic
            // variant then needs D to stand out of them.
            direct_term_se: file.direct_term_se(),
            ..Default::default()
        },
        sensor_banks: args.sensor_banks == crate::args::SensorBanks::Auto,
        calibration: CalibrationParams {
            window: args.window,
            false_alarm_rate: args.false_alarm_rate,
            ..Default::default()
        },
        min_contrast: args.min_contrast,
        strict: true,
        // The calibration records' means; without them, those the model was identified about.
        operating_point: match (args.keep_offsets, file.operating_point()) {
            (true, _) => OperatingPointFrom::Keep,
            (false, Some(op)) if args.calibrate.is_empty() => OperatingPointFrom::Given(op),
            _ => OperatingPointFrom::Healthy,
        },
        // A model identified from decimated records: its detector decimates them alike.
        resample: monitoring::Resample::of_model_file(&file),
        ..DetectorOptions::default()
    };
    let model = &file.model;
    let records = args
        .calibrate
        .iter()
        .map(|path| crate::io::read_channels(model.outputs(), model.inputs(), path, None))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let healthy: Vec<Healthy<'_>> = records
        .iter()
        .map(|r| Healthy::Record(r, args.dt))
        .collect();
    let built = match usecases::detector::build(model, &healthy, &opts) {
        Ok(built) => built,
        Err(BuildError::Refused { problems, built }) => {
            show(&built, &problems);
            return Err(crate::words::build_error(
                BuildError::Refused { problems, built },
                &args.model.display(),
            ));
        }
        Err(e) => return Err(crate::words::build_error(e, &args.model.display())),
    };
    show(&built, &built.warnings);
    built.detector.write(&args.out)?;
    eprintln!("wrote {}", args.out.display());
    Ok(())
}

/// What was built, and the problems that did not refuse it.
fn show(built: &Built, problems: &[Problem]) {
    let det = &built.detector;
    crate::words::banks(&built.banks, det.inputs.len());
    if let Some(why) = &built.no_delivered {
        eprintln!("warning: no delivered-fraction test: {why}");
    }
    crate::report::synthesis(det);
    match &built.contrast {
        Some(c) => crate::report::contrast(det, c),
        None => eprintln!(
            "note: without healthy records (--calibrate HEALTHY.csv) the contrast, what a total failure would show over the healthy residual, is not measured; `fdi design` measures and maximises it"
        ),
    }
    let warnings: Vec<Problem> = problems
        .iter()
        .filter(|p| p.severity == Severity::Warning)
        .cloned()
        .collect();
    crate::words::warnings(&warnings);
}
