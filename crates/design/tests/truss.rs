//! `design` on the simulated truss (method.md section 7): two healthy records in, a
//! calibrated detector out, judged on faulty records of other seeds.

use design::{design, DesignParams};
use lti::IoRecord;
use monitoring::monitor::{monitor, Time};
use testbeds::faults::separation;
use testbeds::truss;

struct Case {
    band_hz: f64,
    noise: f64,
}

fn run(case: &Case, set: char, seeds: [u64; 4]) {
    let sensors = truss::sensor_set(set).unwrap();
    let opts = |seed: u64, faulty: bool| truss::SimOptions {
        seed,
        band_hz: case.band_hz,
        sensor_noise: case.noise,
        force_noise: case.noise,
        faults: if faulty {
            truss::paper_faults()
        } else {
            Vec::new()
        },
        ..Default::default()
    };
    let healthy: Vec<truss::SimRecord> = seeds[..2]
        .iter()
        .map(|&s| truss::simulate(&opts(s, false)))
        .collect();
    let chans: Vec<_> = healthy.iter().map(|r| r.channels(&sensors)).collect();
    let recs: Vec<IoRecord<'_>> = chans
        .iter()
        .map(|(u, y)| IoRecord {
            inputs: u,
            outputs: y,
        })
        .collect();
    let outputs: Vec<String> = sensors.iter().map(|k| format!("a{}", k + 1)).collect();
    let start = std::time::Instant::now();
    let d = design(
        &recs,
        truss::DT,
        vec!["u1".into(), "u2".into()],
        outputs,
        &DesignParams::default(),
    )
    .unwrap();
    let took = start.elapsed().as_secs_f64();
    let w = &d.candidates[d.chosen];
    eprintln!(
        "band {} noise {} set {set}: {} candidates in {took:.1} s, chosen l {} n {} p {}, contrast {:?} (best score {:.1})",
        case.band_hz,
        case.noise,
        d.candidates.len(),
        w.observer_order,
        w.order,
        w.horizon,
        w.contrast,
        d.candidates[d.best].score
    );
    if std::env::var("LIST").is_ok() {
        for c in &d.candidates {
            eprintln!(
                "  l {:4} n {:3} p {:3} tol {:.0e} score {:7.2} unstable {}",
                c.observer_order, c.order, c.horizon, c.rel_tol, c.score, c.unstable
            );
        }
    }
    let det = &d.detector;
    let stored = det.design.as_ref().unwrap();
    assert_eq!(
        (stored.observer_order, stored.order, stored.horizon),
        (w.observer_order, w.order, w.horizon)
    );
    assert_eq!(det.horizon, w.horizon);
    // The detector written is the one scored: the same contrast on the held-out record, to
    // the digits that the tracked calibration's detectors (synthesized from the model's modal
    // form at the held-out records' tracked scale, a few 1e-5 from 1) differ in: 2.7e-6 of it
    // on set B's winner at 150 Hz (observer order 250, order 266); another candidate's
    // contrast differs in the third digit or before.
    for (a, b) in stored.contrast.iter().zip(&w.contrast) {
        assert!((a - b).abs() < 1e-5 * b, "stored {a}, scored {b}");
    }
    // The prediction from healthy data alone is conservative: the measured contrast on the
    // faulty records below comes out 1.1-1.3 times higher.
    assert!(
        w.score >= 15.0,
        "set {set}: predicted contrast {:?}",
        w.contrast
    );
    let faults = truss::paper_faults();
    let mut truth = vec![Vec::new(); 2];
    for f in &faults {
        truth[f.actuator].push((f.start, f.end));
    }
    for &seed in &seeds[2..] {
        let rec = truss::simulate(&opts(seed, true));
        let (u, y) = rec.channels(&sensors);
        let out = monitor(det, Time::Stamps(&rec.t), &y, &u).unwrap();
        let alarms = out.alarms.as_ref().unwrap();
        for i in 0..2 {
            let s = separation(
                &out.residuals[i],
                &out.time,
                &faults,
                i,
                det.horizon as f64 * truss::DT,
            );
            let contrast = s.rms_failed / s.rms_healthy;
            eprintln!(
                "  seed {seed} shaker {}: failed/healthy RMS {contrast:.1}, alarms {:?}",
                i + 1,
                alarms[i]
                    .iter()
                    .map(|a| (a.start, a.end))
                    .collect::<Vec<_>>()
            );
            assert!(
                contrast >= 20.0,
                "set {set} seed {seed} shaker {}: {contrast}",
                i + 1
            );
            // One alarm per failure, on within 0.1 s of its start, none elsewhere.
            assert_eq!(
                alarms[i].len(),
                truth[i].len(),
                "set {set} seed {seed} shaker {}",
                i + 1
            );
            for (a, &(start, end)) in alarms[i].iter().zip(&truth[i]) {
                assert!(
                    a.start >= start && a.start < start + 0.1,
                    "alarm at {} for {start}",
                    a.start
                );
                let off = a.end.unwrap();
                assert!(off > end && off < end + 0.5, "alarm ends {off} for {end}");
            }
        }
    }
}

/// The project's truss at its defaults (400 Hz band, 1% noise), sets A, B, C.
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn design_on_the_truss_at_its_defaults() {
    for set in ['A', 'B', 'C'] {
        run(
            &Case {
                band_hz: 400.0,
                noise: 0.01,
            },
            set,
            [31, 32, 33, 34],
        );
    }
}

/// Away from the defaults: a 150 Hz band and 1.5% sensor and force noise, other seeds.
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn design_on_the_truss_with_a_narrow_band_and_more_noise() {
    for set in ['A', 'B', 'C'] {
        run(
            &Case {
                band_hz: 150.0,
                noise: 0.015,
            },
            set,
            [41, 42, 43, 44],
        );
    }
}

/// Away from the truss: a random lightly damped structure (12 modes, 10-400 Hz, two inputs,
/// three outputs, D != 0), white inputs, 0.5% sensor noise (its random sensor directions
/// make failures small against noise: the exact model's detector separates them only
/// 2.5-5 times at 2%), one record split in two. The design
/// must find a detector whose contrast on the held-out part is real: each actuator's
/// residual during a total failure of it, on a record of another seed, at least 10 times its
/// healthy RMS there, and the other actuator's residual unmoved.
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn design_on_a_random_structure_from_one_record() {
    random_structure(24, 21, 30_000, &DesignParams::default(), 10.0);
}

/// The first tier's case: a smaller random structure, a shorter record, a short search.
#[test]
fn design_on_a_small_random_structure_from_one_record() {
    random_structure(
        8,
        5,
        9_000,
        &DesignParams {
            observer_order_list: Some(vec![20, 40]),
            order_list: Some(vec![8, 12, 16, 24]),
            ..Default::default()
        },
        // Its exact model's detector reaches a worst contrast of 2.5 here; the design 9.6.
        5.0,
    );
}

/// A random structure of `states` states (seed `seed`, two inputs, three outputs) designed
/// from one record of `len` samples, its detector judged against the exact model's on the
/// held-out part (and held to a worst contrast of `min_score`) and on records with each
/// actuator off over the middle third.
fn random_structure(states: usize, seed: u64, len: usize, params: &DesignParams, min_score: f64) {
    let sys = testbeds::random::structure(states, 2, 3, true, seed);
    let (off_from, off_to) = (len / 3, 2 * len / 3);
    let simulate = |seed: u64, off: Option<usize>| {
        let mut rng = testbeds::signals::rng(seed);
        let commanded = testbeds::signals::white_noise(&mut rng, 2, len, 1.0);
        let mut applied = commanded.clone();
        if let Some(i) = off {
            for v in &mut applied[i][off_from..off_to] {
                *v = 0.0;
            }
        }
        let refs: Vec<&[f64]> = applied.iter().map(Vec::as_slice).collect();
        let mut y = sys.simulate(&refs, None);
        testbeds::signals::add_relative_noise(&mut rng, &mut y, 0.005);
        (commanded, y)
    };
    let (u, y) = simulate(1, None);
    let ur: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
    let yr: Vec<&[f64]> = y.iter().map(Vec::as_slice).collect();
    let d = design(
        &[IoRecord {
            inputs: &ur,
            outputs: &yr,
        }],
        sys.dt(),
        sys.inputs().to_vec(),
        sys.outputs().to_vec(),
        params,
    )
    .unwrap();
    // The exact model's detector at its smallest horizon on the same held-out data: what
    // the identification-free method would give. The design must do at least as well.
    let held = len - (params.holdout * len as f64).round() as usize..len;
    let hu: Vec<&[f64]> = ur.iter().map(|c| &c[held.clone()]).collect();
    let hy: Vec<&[f64]> = yr.iter().map(|c| &c[held.clone()]).collect();
    let exact = imatrix::synthesize(&sys, &Default::default()).unwrap();
    let exact_contrast = monitoring::healthy::contrast(
        &[imatrix::residuals(&exact, &hy, &hu).unwrap()],
        &[imatrix::signatures(&exact, &hu).unwrap()],
    );
    let w = &d.candidates[d.chosen];
    eprintln!(
        "random {states}-state structure: chosen l {} n {} p {}, contrast {:?} (exact model: {exact_contrast:?})",
        w.observer_order, w.order, w.horizon, w.contrast
    );
    assert!(w.score >= min_score, "{:?}", w.contrast);
    let exact_worst = exact_contrast.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(
        w.score >= exact_worst,
        "design {:?}, exact {exact_contrast:?}",
        w.contrast
    );
    for i in 0..2 {
        let (u, y) = simulate(2 + i as u64, Some(i));
        let ur: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
        let yr: Vec<&[f64]> = y.iter().map(Vec::as_slice).collect();
        let e = imatrix::residuals(&d.detector, &yr, &ur).unwrap();
        let p = d.detector.horizon;
        let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
        // Residual index k is sample k + p; the fault covers samples off_from..off_to.
        let inside = |k: &Vec<f64>| rms(&k[off_from..off_to - p]);
        let outside = |k: &Vec<f64>| rms(&k[..off_from - p]);
        let own = inside(&e[i]) / outside(&e[i]);
        let other = inside(&e[1 - i]) / outside(&e[1 - i]);
        eprintln!("  actuator {} off: own {own:.1}, other {other:.2}", i + 1);
        assert!(own >= 10.0, "actuator {}: {own}", i + 1);
        assert!(
            other < 1.5,
            "actuator {}'s failure moved the other residual: {other}",
            i + 1
        );
    }
}
