//! What the commands print.

use monitoring::Detector;

/// One line per actuator after synthesis.
pub fn synthesis(det: &Detector) {
    synthesis_table(det);
    if let Some(cal) = &det.calibration {
        println!(
            "calibrated on {} healthy samples: windowed RMS over {} samples, {} false alarms per hour targeted",
            cal.samples, cal.window, cal.false_alarm_rate_per_hour
        );
        println!(
            "{:<12} {:>14} {:>14} {:>8}",
            "actuator", "healthy RMS", "threshold", "dof"
        );
        for a in &cal.actuators {
            println!(
                "{:<12} {:>14.4e} {:>14.4e} {:>8.1}",
                a.name, a.healthy_rms, a.threshold, a.dof
            );
        }
        if let Some(d) = &cal.delivered {
            let secs: Vec<String> = d
                .windows
                .iter()
                .map(|w| format!("{:.3} s", *w as f64 * det.dt))
                .collect();
            println!(
                "delivered fraction (matched filter on the signature): windows {}; per window the healthy spread of the estimate (1 sd), the |z| threshold, and the smallest loss caught 95% of the time within it",
                secs.join(", ")
            );
            println!(
                "{:<12} {:>10} {:>8}  spread / threshold / min. detectable loss",
                "actuator", "bias", "window"
            );
            for a in &d.actuators {
                for (j, w) in a.windows.iter().enumerate() {
                    println!(
                        "{:<12} {:>10} {:>8}  {:.4} / {:.2} / {:.4}",
                        if j == 0 { a.name.as_str() } else { "" },
                        if j == 0 {
                            format!("{:+.4}", a.bias)
                        } else {
                            String::new()
                        },
                        secs[j],
                        w.healthy_sd,
                        w.threshold,
                        w.min_detectable_loss
                    );
                }
            }
        }
        if det.drift.as_ref().is_some_and(|d| d.calibration.is_some()) {
            println!(
                "(thresholds of the detectors as identified, which `monitor --drift off` uses; with the drift tracked `monitor` uses those learnt with it, kept beside them in the file, and design's sensitivity is theirs)"
            );
        }
        if let Some(text) = det.drift.as_ref().and_then(drift_fit) {
            println!("{text}");
        }
    }
}

/// What the calibration fitted the tracked scale to, and the worst actuator's contrast on
/// the healthy records tracked with each fit it tried.
fn drift_fit(d: &monitoring::drift::DriftModel) -> Option<String> {
    use monitoring::drift::ScaleFit;
    let (fit, c) = (d.fit?, d.fit_contrast?);
    let (name, own, other, other_name) = match fit {
        ScaleFit::Output => (
            "the model's output error",
            c.output,
            c.residuals,
            "the residuals",
        ),
        ScaleFit::Residuals => (
            "the residuals",
            c.residuals,
            c.output,
            "the model's output error",
        ),
    };
    let own = own.map_or(String::new(), |v| format!(" {v:.1}"));
    if fit == ScaleFit::Residuals && c.output.is_none() && c.output_fitted == Some(0) {
        return Some(format!(
            "drift tracking fits the frequency scale to the residuals: worst-actuator contrast{own} on the healthy records tracked so; the model's output error fitted none of them (simulated from rest it leaves more than {:.0}% of their outputs' energy; `monitor --drift-fit` overrides)",
            100.0 * monitoring::output_error::OUTPUT_FIT_MAX
        ));
    }
    Some(match other {
        Some(v) => format!(
            "drift tracking fits the frequency scale to {name}: worst-actuator contrast{own} on the healthy records tracked so, {v:.1} by {other_name} (the residuals are taken where more than {:.0}% higher; `monitor --drift-fit` overrides)",
            100.0 * (monitoring::drift::FIT_CONTRAST_MARGIN - 1.0)
        ),
        None => format!(
            "drift tracking fits the frequency scale to {name} (as asked): worst-actuator contrast{own} on the healthy records tracked so"
        ),
    })
}

fn synthesis_table(det: &Detector) {
    if crate::progress::verbose() {
        for a in &det.actuators {
            let d = &a.diagnostics;
            let (s1, sn) = (
                d.singular_values.first().copied().unwrap_or(0.0),
                d.singular_values.last().copied().unwrap_or(0.0),
            );
            eprintln!("{}: interaction system {} x {}, singular values {:.3e} .. {:.3e}, cut-off {:.3e}, rank {}", a.name, d.unknowns, d.equations, s1, sn, d.cutoff, d.rank);
        }
    }
    println!(
        "{} detectors, {} variant, horizon p = {}, model of {} states, {} outputs",
        det.actuators.len(),
        det.variant.name(),
        det.horizon,
        det.states,
        det.outputs.len()
    );
    println!(
        "{:<12} {:>12} {:>12} {:>14} {:>10} {:>10}",
        "actuator", "gain", "Eq.9 resid", "rank/unknowns", "max |coef|", "noise gain"
    );
    for a in &det.actuators {
        let d = &a.diagnostics;
        println!(
            "{:<12} {:>12.4e} {:>12.2e} {:>14} {:>10.3e} {:>10.3e}",
            a.name,
            d.gain,
            d.eq9_residual,
            format!("{}/{}", d.rank, d.unknowns),
            imatrix::check::max_coefficient(a),
            d.noise_gain
        );
    }
    println!(
        "gain: |N' C B_i| (or |N' D_i|), residual per unit of the actuator's own error (output units per input unit); Eq.9 resid: relative residual of the interaction system (0 = exact, large = the equation does not decouple); rank/unknowns: singular values kept of the unknowns per row; max |coef|: largest detector coefficient; noise gain: how many times more strongly sensor noise reaches the residual than through a sensor aligned with the actuator (1 at best)"
    );
}

/// The contrast on the calibration records.
pub fn contrast(det: &Detector, contrast: &[f64]) {
    let text: Vec<String> = det
        .inputs
        .iter()
        .zip(contrast)
        .map(|(n, c)| format!("{n} {c:.1}"))
        .collect();
    println!(
        "contrast on the calibration records (signature RMS / residual RMS: what a total failure would show over the healthy level): {}",
        text.join(", ")
    );
}

/// One line per actuator after monitoring: `(RMS, max |e|)` of each residual.
pub fn monitor(det: &Detector, summary: &monitoring::monitor::Summary) {
    println!("{:<12} {:>12} {:>12}", "actuator", "RMS", "max |e|");
    for (a, (rms, max)) in det
        .actuators
        .iter()
        .zip(summary.rms.iter().zip(&summary.max_abs))
    {
        println!("{:<12} {:>12.4e} {:>12.4e}", a.name, rms, max);
    }
}

/// Residual level of each actuator inside and outside its known failure intervals; true
/// when every actuator's RMS while failed is over ten times its largest value while healthy.
pub fn against_truth(
    det: &Detector,
    time: &[f64],
    residuals: &[Vec<f64>],
    faults: &[testbeds::faults::FaultInterval],
) -> bool {
    let window = det.horizon as f64 * det.dt;
    println!(
        "{:<10} {:>16} {:>16} {:>16} {:>10}  verdict",
        "actuator", "RMS while failed", "RMS while ok", "max while ok", "ratio"
    );
    let mut all_ok = true;
    for (i, (a, e)) in det.actuators.iter().zip(residuals).enumerate() {
        let s = testbeds::faults::separation(e, time, faults, i, window);
        // A partial fault lights the residual in proportion to the loss (1 - g): the energy
        // ratio is no verdict on it (its alarms and their delivered fraction are).
        let partial = faults.iter().any(|f| f.actuator == i && f.delivered != 0.0);
        let ok = s.failed_samples > 0 && s.ratio > 10.0;
        all_ok &= ok || partial;
        // Exact models separate by 1e11: exponent notation keeps the column.
        let ratio = if s.ratio < 1e5 {
            format!("{:.2}", s.ratio)
        } else {
            format!("{:.3e}", s.ratio)
        };
        println!(
            "{:<10} {:>16.4e} {:>16.4e} {:>16.4e} {:>10}  {}",
            a.name,
            s.rms_failed,
            s.rms_healthy,
            s.max_healthy,
            ratio,
            if partial {
                "partial faults: see the alarms' delivered fraction"
            } else if ok {
                "failures detected, isolated"
            } else {
                "NOT separated (ratio <= 10)"
            }
        );
    }
    all_ok
}

/// The mode table and fit after identification.
/// The operating point removed: the channel whose mean is largest against its RMS.
pub fn operating_point(op: &lti::offsets::OperatingPoint, inputs: &[String], outputs: &[String]) {
    let largest = inputs
        .iter()
        .zip(op.inputs.iter().zip(&op.input_rms))
        .chain(outputs.iter().zip(op.outputs.iter().zip(&op.output_rms)))
        .map(|(name, (m, rms))| (name, if *rms > 0.0 { m.abs() / rms } else { 0.0 }, *m))
        .max_by(|a, b| a.1.total_cmp(&b.1));
    match largest {
        Some((name, ratio, mean)) if ratio >= 0.01 => println!(
            "offsets: each record's channel means removed, the largest {name}'s ({mean:.4}, {:.0}% of its RMS); kept as the operating point (--keep-offsets to work on the records as they are)",
            100.0 * ratio
        ),
        _ => println!("offsets: every channel's mean is below 1% of its RMS (removed all the same)"),
    }
}

/// How many of the physical modes the table shows without `-v` when none rates
/// [`era::physical::REPORTED_CONSISTENCY`] or more: the most consistent.
const LEAST_SHOWN: usize = 5;

pub fn identification(id: &sysid::Identified) {
    let s = &id.settings;
    println!(
        "model of order {}{}, observer order {}, Hankel {} x {} blocks, {} solve (Gram condition {:.1e})",
        s.order,
        if s.order_chosen { " (chosen automatically)" } else { "" },
        s.observer_order,
        s.alpha,
        s.beta,
        s.solver,
        s.gram_condition
    );
    if let Some(op) = &id.operating_point {
        operating_point(op, id.model.inputs(), id.model.outputs());
    }
    spikes(&id.spikes, id.model.dt());
    coherence(&id.coherence, "`fdi design` tries the outputs without it");
    let nyquist = 0.5 / id.model.dt();
    physical_modes(&id.physical_modes, id.settings.low_band.as_ref());
    let unstable = id.modes.iter().filter(|m| m.damping_ratio < 0.0).count();
    if !crate::progress::verbose() {
        println!(
            "the realized model (order {}) has {} eigenvalue pairs and real poles, {} unstable; -v lists them",
            id.settings.order,
            id.modes.len(),
            unstable
        );
    } else {
        println!(
            "{:>4} {:>12} {:>10} {:>7} {:>7}  note",
            "pole", "freq (Hz)", "damp (%)", "MPC", "EMAC"
        );
        for (k, m) in id.modes.iter().enumerate() {
            let note = if m.eigenvalue[1] == 0.0 {
                if m.eigenvalue[0] < 0.0 {
                    "real, negative: Nyquist, not a mode"
                } else {
                    "real: no oscillation, not a mode"
                }
            } else if m.frequency_hz >= 0.98 * nyquist {
                "at the Nyquist frequency, not a mode"
            } else if m.damping_ratio < 0.0 {
                "unstable"
            } else {
                ""
            };
            println!(
                "{:>4} {:>12.5} {:>10.4} {:>7.3} {:>7.3}  {}",
                k + 1,
                m.frequency_hz,
                100.0 * m.damping_ratio,
                m.mpc,
                m.emac,
                note
            );
        }
    }
    println!(
        "{:<12} {:>16} {:>16}",
        "output", "simulated NRMSE", "observer NRMSE"
    );
    for f in &id.fit {
        let sim = f
            .simulation_nrmse
            .map_or("unstable".to_string(), |v| format!("{v:.4e}"));
        println!("{:<12} {:>16} {:>16.4e}", f.output, sim, f.observer_nrmse);
    }
}

/// One line per actuator: its alarms.
pub fn alarms(cal: &monitoring::alarm::Calibration, found: &[Vec<monitoring::alarm::Alarm>]) {
    println!(
        "{:<12} {:>12} {:>7}  alarms (start-end s, peak, delivered fraction and kind where estimated)",
        "actuator", "threshold", "count"
    );
    let mut driven_hard = false;
    for (a, list) in cal.actuators.iter().zip(found) {
        let text: Vec<String> = list
            .iter()
            .take(6)
            .map(|al| {
                // Noted where what reached the structure (the delivered part of the command)
                // was at least twice the healthy records' strongest.
                let no_command = al
                    .excitation
                    .filter(|x| monitoring::changes::no_command(*x));
                let hard = match (al.excitation, al.delivered) {
                    (Some(x), Some(g))
                        if no_command.is_none()
                            && x * g.abs() >= monitoring::changes::EXCITATION_NOTE =>
                    {
                        format!(", excitation {x:.1}x")
                    }
                    _ => String::new(),
                };
                driven_hard |= !hard.is_empty();
                let est = match (al.delivered, al.kind, no_command) {
                    // A response with no command behind it: no fraction of it to give.
                    (Some(_), Some(kind), Some(x)) => format!(
                        ", no command over it ({x:.1e}x the healthy records'), {}",
                        kind.name()
                    ),
                    // No "-0.000".
                    (Some(g), Some(kind), None) => {
                        let g = if g.abs() < 5e-4 { 0.0 } else { g };
                        format!(", delivered {g:.3} {}", kind.name())
                    }
                    _ => String::new(),
                };
                match al.end {
                    Some(end) => {
                        format!("{:.3}-{:.3} ({:.3e}{est}{hard})", al.start, end, al.peak)
                    }
                    None => format!("{:.3}-on ({:.3e}{est}{hard})", al.start, al.peak),
                }
            })
            .collect();
        let more = if list.len() > 6 {
            format!(" and {} more", list.len() - 6)
        } else {
            String::new()
        };
        println!(
            "{:<12} {:>12.4e} {:>7}  {}{}",
            a.name,
            a.threshold,
            list.len(),
            if list.is_empty() {
                "none".to_string()
            } else {
                text.join(", ")
            },
            more
        );
    }
    if driven_hard {
        println!(
            "excitation: the command's RMS over the alarm against the healthy records' strongest; where its delivered part reaches {:.0}x the structure is driven harder than the detector learnt from, and may respond otherwise (a bridge softens in a strong earthquake): such an alarm can be the structure's, not the actuator's",
            monitoring::changes::EXCITATION_NOTE
        );
    }
}

/// `-v`: the least-squares and realization diagnostics.
pub fn identification_details(id: &sysid::Identified) {
    let s = &id.settings;
    eprintln!(
        "OKID: {} equations ({}), {} unknowns per output, rank {}, {} solve, Gram condition estimate {:.3e}",
        s.equations,
        if s.initial_state == "rest" {
            "every sample, zero history before each record".to_string()
        } else {
            format!("the first {} samples of each record as history", s.observer_order)
        },
        s.unknowns, s.rank, s.solver, s.gram_condition
    );
    for (f, w) in id.fit.iter().zip(&s.whiteness_max) {
        eprintln!("  {}: observer prediction error {:.3e} of the output RMS, largest |autocorrelation| over 20 lags {:.3}", f.output, f.observer_nrmse, w);
    }
    let sv = &id.hankel_singular_values;
    let n = s.order;
    if n > 0 && n <= sv.len() {
        eprintln!(
            "ERA: Hankel {} x {} blocks, singular values s_1 = {:.3e}, s_n = {:.3e}, s_(n+1) = {:.3e}, spectral radius {:.6}",
            s.alpha,
            s.beta,
            sv[0],
            sv[n - 1],
            sv.get(n).copied().unwrap_or(0.0),
            id.spectral_radius
        );
    }
}

/// The candidates of `fdi design` (the best per observer order; every one with `-v`), the
/// winner and why, then the detector as `synthesize` prints it.
pub fn design(d: &design::Design) {
    let Some(s) = &d.detector.design else {
        return;
    };
    println!(
        "model identified on {}; {} candidates scored, and thresholds calibrated, on {}",
        s.identified_on, s.candidates, s.scored_on
    );
    if let Some(op) = &d.detector.operating_point {
        operating_point(op, &d.detector.inputs, &d.detector.outputs);
    }
    spikes(&d.identified.spikes, d.detector.record_dt());
    let o = &d.outputs;
    coherence(
        &o.coherence,
        if o.tried.len() > 1 {
            "searched without it too"
        } else {
            "--weak-outputs try searches without it too"
        },
    );
    if o.tried.len() > 1 {
        println!("outputs: {}", o.reason);
    }
    if let Some(rs) = &d.detector.resample {
        println!(
            "rate: the records decimated by {} to {} Hz (zero-phase low-pass at {:.1} Hz) for identification and scoring; the detector decimates the records it monitors alike (--resample off: the records' rate)",
            rs.factor,
            rate(1.0 / d.detector.dt),
            lti::resample::CUTOFF * 0.5 / d.detector.dt
        );
    }
    if let Some(text) = s.held_out_scale.and_then(design::held_out_scale_problem) {
        eprintln!("warning: {text}; monitor with --drift off");
    }
    if let Some(scale) = s.held_out_scale {
        if (scale - 1.0).abs() > design::SCALE_TOL {
            println!(
                "frequency scale: the held-out data's natural frequencies are {scale:.4} times the identification data's; the candidates were scored at that scale, and the detector (of the identified structure) calibrated with the drift tracked to it; its healthy range of the scale covers both"
            );
        } else {
            println!(
                "frequency scale: the held-out data's natural frequencies are {scale:.4} times the identification data's (within {:.1}%: scored as identified)",
                100.0 * design::SCALE_TOL
            );
        }
    }
    println!(
        "score = the worst actuator's contrast RMS(signature) / RMS(residual) on the held-out healthy data: how many times its healthy level a total failure would show"
    );
    candidates(&d.candidates, Some(d.chosen), &d.detector.inputs);
    println!(
        "chosen: observer order {}, order {}, horizon {}, Hankel {} x {} blocks: {}",
        s.observer_order, s.order, s.horizon, s.alpha, s.beta, s.reason
    );
    let id = &d.identified;
    let unstable = d.candidates[d.chosen].unstable;
    println!(
        "model: {} states, {} modes{}",
        id.model.n(),
        id.modes.len(),
        if unstable > 0 {
            format!(", {unstable} unstable (harmless to the detector, which is a finite impulse response; the model is not for simulation)")
        } else {
            String::new()
        }
    );
    synthesis(&d.detector);
}

/// What a refused `fdi design` tried: its candidates, and those it calibrated, none of which
/// sees a total failure within `bound` seconds (the first, the one it chose, is what the
/// sensitivity table that follows describes).
pub fn refused_search(tried: &design::Tried, names: &[String], bound: f64) {
    if tried.candidates.is_empty() {
        return;
    }
    println!(
        "{} candidates scored on the held-out data (score = the worst actuator's contrast RMS(signature) / RMS(residual)):",
        tried.candidates.len()
    );
    candidates(&tried.candidates, tried.calibrated.first().copied(), names);
    let calibrated: Vec<String> = tried
        .calibrated
        .iter()
        .filter_map(|&k| tried.candidates.get(k))
        .map(|c| {
            format!(
                "observer order {}, order {}, horizon {} (score {:.2})",
                c.observer_order, c.order, c.horizon, c.score
            )
        })
        .collect();
    println!(
        "calibrated, and none sees a total failure of every actuator within {bound:.2} s: {}; the chosen one (*) can see:",
        calibrated.join("; ")
    );
}

/// The table of `fdi design`'s candidates: the best per observer order and `chosen` (marked
/// `*`); every one with `-v`.
pub fn candidates(cands: &[design::Candidate], chosen: Option<usize>, names: &[String]) {
    let all = crate::progress::verbose();
    let row = |c: &design::Candidate, mark: &str| {
        let contrast: Vec<String> = c.contrast.iter().map(|v| format!("{v:.1}")).collect();
        println!(
            "{:<2}{:>8} {:>6} {:>8} {:>8} {:>8.2} {:>9} {:>9}  {}",
            mark,
            c.observer_order,
            c.order,
            c.horizon,
            format!("{:.0e}", c.rel_tol),
            c.score,
            c.unstable,
            c.alpha,
            match &c.failed {
                Some(why) => format!("failed: {why}"),
                None if all => format!("{}  ({:.2} s)", contrast.join(" / "), c.seconds),
                None => contrast.join(" / "),
            }
        );
    };
    println!(
        "  {:>8} {:>6} {:>8} {:>8} {:>8} {:>9} {:>9}  contrast per actuator ({})",
        "observer",
        "order",
        "horizon",
        "cut-off",
        "score",
        "unstable",
        "Hankel",
        names.join(" / ")
    );
    let mut orders: Vec<usize> = cands.iter().map(|c| c.observer_order).collect();
    orders.sort_unstable();
    orders.dedup();
    for l in orders {
        let of_l: Vec<usize> = (0..cands.len())
            .filter(|&k| cands[k].observer_order == l)
            .collect();
        let best = of_l
            .iter()
            .copied()
            .max_by(|&a, &b| cands[a].score.total_cmp(&cands[b].score));
        for k in of_l {
            if all || Some(k) == best || Some(k) == chosen {
                let mark = if Some(k) == chosen { "*" } else { "" };
                row(&cands[k], mark);
            }
        }
    }
    if !all {
        println!("(the best per observer order, and the chosen one, marked *; -v lists all)");
    }
}

/// The sensor alarms of a detector with sensor banks.
pub fn sensor_alarms(
    det: &monitoring::Detector,
    sensors: &[Vec<monitoring::isolation::SensorAlarm>],
) {
    println!(
        "{:<12} {:>7}  sensor alarms (start-end s, kind)",
        "sensor", "count"
    );
    for (name, list) in det.outputs.iter().zip(sensors) {
        let text: Vec<String> = list
            .iter()
            .take(6)
            .map(|a| {
                let end = a.end.map_or("on".to_string(), |e| format!("{e:.3}"));
                match a.gain {
                    Some(g) => format!("{:.3}-{end} ({} {g:.2})", a.start, a.kind),
                    None => format!("{:.3}-{end} ({})", a.start, a.kind),
                }
            })
            .collect();
        println!(
            "{:<12} {:>7}  {}{}",
            name,
            list.len(),
            if list.is_empty() {
                "none".to_string()
            } else {
                text.join(", ")
            },
            if list.len() > 6 {
                format!(" and {} more", list.len() - 6)
            } else {
                String::new()
            }
        );
    }
}

/// A sample rate for the reader: to six decimals, trailing zeros dropped (`50`, not
/// `50.00000000000001` from a time column's rounding).
fn rate(hz: f64) -> String {
    let s = format!("{hz:.6}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// The drift tracking's result: the record's frequency scale and the structure alarms.
pub fn structure(structure: Option<&monitoring::monitor::Structure>) {
    let Some(s) = structure else {
        return;
    };
    let alarms: Vec<String> = s
        .alarms
        .iter()
        .map(|a| {
            let end = a.end.map_or("on".to_string(), |e| format!("{e:.3}"));
            format!(
                "{:.3}-{end} ({}, scale {:.5})",
                a.start, a.kind, a.frequency_scale
            )
        })
        .collect();
    if let Some(text) = &s.fit_warning {
        eprintln!("warning: {text}");
    }
    if let Some(end) = s.at_range_end {
        eprintln!(
            "warning: the tracked frequency scale sits at the end of the range it may follow ({end:.5}) over most of the record: the structure may have moved further, or the record's excitation differs from the healthy records' so that no scale in range explains it; a wider --drift-range, or --drift off"
        );
    }
    println!(
        "structure: frequency scale {:.5} (median of the tracked scale; 1 = the detector's model); structure alarms: {}",
        s.frequency_scale,
        if alarms.is_empty() {
            "none".to_string()
        } else {
            alarms.join(", ")
        }
    );
    if let Some(first) = s.series.first() {
        println!(
            "the first search of the frequency scale ended at {:.3} s: the alarms of the rows before were decided then, at the scale it found",
            first.t
        );
    }
}

/// The offset check of a monitored record: a warning when its offsets are not those the
/// detector was calibrated about (nothing when they are, or without an operating point).
pub fn offsets(det: &monitoring::Detector, offsets: Option<&monitoring::offsets::Offsets>) {
    if let Some(text) = offsets.and_then(|o| o.warning(det)) {
        eprintln!("warning: {text}");
    }
}

/// What the calibrated detector can see: per actuator, the time to detect a total failure
/// and a 50% loss, and the smallest loss detected within 1, 10 and 60 s.
pub fn sensitivity(s: &[monitoring::sensitivity::ActuatorSensitivity], bound: f64) {
    println!(
        "what the detector can see (95% of the time, at the calibrated false-alarm rate; a total failure must be seen within {bound:.2} s):"
    );
    let bounds: Vec<String> = monitoring::sensitivity::BOUNDS_S
        .iter()
        .map(|b| format!("loss in {b:.0} s"))
        .collect();
    println!(
        "{:<10} {:>13} {:>13} {}",
        "actuator",
        "total failure",
        "50% loss",
        bounds
            .iter()
            .map(|b| format!("{b:>12}"))
            .collect::<Vec<_>>()
            .join(" ")
    );
    let time = |t: Option<f64>| t.map_or("never".to_string(), |t| format!("{t:.2} s"));
    for a in s {
        let losses: Vec<String> = a
            .smallest_loss
            .iter()
            .map(|(_, l)| {
                let text = match l {
                    Some(l) if *l <= 1.0 => format!("{:.0}%", 100.0 * l),
                    _ => "none".into(),
                };
                format!("{text:>12}")
            })
            .collect();
        println!(
            "{:<10} {:>13} {:>13} {}",
            a.name,
            time(a.total_failure_s),
            time(a.half_loss_s),
            losses.join(" ")
        );
    }
}

/// Each output's coherence with the inputs, and the weak channels with `what` to do.
pub fn coherence(channels: &[sysid::ChannelCoherence], what: &str) {
    if channels.is_empty() {
        return;
    }
    let list: Vec<String> = channels
        .iter()
        .map(|c| format!("{} {:.2}", c.output, c.explained))
        .collect();
    println!(
        "coherence with the inputs (the share of each output's energy they explain; lower bounds where the structure rings longer than the spectra's segments): {}",
        list.join(", ")
    );
    let shares: Vec<f64> = channels.iter().map(|c| c.explained).collect();
    for c in lti::coherence::weak(&shares)
        .into_iter()
        .map(|k| &channels[k])
    {
        if c.silent {
            println!(
                "  {} does not vary in any record (a dead, disconnected or stuck sensor): a detection equation has nothing to see with it; {what}",
                c.output
            );
        } else {
            println!(
                "  {} carries much excitation the inputs do not measure ({:.0}% explained): a detection equation on it hears that as a fault; {what}",
                c.output,
                100.0 * c.explained
            );
        }
    }
}

/// The spikes found (and repaired) before identification, per channel (sample times at
/// `dt`, from each record's start).
pub fn spikes(reports: &[sysid::SpikeReport], dt: f64) {
    for r in reports {
        let mut at: Vec<String> = r
            .spikes
            .iter()
            .take(5)
            .map(|k| format!("{:.3} s", *k as f64 * dt))
            .collect();
        if r.spikes.len() > 5 {
            at.push("...".into());
        }
        if r.repaired {
            println!(
                "spikes: record {} {}: {} sample(s) repaired (the mean of the samples either side), at {}",
                r.record,
                r.channel,
                r.spikes.len(),
                at.join(", ")
            );
        } else {
            println!(
                "spikes: record {} {}: {} sample(s) jump away from their neighbours and back, at {}; left as they are (--repair-spikes repairs isolated ones; in impulsive records some are genuine)",
                r.record,
                r.channel,
                r.spikes.len(),
                at.join(", ")
            );
        }
    }
}

/// Where the time of `what` went, stage by stage (`-v`), on standard error: a measurement of
/// this run, never in a file.
pub fn timings(what: &str, t: &lti::timing::Timings) {
    if t.is_empty() {
        return;
    }
    eprintln!("{what}: wall-clock time by stage");
    for s in &t.stages {
        let count = if s.count > 1 {
            format!(" ({} runs)", s.count)
        } else {
            String::new()
        };
        eprintln!("  {:<28} {:>9.3} s{count}", s.name, s.seconds);
    }
    eprintln!("  {:<28} {:>9.3} s", "all stages", t.total());
}

/// The table of the physical modes, by frequency, each with its consistency
/// ([`era::physical::PhysicalMode::rate`]): those rated at least
/// [`era::physical::REPORTED_CONSISTENCY`] (marked, and named after the table), or with
/// none rated so the [`LEAST_SHOWN`] most consistent; `-v` every one (a low rating can be the
/// Hankel matrix's, a well-damped high mode decaying before its last block rows, rather
/// than the mode's). The numbers are those of the whole list, as `-v` and the model file
/// have it.
fn physical_modes(modes: &[era::physical::PhysicalMode], low_band: Option<&sysid::LowBand>) {
    if modes.is_empty() {
        println!("physical modes: none stood out over the sweep of orders");
        return;
    }
    let floor = era::physical::REPORTED_CONSISTENCY;
    println!(
        "physical modes (stable over a sweep of model orders; +- the spread across orders; * consistency {floor} or more):"
    );
    if let Some(b) = low_band {
        println!(
            "  below {:.1} Hz: from the records low-passed and decimated to {} Hz, which keeps {}% of each output's energy (--single-band: from the records' rate only)",
            b.below_hz,
            rate(b.sample_rate_hz),
            100.0 * sysid::LOW_BAND_ENERGY
        );
    }
    println!(
        "{:>4} {:>18} {:>16} {:>7} {:>7} {:>14} {:>9} {:>9}",
        "mode", "freq (Hz)", "damp (%)", "MPC", "EMAC", "orders (n)", "rate (Hz)", "consist."
    );
    let consistency = |m: &era::physical::PhysicalMode| m.consistency.unwrap_or(0.0);
    let mut shown: Vec<usize> = if crate::progress::verbose() {
        (0..modes.len()).collect()
    } else if modes.iter().any(|m| m.reported()) {
        (0..modes.len()).filter(|&k| modes[k].reported()).collect()
    } else {
        let mut best: Vec<usize> = (0..modes.len()).collect();
        best.sort_by(|&a, &b| consistency(&modes[b]).total_cmp(&consistency(&modes[a])));
        best.truncate(LEAST_SHOWN);
        best
    };
    shown.sort_unstable();
    for &k in &shown {
        let m = &modes[k];
        let mark = if m.reported() { "*" } else { " " };
        println!(
            "{:>4} {:>9.4} +-{:>7.4} {:>7.3} +-{:>6.3} {:>7.3} {:>7} {:>14} {:>9} {:>8}{mark}",
            k + 1,
            m.frequency_hz,
            m.frequency_spread,
            100.0 * m.damping_ratio,
            100.0 * m.damping_spread,
            m.mpc,
            m.emac.map_or("-".to_string(), |e| format!("{e:.3}")),
            format!("{}-{} ({})", m.orders[0], m.orders[1], m.count),
            m.sample_rate_hz.map_or("-".to_string(), rate),
            m.consistency.map_or("-".to_string(), |c| format!("{c:.2}"))
        );
    }
    if shown.len() < modes.len() {
        println!(
            "  {} more stable column(s) of the sweep, rated below {floor}: -v lists every one",
            modes.len() - shown.len()
        );
    }
    let mut ranked: Vec<&era::physical::PhysicalMode> =
        modes.iter().filter(|m| m.reported()).collect();
    ranked.sort_by(|a, b| {
        let c = |m: &era::physical::PhysicalMode| m.consistency.unwrap_or(0.0);
        c(b).total_cmp(&c(a))
    });
    if ranked.is_empty() {
        println!(
            "  none of the {} rates {floor} or more in consistency (persistence x MPC x frequency steadiness): read them with care",
            modes.len()
        );
    } else {
        let names: Vec<String> = ranked
            .iter()
            .map(|m| format!("{:.2} Hz", m.frequency_hz))
            .collect();
        println!(
            "  {} of {} rate {floor} or more in consistency (persistence x MPC x frequency steadiness), most consistent first: {}",
            ranked.len(),
            modes.len(),
            names.join(", ")
        );
    }
}
