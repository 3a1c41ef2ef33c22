//! The drift tracking between the grid points of its detectors (method.md section 9): a
//! detector of the truss's exact model (four sensors, banks), calibrated with tracking on one healthy
//! record, monitors records drifted to scales halfway between the 0.001 grid's points. The
//! tracked scale is the truth (times the healthy records' median) to 5e-4 (measured: 1.7e-4
//! and 1e-5), the structure verdict is one `drift`, and the only actuator alarm is the real
//! fault, sized.

use monitoring::drift::{estimate_scale, DriftOptions, Grid, GridCache, BANKS_STEP};
use monitoring::monitor::{monitor_with, monitor_with_cached, Time};
use std::sync::Arc;
use testbeds::faults::FaultInterval;
use testbeds::truss;
use usecases::detector::{build, DetectorOptions, Healthy};

/// The detector of the truss's exact model (four sensors, banks), calibrated with tracking on
/// `seconds` of a healthy record.
fn calibrated(seconds: f64) -> monitoring::Detector {
    let model = truss::model(&truss::fe_model(), &[0, 1, 2, 3]);
    let healthy = truss::simulate(&truss::SimOptions {
        seconds,
        seed: 2,
        ..Default::default()
    });
    let (hy, hu): (Vec<&[f64]>, Vec<&[f64]>) = (
        healthy.accelerations.iter().map(Vec::as_slice).collect(),
        healthy.forces.iter().map(Vec::as_slice).collect(),
    );
    build(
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
    .detector
}

#[test]
fn the_tracked_detectors_hold_between_grid_points() {
    let det = calibrated(30.0);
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
        // Its start and end, found samples back, are those samples' times.
        let end = a.end.expect("ended");
        assert!(
            out.time.contains(&a.start) && out.time.contains(&end),
            "{what}: {a:?} not at sample times"
        );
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

/// The grid synthesizes every detector with the file's Eq. 9 cut-off and its taper: the hard
/// cut by default, 4 when the detector was synthesized so.
#[test]
fn the_grid_synthesizes_with_the_detectors_taper() {
    let model = truss::model(&truss::fe_model(), &[0, 3]);
    for taper in [1.0, 4.0] {
        let opts = DetectorOptions {
            synthesis: imatrix::SynthesisParams {
                taper,
                ..Default::default()
            },
            ..DetectorOptions::default()
        };
        let det = build(&model, &[], &opts)
            .expect("the truss's detector")
            .detector;
        assert_eq!(det.equations.taper, taper);
        let drift = det.drift.as_ref().expect("a drift model");
        let grid =
            Grid::new(&det.equations, drift, &[], DriftOptions::default().step).expect("a grid");
        let at_one = grid.point(0, false).expect("synthesized");
        assert_eq!(at_one.full.taper, taper);
        let off = grid.exact(1.0031, false).expect("synthesized");
        assert_eq!(off.full.taper, taper);
        // What the grid synthesizes at 1: the modal form's model with the file's settings.
        let form = drift.form(&det.equations).expect("a modal form");
        let own = imatrix::synthesize(
            &form.scaled(1.0).expect("scaled"),
            &imatrix::SynthesisParams {
                horizon: Some(det.equations.horizon),
                variant: Some(det.equations.variant),
                rel_tol: det.equations.rel_tol,
                taper,
                ..Default::default()
            },
        )
        .expect("synthesized");
        assert_eq!(own, at_one.full);
    }
}

/// The sensor banks at a scale are those of the nearest point of their finer grid
/// ([`BANKS_STEP`] of the step apart: `Grid::banks_near`), synthesized once there. On a record
/// at the scale farthest from that grid's points, each such bank's residual is the exact
/// bank's at the scale to a few percent of it (measured: 1.6% half a fine step away, 32% a
/// whole step away).
#[test]
fn banks_come_from_the_nearest_point_of_their_finer_grid() {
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
    let fine = BANKS_STEP * step;
    let drift = det.drift.as_ref().expect("a drift model");
    let grid = Grid::new(&det.equations, drift, &banks, step).expect("a grid");
    let (at, first) = grid.banks_near(0.99 + 0.3 * fine).expect("synthesized");
    assert!((at - 0.99).abs() < 1e-12, "{at}");
    assert_eq!(first.len(), 4);
    // The synthesis at that point itself, and kept for the scales that round to it.
    assert_eq!(*first, grid.exact(at, true).expect("synthesized").banks);
    let (_, again) = grid.banks_near(0.99 - 0.4 * fine).expect("kept");
    assert!(Arc::ptr_eq(&first, &again));
    let (next, _) = grid.banks_near(0.99 + 0.6 * fine).expect("synthesized");
    assert!((next - (0.99 + fine)).abs() < 1e-12, "{next}");

    let near = 0.99 + 0.49 * fine;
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
    // The share of the exact bank's residual RMS by which the residuals of `these` banks
    // differ from it, worst over banks and actuators.
    let exact = grid.exact(near, true).expect("synthesized");
    let off_by = |these: &[imatrix::Equations]| {
        let mut worst = 0.0f64;
        for ((b, (s, _)), own) in these.iter().zip(&banks).zip(&exact.banks) {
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
    let (_, loaded) = grid.banks_near(near).expect("kept");
    assert!(Arc::ptr_eq(&first, &loaded));
    let loaded_off = off_by(&loaded);
    let step_off = off_by(&grid.exact(near + step, true).expect("synthesized").banks);
    assert!(
        loaded_off < 0.03,
        "the fine grid's banks off by {loaded_off}"
    );
    assert!(step_off > 8.0 * loaded_off, "a step away off by {step_off}");
}

/// With the scale fitted to the model's output error, the full detectors at a rest are those
/// of the nearest point of the banks' finer grid (`Grid::full_near`): a grid point's own on a
/// grid point (no synthesis more), else synthesized once at the fine point and kept for the
/// scales that round to it; half a fine step from it their residuals are the exact ones' to
/// a few percent, a whole grid step away far from them.
#[test]
fn full_detectors_at_a_rest_come_from_the_nearest_point_of_the_finer_grid() {
    let model = truss::model(&truss::fe_model(), &[0, 2]);
    let det = build(&model, &[], &DetectorOptions::default())
        .expect("the truss's detector")
        .detector;
    let step = DriftOptions::default().step;
    let fine = BANKS_STEP * step;
    let drift = det.drift.as_ref().expect("a drift model");
    let grid = Grid::new(&det.equations, drift, &[], step).expect("a grid");
    let point = grid.point(-10, false).expect("synthesized");
    let made = grid.syntheses();
    let (at, on_point) = grid.full_near(0.99 + 0.3 * fine).expect("the grid point's");
    assert_eq!(at, grid.scale(-10));
    assert!(Arc::ptr_eq(&point, &on_point));
    assert_eq!(grid.syntheses(), made);
    let near = 0.99 + 0.51 * fine;
    let (at, first) = grid.full_near(near).expect("synthesized");
    assert!((at - (0.99 + fine)).abs() < 1e-12, "{at}");
    assert_eq!(grid.syntheses(), made + 1);
    let (_, again) = grid.full_near(0.99 + 1.4 * fine).expect("kept");
    assert!(Arc::ptr_eq(&first, &again));
    assert_eq!(grid.syntheses(), made + 1);

    let rec = truss::simulate(&truss::SimOptions {
        seconds: 10.0,
        seed: 13,
        structure: truss::Structure {
            frequency_scale: near,
            damage: Vec::new(),
        },
        ..Default::default()
    });
    let (u, y) = rec.channels(&[0, 2]);
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    let exact = grid.exact(near, false).expect("synthesized");
    let e0 = imatrix::residuals(&exact.full, &y, &u).expect("residuals");
    let off_by = |these: &imatrix::Equations| {
        let e = imatrix::residuals(these, &y, &u).expect("residuals");
        e.iter().zip(&e0).fold(0.0f64, |worst, (e, e0)| {
            let d: Vec<f64> = e.iter().zip(e0).map(|(a, b)| a - b).collect();
            worst.max(rms(&d) / rms(e0))
        })
    };
    let loaded_off = off_by(&first.full);
    let step_off = off_by(&grid.exact(near + step, false).expect("synthesized").full);
    assert!(
        loaded_off < 0.03,
        "the fine grid's detectors off by {loaded_off}"
    );
    assert!(step_off > 8.0 * loaded_off, "a step away off by {step_off}");
}

/// One detector's drift grid kept across records ([`GridCache`]): each record's results are
/// exactly those of monitoring it alone, in either order, and the second record, near the
/// first's scale, synthesizes nothing again.
#[test]
fn a_kept_grid_serves_the_next_record_with_the_same_numbers() {
    let det = calibrated(20.0).tracking();
    assert_eq!(det.sensor_banks.len(), 4);
    let records: Vec<truss::SimRecord> = [(0.99, 21), (0.99002, 22)]
        .into_iter()
        .map(|(scale, seed)| {
            truss::simulate(&truss::SimOptions {
                seconds: 15.0,
                seed,
                faults: vec![FaultInterval {
                    actuator: 0,
                    start: 8.0,
                    end: 11.0,
                    delivered: 0.5,
                }],
                structure: truss::Structure {
                    frequency_scale: scale,
                    damage: Vec::new(),
                },
                ..Default::default()
            })
        })
        .collect();
    let time = Time::Uniform {
        t0: 0.0,
        dt: truss::DT,
    };
    let opts = Some(DriftOptions::default());
    let run = |rec: &truss::SimRecord, grids: Option<&GridCache>| {
        let y: Vec<&[f64]> = rec.accelerations.iter().map(Vec::as_slice).collect();
        let u: Vec<&[f64]> = rec.forces.iter().map(Vec::as_slice).collect();
        match grids {
            Some(g) => monitor_with_cached(&det, time, &y, &u, opts, g),
            None => monitor_with(&det, time, &y, &u, opts),
        }
        .expect("monitored")
    };
    let alone: Vec<_> = records.iter().map(|r| run(r, None)).collect();
    assert!(alone.iter().all(|m| m.structure.is_some()), "tracked");
    for order in [[0, 1], [1, 0]] {
        let grids = GridCache::new();
        let mut count = Vec::new();
        for k in order {
            let out = run(&records[k], Some(&grids));
            assert!(
                out == alone[k],
                "record {k} after {order:?} differs from alone"
            );
            count.push(grids.kept().expect("a grid").syntheses());
        }
        // The model's output error reproduces these records, so the first search takes its
        // scale and runs no residual walk: the first record synthesizes the full detectors
        // and the four banks at one point of the banks' finer grid (0.9900), and the second,
        // whose scale rounds to the same point, nothing (before the walk was skipped there:
        // 12 and 20, each bank counted).
        let second = count[1] - count[0];
        assert!(
            second == 0 && count[0] <= 1 + det.sensor_banks.len(),
            "{order:?}: the second record synthesized {second}, the first {}",
            count[0]
        );
    }
}

/// A grid of the detector's full detectors without its banks (what design estimates the
/// held-out scale on) seeds the monitor's grid: the record's results are exactly those of
/// monitoring it alone, and the full detectors at the points the seed holds are not
/// synthesized again (only the banks are). A seed of another step gives nothing.
#[test]
fn a_grid_without_banks_seeds_the_detectors_grid() {
    let det = calibrated(20.0).tracking();
    let model = det.drift.clone().expect("a drift model");
    let rec = truss::simulate(&truss::SimOptions {
        seconds: 15.0,
        seed: 21,
        structure: truss::Structure {
            frequency_scale: 0.99,
            damage: Vec::new(),
        },
        ..Default::default()
    });
    let time = Time::Uniform {
        t0: 0.0,
        dt: truss::DT,
    };
    let opts = Some(DriftOptions::default());
    let step = DriftOptions::default().step;
    let y: Vec<&[f64]> = rec.accelerations.iter().map(Vec::as_slice).collect();
    let u: Vec<&[f64]> = rec.forces.iter().map(Vec::as_slice).collect();
    let alone = monitor_with(&det, time, &y, &u, opts).expect("monitored");
    let unseeded = GridCache::new();
    let out = monitor_with_cached(&det, time, &y, &u, opts, &unseeded).expect("monitored");
    assert!(out == alone, "unseeded");
    let made = unseeded.kept().expect("a grid").syntheses();
    for (seed_step, saved) in [(step, 1), (2.0 * step, 0)] {
        let seed = Arc::new(Grid::new(&det, &model, &[], seed_step).expect("a seed grid"));
        // The points about 0.99, where the record's scale lies.
        for j in -12..=-8 {
            seed.point((j as f64 * step / seed_step).round() as i64, false)
                .expect("a point");
        }
        let cache = GridCache::seeded(seed.clone());
        let out = monitor_with_cached(&det, time, &y, &u, opts, &cache).expect("monitored");
        assert!(
            out == alone,
            "seeded at step {seed_step}: differs from alone"
        );
        let grid = cache.kept().expect("a grid");
        assert!(
            !Arc::ptr_eq(&grid, &seed),
            "the banks' grid replaces the seed"
        );
        assert_eq!(
            grid.syntheses(),
            made - saved,
            "seeded at step {seed_step}: {} syntheses, {made} unseeded",
            grid.syntheses()
        );
    }
}
