//! `fdi simulate`.

use crate::args::{Measure, SimulateArgs, Testbed};
use anyhow::{bail, Context};
use lti::model_file::ModelFile;
use std::path::Path;
use testbeds::faults::FaultInterval;
use testbeds::{smd, truss};

fn fraction(name: &str, v: f64) -> anyhow::Result<f64> {
    testbeds::noise_fraction(name, v).map_err(anyhow::Error::msg)
}

/// Parses `--fault INPUT:START-END[:FRACTION]` against the test bed's input names.
fn parse_fault(text: &str, inputs: &[String]) -> anyhow::Result<FaultInterval> {
    testbeds::faults::parse(text, inputs).map_err(|e| anyhow::anyhow!("--fault {e}"))
}

pub fn run(args: &SimulateArgs) -> anyhow::Result<()> {
    let dt = match args.testbed {
        Testbed::Smd => smd::DT,
        Testbed::Truss => truss::DT,
    };
    testbeds::record_length(args.seconds, dt).context("--seconds")?;
    match args.testbed {
        Testbed::Smd => simulate_smd(args),
        Testbed::Truss => simulate_truss(args),
    }
}

fn simulate_smd(args: &SimulateArgs) -> anyhow::Result<()> {
    if !args.sensor_fault.is_empty() {
        bail!("--sensor-fault applies to the truss only: the Section III system has one sensor per actuator (q = r), too few to tell a sensor fault from an actuator fault");
    }
    let noise = fraction("--noise", args.noise.unwrap_or(0.0))?;
    let output = match args.measure {
        Measure::Displacement => smd::Output::Displacement,
        Measure::Acceleration => smd::Output::Acceleration,
    };
    let model = smd::model(output);
    let mut faults = if args.faulty {
        smd::fig2_faults()
    } else {
        Vec::new()
    };
    for f in &args.fault {
        faults.push(parse_fault(f, model.inputs())?);
    }
    let rec = smd::simulate(
        &model,
        &smd::SimOptions {
            output,
            seconds: args.seconds,
            noise,
            faults: faults.clone(),
            seed: args.seed,
            ..Default::default()
        },
    );
    write_record(
        &args.out,
        &rec.t,
        model.inputs(),
        &rec.commanded,
        model.outputs(),
        &rec.outputs,
    )?;
    if let Some(path) = &args.model_out {
        let mut file = ModelFile::new(model.clone());
        file.extra.insert(
            "source".into(),
            serde_json::json!(format!(
                "fdi simulate smd: exact ZOH model of the paper's Section III system, {} output",
                args.measure.name()
            )),
        );
        file.write(path)?;
    }
    if let Some(path) = &args.truth_out {
        write_truth(path, model.inputs(), &faults, serde_json::Value::Null)?;
    }
    eprintln!(
        "wrote {} ({} samples, dt = {} s{})",
        args.out.display(),
        rec.t.len(),
        model.dt(),
        if faults.is_empty() {
            ", healthy"
        } else if args.faulty {
            ", Fig. 2 failure profile"
        } else {
            ", with the faults given"
        }
    );
    Ok(())
}

fn simulate_truss(args: &SimulateArgs) -> anyhow::Result<()> {
    if args.measure != Measure::Displacement {
        bail!("--measure applies to smd only: the truss has accelerometers");
    }
    let inputs = ["u1".to_string(), "u2".to_string()];
    let mut faults = if args.faulty {
        truss::paper_faults()
    } else {
        Vec::new()
    };
    for f in &args.fault {
        faults.push(parse_fault(f, &inputs)?);
    }
    let outputs: Vec<String> = (1..=4).map(|i| format!("a{i}")).collect();
    let sensor_faults = args
        .sensor_fault
        .iter()
        .map(|f| {
            testbeds::sensors::parse(f, &outputs).map_err(|e| anyhow::anyhow!("--sensor-fault {e}"))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let defaults = truss::SimOptions::default();
    let band_hz = truss::check_band("--band", args.band.unwrap_or(defaults.band_hz))
        .map_err(anyhow::Error::msg)?;
    let opts = truss::SimOptions {
        band_hz,
        seconds: args.seconds,
        sensor_noise: fraction("--noise", args.noise.unwrap_or(0.01))?,
        force_noise: fraction("--force-noise", args.force_noise.unwrap_or(0.01))?,
        faults: faults.clone(),
        sensor_faults: sensor_faults.clone(),
        seed: args.seed,
        ..defaults
    };
    let rec = truss::simulate(&opts);
    write_record(
        &args.out,
        &rec.t,
        &inputs,
        &rec.forces,
        &outputs,
        &rec.accelerations,
    )?;
    let fe = truss::fe_model();
    if let Some(path) = &args.model_out {
        let mut file = ModelFile::new(truss::model(&fe, &[0, 1, 2, 3]));
        file.extra.insert(
            "source".into(),
            serde_json::json!("fdi simulate truss: the FE truss's modal model (modes below 400 Hz), ZOH at 1 ms, all four accelerometers"),
        );
        file.write(path)?;
    }
    if let Some(path) = &args.truth_out {
        write_truth(
            path,
            &inputs,
            &faults,
            serde_json::to_value(truss::fe_modes(&fe))?,
        )?;
        if !sensor_faults.is_empty() {
            add_sensor_truth(path, &outputs, &sensor_faults)?;
        }
    }
    eprintln!(
        "wrote {} ({} samples, dt = {} s{})",
        args.out.display(),
        rec.t.len(),
        truss::DT,
        if faults.is_empty() && sensor_faults.is_empty() {
            ", healthy"
        } else if args.faulty {
            ", shaker 1 off 20-40 s, shaker 2 off 10-15 s and 30-40 s"
        } else {
            ", with the faults given"
        }
    );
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

/// Writes `t`, the (commanded) inputs and the outputs of a simulated record.
pub fn write_record(
    path: &Path,
    t: &[f64],
    input_names: &[String],
    inputs: &[Vec<f64>],
    output_names: &[String],
    outputs: &[Vec<f64>],
) -> anyhow::Result<()> {
    let mut header = vec!["t".to_string()];
    header.extend(input_names.iter().cloned());
    header.extend(output_names.iter().cloned());
    let mut cols: Vec<&[f64]> = vec![t];
    cols.extend(inputs.iter().map(Vec::as_slice));
    cols.extend(outputs.iter().map(Vec::as_slice));
    lti::record::write_csv(path, &header, &cols)
        .with_context(|| format!("writing {}", path.display()))
}

/// The truth file: fault intervals by input name, and the test bed's modes.
pub fn write_truth(
    path: &Path,
    inputs: &[String],
    faults: &[FaultInterval],
    modes: serde_json::Value,
) -> anyhow::Result<()> {
    let faults: Vec<serde_json::Value> = faults
        .iter()
        .map(
            |f| serde_json::json!({"actuator": inputs[f.actuator], "start": f.start, "end": f.end, "delivered": f.delivered}),
        )
        .collect();
    let text =
        serde_json::to_string_pretty(&serde_json::json!({"faults": faults, "modes": modes}))?
            + "\n";
    lti::atomic::write_string(path, &text).with_context(|| format!("writing {}", path.display()))
}

/// Adds the sensor faults to a truth file just written:
/// `"sensor_faults": [{"sensor", "start", "end", "kind", "value"}]`.
fn add_sensor_truth(
    path: &Path,
    outputs: &[String],
    faults: &[testbeds::sensors::SensorFault],
) -> anyhow::Result<()> {
    use testbeds::sensors::SensorFaultKind;
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut truth: serde_json::Value = serde_json::from_str(&text)?;
    let list: Vec<serde_json::Value> = faults
        .iter()
        .map(|f| {
            let value = match f.fault {
                SensorFaultKind::Gain(g) => serde_json::json!(g),
                SensorFaultKind::Offset(v) => serde_json::json!(v),
                _ => serde_json::Value::Null,
            };
            serde_json::json!({"sensor": outputs[f.sensor], "start": f.start, "end": f.end, "kind": f.fault.name(), "value": value})
        })
        .collect();
    truth["sensor_faults"] = serde_json::Value::Array(list);
    let text = serde_json::to_string_pretty(&truth)? + "\n";
    lti::atomic::write_string(path, &text).with_context(|| format!("writing {}", path.display()))
}
