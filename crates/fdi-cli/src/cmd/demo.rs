//! `fdi demo`: the paper's Section III example, end to end.

use crate::args::DemoArgs;
use crate::cmd::{monitor, simulate};
use anyhow::{bail, Context};
use imatrix::SynthesisParams;
use lti::model_file::ModelFile;
use testbeds::smd;

pub fn run(args: &DemoArgs) -> anyhow::Result<()> {
    let model = smd::model(smd::Output::Displacement);
    let faults = smd::fig2_faults();
    let rec = smd::simulate(
        &model,
        &smd::SimOptions {
            faults: faults.clone(),
            seed: args.seed,
            ..Default::default()
        },
    );
    println!("fdi demo: the paper's Section III system (3 masses, 3 actuators, displacement sensors, dt = 0.1 s)");
    println!("Fig. 2 profile: actuator 1 off 10-15 s and 30-35 s, actuator 2 off 10-15 s, actuator 3 off 15-35 s.\n");
    let det = imatrix::synthesize(&model, &SynthesisParams::default())?;
    crate::report::synthesis(&det);

    // Monitor through the same path as `fdi monitor`: the record as a data CSV would be.
    let mut names = model.inputs().to_vec();
    names.extend(model.outputs().iter().cloned());
    let mut columns = rec.commanded.clone();
    columns.extend(rec.outputs.iter().cloned());
    let record = lti::record::Record {
        source: "simulated Section III record".into(),
        names,
        columns,
        time: Some(rec.t.clone()),
    };
    let res = monitor::residuals(&det, &record, None)?;
    println!();
    let ok = crate::report::against_truth(&det, &res.time, &res.residuals, &faults);

    if let Some(dir) = &args.out_dir {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        simulate::write_record(&dir.join("record.csv"), &model, &rec)?;
        ModelFile::new(model.clone()).write(&dir.join("model.json"))?;
        det.write(&dir.join("detector.json"))?;
        monitor::write(&dir.join("residuals.csv"), &det, &res)?;
        println!(
            "\nwrote record.csv, model.json, detector.json, residuals.csv to {}",
            dir.display()
        );
    }
    if !ok {
        bail!("the demo's residuals did not separate failed from healthy actuators");
    }
    Ok(())
}
