//! Decisions from identified models: calibrated thresholds, one alarm per failure.

use crate::common::{channels, identify_smd, order6};
use monitoring::alarm::{alarms, calibrate, score, CalibrationParams};
use testbeds::smd::{self, Output, SimOptions};

#[test]
fn section3_identified_calibrated_one_alarm_per_fault_over_ten_seeds() {
    let model = smd::model(Output::Displacement);
    for seed in 0..10u64 {
        let sim = |seconds: f64, s: u64, faults| {
            smd::simulate(
                &model,
                &SimOptions {
                    seconds,
                    noise: 0.001,
                    seed: s,
                    faults,
                    ..Default::default()
                },
            )
        };
        let healthy = sim(499.9, 100 + seed, Vec::new());
        let id = identify_smd(&healthy, &order6());
        let det = imatrix::synthesize(&id.model, &Default::default()).unwrap();
        let second = sim(499.9, 200 + seed, Vec::new());
        let (u, y) = channels(&second);
        let cal = calibrate(
            &det,
            &[imatrix::residuals(&det, &y, &u).unwrap()],
            &CalibrationParams::default(),
        )
        .unwrap();
        let faulty = sim(50.0, 300 + seed, smd::fig2_faults());
        let (u, y) = channels(&faulty);
        let e = imatrix::residuals(&det, &y, &u).unwrap();
        let time = &faulty.t[det.horizon..];
        let found = alarms(&cal, time, &e);
        let mut truth = vec![Vec::new(); 3];
        for f in smd::fig2_faults() {
            truth[f.actuator].push((f.start, f.end));
        }
        let grace = det.horizon as f64 * smd::DT + cal.hold as f64 * smd::DT + 1.0;
        let s = score(&found, &truth, grace, 50.0);
        assert_eq!(s.missed, 0, "seed {seed}: {s:?} {found:?}");
        assert_eq!(
            s.split, 0,
            "seed {seed}: one alarm per fault interval: {found:?}"
        );
        assert_eq!(s.false_alarms, 0, "seed {seed}: {found:?}");
        assert_eq!(
            found.iter().map(Vec::len).sum::<usize>(),
            4,
            "seed {seed}: {found:?}"
        );
        for d in &s.delays {
            assert!(
                (0.0..=1.0).contains(d),
                "seed {seed}: delay {d} s: {found:?}"
            );
        }
    }
}
