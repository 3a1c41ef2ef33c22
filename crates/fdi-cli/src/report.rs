//! What the commands print.

use imatrix::Detector;

fn rms(x: &[f64]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

/// One line per actuator after synthesis.
pub fn synthesis(det: &Detector) {
    println!(
        "{} detectors, {} variant, horizon p = {}, model of {} states, {} outputs",
        det.actuators.len(),
        det.variant.name(),
        det.horizon,
        det.states,
        det.outputs.len()
    );
    println!(
        "{:<12} {:>12} {:>12} {:>14} {:>10}",
        "actuator", "gain", "Eq.9 resid", "rank/unknowns", "max |coef|"
    );
    for a in &det.actuators {
        let d = &a.diagnostics;
        let max_coef =
            a.a.iter()
                .flatten()
                .chain(&a.b)
                .fold(0.0f64, |m, v| m.max(v.abs()));
        println!(
            "{:<12} {:>12.4e} {:>12.2e} {:>14} {:>10.3e}",
            a.name,
            d.gain,
            d.eq9_residual,
            format!("{}/{}", d.rank, d.unknowns),
            max_coef
        );
    }
}

/// One line per actuator after monitoring.
pub fn monitor(det: &Detector, residuals: &[Vec<f64>]) {
    println!("{:<12} {:>12} {:>12}", "actuator", "RMS", "max |e|");
    for (a, e) in det.actuators.iter().zip(residuals) {
        let max = e.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        println!("{:<12} {:>12.4e} {:>12.4e}", a.name, rms(e), max);
    }
}

/// Residual level of each actuator inside and outside its known failure intervals.
pub fn against_truth(
    det: &Detector,
    time: &[f64],
    residuals: &[Vec<f64>],
    faults: &[testbeds::faults::FaultInterval],
) -> bool {
    let p = det.horizon as f64 * det.dt;
    println!(
        "{:<10} {:>16} {:>16} {:>12}  verdict",
        "actuator", "RMS while failed", "max while ok", "ratio"
    );
    let mut all_ok = true;
    for (i, (a, e)) in det.actuators.iter().zip(residuals).enumerate() {
        let mine: Vec<_> = faults.iter().filter(|f| f.actuator == i).collect();
        // A residual sample at t sees the actuator's errors from t - p dt to t.
        let failed_at = |t: f64| mine.iter().any(|f| t >= f.start && t - p < f.end);
        let inside: Vec<f64> = time
            .iter()
            .zip(e)
            .filter(|(t, _)| failed_at(**t))
            .map(|(_, v)| *v)
            .collect();
        let ok_max = time
            .iter()
            .zip(e)
            .filter(|(t, _)| !failed_at(**t))
            .fold(0.0f64, |m, (_, v)| m.max(v.abs()));
        let failed_rms = rms(&inside);
        let ratio = if ok_max > 0.0 {
            failed_rms / ok_max
        } else {
            f64::INFINITY
        };
        let ok = !inside.is_empty() && ratio > 10.0;
        all_ok &= ok;
        println!(
            "{:<10} {:>16.4e} {:>16.4e} {:>12.3e}  {}",
            a.name,
            failed_rms,
            ok_max,
            ratio,
            if ok {
                "failures detected, isolated"
            } else {
                "NOT separated"
            }
        );
    }
    all_ok
}

/// The mode table and fit after identification.
pub fn identification(id: &sysid::Identified) {
    let s = &id.settings;
    println!(
        "model of order {}{}, observer order {}, Hankel {} x {} blocks, {} solve (Gram condition {:.1e})",
        s.order,
        if s.order_chosen { " (chosen from the Hankel singular values)" } else { "" },
        s.observer_order,
        s.alpha,
        s.beta,
        s.solver,
        s.gram_condition
    );
    println!(
        "{:>4} {:>12} {:>10} {:>7} {:>7}",
        "mode", "freq (Hz)", "damp (%)", "MPC", "EMAC"
    );
    for (k, m) in id.modes.iter().enumerate() {
        println!(
            "{:>4} {:>12.5} {:>10.4} {:>7.3} {:>7.3}",
            k + 1,
            m.frequency_hz,
            100.0 * m.damping_ratio,
            m.mpc,
            m.emac
        );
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
