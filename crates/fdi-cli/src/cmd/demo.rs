//! `fdi demo`: the paper's experiments, end to end.

use crate::args::{DemoArgs, Testbed};
use crate::cmd::simulate;
use anyhow::{bail, Context};
use files::model_file::ModelFile;
use files::record::Record;
use imatrix::SynthesisParams;
use lti::IoRecord;
use testbeds::{smd, truss};
use usecases::detector::DetectorOptions;

pub fn run(args: &DemoArgs) -> anyhow::Result<()> {
    if let Some(dir) = &args.out_dir {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let ok = match args.testbed {
        Testbed::Truss => truss_demo(args)?,
        Testbed::Smd => smd_demo(args)?,
    };
    if !ok {
        bail!("the demo's residuals did not separate failed from healthy actuators");
    }
    Ok(())
}

/// The detector of `model` as `fdi synthesize` builds it (sensor banks where the sensors
/// allow, the checks), reported.
fn detector(
    model: &lti::StateSpace,
    direct_term_se: Option<Vec<Vec<f64>>>,
) -> anyhow::Result<monitoring::Detector> {
    let opts = DetectorOptions {
        synthesis: SynthesisParams {
            direct_term_se,
            ..Default::default()
        },
        ..Default::default()
    };
    let built = usecases::detector::synthesize(model, &opts)
        .map_err(|e| crate::words::build_error(e, &"the identified model"))?;
    crate::words::banks(&built.banks, built.detector.inputs.len());
    crate::report::synthesis(&built.detector);
    crate::words::warnings(&built.warnings);
    Ok(built.detector)
}

/// A record held in memory as a data CSV would hold it.
fn as_record(source: &str, t: &[f64], names: &[&[String]], columns: &[&[Vec<f64>]]) -> Record {
    Record {
        source: source.into(),
        names: names.iter().flat_map(|n| n.iter().cloned()).collect(),
        columns: columns.iter().flat_map(|c| c.iter().cloned()).collect(),
        time: Some(t.to_vec()),
    }
}

fn truss_demo(args: &DemoArgs) -> anyhow::Result<bool> {
    let set = truss::sensor_set('A').context("sensor set A")?;
    println!("fdi demo: the paper's Section IV experiment on the simulated eight-bay truss");
    println!("two shakers (u1 at the free end, u2 mid-span), accelerometers at bays 4 and 8 (sensor set A), 1 kHz, 50 s records,");
    println!("1% sensor and force-transducer noise; faulty run: shaker 1 off 20-40 s, shaker 2 off 10-15 s and 30-40 s.\n");
    let healthy = truss::simulate(&truss::SimOptions {
        seed: args.seed,
        ..Default::default()
    });
    let faults = truss::paper_faults();
    let faulty = truss::simulate(&truss::SimOptions {
        seed: args.seed + 1,
        faults: faults.clone(),
        ..Default::default()
    });
    let inputs = vec!["u1".to_string(), "u2".to_string()];
    let outputs: Vec<String> = set.iter().map(|k| format!("a{}", k + 1)).collect();
    let (u, y) = healthy.channels(&set);
    let id = sysid::identify(
        &[IoRecord {
            inputs: &u,
            outputs: &y,
        }],
        truss::DT,
        inputs.clone(),
        outputs.clone(),
        &sysid::IdentifyParams {
            order: Some(160),
            ..Default::default()
        },
    )
    .context("identifying the truss from the healthy record")?;
    let s = &id.settings;
    println!(
        "identified from the healthy record: {} states (OKID observer order {}, ERA Hankel {} x {} blocks)",
        s.order, s.observer_order, s.alpha, s.beta
    );
    if id.spectral_radius >= 1.0 {
        let unstable = id.model.poles().iter().filter(|l| l.norm() >= 1.0).count();
        println!(
            "note: the identified model is unstable (spectral radius {:.4}, {unstable} poles with |lambda| >= 1; `fdi identify` lists them); the detection equations are finite impulse response filters and do not need a stable model",
            id.spectral_radius
        );
    }
    let fe = truss::fe_model();
    println!(
        "{:<28} {:>10} {:>12} {:>8}",
        "horizontal bending mode", "FE (Hz)", "fdi (Hz)", "error"
    );
    for (k, f) in truss::bending_frequencies(&fe, 3).iter().enumerate() {
        let m = id
            .modes
            .iter()
            .min_by(|a, b| {
                (a.frequency_hz - f)
                    .abs()
                    .total_cmp(&(b.frequency_hz - f).abs())
            })
            .context("no identified modes")?;
        println!(
            "{:<28} {:>10.3} {:>12.3} {:>7.3}%",
            k + 1,
            f,
            m.frequency_hz,
            100.0 * (m.frequency_hz - f) / f
        );
    }
    println!();
    let det = detector(&id.model, Some(id.direct_term_se.clone()))?;
    let faulty_outputs: Vec<Vec<f64>> = set
        .iter()
        .map(|&k| faulty.accelerations[k].clone())
        .collect();
    let record = as_record(
        "simulated faulty truss record",
        &faulty.t,
        &[&inputs, &outputs],
        &[&faulty.forces, &faulty_outputs],
    );
    let res = monitoring::monitor::monitor_record(&det, &record, None)?;
    println!();
    let ok = crate::report::against_truth(&det, &res.time, &res.residuals, &faults);
    if let Some(dir) = &args.out_dir {
        let all: Vec<String> = (1..=4).map(|i| format!("a{i}")).collect();
        simulate::write_record(
            &dir.join("healthy.csv"),
            &healthy.t,
            &inputs,
            &healthy.forces,
            &all,
            &healthy.accelerations,
        )?;
        simulate::write_record(
            &dir.join("faulty.csv"),
            &faulty.t,
            &inputs,
            &faulty.forces,
            &all,
            &faulty.accelerations,
        )?;
        simulate::write_truth(
            &dir.join("truth.json"),
            &inputs,
            &faults,
            serde_json::to_value(truss::fe_modes(&fe))?,
            None,
        )?;
        let mut file = ModelFile::new(id.model.clone());
        file.extra.insert("identification".into(), id.metadata());
        file.write(&dir.join("model.json"))?;
        det.write(&dir.join("detector.json"))?;
        crate::io::write_residuals(&dir.join("residuals.csv"), &det, &res.time, &res.residuals)?;
        plot(
            &dir.join("residuals.png"),
            "truss, sensor set A (bays 4 and 8): residuals, shaker-off intervals shaded",
            "residual (m/s^2)",
            &det,
            &res,
            &faults,
        )?;
        println!(
            "\nwrote healthy.csv, faulty.csv, truth.json, model.json, detector.json, residuals.csv, residuals.png to {}",
            dir.display()
        );
    }
    Ok(ok)
}

fn smd_demo(args: &DemoArgs) -> anyhow::Result<bool> {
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
    let det = detector(&model, None)?;
    let record = as_record(
        "simulated Section III record",
        &rec.t,
        &[model.inputs(), model.outputs()],
        &[&rec.commanded, &rec.outputs],
    );
    let res = monitoring::monitor::monitor_record(&det, &record, None)?;
    println!();
    let ok = crate::report::against_truth(&det, &res.time, &res.residuals, &faults);
    if let Some(dir) = &args.out_dir {
        simulate::write_record(
            &dir.join("record.csv"),
            &rec.t,
            model.inputs(),
            &rec.commanded,
            model.outputs(),
            &rec.outputs,
        )?;
        ModelFile::new(model.clone()).write(&dir.join("model.json"))?;
        det.write(&dir.join("detector.json"))?;
        crate::io::write_residuals(&dir.join("residuals.csv"), &det, &res.time, &res.residuals)?;
        plot(
            &dir.join("residuals.png"),
            "Section III system (exact model): residuals, failure intervals shaded",
            "residual (m)",
            &det,
            &res,
            &faults,
        )?;
        println!(
            "\nwrote record.csv, model.json, detector.json, residuals.csv, residuals.png to {}",
            dir.display()
        );
    }
    Ok(ok)
}

/// The residual plot with the known failure intervals shaded.
fn plot(
    path: &std::path::Path,
    title: &str,
    y_label: &str,
    det: &monitoring::Detector,
    res: &monitoring::monitor::Monitored,
    faults: &[testbeds::faults::FaultInterval],
) -> anyhow::Result<()> {
    let shaded: Vec<(usize, f64, f64)> = faults
        .iter()
        .map(|f| (f.actuator, f.start, f.end))
        .collect();
    crate::plot::residuals(
        path,
        &crate::plot::ResidualPlot {
            title,
            y_label,
            time: &res.time,
            residuals: &res.residuals,
            names: &det.inputs,
            shaded: &shaded,
            alarms: &[],
            sensor_alarms: &[],
            statistic: None,
            delivered: None,
            truth_fraction: &[],
            scale: None,
        },
    )
}
