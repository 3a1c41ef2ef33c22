//! `design` on two healthy runs of one truss at different frequency scales (issue #26,
//! method.md section 9): the held-out run's scale is estimated before the candidates are
//! scored, the candidates are scored at it, and the detector follows the drift between the
//! two runs' structures without a false alarm, still sizing a partial loss.

use design::{design, DesignParams};
use lti::IoRecord;
use monitoring::drift::DriftOptions;
use monitoring::monitor::{monitor_with, Time};
use testbeds::faults::FaultInterval;
use testbeds::truss;

struct Case {
    /// Sensors (0-based accelerometers).
    sensors: [usize; 2],
    /// The held-out run's frequency scale (the identification run's is 1).
    scale: f64,
    seconds: f64,
    noise: f64,
    /// The partial loss monitored: actuator, start, end (s), fraction delivered.
    loss: (usize, f64, f64, f64),
}

fn record(case: &Case, seed: u64, scale: f64, faulty: bool) -> truss::SimRecord {
    let (actuator, start, end, delivered) = case.loss;
    truss::simulate(&truss::SimOptions {
        seed,
        seconds: case.seconds,
        sensor_noise: case.noise,
        force_noise: case.noise,
        faults: if faulty {
            vec![FaultInterval {
                actuator,
                start,
                end,
                delivered,
            }]
        } else {
            Vec::new()
        },
        structure: truss::Structure {
            frequency_scale: scale,
            ..Default::default()
        },
        ..Default::default()
    })
}

/// Designs on a run at scale 1 and a run at `case.scale`, then monitors a healthy run and a
/// run with the loss at each of the two scales. Returns the best score.
fn run(case: &Case, seeds: [u64; 2]) -> f64 {
    let s = case.scale;
    let healthy = [
        record(case, seeds[0], 1.0, false),
        record(case, seeds[1], s, false),
    ];
    let chans: Vec<_> = healthy.iter().map(|r| r.channels(&case.sensors)).collect();
    let recs: Vec<IoRecord<'_>> = chans
        .iter()
        .map(|(u, y)| IoRecord {
            inputs: u,
            outputs: y,
        })
        .collect();
    let outputs: Vec<String> = case.sensors.iter().map(|k| format!("a{}", k + 1)).collect();
    let d = design(
        &recs,
        truss::DT,
        vec!["u1".into(), "u2".into()],
        outputs,
        &DesignParams::default(),
    )
    .unwrap();
    let stored = d.detector.design.as_ref().unwrap();
    let found = stored.held_out_scale.unwrap();
    let best = d.candidates[d.best].score;
    eprintln!(
        "scale {s}: held-out scale {found:.5}, best score {best:.1}, chosen n {} (l {})",
        stored.order, stored.observer_order
    );
    assert!((found - s).abs() < 1e-3, "held-out scale {found} for {s}");
    // The detector is the identified structure's; its healthy range covers both runs'.
    let healthy_range = d.detector.drift.as_ref().unwrap().healthy.unwrap();
    for run_scale in [1.0, s] {
        assert!(
            healthy_range.low <= run_scale && run_scale <= healthy_range.high,
            "{run_scale} outside {healthy_range:?}"
        );
    }
    let (actuator, start, end, delivered) = case.loss;
    let mut seed = seeds[1] + 1;
    // Four healthy runs of the identification records' structure, whose thresholds were
    // learnt at the held-out scale: no alarm on any. (Before the delivered-fraction test
    // took the noise factors, 3 such runs of 12 raised one of 0.1-0.5 s, delivered 0.98-0.99,
    // in the stiffer case, seeds 30-41; the one run here had passed by chance.)
    let runs = [(s, false), (s, true), (1.0, true)]
        .into_iter()
        .chain(std::iter::repeat_n((1.0, false), 4));
    for (run_scale, faulty) in runs {
        seed += 1;
        let rec = record(case, seed, run_scale, faulty);
        let (u, y) = rec.channels(&case.sensors);
        let out = monitor_with(
            &d.detector,
            Time::Stamps(&rec.t),
            &y,
            &u,
            Some(DriftOptions::default()),
        )
        .unwrap();
        let alarms = out.alarms.as_ref().unwrap();
        let structure = out.structure.as_ref().unwrap();
        eprintln!(
            "  run at {run_scale} (faulty {faulty}): tracked {:.5}, alarms {:?}, structure {:?}",
            structure.frequency_scale,
            alarms
                .iter()
                .map(|a| a
                    .iter()
                    .map(|a| (a.start, a.end, a.delivered))
                    .collect::<Vec<_>>())
                .collect::<Vec<_>>(),
            structure.alarms
        );
        assert!(structure.alarms.is_empty(), "{:?}", structure.alarms);
        for (i, list) in alarms.iter().enumerate() {
            if faulty && i == actuator {
                assert_eq!(list.len(), 1, "actuator {i}: {list:?}");
                let a = &list[0];
                assert!((a.start - start).abs() < 0.5, "{a:?}");
                assert!((a.end.unwrap() - end).abs() < 1.5, "{a:?}");
                let g = a.delivered.unwrap();
                assert!(
                    (g - delivered).abs() < 0.05,
                    "delivered {g} for {delivered}"
                );
            } else {
                assert!(list.is_empty(), "actuator {i} (faulty {faulty}): {list:?}");
            }
        }
    }
    best
}

/// The held-out run 2% softer than the identification run (a warmer day), end sensors,
/// 20 s runs: scored as identified the best candidate reached a contrast of 4.2 on such a
/// pair (50 s runs); scored at the scale found, at least 15.
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn design_scores_at_the_held_out_runs_scale_when_softer() {
    let case = Case {
        sensors: [0, 3],
        scale: 0.98,
        seconds: 20.0,
        noise: 0.01,
        loss: (1, 10.0, 15.0, 0.5),
    };
    let best = run(&case, [11, 12]);
    assert!(best >= 15.0, "best score {best}");
}

/// The held-out run 1.5% stiffer, middle sensors, 2% noise, 20 s runs: the detector is the
/// identification run's structure and is judged at the held-out scale; its thresholds,
/// learnt 1.5% stiffer, are raised by the noise factors on the identification run's
/// structure (without them an alarm of 42 ms and a `change` there).
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn design_scores_at_the_held_out_runs_scale_when_stiffer() {
    let case = Case {
        sensors: [1, 2],
        scale: 1.015,
        seconds: 20.0,
        noise: 0.02,
        loss: (0, 8.0, 12.0, 0.5),
    };
    let best = run(&case, [21, 22]);
    assert!(best >= 10.0, "best score {best}");
}
