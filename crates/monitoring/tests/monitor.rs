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
    y[1][777] = f64::NAN;
    y[0][900] = f64::INFINITY;
    let err = monitor(&det, uniform, &slices(&y), &slices(&u)).unwrap_err();
    assert!(
        matches!(&err, MonitorError::NonFinite { sample: 777, what, .. } if what == "output 2"),
        "{err}"
    );
    let mut mon = Monitor::new(&det).unwrap();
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
