//! The drift tracking between the grid points of its detectors (method.md section 9): a
//! detector of the truss's exact model (four sensors, banks), calibrated with tracking on one healthy
//! record, monitors records drifted to scales halfway between the 0.001 grid's points. The
//! tracked scale is the truth (times the healthy records' median) to 5e-4 (measured: 1.7e-4
//! and 1e-5), the structure verdict is one `drift`, and the only actuator alarm is the real
//! fault, sized.

use monitoring::drift::{estimate_scale, DriftOptions, Grid};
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
