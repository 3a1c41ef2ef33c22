//! The monitoring engine: sample by sample and on whole arrays, the same checks and the same
//! numbers; the time-step rule; bad arrays and absurd detectors refused, never a panic.

use files::record::TimeStepError;
use imatrix::SynthesisParams;
use monitoring::alarm::{calibrate, CalibrationParams};
use monitoring::monitor::{monitor, Monitor, MonitorError, Time};
use monitoring::Detector;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

/// The detector of `sys` (equations alone).
fn synthesize(
    sys: &lti::StateSpace,
    params: &SynthesisParams,
) -> Result<Detector, imatrix::SynthesisError> {
    imatrix::synthesize(sys, params).map(Detector::from)
}

/// A random system with 1% output noise, a calibrated detector, and a record in which
/// actuator 1 fails for a while.
fn setup(seed: u64) -> (Detector, Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let sys = testbeds::random::stable(&mut rng, 6, 2, 3, false, 0.9).unwrap();
    let det = synthesize(&sys, &SynthesisParams::default()).unwrap();
    let record = |rng: &mut ChaCha8Rng, fail: bool| {
        let len = 6000;
        let cmd: Vec<Vec<f64>> = (0..2)
            .map(|_| (0..len).map(|_| normal(rng)).collect())
            .collect();
        let mut applied = cmd.clone();
        if fail {
            for v in &mut applied[1][3000..4000] {
                *v = 0.0;
            }
        }
        let refs: Vec<&[f64]> = applied.iter().map(Vec::as_slice).collect();
        let mut y = sys.simulate(&refs, None);
        for ch in &mut y {
            let rms = (ch.iter().map(|v| v * v).sum::<f64>() / len as f64).sqrt();
            for v in ch.iter_mut() {
                *v += 0.01 * rms * normal(rng);
            }
        }
        (cmd, y)
    };
    let (hu, hy) = record(&mut rng, false);
    let hyr: Vec<&[f64]> = hy.iter().map(Vec::as_slice).collect();
    let hur: Vec<&[f64]> = hu.iter().map(Vec::as_slice).collect();
    let healthy = imatrix::residuals(&det, &hyr, &hur).unwrap();
    let mut det = det;
    det.calibration = Some(calibrate(&det, &[healthy], &CalibrationParams::default()).unwrap());
    let (u, y) = record(&mut rng, true);
    (det, y, u)
}

fn slices(v: &[Vec<f64>]) -> Vec<&[f64]> {
    v.iter().map(Vec::as_slice).collect()
}

#[test]
fn sample_by_sample_equals_whole_arrays_bit_for_bit() {
    let (det, y, u) = setup(11);
    let dt = det.dt;
    let batch = monitor(
        &det,
        Time::Uniform { t0: 2.0, dt },
        &slices(&y),
        &slices(&u),
    )
    .unwrap();
    let mut mon = Monitor::new(&det).unwrap();
    let (mut k_res, mut changes) = (0, 0);
    for k in 0..y[0].len() {
        let t = 2.0 + k as f64 * dt;
        let ys: Vec<f64> = y.iter().map(|c| c[k]).collect();
        let us: Vec<f64> = u.iter().map(|c| c[k]).collect();
        if let Some(step) = mon.push(t, &ys, &us).unwrap() {
            assert_eq!(step.t, batch.time[k_res]);
            for (i, e) in step.residuals.iter().enumerate() {
                assert_eq!(e.to_bits(), batch.residuals[i][k_res].to_bits(), "k = {k}");
            }
            let levels = step.levels.unwrap();
            for (i, l) in levels.iter().enumerate() {
                assert_eq!(*l, batch.levels.as_ref().unwrap()[i][k_res]);
            }
            k_res += 1;
            changes += step.changes.len();
        } else {
            assert!(k < det.horizon);
        }
    }
    let out = mon.finish().unwrap();
    assert_eq!(k_res, batch.time.len());
    assert_eq!(out.summary, batch.summary);
    assert_eq!(out.alarms, batch.alarms);
    // The failure was found, by the actuator that failed only: one alarm (two changes, on
    // and off) on actuator 1.
    let alarms = batch.alarms.unwrap();
    assert!(alarms[0].is_empty(), "{alarms:?}");
    assert_eq!(alarms[1].len(), 1, "{alarms:?}");
    assert_eq!(changes, 2);
    let a = alarms[1][0];
    assert!(
        a.start >= 2.0 + 3000.0 * dt && a.start < 2.0 + 3050.0 * dt,
        "{a:?}"
    );
}

/// One rule for time stamps: each step within 0.1% of the detector's sample time. Jitter of
/// 0.08% either way passes in both forms; 0.15% on one step is refused by both, at that
/// sample.
#[test]
fn one_time_step_rule_for_both_forms() {
    let (det, y, u) = setup(12);
    let dt = det.dt;
    let n = y[0].len();
    let jittered: Vec<f64> = (0..n)
        .map(|k| k as f64 * dt + if k % 2 == 1 { 0.0008 * dt } else { 0.0 })
        .collect();
    let mut bad = (0..n).map(|k| k as f64 * dt).collect::<Vec<_>>();
    for v in &mut bad[500..] {
        *v += 0.0015 * dt;
    }
    let run_stream = |t: &[f64]| -> Result<(), MonitorError> {
        let mut mon = Monitor::new(&det)?;
        for k in 0..n {
            let ys: Vec<f64> = y.iter().map(|c| c[k]).collect();
            let us: Vec<f64> = u.iter().map(|c| c[k]).collect();
            mon.push(t[k], &ys, &us)?;
        }
        mon.finish().map(|_| ())
    };
    assert!(monitor(&det, Time::Stamps(&jittered), &slices(&y), &slices(&u)).is_ok());
    assert!(run_stream(&jittered).is_ok());
    for err in [
        monitor(&det, Time::Stamps(&bad), &slices(&y), &slices(&u)).unwrap_err(),
        run_stream(&bad).unwrap_err(),
    ] {
        match err {
            MonitorError::Time {
                sample: 500,
                source: TimeStepError::NotUniform { step, reference },
            } => {
                assert!((step / dt - 1.0015).abs() < 1e-6 && reference == dt);
            }
            other => panic!("{other}"),
        }
    }
    // A sample time other than the detector's is refused up front.
    let err = monitor(
        &det,
        Time::Uniform {
            t0: 0.0,
            dt: 1.01 * dt,
        },
        &slices(&y),
        &slices(&u),
    )
    .unwrap_err();
    assert!(matches!(err, MonitorError::SampleTime { .. }), "{err}");
}

#[test]
fn bad_arrays_are_refused_with_the_channel_and_sample() {
    let (det, mut y, u) = setup(13);
    let uniform = Time::Uniform {
        t0: 0.0,
        dt: det.dt,
    };
    let err = monitor(&det, uniform, &slices(&y[..2]), &slices(&u)).unwrap_err();
    assert!(
        matches!(
            err,
            MonitorError::Channels {
                what: "outputs",
                found: 2,
                expected: 3
            }
        ),
        "{err}"
    );
    let short: Vec<&[f64]> = vec![&y[0], &y[1], &y[2][..100]];
    let err = monitor(&det, uniform, &short, &slices(&u)).unwrap_err();
    assert_eq!(
        err.to_string(),
        "output 3 has 100 samples, the first output channel has 6000"
    );
    // A non-finite output is a dropout (below); a non-finite input is refused.
    let mut u = u;
    u[1][777] = f64::NAN;
    y[0][900] = f64::INFINITY;
    let err = monitor(&det, uniform, &slices(&y), &slices(&u)).unwrap_err();
    assert!(
        matches!(&err, MonitorError::NonFinite { sample: 777, what, .. } if what == "input 2"),
        "{err}"
    );
    let mut mon = Monitor::new(&det).unwrap().with_dropouts();
    let mut first_error = None;
    for k in 0..y[0].len() {
        let ys: Vec<f64> = y.iter().map(|c| c[k]).collect();
        let us: Vec<f64> = u.iter().map(|c| c[k]).collect();
        if let Err(e) = mon.push(k as f64 * det.dt, &ys, &us) {
            first_error = Some(e);
            break;
        }
    }
    assert_eq!(
        first_error.map(|e| e.to_string()),
        Some(err.to_string()),
        "both forms stop at the same sample"
    );
    // A refused sample changes nothing: the monitor goes on from the sample before it.
    assert_eq!(mon.samples(), 777);
    let err = mon.push(777.0 * det.dt, &[0.0; 3], &[0.0; 1]).unwrap_err();
    assert!(matches!(err, MonitorError::Channels { what: "inputs", .. }));
    assert!(mon.push(777.0 * det.dt, &[0.0; 3], &[0.0; 2]).is_ok());
    // Too short for one residual.
    let few: Vec<&[f64]> = y.iter().map(|c| &c[..det.horizon]).collect();
    let fu: Vec<&[f64]> = u.iter().map(|c| &c[..det.horizon]).collect();
    let err = monitor(&det, uniform, &few, &fu).unwrap_err();
    assert!(matches!(err, MonitorError::TooShort { .. }), "{err}");
}

/// Detectors that parse but are absurd: refused by every entry point, never a panic or an
/// attempt to allocate what they ask for.
#[test]
fn absurd_detectors_are_refused() {
    let (det, y, u) = setup(14);
    let mut huge = det.clone();
    huge.horizon = usize::MAX;
    for eq in &mut huge.actuators {
        eq.a.clear();
        eq.b.clear();
    }
    let mut window = det.clone();
    window.calibration.as_mut().unwrap().window = 100_000_000_000_000;
    let mut hold = det.clone();
    hold.calibration.as_mut().unwrap().hold = usize::MAX;
    let mut mismatch = det.clone();
    mismatch.horizon += 1;
    for (bad, needle) in [
        (&huge, "horizon"),
        (&window, "window = 100000000000000"),
        (&hold, "hold"),
        (&mismatch, "coefficients"),
    ] {
        let err = Monitor::new(bad).unwrap_err();
        assert!(err.to_string().contains(needle), "{err}");
        let err = monitor(
            bad,
            Time::Uniform {
                t0: 0.0,
                dt: det.dt,
            },
            &slices(&y),
            &slices(&u),
        )
        .unwrap_err();
        assert!(err.to_string().contains(needle), "{err}");
        // The residual filters take the equations alone: they refuse what is wrong with
        // those, and have no use for the calibration's windows.
        let equations_wrong = matches!(needle, "horizon" | "coefficients");
        assert_eq!(imatrix::ResidualFilter::new(bad).is_err(), equations_wrong);
        let text = bad.to_json();
        let err = Detector::from_json(&text, std::path::Path::new("d.json")).unwrap_err();
        assert!(err.to_string().contains(needle), "{err}");
    }
}

/// Rows filtered ahead in blocks ([`Monitor::prefilter`], what `fdi monitor` does with a
/// file) give every step bit for bit as rows pushed one by one, with sensor banks, a sensor
/// fault, dropouts, a shaker fault, and a refused row at the end.
#[test]
fn prefiltered_blocks_equal_rows_one_by_one() {
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let sys = testbeds::random::stable(&mut rng, 6, 2, 4, false, 0.9).unwrap();
    let full = synthesize(&sys, &SynthesisParams::default()).unwrap();
    let mut det = full.clone();
    det.sensor_banks = imatrix::banks::synthesize_banks(&sys, &full, &SynthesisParams::default())
        .unwrap()
        .into_iter()
        .map(Into::into)
        .collect();
    let len = 8000;
    let mut record = |fail: bool| {
        let cmd: Vec<Vec<f64>> = (0..2)
            .map(|_| (0..len).map(|_| normal(&mut rng)).collect())
            .collect();
        let mut applied = cmd.clone();
        if fail {
            applied[0][6000..7000].fill(0.0);
        }
        let mut y = sys.simulate(&slices(&applied), None);
        for ch in &mut y {
            for v in ch.iter_mut() {
                *v += 0.01 * normal(&mut rng);
            }
        }
        if fail {
            for v in &mut y[1][2000..3500] {
                *v *= 0.3;
            }
            y[2][4000..4040].fill(f64::NAN);
            y[3][5000] = f64::NAN;
        }
        (cmd, y)
    };
    let (hu, hy) = record(false);
    let dt = det.dt;
    let healthy = monitor(
        &det,
        Time::Uniform { t0: 0.0, dt },
        &slices(&hy),
        &slices(&hu),
    )
    .unwrap();
    monitoring::healthy::calibrate_monitored(&det, vec![healthy], &CalibrationParams::default())
        .unwrap()
        .apply(&mut det);
    let (u, y) = record(true);
    let row = |k: usize| -> Vec<f64> {
        let mut r = vec![k as f64 * dt];
        r.extend(y.iter().map(|c| c[k]));
        r.extend(u.iter().map(|c| c[k]));
        r
    };
    let mut rows: Vec<f64> = (0..len).flat_map(row).collect();
    // A refused row at the end: a time step of twice the sample time.
    let width = 1 + 4 + 2;
    rows[(len - 1) * width] += dt;
    let mut one = Monitor::new(&det).unwrap().with_dropouts();
    let mut ahead = Monitor::new(&det).unwrap().with_dropouts();
    let (mut k, mut blocked, mut sensor_changes) = (0, 0, 0);
    let sizes = [1, 300, 1024, 7, 5000];
    let mut next = 0;
    while k < len {
        let n = ahead
            .prefilter(&rows[k * width..(k + sizes[next % sizes.len()]).min(len) * width])
            .max(1);
        next += 1;
        if n > 1 {
            blocked += n;
        }
        for j in k..k + n {
            let r = &rows[j * width..(j + 1) * width];
            let (t, ys, us) = (r[0], &r[1..5], &r[5..]);
            let a = one.push(t, ys, us).map(|s| {
                s.map(|s| {
                    let bits: Vec<u64> = s.residuals.iter().map(|v| v.to_bits()).collect();
                    (bits, s.changes.to_vec(), s.sensor_changes.to_vec())
                })
            });
            let b = ahead.push(t, ys, us).map(|s| {
                s.map(|s| {
                    let bits: Vec<u64> = s.residuals.iter().map(|v| v.to_bits()).collect();
                    (bits, s.changes.to_vec(), s.sensor_changes.to_vec())
                })
            });
            match (a, b) {
                (Ok(a), Ok(b)) => {
                    sensor_changes += a.as_ref().map_or(0, |s| s.2.len());
                    assert_eq!(a, b, "row {j}");
                }
                (Err(a), Err(b)) => {
                    assert_eq!(j, len - 1, "{a}");
                    assert_eq!(a.to_string(), b.to_string());
                }
                (a, b) => panic!("row {j}: {a:?} against {b:?}"),
            }
        }
        k += n;
    }
    // Most rows went through the blocks (not the filling after each dropout).
    assert!(blocked > len * 3 / 4, "{blocked}");
    assert_eq!(one.alarms(), ahead.alarms());
    assert_eq!(one.sensor_alarms(), ahead.sensor_alarms());
    // Both dropouts and the weak sensor came and went; the shaker fault was named.
    assert!(sensor_changes >= 4, "{sensor_changes}");
    let alarms = one.alarms().unwrap();
    assert!(!alarms[0].is_empty(), "{alarms:?}");
    let sensors = one.sensor_alarms().unwrap();
    assert!(
        sensors[2].iter().any(|a| a.kind == "dropout"),
        "{sensors:?}"
    );
}

/// A detector with an operating point removes it alike sample by sample and on arrays (bit
/// for bit), gives the residuals of the record without its offsets, and the offset check's
/// residual shift is the shift the residuals show when the offsets are not the healthy ones.
#[test]
fn the_operating_point_is_removed_alike_and_its_check_predicts_the_shift() {
    let (mut det, y, u) = setup(5);
    let dt = det.dt;
    let plain = monitor(
        &det,
        Time::Uniform { t0: 0.0, dt },
        &slices(&y),
        &slices(&u),
    )
    .unwrap();
    let rms = |c: &[f64]| (c.iter().map(|v| v * v).sum::<f64>() / c.len() as f64).sqrt();
    let (ym, um) = ([3.0, -2.0, 0.5], [1.5, -4.0]);
    det.operating_point = Some(lti::offsets::OperatingPoint {
        outputs: y.iter().zip(ym).map(|(c, m)| m * rms(c)).collect(),
        inputs: u.iter().zip(um).map(|(c, m)| m * rms(c)).collect(),
        output_rms: y.iter().map(|c| rms(c)).collect(),
        input_rms: u.iter().map(|c| rms(c)).collect(),
    });
    let op = det.operating_point.clone().unwrap();
    // The record with the healthy offsets, and with other offsets besides (`extra` of each
    // channel's RMS).
    let shifted = |extra: f64| -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
        let add = |c: &[f64], m: f64, s: f64| c.iter().map(|v| v + m + extra * s).collect();
        (
            y.iter()
                .zip(&op.outputs)
                .zip(&op.output_rms)
                .map(|((c, m), s)| add(c, *m, *s))
                .collect(),
            u.iter()
                .zip(&op.inputs)
                .zip(&op.input_rms)
                .map(|((c, m), s)| add(c, *m, *s))
                .collect(),
        )
    };
    let (yo, uo) = shifted(0.0);
    let batch = monitor(
        &det,
        Time::Uniform { t0: 0.0, dt },
        &slices(&yo),
        &slices(&uo),
    )
    .unwrap();
    let mut mon = Monitor::new(&det).unwrap();
    let mut k_res = 0;
    for k in 0..yo[0].len() {
        let ys: Vec<f64> = yo.iter().map(|c| c[k]).collect();
        let us: Vec<f64> = uo.iter().map(|c| c[k]).collect();
        if let Some(step) = mon.push(k as f64 * dt, &ys, &us).unwrap() {
            for (i, e) in step.residuals.iter().enumerate() {
                assert_eq!(e.to_bits(), batch.residuals[i][k_res].to_bits(), "k = {k}");
            }
            k_res += 1;
        }
    }
    assert_eq!(mon.finish().unwrap().alarms, batch.alarms);
    assert!(mon.offsets_complete());
    assert_eq!(mon.offsets().as_ref(), batch.offsets.as_ref());
    assert!(batch.offsets.as_ref().unwrap().plausible);
    let times = |a: &Option<Vec<Vec<monitoring::changes::Alarm>>>| -> Vec<Vec<(f64, Option<f64>)>> {
        a.iter()
            .flatten()
            .map(|l| l.iter().map(|x| (x.start, x.end)).collect())
            .collect()
    };
    assert_eq!(times(&batch.alarms), times(&plain.alarms));
    for (a, b) in plain.residuals.iter().zip(&batch.residuals) {
        let worst = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-9 * rms(a), "{worst}");
    }
    // Offsets of 0.3 RMS on every channel besides: each residual moves by a constant, which
    // the check predicts from the filter's gain at zero frequency.
    let (ye, ue) = shifted(0.3);
    let off = monitor(
        &det,
        Time::Uniform { t0: 0.0, dt },
        &slices(&ye),
        &slices(&ue),
    )
    .unwrap();
    // (Each check also sees the record's own means over its first 10 s: the difference of the
    // two checks is the shift the 0.3 RMS cause.)
    let check = off.offsets.as_ref().unwrap();
    let before = batch.offsets.as_ref().unwrap();
    let cal = det.calibration.as_ref().unwrap();
    for (i, (a, b)) in batch.residuals.iter().zip(&off.residuals).enumerate() {
        let moved = b.iter().zip(a).map(|(x, y)| x - y).sum::<f64>() / a.len() as f64;
        let predicted =
            (check.residual_shift[i] - before.residual_shift[i]) * cal.actuators[i].healthy_rms;
        assert!(
            (moved - predicted).abs() <= 1e-6 * moved.abs().max(1e-12),
            "actuator {i}: moved {moved}, predicted {predicted}"
        );
    }
    for ((d, d0), s) in check
        .outputs
        .iter()
        .zip(&before.outputs)
        .zip(&op.output_rms)
    {
        assert!((d - d0 - 0.3 * s).abs() < 1e-9 * s, "{d} {d0} {s}");
    }
    assert_eq!(
        check.plausible,
        check
            .residual_shift
            .iter()
            .all(|s| s.abs() <= monitoring::offsets::MAX_RESIDUAL_SHIFT)
    );
}

/// A detector at a lower rate than its records decimates them on the fly: the residuals of
/// the records as they are equal (bit for bit) those of the record decimated by
/// [`lti::resample::decimate`] from the filter's delay on, at the time stamps of the samples
/// they are centred on, in the batch and the sample-by-sample monitor alike; a record at the
/// detector's own rate is refused with the rate it needs.
#[test]
fn a_decimating_detector_monitors_records_at_their_own_rate() {
    let (mut det, y, u) = setup(17);
    let k = 3;
    let dt = det.dt;
    det.resample = Some(monitoring::Resample {
        factor: k,
        record_dt: dt / k as f64,
    });
    det.validate().unwrap();
    // A record at k times the rate: each sample held k times, then a little noise on top.
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut up = |c: &[f64]| -> Vec<f64> {
        c.iter()
            .flat_map(|v| std::iter::repeat_n(*v, k))
            .map(|v| v + 0.01 * normal(&mut rng))
            .collect()
    };
    let (yr, ur): (Vec<Vec<f64>>, Vec<Vec<f64>>) = (
        y.iter().map(|c| up(c)).collect(),
        u.iter().map(|c| up(c)).collect(),
    );
    let rdt = dt / k as f64;
    let batch = monitor(
        &det,
        Time::Uniform { t0: 1.0, dt: rdt },
        &slices(&yr),
        &slices(&ur),
    )
    .unwrap();
    // The decimated record through the detector's filters directly.
    let yd: Vec<Vec<f64>> = yr.iter().map(|c| lti::resample::decimate(c, k)).collect();
    let ud: Vec<Vec<f64>> = ur.iter().map(|c| lti::resample::decimate(c, k)).collect();
    let direct = imatrix::residuals(&det, &slices(&yd), &slices(&ud)).unwrap();
    let delay = 20; // decimated samples: M = 20 k record samples
    let p = det.horizon;
    assert!(batch.time.len() > 1000);
    for (j, t) in batch.time.iter().enumerate() {
        let c = (delay + p + j) * k; // the record sample the row is centred on
        assert_eq!(*t, 1.0 + c as f64 * rdt, "row {j}");
        for (b, e) in batch.residuals.iter().zip(&direct) {
            assert_eq!(b[j].to_bits(), e[delay + j].to_bits(), "row {j}");
        }
    }
    let mut mon = Monitor::new(&det).unwrap();
    let mut rows = 0;
    for n in 0..yr[0].len() {
        let ys: Vec<f64> = yr.iter().map(|c| c[n]).collect();
        let us: Vec<f64> = ur.iter().map(|c| c[n]).collect();
        if let Some(step) = mon.push(1.0 + n as f64 * rdt, &ys, &us).unwrap() {
            assert_eq!(step.t, batch.time[rows]);
            assert_eq!(
                step.residuals[0].to_bits(),
                batch.residuals[0][rows].to_bits()
            );
            rows += 1;
        }
    }
    assert_eq!(rows, batch.time.len());
    assert_eq!(mon.finish().unwrap().alarms, batch.alarms);
    // The failure (actuator 1 from sample 3000 to 4000 of the detector's rate) is found.
    let alarms = batch.alarms.unwrap();
    assert!(alarms[0].is_empty() && alarms[1].len() == 1, "{alarms:?}");
    assert!(
        (alarms[1][0].start - (1.0 + 3000.0 * dt)).abs() < 50.0 * dt,
        "{alarms:?}"
    );
    // At the detector's own rate: refused, naming the rate the records need.
    let e = monitor(
        &det,
        Time::Uniform { t0: 0.0, dt },
        &slices(&y),
        &slices(&u),
    )
    .unwrap_err();
    assert!(matches!(e, MonitorError::SampleTime { .. }), "{e}");
    // Too short for one residual after the filter's delay: said so.
    let short: Vec<Vec<f64>> = yr.iter().map(|c| c[..100].to_vec()).collect();
    let shortu: Vec<Vec<f64>> = ur.iter().map(|c| c[..100].to_vec()).collect();
    let e = monitor(
        &det,
        Time::Uniform { t0: 0.0, dt: rdt },
        &slices(&short),
        &slices(&shortu),
    )
    .unwrap_err();
    assert!(e.to_string().contains("decimated by 3"), "{e}");
}

/// A whole record with sensor dropouts (non-finite outputs) gives what pushing its samples
/// one by one into a monitor with dropouts gives: the same residual bits, alarms and the
/// dropouts as sensor alarms.
#[test]
fn dropouts_in_a_whole_record_are_the_streams() {
    let (det, mut y, u) = setup(15);
    for v in &mut y[1][2000..2300] {
        *v = f64::NAN;
    }
    y[2][4500] = f64::INFINITY;
    let uniform = Time::Uniform {
        t0: 0.0,
        dt: det.dt,
    };
    let batch = monitor(&det, uniform, &slices(&y), &slices(&u)).unwrap();
    let mut mon = Monitor::new(&det).unwrap().with_dropouts();
    let mut rows: Vec<Vec<u64>> = Vec::new();
    for k in 0..y[0].len() {
        let ys: Vec<f64> = y.iter().map(|c| c[k]).collect();
        let us: Vec<f64> = u.iter().map(|c| c[k]).collect();
        if let Some(step) = mon.push(k as f64 * det.dt, &ys, &us).unwrap() {
            rows.push(step.residuals.iter().map(|v| v.to_bits()).collect());
        }
    }
    assert_eq!(rows.len(), batch.time.len());
    for (k, row) in rows.iter().enumerate() {
        let b: Vec<u64> = batch.residuals.iter().map(|c| c[k].to_bits()).collect();
        assert_eq!(row, &b, "row {k}");
    }
    // Paused while output 2 was out (and its history refilled), then back.
    let paused = batch.residuals[0].iter().filter(|v| v.is_nan()).count();
    assert!(paused >= 300, "{paused}");
    assert!(batch.residuals[0].last().unwrap().is_finite());
    let outcome = mon.finish().unwrap();
    assert_eq!(batch.alarms, outcome.alarms);
    let sensors = batch.sensor_alarms.expect("the dropouts as sensor alarms");
    assert_eq!(Some(sensors.clone()), mon.sensor_alarms());
    let kinds: Vec<(usize, &str)> = sensors
        .iter()
        .enumerate()
        .flat_map(|(c, list)| list.iter().map(move |a| (c, a.kind.as_str())))
        .collect();
    assert_eq!(kinds, vec![(1, "dropout"), (2, "dropout")], "{sensors:?}");
}

/// The first search's rows filtered again are matched to the rows written by their times,
/// from the end: a row written before a dropout restarted the search stays unmatched.
#[test]
fn the_first_search_rows_are_matched_by_time_from_the_end() {
    let rows = monitoring::monitor::FirstSearch {
        time: vec![0.3, 0.4, 0.5],
        residuals: vec![0.0; 6],
        signatures: vec![0.0; 6],
    };
    // Written: 0.0-0.2 before a dropout, then 0.3-0.5 again.
    let written = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5];
    assert_eq!(rows.matched(&written), vec![(5, 2), (4, 1), (3, 0)]);
    // A time missing among those written ends the match there.
    assert_eq!(rows.matched(&[0.3, 0.5]), vec![(1, 2)]);
    assert!(rows.matched(&[]).is_empty());
}
