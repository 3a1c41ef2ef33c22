//! `fdi simulate`.

use crate::args::{Measure, SimulateArgs, Testbed};
use anyhow::{bail, Context};
use lti::model_file::ModelFile;
use testbeds::smd;

pub fn run(args: &SimulateArgs) -> anyhow::Result<()> {
    if !(args.noise.is_finite() && args.noise >= 0.0) {
        bail!(
            "--noise {} must be a non-negative fraction (0.01 is 1% of each output's RMS)",
            args.noise
        );
    }
    if !(args.seconds.is_finite() && args.seconds > 0.0) {
        bail!("--seconds {} must be a positive number", args.seconds);
    }
    match args.testbed {
        Testbed::Smd => {
            let output = match args.measure {
                Measure::Displacement => smd::Output::Displacement,
                Measure::Acceleration => smd::Output::Acceleration,
            };
            let model = smd::model(output);
            let rec = smd::simulate(
                &model,
                &smd::SimOptions {
                    output,
                    seconds: args.seconds,
                    noise: args.noise,
                    faults: if args.faulty {
                        smd::fig2_faults()
                    } else {
                        Vec::new()
                    },
                    seed: args.seed,
                    ..Default::default()
                },
            );
            write_record(&args.out, &model, &rec)?;
            if let Some(path) = &args.model_out {
                let mut file = ModelFile::new(model.clone());
                file.extra.insert(
                    "source".into(),
                    serde_json::json!(format!("fdi simulate smd: exact ZOH model of the paper's Section III system, {} output", args.measure.name())),
                );
                file.write(path)?;
            }
            eprintln!(
                "wrote {} ({} samples, dt = {} s{})",
                args.out.display(),
                rec.t.len(),
                model.dt(),
                if args.faulty {
                    ", Fig. 2 failure profile"
                } else {
                    ", healthy"
                }
            );
        }
    }
    Ok(())
}

impl Measure {
    fn name(self) -> &'static str {
        match self {
            Measure::Displacement => "displacement",
            Measure::Acceleration => "acceleration",
        }
    }
}

/// Writes `t`, the commanded inputs and the outputs of a simulated record.
pub fn write_record(
    path: &std::path::Path,
    model: &lti::StateSpace,
    rec: &smd::SimRecord,
) -> anyhow::Result<()> {
    let mut header = vec!["t".to_string()];
    header.extend(model.inputs().iter().cloned());
    header.extend(model.outputs().iter().cloned());
    let mut cols: Vec<&[f64]> = vec![&rec.t];
    cols.extend(rec.commanded.iter().map(Vec::as_slice));
    cols.extend(rec.outputs.iter().map(Vec::as_slice));
    lti::record::write_csv(path, &header, &cols)
        .with_context(|| format!("writing {}", path.display()))
}
