//! `fdi simulate`.

use crate::args::{Measure, SimulateArgs, Testbed};
use anyhow::Context;
use files::model_file::ModelFile;
use std::path::Path;
use testbeds::faults::FaultInterval;
use usecases::scenario::{self, Scenario, ScenarioError};

fn parse_fault(text: &str, inputs: &[String]) -> anyhow::Result<FaultInterval> {
    testbeds::faults::parse(text, inputs).map_err(|e| anyhow::anyhow!("--fault {e}"))
}

pub fn run(args: &SimulateArgs) -> anyhow::Result<()> {
    let testbed = match args.testbed {
        Testbed::Smd => scenario::Testbed::Smd,
        Testbed::Truss => scenario::Testbed::Truss,
    };
    let (inputs, outputs) = (testbed.inputs(), testbed.outputs());
    let faults = args
        .fault
        .iter()
        .map(|f| parse_fault(f, &inputs))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let sensor_faults = args
        .sensor_fault
        .iter()
        .map(|f| {
            testbeds::sensors::parse(f, &outputs).map_err(|e| anyhow::anyhow!("--sensor-fault {e}"))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let damage = args
        .damage
        .iter()
        .map(|d| {
            testbeds::truss::Structure::parse_damage(d).map_err(|e| anyhow::anyhow!("--damage {e}"))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let structure = testbeds::truss::Structure {
        frequency_scale: args.frequency_scale.unwrap_or(1.0),
        damage,
    };
    let sim = scenario::simulate(&Scenario {
        testbed,
        seconds: args.seconds,
        noise: args.noise,
        force_noise: args.force_noise,
        band_hz: args.band,
        paper_faults: args.faulty,
        faults,
        sensor_faults,
        acceleration: args.measure == Measure::Acceleration,
        structure,
        seed: args.seed,
    })
    .map_err(words)?;
    write_record(
        &args.out,
        &sim.t,
        &inputs,
        &sim.inputs,
        &outputs,
        &sim.outputs,
    )?;
    if let Some(path) = &args.model_out {
        let source = match testbed {
            scenario::Testbed::Smd => format!(
                "fdi simulate smd: exact ZOH model of the paper's Section III system, {} output",
                args.measure.name()
            ),
            scenario::Testbed::Truss => "fdi simulate truss: the FE truss's modal model (modes below 400 Hz), ZOH at 1 ms, all four accelerometers".into(),
        };
        let mut file = ModelFile::new(sim.model.clone());
        file.extra
            .insert("source".into(), serde_json::json!(source));
        file.write(path)?;
    }
    if let Some(path) = &args.truth_out {
        let modes = match testbed {
            scenario::Testbed::Smd => serde_json::Value::Null,
            scenario::Testbed::Truss => serde_json::to_value(&sim.fe_modes)?,
        };
        write_truth(path, &inputs, &sim.faults, modes, sim.structure.as_ref())?;
        if !sim.sensor_faults.is_empty() {
            add_sensor_truth(path, &outputs, &sim.sensor_faults)?;
        }
    }
    let healthy = sim.faults.is_empty() && sim.sensor_faults.is_empty();
    eprintln!(
        "wrote {} ({} samples, dt = {} s{})",
        args.out.display(),
        sim.t.len(),
        sim.model.dt(),
        match (healthy, args.faulty, testbed) {
            (true, _, _) => ", healthy",
            (false, true, scenario::Testbed::Smd) => ", Fig. 2 failure profile",
            (false, true, scenario::Testbed::Truss) => {
                ", shaker 1 off 20-40 s, shaker 2 off 10-15 s and 30-40 s"
            }
            (false, false, _) => ", with the faults given",
        }
    );
    Ok(())
}

/// A scenario's problem with the flag to change.
fn words(e: ScenarioError) -> anyhow::Error {
    use scenario::Setting;
    match e {
        ScenarioError::Seconds(m) => anyhow::anyhow!("--seconds: {m}"),
        ScenarioError::Noise { force, message } => anyhow::anyhow!(
            "{}: {message}",
            if force { "--force-noise" } else { "--noise" }
        ),
        ScenarioError::Band(m) => anyhow::anyhow!("--band: {m}"),
        ScenarioError::Structure(m) => anyhow::anyhow!("--frequency-scale / --damage: {m}"),
        ScenarioError::NotForTestbed { setting, .. } => anyhow::anyhow!(match setting {
            Setting::SensorFaults => "--sensor-fault applies to the truss only: the Section III system has one sensor per actuator (q = r), too few to tell a sensor fault from an actuator fault",
            Setting::Measure => "--measure applies to smd only: the truss has accelerometers",
            Setting::ForceNoise => "--force-noise applies to the truss only",
            Setting::Band => "--band applies to the truss only",
            Setting::Structure => "--frequency-scale and --damage apply to the truss only",
        }),
        other => anyhow::Error::new(other),
    }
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
    files::record::write_csv(path, &header, &cols)
        .with_context(|| format!("writing {}", path.display()))
}

/// The truth file: fault intervals by input name, and the test bed's modes.
pub fn write_truth(
    path: &Path,
    inputs: &[String],
    faults: &[FaultInterval],
    modes: serde_json::Value,
    structure: Option<&scenario::StructureTruth>,
) -> anyhow::Result<()> {
    let faults: Vec<serde_json::Value> = faults
        .iter()
        .map(
            |f| serde_json::json!({"actuator": inputs[f.actuator], "start": f.start, "end": f.end, "delivered": f.delivered}),
        )
        .collect();
    let mut truth = serde_json::json!({"faults": faults, "modes": modes});
    if let Some(structure) = structure {
        truth["structure"] = serde_json::to_value(structure)?;
    }
    let text = serde_json::to_string_pretty(&truth)? + "\n";
    files::atomic::write_string(path, &text).with_context(|| format!("writing {}", path.display()))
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
    files::atomic::write_string(path, &text).with_context(|| format!("writing {}", path.display()))
}
