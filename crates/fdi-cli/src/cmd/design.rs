//! `fdi design`.

use crate::args::DesignArgs;
use anyhow::Context;
use design::{DesignError, DesignParams};
use lti::IoRecord;
use monitoring::alarm::CalibrationParams;

pub fn run(args: &DesignArgs) -> anyhow::Result<()> {
    if let Some(plot) = &args.plot {
        crate::plot::check_extension(plot)?;
    }
    crate::io::with_records(
        &args.data,
        &args.inputs,
        &args.outputs,
        args.columns.as_deref(),
        args.dt,
        |io, dt| run_on(args, io, dt),
    )
}

fn run_on(args: &DesignArgs, io: &[IoRecord<'_>], dt: f64) -> anyhow::Result<()> {
    let params = DesignParams {
        observer_order_list: args.observer_orders.clone(),
        order_list: args.orders.clone(),
        max_order: args.max_order,
        variant: args.variant.variant(),
        taper: args.taper,
        holdout: args.holdout,
        min_contrast: args.min_contrast,
        calibration: CalibrationParams {
            window: args.window,
            false_alarm_rate: args.false_alarm_rate,
            ..Default::default()
        },
        initial_state: if args.from_rest {
            okid::InitialState::Rest
        } else {
            okid::InitialState::Unknown
        },
        sensor_banks: args.sensor_banks == crate::args::SensorBanks::Auto,
        keep_offsets: args.keep_offsets,
        repair_spikes: args.repair_spikes,
        max_detection_time: args.max_detection_time,
        weak_outputs: match args.weak_outputs {
            crate::args::WeakOutputsArg::Try => design::outputs::WeakOutputs::Try,
            crate::args::WeakOutputsArg::Keep => design::outputs::WeakOutputs::Keep,
        },
        band: match args.resample.as_str() {
            "auto" => design::Band::Auto,
            "off" => design::Band::Records,
            hz => {
                let hz: f64 = hz.parse().map_err(|_| {
                    anyhow::anyhow!("--resample {hz}: expected a rate in Hz, auto or off")
                })?;
                design::Band::Factor(lti::resample::factor(dt, hz).context("--resample")?)
            }
        },
        ..Default::default()
    };
    let files = args
        .data
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ");
    let spin = crate::progress::spinner(
        "designing: OKID per observer order, ERA and synthesis per model order, scored on held-out data",
    );
    let result = design::design(io, dt, args.inputs.clone(), args.outputs.clone(), &params);
    spin.finish_and_clear();
    let d = match result {
        Ok(d) => d,
        Err(e @ DesignError::LowContrast { .. }) => {
            return Err(anyhow::anyhow!("{e}")).context(format!(
                "designing a detector from {files}; no file written. {} (--min-contrast)",
                capitalized(design::LOW_CONTRAST_ADVICE)
            ))
        }
        Err(DesignError::Undetectable {
            actuator,
            total_failure_s,
            max_detection_time,
            score,
            sensitivity,
            tried,
        }) => {
            crate::report::refused_search(&tried, &args.inputs, max_detection_time);
            crate::report::sensitivity(&sensitivity, max_detection_time);
            if crate::progress::verbose() {
                crate::report::timings("design", &tried.timings);
            }
            let e = DesignError::Undetectable {
                actuator,
                total_failure_s,
                max_detection_time,
                score,
                sensitivity,
                tried,
            };
            return Err(anyhow::anyhow!("{e} (worst-actuator contrast {score:.2})")).context(
                format!(
                    "designing a detector from {files}; no file written. {} (--max-detection-time)",
                    capitalized(design::UNDETECTABLE_ADVICE)
                ),
            );
        }
        Err(e) => return Err(e).with_context(|| format!("designing a detector from {files}")),
    };
    crate::report::design(&d);
    if crate::progress::verbose() {
        crate::report::timings("design", &d.timings);
    }
    if let Some(s) = &d.sensitivity {
        crate::report::sensitivity(s, d.max_detection_time);
    }
    crate::words::banks(&d.banks, d.detector.inputs.len());
    // The detector's own checks, with the contrast measured: warnings only.
    crate::words::warnings(&d.warnings);
    if let Some(why) = &d.no_delivered {
        eprintln!("warning: no delivered-fraction test: {why}");
    }
    d.detector.write(&args.out)?;
    eprintln!("wrote {}", args.out.display());
    if let Some(path) = &args.model_out {
        crate::io::write_model(path, &d.identified, &args.data)?;
    }
    if let Some(plot) = &args.plot {
        let name = args
            .data
            .iter()
            .filter_map(|p| p.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .collect::<Vec<_>>()
            .join(", ");
        crate::plot::design(plot, &format!("design from {name}"), &d)?;
        eprintln!("wrote {}", plot.display());
    }
    Ok(())
}

/// `text` with its first letter in upper case.
fn capitalized(text: &str) -> String {
    let mut chars = text.chars();
    chars.next().map_or_else(String::new, |c| {
        c.to_uppercase().chain(chars).collect::<String>()
    })
}
