//! What to do about an error: the flag advice that the library errors leave to the command
//! line (libraries describe the problem; only the CLI knows its flags).

use files::record::RecordError;
use imatrix::SynthesisError;
use monitoring::alarm::CalibrationError;
use monitoring::monitor::MonitorError;
use monitoring::DetectorFileError;

/// The advice for the first error in the chain that has one.
pub fn for_error(err: &anyhow::Error) -> Option<String> {
    err.chain().find_map(|e| {
        if let Some(e) = e.downcast_ref::<RecordError>() {
            record(e)
        } else if let Some(e) = e.downcast_ref::<MonitorError>() {
            monitor(e)
        } else if let Some(e) = e.downcast_ref::<SynthesisError>() {
            synthesis(e)
        } else if let Some(e) = e.downcast_ref::<DetectorFileError>() {
            detector_file(e)
        } else if let Some(e) = e.downcast_ref::<CalibrationError>() {
            calibration(e)
        } else if let Some(e) = e.downcast_ref::<sysid::SysidError>() {
            sysid(e)
        } else if let Some(e) = e.downcast_ref::<okid::OkidError>() {
            okid(e)
        } else if let Some(e) = e.downcast_ref::<era::EraError>() {
            era(e)
        } else {
            None
        }
    })
}

fn record(e: &RecordError) -> Option<String> {
    Some(match e {
        RecordError::NoTime { .. } => {
            "add a time column or pass --dt SECONDS (the sample time)".into()
        }
        RecordError::DtConflict { .. } => "drop --dt, or fix it or the time column".into(),
        RecordError::BadDt(_) => "--dt takes the sample time in seconds, e.g. --dt 0.001".into(),
        RecordError::TooShort { .. } => {
            "use a longer record (or pass --dt SECONDS for a record of one sample)".into()
        }
        RecordError::Mat { message, .. } if message.contains("column names") => {
            "--columns NAMES names the channels of a MAT file's one matrix, comma-separated".into()
        }
        RecordError::MissingChannel { name, .. } if name.contains(' ') => {
            "channel lists are comma-separated: --inputs u1,u2".into()
        }
        RecordError::Io { path, source }
            if source.kind() == std::io::ErrorKind::NotFound && path.extension().is_none() =>
        {
            format!(
                "is {:?} a channel name? channel lists are comma-separated, without spaces: --inputs u1,u2",
                path.display().to_string()
            )
        }
        _ => return None,
    })
}

fn monitor(e: &MonitorError) -> Option<String> {
    match e {
        MonitorError::Record(e) => record(e),
        MonitorError::InRecord { error, .. } => monitor(error),
        MonitorError::Drift(_) => Some(
            "monitor with --drift off to use the detectors as identified, or narrow --drift-range"
                .into(),
        ),
        MonitorError::SampleTime { expected, .. } => Some(format!(
            "resample the record to the detector's {expected} s, or identify and synthesize at this rate (check --dt)"
        )),
        MonitorError::Time { .. } => {
            Some("resample the record onto a uniform time grid first".into())
        }
        _ => None,
    }
}

fn synthesis(e: &SynthesisError) -> Option<String> {
    match e {
        SynthesisError::InfeasibleHorizon { minimal, .. } => Some(format!(
            "use --horizon {minimal} or more, or leave --horizon out for the smallest"
        )),
        SynthesisError::TooLarge {
            largest: Some(l), ..
        } => Some(format!("use --horizon {l} or less")),
        _ => None,
    }
}

fn detector_file(e: &DetectorFileError) -> Option<String> {
    match e {
        DetectorFileError::Json { .. } | DetectorFileError::Invalid { .. } => Some(
            "make a detector file with `fdi synthesize MODEL.json --out DETECTOR.json` (monitor takes the detector first, then the data)"
                .into(),
        ),
        DetectorFileError::Version { .. } => {
            Some("synthesize it again with this fdi (`fdi synthesize`)".into())
        }
        _ => None,
    }
}

fn calibration(e: &CalibrationError) -> Option<String> {
    match e {
        CalibrationError::TooShort { .. } => {
            Some("calibrate on longer healthy records, or use a shorter --window".into())
        }
        CalibrationError::BadParameter(m) if m.contains("window") => Some(format!(
            "--window takes 1 to {} samples",
            monitoring::alarm::MAX_WINDOW
        )),
        _ => None,
    }
}

fn sysid(e: &sysid::SysidError) -> Option<String> {
    match e {
        sysid::SysidError::Okid(e) => okid(e),
        sysid::SysidError::Era(e) => era(e),
        sysid::SysidError::OrderTooLarge { max, .. } => Some(format!("use --order {max} or less")),
        _ => None,
    }
}

fn okid(e: &okid::OkidError) -> Option<String> {
    match e {
        okid::OkidError::TooLittleData { max_order, .. } => Some(format!(
            "use --observer-order {max_order} or less (by default it is at least --order / outputs), or more data"
        )),
        okid::OkidError::TooLarge { max_order, .. } => Some(format!(
            "use --observer-order {max_order} or less (by default it is at least --order / outputs)"
        )),
        _ => None,
    }
}

fn era(e: &era::EraError) -> Option<String> {
    match e {
        era::EraError::TooLarge { .. } => Some(
            "use smaller --alpha/--beta (their default is the observer order), or a smaller --era-dc"
                .into(),
        ),
        // Below the Hankel matrix's size its numerical rank holds the order: an observer of
        // order `l` makes Markov parameters of at most `l q` states, noise-free data of an
        // `n`-state system `n`, whatever the Hankel size.
        era::EraError::OrderTooLarge {
            max, rows, cols, ..
        } if 0 < *max && max < rows.min(cols) => Some(format!(
            "lower --order to {max} or less: the Markov parameters hold {max} states (an observer of order l gives at most l x outputs, so a larger --observer-order can give more; noise-free data of an n-state system give n; larger --alpha/--beta add none)"
        )),
        era::EraError::OrderTooLarge { .. } => Some(
            "lower --order, or raise --observer-order or --alpha/--beta".into(),
        ),
        era::EraError::TooFewMarkov { .. } => {
            Some("lower --alpha/--beta or --era-dc".into())
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The order hint names the rank where the Markov parameters hold some states, and says
    /// nothing of lowering the order to 0 where they hold none.
    #[test]
    fn the_order_hint_names_a_rank_above_zero_only() {
        let e = |max| era::EraError::OrderTooLarge {
            order: 5,
            max,
            rows: 10,
            cols: 10,
        };
        let some = era(&e(3)).unwrap();
        assert!(some.starts_with("lower --order to 3 or less"), "{some}");
        let none = era(&e(0)).unwrap();
        assert!(!none.contains("to 0"), "{none}");
        assert!(none.contains("raise --observer-order"), "{none}");
    }
}
