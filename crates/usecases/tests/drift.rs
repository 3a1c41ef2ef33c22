//! The drift tracking between the grid points of its detectors (method.md section 9): a
//! detector of the truss's exact model (four sensors, banks), calibrated with tracking on one healthy
//! record, monitors records drifted to scales halfway between the 0.001 grid's points. The
//! tracked scale is the truth (times the healthy records' median) to 5e-4 (measured: 1.7e-4
//! and 1e-5), the structure verdict is one `drift`, and the only actuator alarm is the real
//! fault, sized.

use monitoring::drift::{estimate_scale, DriftOptions, Grid, BANKS_NEAR};
use monitoring::monitor::{monitor_with, Time};
use testbeds::faults::FaultInterval;
use testbeds::truss;
use usecases::detector::{build, DetectorOptions, Healthy};

#[test]
fn the_tracked_detectors_hold_between_grid_points() {
    let model = truss::model(&truss::fe_model(), &[0, 1, 2, 3]);
    let healthy = truss::simulate(&truss::SimOptions {
        seconds: 30.0,
        seed: 2,
        ..Default::default()
    });
    let (hy, hu): (Vec<&[f64]>, Vec<&[f64]>) = (
        healthy.accelerations.iter().map(Vec::as_slice).collect(),
        healthy.forces.iter().map(Vec::as_slice).collect(),
    );
    let det = build(
        &model,
        &[Healthy::Arrays {
            outputs: &hy,
            inputs: &hu,
        }],
        &DetectorOptions {
            min_contrast: 1.0,
            ..DetectorOptions::default()
        },
    )
    .expect("the truss's detector")
    .detector;
    let median = det
        .drift
        .as_ref()
        .and_then(|d| d.healthy)
        .expect("a healthy range")
        .median;
    let step = DriftOptions::default().step;
    for (k, scale) in [1.0 - 2.5 * step, 1.0 + 6.5 * step].into_iter().enumerate() {
        let rec = truss::simulate(&truss::SimOptions {
            seconds: 30.0,
            seed: 5 + k as u64,
            faults: vec![FaultInterval {
                actuator: 1,
                start: 15.0,
                end: 22.0,
                delivered: 0.5,
            }],
            structure: truss::Structure {
                frequency_scale: scale,
                damage: Vec::new(),
            },
            ..Default::default()
        });
        let y: Vec<&[f64]> = rec.accelerations.iter().map(Vec::as_slice).collect();
        let u: Vec<&[f64]> = rec.forces.iter().map(Vec::as_slice).collect();
        let time = Time::Uniform {
            t0: 0.0,
            dt: truss::DT,
        };
        let out = monitor_with(&det.tracking(), time, &y, &u, Some(DriftOptions::default()))
            .expect("monitored");
        let what = format!("scale {scale}");
        let structure = out.structure.expect("tracked");
        assert!(
            (structure.frequency_scale - scale * median).abs() < 5e-4,
            "{what}: tracked {}",
            structure.frequency_scale
        );
        let kinds: Vec<&str> = structure.alarms.iter().map(|a| a.kind.as_str()).collect();
        assert_eq!(kinds, ["drift"], "{what}");
        let alarms = out.alarms.expect("calibrated");
        assert!(alarms[0].is_empty(), "{what}: shaker 1 {:?}", alarms[0]);
        assert_eq!(alarms[1].len(), 1, "{what}: shaker 2 {:?}", alarms[1]);
        let a = &alarms[1][0];
        assert!((a.start - 15.0).abs() < 0.5, "{what}: {a:?}");
        let g = a.delivered.expect("sized");
        assert!((g - 0.5).abs() < 0.05, "{what}: {a:?}");
    }
}

/// The first search ends on the scale its last detectors were synthesized at, so that the
/// monitor starting there finds them kept ([`Grid::exact`]) rather than synthesizing them
/// again a step of under 1e-6 away (a dozen syntheses make a tracked record's fixed cost:
/// `cargo bench -p fdi-perf --bench drift -- identified`).
#[test]
fn the_first_search_ends_on_detectors_it_synthesized() {
    let model = truss::model(&truss::fe_model(), &[0, 1, 2, 3]);
    let det = build(&model, &[], &DetectorOptions::default())
        .expect("the truss's detector")
        .detector;
    let opts = DriftOptions::default();
    let grid = Grid::new(
        &det.equations,
        det.drift.as_ref().expect("a drift model"),
        &[],
        opts.step,
    )
    .expect("a grid");
    let rec = truss::simulate(&truss::SimOptions {
        seconds: 5.0,
        seed: 9,
        structure: truss::Structure {
            frequency_scale: 0.9925,
            damage: Vec::new(),
        },
        ..Default::default()
    });
    let y: Vec<&[f64]> = rec.accelerations.iter().map(Vec::as_slice).collect();
    let u: Vec<&[f64]> = rec.forces.iter().map(Vec::as_slice).collect();
    let found = estimate_scale(
        &grid,
        opts.reach(),
        &[1.0, 1.0],
        &[(&y[..], &u[..])],
        None,
        None,
    )
    .expect("a scale");
    assert!((found.scale - 0.9925).abs() < 1e-3, "{}", found.scale);
    let kept = grid.exact_scales();
    assert_eq!(kept.last(), Some(&found.scale), "{kept:?}");
}

/// Sensor banks synthesized within [`BANKS_NEAR`] of a grid step of a scale serve there
/// (`Grid::exact`), the full detectors synthesized at the scale itself; farther, the banks
/// are synthesized again. On a record at the borrowing scale, each borrowed bank's residual
/// is the exact bank's to a few percent of the exact one (measured: 2.8% at 0.9 of the
/// tolerance, 32% a whole step away).
#[test]
fn banks_synthesized_near_a_scale_serve_there() {
    let model = truss::model(&truss::fe_model(), &[0, 1, 2, 3]);
    let det = build(&model, &[], &DetectorOptions::default())
        .expect("the truss's detector")
        .detector;
    assert_eq!(det.sensor_banks.len(), 4);
    let banks: Vec<(usize, &imatrix::Equations)> = det
        .sensor_banks
        .iter()
        .map(|b| {
            let s = det
                .outputs
                .iter()
                .position(|o| *o == b.sensor)
                .expect("an output");
            (s, &b.detector.equations)
        })
        .collect();
    let step = DriftOptions::default().step;
    let drift = det.drift.as_ref().expect("a drift model");
    let grid = || Grid::new(&det.equations, drift, &banks, step).expect("a grid");
    let (shared, fresh) = (grid(), grid());
    let s0 = 0.9903;
    let first = shared.exact(s0, true).expect("synthesized");
    assert_eq!(first.banks_at, s0);
    assert_eq!(first.banks.len(), 4);
    let near = s0 + 0.9 * BANKS_NEAR * step;
    let borrowed = shared.exact(near, true).expect("synthesized");
    assert_eq!(borrowed.banks_at, s0, "the banks of {s0}");
    assert_eq!(borrowed.banks, first.banks);
    assert_ne!(
        borrowed.full, first.full,
        "the full detectors at {near} itself"
    );
    let far = s0 + 1.1 * BANKS_NEAR * step;
    assert_eq!(shared.exact(far, true).expect("synthesized").banks_at, far);
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    let rec = truss::simulate(&truss::SimOptions {
        seconds: 10.0,
        seed: 12,
        structure: truss::Structure {
            frequency_scale: near,
            damage: Vec::new(),
        },
        ..Default::default()
    });
    let u: Vec<&[f64]> = rec.forces.iter().map(Vec::as_slice).collect();
    // The share of the exact bank's residual RMS by which bank residuals at scale `s` differ
    // from it, worst over banks and actuators.
    let exact = fresh.exact(near, true).expect("synthesized");
    let off_by = |at: &monitoring::drift::GridPoint| {
        let mut worst = 0.0f64;
        for ((b, (s, _)), own) in at.banks.iter().zip(&banks).zip(&exact.banks) {
            let y: Vec<&[f64]> = (0..4)
                .filter(|k| k != s)
                .map(|k| rec.accelerations[k].as_slice())
                .collect();
            let e = imatrix::residuals(b, &y, &u).expect("residuals");
            let e0 = imatrix::residuals(own, &y, &u).expect("residuals");
            for (e, e0) in e.iter().zip(&e0) {
                let d: Vec<f64> = e.iter().zip(e0).map(|(a, b)| a - b).collect();
                worst = worst.max(rms(&d) / rms(e0));
            }
        }
        worst
    };
    let borrowed_off = off_by(&borrowed);
    let step_off = off_by(&fresh.exact(near + step, true).expect("synthesized"));
    assert!(borrowed_off < 0.05, "borrowed banks off by {borrowed_off}");
    assert!(
        step_off > 4.0 * borrowed_off,
        "a step away off by {step_off}"
    );
}
