//! The paper's Section IV experiment on the simulated truss: sensor sets A, B and C.

use monitoring::alarm::{alarms, calibrate, score, CalibrationParams};
use sysid::IdentifyParams;
use testbeds::faults::separation;
use testbeds::truss;

#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn sensor_sets_a_b_c_identify_and_isolate() {
    let fe = truss::fe_model();
    let bending = truss::bending_frequencies(&fe, 2);
    let healthy = truss::simulate(&truss::SimOptions {
        seed: 11,
        ..Default::default()
    });
    let faults = truss::paper_faults();
    let faulty = truss::simulate(&truss::SimOptions {
        seed: 12,
        faults: faults.clone(),
        ..Default::default()
    });
    let second = truss::simulate(&truss::SimOptions {
        seed: 13,
        ..Default::default()
    });
    let mut truth = vec![Vec::new(); 2];
    for f in &faults {
        truth[f.actuator].push((f.start, f.end));
    }
    for set in ['A', 'B', 'C'] {
        let sensors = truss::sensor_set(set).unwrap();
        let id = crate::common::identify_truss(
            &healthy,
            &sensors,
            // The paper's fixed settings (n = 160, the default l = 1000) with the Hankel
            // size this test was written for, ceil(l / 2) blocks: at the present default of
            // l blocks, set B's shaker 2 separates at 9.7 (RMS while off over the largest
            // healthy value; 45 over the healthy RMS) instead of above 10. Detection settings
            // are `fdi design`'s job (crates/design/tests/truss.rs).
            &IdentifyParams {
                order: Some(160),
                alpha: Some(500),
                beta: Some(500),
                ..Default::default()
            },
        );
        assert_eq!(id.model.n(), 160);
        // The first two horizontal bending modes within 0.5% of the FE model's.
        for f in &bending {
            let nearest = id
                .modes
                .iter()
                .map(|m| m.frequency_hz)
                .min_by(|a, b| (a - f).abs().total_cmp(&(b - f).abs()))
                .unwrap();
            assert!(
                (nearest - f).abs() < 0.005 * f,
                "set {set}: FE {f} Hz, identified {nearest} Hz"
            );
            // And among the physical modes, rated consistent (era::physical::PhysicalMode::rate).
            let pm = id
                .physical_modes
                .iter()
                .find(|m| (m.frequency_hz - f).abs() < 0.005 * f)
                .unwrap_or_else(|| panic!("set {set}: no physical mode at {f} Hz"));
            assert!(pm.reported(), "set {set}: {pm:?}");
        }
        // A group whose frequency wanders by 1% or more across the orders rates 0.
        for pm in &id.physical_modes {
            let c = pm.consistency.unwrap();
            if pm.frequency_spread >= 0.01 * pm.frequency_hz {
                assert_eq!(c, 0.0, "set {set}: {pm:?}");
            }
        }
        let det = imatrix::synthesize(&id.model, &Default::default()).unwrap();
        let (u, y) = faulty.channels(&sensors);
        let e = imatrix::residuals(&det, &y, &u).unwrap();
        let time: Vec<f64> = faulty.t[det.horizon..].to_vec();
        for (i, res) in e.iter().enumerate() {
            let s = separation(res, &time, &faults, i, det.horizon as f64 * truss::DT);
            eprintln!("set {set} shaker {}: {s:?}", i + 1);
            assert!(
                s.ratio > 10.0,
                "set {set}, shaker {}: RMS while off {:e}, max while on {:e}",
                i + 1,
                s.rms_failed,
                s.max_healthy
            );
        }
        // Calibrated on a second healthy record, the alarms: every shaker-off interval
        // alarmed within 0.1 s of its onset, ended within 0.5 s of the restart, and no
        // alarm elsewhere or on the wrong shaker.
        let (u, y) = second.channels(&sensors);
        let cal = calibrate(
            &det,
            &[imatrix::residuals(&det, &y, &u).unwrap()],
            &CalibrationParams::default(),
        )
        .unwrap();
        let found = alarms(&cal, &time, &e);
        let sc = score(&found, &truth, 0.5, 50.0);
        eprintln!("set {set}: {sc:?}");
        assert_eq!(
            (sc.missed, sc.split, sc.false_alarms, sc.isolation_errors),
            (0, 0, 0, 0),
            "set {set}: {found:?}"
        );
        for d in &sc.delays {
            assert!((0.0..=0.1).contains(d), "set {set}: onset delay {d} s");
        }
        for l in &sc.end_lags {
            let l = l.expect("every alarm ends after its shaker restarts");
            assert!(
                (0.0..=0.5).contains(&l),
                "set {set}: alarm ends {l} s after the restart"
            );
        }
    }
}
