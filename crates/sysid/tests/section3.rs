//! Identification of the paper's Section III system from simulated records.

use crate::common::{channels, identify_smd, order6};
use lti::StateSpace;
use std::f64::consts::PI;
use sysid::IdentifyParams;
use testbeds::smd::{self, Output, SimOptions};

/// Exact natural frequencies (Hz) and damping ratios from the continuous model.
fn exact_modes() -> Vec<(f64, f64)> {
    let (ac, ..) = smd::continuous(Output::Displacement);
    let mut m: Vec<(f64, f64)> = ac
        .eigenvalues()
        .unwrap()
        .iter()
        .filter(|s| s.im > 0.0)
        .map(|s| (s.norm() / (2.0 * PI), -s.re / s.norm()))
        .collect();
    m.sort_by(|a, b| a.0.total_cmp(&b.0));
    m
}

fn record(model: &StateSpace, seconds: f64, noise: f64, seed: u64, faulty: bool) -> smd::SimRecord {
    smd::simulate(
        model,
        &SimOptions {
            seconds,
            noise,
            seed,
            faults: if faulty {
                smd::fig2_faults()
            } else {
                Vec::new()
            },
            ..Default::default()
        },
    )
}

#[test]
fn frequencies_within_005_percent_and_damping_within_10_percent() {
    let model = smd::model(Output::Displacement);
    let exact = exact_modes();
    for seed in [1u64, 2, 3] {
        // 5,000 samples: 499.9 s at 0.1 s.
        let rec = record(&model, 499.9, 0.01, seed, false);
        assert_eq!(rec.t.len(), 5000);
        let id = identify_smd(&rec, &order6());
        assert_eq!(id.modes.len(), 3, "{:?}", id.modes);
        for (m, (f, z)) in id.modes.iter().zip(&exact) {
            let df = (m.frequency_hz - f).abs() / f;
            let dz = (m.damping_ratio - z).abs() / z;
            assert!(
                df < 5e-4,
                "seed {seed}: {} Hz vs {f} Hz ({df:e})",
                m.frequency_hz
            );
            assert!(
                dz < 0.1,
                "seed {seed}: damping {} vs {z} ({dz:e})",
                m.damping_ratio
            );
        }
        for fit in &id.fit {
            assert!(fit.simulation_nrmse.unwrap() < 0.05, "{fit:?}");
        }
    }
}

#[test]
fn acceleration_output_identifies_d_and_the_detector_works() {
    let model = smd::model(Output::Acceleration);
    let healthy = smd::simulate(
        &model,
        &SimOptions {
            output: Output::Acceleration,
            seconds: 499.9,
            noise: 0.001,
            seed: 4,
            ..Default::default()
        },
    );
    let id = identify_smd(&healthy, &order6());
    // D = M^-1 = I, identified rather than assumed.
    let d = id.model.d();
    for i in 0..3 {
        for j in 0..3 {
            let exact = if i == j { 1.0 } else { 0.0 };
            assert!(
                (d[(i, j)] - exact).abs() < 0.01,
                "D[{i},{j}] = {}",
                d[(i, j)]
            );
        }
    }
    let det = imatrix::synthesize(&id.model, &Default::default()).unwrap();
    assert_eq!(det.variant, imatrix::Variant::Acceleration);
    let faulty = smd::simulate(
        &model,
        &SimOptions {
            output: Output::Acceleration,
            noise: 0.001,
            seed: 5,
            faults: smd::fig2_faults(),
            ..Default::default()
        },
    );
    let (u, y) = channels(&faulty);
    let e = imatrix::residuals(&det, &y, &u).unwrap();
    let p = det.horizon;
    for (i, res) in e.iter().enumerate() {
        let (mut on, mut off) = (Vec::new(), Vec::new());
        for (k, v) in res.iter().enumerate() {
            let s = k + p;
            let failed = (s - p..=s).any(|t| faulty.applied[i][t] != faulty.commanded[i][t]);
            if failed {
                off.push(*v)
            } else {
                on.push(*v)
            }
        }
        let rms = |x: &[f64]| (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
        let ratio = rms(&off) / rms(&on);
        assert!(
            ratio > 10.0,
            "actuator {i}: failed/healthy RMS ratio {ratio}"
        );
    }
}

#[test]
fn era_dc_gives_the_same_modes() {
    let model = smd::model(Output::Displacement);
    let exact = exact_modes();
    let rec = record(&model, 499.9, 0.01, 7, false);
    let id = identify_smd(
        &rec,
        &IdentifyParams {
            data_correlation: Some(2),
            ..order6()
        },
    );
    assert_eq!(id.modes.len(), 3);
    for (m, (f, z)) in id.modes.iter().zip(&exact) {
        assert!(
            (m.frequency_hz - f).abs() < 5e-4 * f,
            "{} Hz vs {f} Hz",
            m.frequency_hz
        );
        assert!(
            (m.damping_ratio - z).abs() < 0.1 * z,
            "damping {} vs {z}",
            m.damping_ratio
        );
    }
}

/// `identify_with` given the OKID fit and the Hankel factorization of the same settings
/// gives exactly what `identify` gives; a factorization that keeps too few orders is
/// factored again (same result); a fit of another observer order is refused.
#[test]
fn reusing_the_fit_and_the_factorization_changes_nothing() {
    let model = smd::model(Output::Displacement);
    let rec = record(&model, 299.9, 0.01, 7, false);
    let (u, y) = channels(&rec);
    let recs = [lti::IoRecord {
        inputs: &u,
        outputs: &y,
    }];
    let names = |p: &str| (1..=3).map(|i| format!("{p}{i}")).collect::<Vec<_>>();
    let params = IdentifyParams {
        order: Some(6),
        observer_order: Some(12),
        alpha: Some(20),
        beta: Some(20),
        // The fit below is of the records as given: so must identification's be.
        keep_offsets: true,
        skip_spikes: true,
        ..Default::default()
    };
    let plain = sysid::identify(&recs, smd::DT, names("u"), names("y"), &params).unwrap();
    let fit_at = |l: usize| {
        okid::identify(
            &recs,
            &okid::OkidParams {
                observer_order: Some(l),
                ..Default::default()
            },
        )
        .unwrap()
    };
    let fit = fit_at(12);
    let ys = fit.system(era::check_size(3, 3, 20, 20, None).unwrap() + 1);
    let with = |factored: Option<&era::Factored>, markov: &okid::Markov| {
        sysid::identify_with(
            &recs,
            smd::DT,
            names("u"),
            names("y"),
            &params,
            Some(sysid::Computed { markov, factored }),
        )
    };
    let full = era::Factored::new(&ys, 20, 20, None).unwrap();
    let short = era::Factored::new(&ys, 20, 20, Some(8)).unwrap();
    let other_blocks = era::Factored::new(&ys, 19, 20, None).unwrap();
    for f in [None, Some(&full), Some(&short), Some(&other_blocks)] {
        let reused = with(f, &fit).unwrap();
        assert_eq!(format!("{:?}", reused.model), format!("{:?}", plain.model));
        assert_eq!(format!("{:?}", reused.modes), format!("{:?}", plain.modes));
        assert_eq!(
            format!("{:?}", reused.physical_modes),
            format!("{:?}", plain.physical_modes)
        );
        assert_eq!(reused.hankel_singular_values, plain.hankel_singular_values);
        assert_eq!(reused.direct_term_se, plain.direct_term_se);
    }
    let err = with(Some(&full), &fit_at(10)).unwrap_err();
    assert!(err.to_string().contains("observer order 10"), "{err}");
}

#[test]
fn every_stage_is_timed_in_order_and_the_stages_fit_in_the_whole() {
    let model = smd::model(Output::Displacement);
    let rec = record(&model, 99.9, 0.01, 3, false);
    // The default chain: order chosen by the sweep, the low band, the fit, the coherence.
    let start = std::time::Instant::now();
    let id = identify_smd(&rec, &IdentifyParams::default());
    let wall = start.elapsed().as_secs_f64();
    let names: Vec<&str> = id.timings.stages.iter().map(|s| s.name.as_str()).collect();
    let order = [
        "spikes",
        "offsets",
        "okid gram",
        "okid solve",
        "okid markov",
        "era factor",
        "era sweep",
        "era realize",
        "modes",
        "fit",
        "coherence",
    ];
    let mut at = 0;
    for stage in order {
        let k = names
            .iter()
            .position(|n| *n == stage)
            .unwrap_or_else(|| panic!("no stage {stage} in {names:?}"));
        assert!(k >= at, "{stage} out of order in {names:?}");
        at = k;
    }
    for s in &id.timings.stages {
        assert!(s.seconds >= 0.0 && s.seconds.is_finite(), "{s:?}");
        assert_eq!(s.count, 1, "{s:?}");
    }
    // The stages do not overlap: together they take no longer than the call.
    let total = id.timings.total();
    assert!(
        total <= wall * 1.01 + 1e-3,
        "stages {total} s > call {wall} s"
    );
    // And most of the call is in them (the rest: copies and checks between stages). The
    // call is a few milliseconds, and the other tests of this binary run beside it: a thread
    // descheduled between two stages (66 ms of wall for 4 ms of stages, seen in `.ci/run`)
    // only ever lengthens the call, so the best of three calls is held to it (an untimed
    // stage would fail all three).
    let share = |id: &sysid::Identified, wall: f64| id.timings.total() / wall;
    let mut best = share(&id, wall);
    for _ in 0..2 {
        let start = std::time::Instant::now();
        let again = identify_smd(&rec, &IdentifyParams::default());
        best = best.max(share(&again, start.elapsed().as_secs_f64()));
    }
    assert!(
        best >= 0.5,
        "stages {best:.3} of the call at best, in three calls"
    );
    // A model asked for at an order: no sweep choosing it, the same stages otherwise.
    let at6 = identify_smd(&rec, &order6());
    assert!(at6.timings.seconds("era realize").is_some());
    assert!(at6.timings.seconds("okid gram").is_some());
}
