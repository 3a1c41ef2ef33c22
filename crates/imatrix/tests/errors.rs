//! Synthesis errors are typed and say what to do.

use crate::common::random_system;
use faer::Mat;
use imatrix::{synthesize, SynthesisError, SynthesisParams, Variant};
use lti::StateSpace;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[test]
fn infeasible_horizon_names_the_minimum() {
    let sys = testbeds::smd::model(testbeds::smd::Output::Displacement);
    let err = synthesize(
        &sys,
        &SynthesisParams {
            horizon: Some(3),
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(matches!(
        err,
        SynthesisError::InfeasibleHorizon {
            p: 3,
            minimal: 4,
            ..
        }
    ));
    // The library names the problem and the minimum; flag advice is the CLI's.
    let text = err.to_string();
    assert!(text.contains("smallest feasible horizon is 4"), "{err}");
    assert!(!text.contains("--"), "{err}");
}

/// Eq. 9 solved with almost every singular value cut away is an approximation, not a
/// solution: its residual must be reported as large (the default cut-off solves it to
/// rounding). A residual computed from the wrong matrices, or not at all, fails one of the two.
#[test]
fn an_infeasible_eq9_system_reports_a_large_residual() {
    let sys = testbeds::smd::model(testbeds::smd::Output::Displacement);
    let exact = synthesize(&sys, &SynthesisParams::default()).unwrap();
    let truncated = synthesize(
        &sys,
        &SynthesisParams {
            rel_tol: 0.5,
            ..Default::default()
        },
    )
    .unwrap();
    for (e, t) in exact.actuators.iter().zip(&truncated.actuators) {
        assert!(e.diagnostics.eq9_residual < 1e-8, "{:?}", e.diagnostics);
        assert!(t.diagnostics.rank < e.diagnostics.rank);
        assert!(
            t.diagnostics.eq9_residual > 1e-2,
            "rank {} of {}: residual {}",
            t.diagnostics.rank,
            e.diagnostics.rank,
            t.diagnostics.eq9_residual
        );
    }
}

/// A horizon whose interaction system would not fit in memory is refused before anything is
/// allocated, with the largest horizon that fits; one that overflows `usize` likewise.
#[test]
fn a_horizon_too_large_for_memory_is_refused_with_the_largest_that_fits() {
    let sys = testbeds::smd::model(testbeds::smd::Output::Displacement);
    for p in [2_000_000, usize::MAX] {
        let err = synthesize(
            &sys,
            &SynthesisParams {
                horizon: Some(p),
                ..Default::default()
            },
        )
        .unwrap_err();
        let SynthesisError::TooLarge { largest, limit, .. } = err else {
            panic!("{err}")
        };
        // n = 6, q = r = 3, displacement: pq (n + 2 (p - 1)) entries.
        let entries = |p: usize| 3 * p * (6 + 2 * (p - 1));
        let l = largest.unwrap();
        assert!(entries(l) <= limit && entries(l + 1) > limit, "{l}");
        // ... and that horizon is accepted by the check (a small limit keeps the test fast).
        let small = SynthesisParams {
            max_system_entries: entries(40),
            ..Default::default()
        };
        let ok = synthesize(
            &sys,
            &SynthesisParams {
                horizon: Some(40),
                ..small.clone()
            },
        );
        assert!(ok.is_ok(), "{ok:?}");
        let refused = synthesize(
            &sys,
            &SynthesisParams {
                horizon: Some(41),
                ..small
            },
        );
        assert!(matches!(
            refused,
            Err(SynthesisError::TooLarge {
                largest: Some(40),
                ..
            })
        ));
    }
}

#[test]
fn fewer_outputs_than_actuators() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let sys = random_system(&mut rng, 5, 3, 2, false, 0.9);
    let err = synthesize(&sys, &SynthesisParams::default()).unwrap_err();
    assert!(
        matches!(err, SynthesisError::TooFewOutputs { q: 2, r: 3 }),
        "{err}"
    );
}

#[test]
fn an_actuator_in_the_span_of_the_others_cannot_be_isolated() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let base = random_system(&mut rng, 6, 2, 3, false, 0.9);
    // Actuator 3 pushes where actuators 1 and 2 push together.
    let b = Mat::from_fn(6, 3, |i, j| {
        if j < 2 {
            base.b()[(i, j)]
        } else {
            base.b()[(i, 0)] - 2.0 * base.b()[(i, 1)]
        }
    });
    let sys = StateSpace::with_default_names(
        base.a().clone(),
        b,
        base.c().clone(),
        Mat::zeros(3, 3),
        0.01,
    )
    .unwrap();
    let err = synthesize(
        &sys,
        &SynthesisParams {
            variant: Some(Variant::Displacement),
            ..Default::default()
        },
    )
    .unwrap_err();
    match &err {
        SynthesisError::NotIsolable { name, .. } => assert_eq!(name, "u1"),
        other => panic!("{other}"),
    }
    assert!(err.to_string().contains("cannot be isolated"));
}
